#!/usr/bin/env python3
"""Plot the columns of a subsoil-dem time-series file (written by dem::TimeSeriesFile).

    python3 scripts/plot_timeseries.py FILE.h5 [--columns a,b] [--out DIR]

Prints the file's row count and its columns with units, then writes one PNG per column
(DIR/NAME.png, the column against time). Needs h5py, numpy and matplotlib (Debian:
python3-h5py python3-matplotlib). The file may still be open by a running simulation: it is read
without HDF5 file locking, and a half-written last row (a column shorter than time) is cut off.
"""
import argparse
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import h5py
    import numpy as np
except ImportError as err:  # e.g. a pyenv python3 ahead of Debian's /usr/bin/python3 on PATH
    sys.exit(f"error: {err}; needs h5py, numpy and matplotlib (Debian: apt-get install python3-h5py "
             f"python3-matplotlib, then run with /usr/bin/python3)")


def text(value):
    """Attribute/dataset string as str (fixed-length strings come back as bytes)."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bytes, np.bytes_)):
        return value.decode("utf-8", errors="replace")
    return str(value)


def open_file(path):
    try:
        return h5py.File(path, "r", locking=False)
    except TypeError:  # h5py older than 3.5 has no locking argument
        os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
        return h5py.File(path, "r")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", help="time-series HDF5 file")
    parser.add_argument("--columns", help="comma-separated column names to plot (default: all)")
    parser.add_argument("--out", default=".", help="directory for the PNGs (default: .)")
    args = parser.parse_args(argv)

    try:
        f = open_file(args.file)
    except OSError as err:
        print(f"error: cannot open {args.file}: {err}", file=sys.stderr)
        return 2
    with f:
        if "timeseries" not in f or "time" not in f["timeseries"]:
            print(f"error: {args.file} has no /timeseries/time: not a time-series file", file=sys.stderr)
            return 2
        group = f["timeseries"]
        names = [n for n in group.keys() if n != "time"]  # creation order where the file tracks it
        data = {n: group[n][...] for n in ["time"] + names}
        units = {n: text(group[n].attrs.get("units", "")) for n in data}
        rows = min(len(v) for v in data.values())

        print(f"{args.file}: {rows} rows")
        if "run" in f:
            run = f["run"]
            for key in ("code_version", "created"):
                if key in run.attrs:
                    print(f"  {key}: {text(run.attrs[key])}")
        for n in ["time"] + names:
            print(f"  {n} [{units[n]}]" if units[n] else f"  {n} [-]")

    if args.columns:
        wanted = [c.strip() for c in args.columns.split(",") if c.strip()]
        unknown = [c for c in wanted if c not in names]
        if unknown:
            print(f"error: no column(s) {', '.join(unknown)} in {args.file}; have: {', '.join(names)}",
                  file=sys.stderr)
            return 2
    else:
        wanted = names

    os.makedirs(args.out, exist_ok=True)
    t = data["time"][:rows]
    time_label = f"time [{units['time']}]" if units["time"] else "time"
    for n in wanted:
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(t, data[n][:rows], lw=1.0)
        ax.set_xlabel(time_label)
        ax.set_ylabel(f"{n} [{units[n]}]" if units[n] else n)
        ax.set_title(f"{os.path.basename(args.file)}: {n}")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        out = os.path.join(args.out, f"{n}.png")
        fig.savefig(out, dpi=100)
        plt.close(fig)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
