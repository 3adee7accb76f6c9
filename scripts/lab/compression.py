#!/usr/bin/python3
"""Confined compression test of thesis section 5.3: the assembly stiffness from the loading branches.

    /usr/bin/python3 scripts/lab/compression.py [--out runs/lab/compression] [--jobs N] [--kn 3.2e5,3.2e4]
                                                [--ks-ratio 1.0,0.1] [--analyse RUN.h5 ...]

Runs scripts/lab/lab_decks.py compression() for each particle stiffness (default the used 3.2e5 N/m of table
5.3.2 and the calibrated 3.2e4 N/m of table 5.3.1) as separate `dem run` processes (lab_runs.py: parallel,
resumable), and for each --ks-ratio R (ks = R kn; default 1, the thesis's ks = kn), then for each run:
  force F = the lid's load (wall.lid.fz), displacement u = the lid's servo travel (wall.lid.servo_offset)
  from where it was when F first reached 1 kN,
  each loading branch (the servo target rising, wall.lid.servo_target) gives the slope of the straight line
  through its points at 15 kN and 45 kN (section 5.3; linear interpolation between samples),
  the mean of the four slopes is the assembly stiffness, printed beside table 5.3.1's required 1.12e6 N/m
  (and the thesis's own 8.02e6 N/m at kn = 3.2e5, table 5.3.2; 1.16e6 N/m at kn = 3.2e4, table 5.3.1).
Writes OUT/compression.csv, OUT/compression.h5 (curves and slopes) and OUT/compression.png (the loops).
"""
import argparse
import csv
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import lab_decks  # noqa: E402
import lab_runs  # noqa: E402

REQUIRED = 1.12e6  # N/m, table 5.3.1
THESIS = {3.2e5: 8.02e6, 3.2e4: 1.16e6}  # assembly stiffness the thesis got, tables 5.3.2 and 5.3.1
F_LO, F_HI = 15e3, 45e3  # N, section 5.3


def read(path):
    import h5py
    with h5py.File(path, "r") as f:
        ts = f["/timeseries"]
        return {k: ts[k][()] for k in ("time", "wall.lid.fz", "wall.lid.servo_offset", "wall.lid.servo_target")}


def crossing(u, F, level):
    """u where F first reaches `level` along the branch (linear interpolation), or None."""
    k = np.nonzero(F >= level)[0]
    if len(k) == 0 or k[0] == 0:
        return None
    i = k[0]
    return u[i - 1] + (level - F[i - 1]) * (u[i] - u[i - 1]) / (F[i] - F[i - 1])


def loading_slopes(s):
    """Slopes (N/m) of the loading branches between F_LO and F_HI, and the displacement zero."""
    F, u, target = s["wall.lid.fz"], s["wall.lid.servo_offset"], s["wall.lid.servo_target"]
    touched = np.nonzero(F >= 1e3)[0]
    u0 = u[touched[0]] if len(touched) else 0.0
    rising = np.diff(target, prepend=target[0]) > 0
    slopes = []
    starts = np.nonzero(rising & ~np.roll(rising, 1))[0]
    for a in starts:
        b = a
        while b < len(rising) and rising[b]:
            b += 1
        lo, hi = crossing(u[a:b], F[a:b], F_LO), crossing(u[a:b], F[a:b], F_HI)
        if lo is not None and hi is not None and hi > lo:
            slopes.append((F_HI - F_LO) / (hi - lo))
    return slopes, u0


def main(argv=None):
    ap = argparse.ArgumentParser(description="confined compression (thesis 5.3): assembly stiffness")
    ap.add_argument("--out", default=os.path.join(lab_runs.ROOT, "runs", "lab", "compression"))
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--kn", default="3.2e5,3.2e4", help="particle stiffnesses N/m, comma-separated")
    ap.add_argument("--ks-ratio", default="1.0", help="ks / kn, comma-separated (every kn runs with each)")
    ap.add_argument("--period", type=float, default=2.0, help="length of one load cycle, s")
    ap.add_argument("--dem", default=None)
    ap.add_argument("--analyse", nargs="*", help="only analyse these run.h5 files")
    a = ap.parse_args(argv)
    if a.analyse:
        runs = {p: None for p in a.analyse}
    else:
        cases = {}
        ratios = [float(r) for r in a.ks_ratio.split(",")]
        for kn in (float(k) for k in a.kn.split(",")):
            for ratio in ratios:
                tag = f"kn{kn:.2g}".replace(".", "p").replace("+0", "").replace("+", "")
                if ratio != 1.0:
                    tag += f"_ks{ratio:g}".replace(".", "p")
                cases[os.path.join(a.out, tag)] = (kn, lab_decks.compression(period=a.period,
                                                                             params=dict(kn=kn, ks=ratio * kn)))
        print(f"compression: {len(cases)} cases in {a.out}, {a.jobs} at a time", flush=True)
        lab_runs.run_all(lab_runs.find_dem(a.dem), {f: t for f, (_, t) in cases.items()}, a.jobs)
        runs = {os.path.join(f, "run.h5"): kn for f, (kn, _) in cases.items()}
        os.makedirs(a.out, exist_ok=True)
    results = []
    for path, kn in runs.items():
        s = read(path)
        slopes, u0 = loading_slopes(s)
        mean = float(np.mean(slopes)) if slopes else float("nan")
        results.append((path, kn, slopes, mean, s, u0))
        secs = lab_runs.engine_seconds(os.path.dirname(path))
        ref = f", thesis {THESIS[kn]:.3g} N/m" if kn in THESIS else ""
        later = f", cycles 2-{len(slopes)} {np.mean(slopes[1:]):.3g} N/m" if len(slopes) > 1 else ""
        print(f"  {path}: kn {kn if kn else '?'}: loading slopes 15-45 kN " + ", ".join(f"{x:.3g}" for x in slopes) +
              f" N/m; mean {mean:.3g} N/m{later} (required {REQUIRED:.3g}{ref})" + (f"; {secs:.0f} s wall" if secs else ""))
    if a.analyse:
        return 0
    import h5py
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    with open(os.path.join(a.out, "compression.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "particle_kn_N_per_m", "slopes_N_per_m", "mean_slope_N_per_m", "required_N_per_m", "thesis_N_per_m"])
        for path, kn, slopes, mean, _, _ in results:
            w.writerow([os.path.basename(os.path.dirname(path)), f"{kn:g}", " ".join(f"{x:.4g}" for x in slopes), f"{mean:.4g}",
                        f"{REQUIRED:g}", f"{THESIS.get(kn, float('nan')):g}"])
    fig, ax = plt.subplots(figsize=(7, 4.5))
    with h5py.File(os.path.join(a.out, "compression.h5"), "w") as h:
        for path, kn, slopes, mean, s, u0 in results:
            g = h.create_group(os.path.basename(os.path.dirname(path)))
            g.create_dataset("displacement", data=s["wall.lid.servo_offset"] - u0).attrs["units"] = "m"
            g.create_dataset("force", data=s["wall.lid.fz"]).attrs["units"] = "N"
            g.attrs["slopes"], g.attrs["mean_slope"], g.attrs["particle_kn"] = slopes, mean, kn
            on = s["wall.lid.fz"] >= 0.0
            on &= np.cumsum(s["wall.lid.fz"] >= 1e3) > 0  # from the first contact on
            ax.plot(1e3 * (s["wall.lid.servo_offset"][on] - u0), s["wall.lid.fz"][on] / 1e3, lw=0.8,
                    label=f"{os.path.basename(os.path.dirname(path))}: mean slope {mean:.3g} N/m")
    ax.axhline(F_LO / 1e3, color="0.7", lw=0.5)
    ax.axhline(F_HI / 1e3, color="0.7", lw=0.5)
    ax.set_xlabel("lid displacement (mm)")
    ax.set_ylabel("lid force (kN)")
    ax.set_title(f"confined compression, 4 cycles 0-50 kN (required slope {REQUIRED:.3g} N/m)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "compression.png"), dpi=120)
    plt.close(fig)
    print(f"wrote {a.out}/compression.csv, compression.h5, compression.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
