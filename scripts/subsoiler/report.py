#!/usr/bin/env python3
"""Report of a subsoiler sweep: tables E.1.1, E.1.2, E.2.1, E.2.2 and figures 7.4.1, 7.4.2, 7.5.1, 7.6.1, 7.6.2, E.1.1.

    /usr/bin/python3 scripts/subsoiler/report.py SWEEP_DIR [--out DIR] [--entry M] [--exit M] [--sphere NAME]

SWEEP_DIR holds one time-series file per case, named <case>.h5 (cases.py: no_vibration, run1_12p7Hz, ...;
<stem>_particles.h5 snapshot files are ignored). Writes into DIR (default SWEEP_DIR/report): table_E_1_1.md/.csv,
table_E_1_2.*, table_E_2_1.*, table_E_2_2.*, results.csv (every number of every case), summary.md and the
PNGs, and prints the summary. The steady-state rule is in steady.py; the power definitions in power.py.
Exit status: 0, or 1 if no case could be analysed.
"""
import argparse
import csv
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import analysis  # noqa: E402
import cases  # noqa: E402
import figures  # noqa: E402
import series  # noqa: E402
import tables  # noqa: E402
import thesis_data  # noqa: E402


def find_case_files(sweep_dir):
    """{case name: path} of the *.h5 files of the sweep directory that follow cases.py's naming."""
    found, other = {}, []
    for entry in sorted(os.listdir(sweep_dir)):
        if not entry.endswith(".h5") or entry.endswith("_particles.h5"):
            continue
        stem = entry[:-3]
        if cases.parse_case_name(stem):
            found[stem] = os.path.join(sweep_dir, entry)
        else:
            other.append(stem)
    return found, other


def analyse_all(files, entry=None, exit_margin=None, log=print, decks_dir=None):
    """Read and analyse every case file; returns (series by case, results by case, baseline result or None),
    keyed by the canonical case name of cases.py (the file may be named run1_20p0Hz for run1_20Hz)."""
    runs, results = {}, {}
    for stem, path in files.items():
        case = cases.case_of(stem)
        if case is None:
            log(f"{stem}: not a case of table 6.2.1; skipped")
            continue
        if case.name in results:
            log(f"{stem}: a second file for case {case.name}; skipped")
            continue
        deck_path = os.path.join(decks_dir, stem + ".toml") if decks_dir else None
        try:
            s = series.read_run(path, deck_path=deck_path)
            runs[case.name] = s
            results[case.name] = analysis.analyse(case.name, case.run, s, entry, exit_margin)
        except (ValueError, KeyError, OSError) as err:
            log(f"{stem}: not analysed: {err}")
    baseline = results.get("no_vibration")
    analysis.compare_with_baseline(results.values(), baseline)
    return runs, results, baseline


def results_csv(path, results):
    keys = ["name", "run", "amplitude", "frequency", "speed", "velocity_ratio", "t_start", "t_end", "periods",
            "draft", "vertical", "moment", "torque", "draft_power", "vibration_power", "total_power", "work_rate",
            "drift", "draft_reduction", "power_ratio", "notes"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in sorted(results.values(), key=lambda r: (r.run, r.frequency)):
            d = dict(vars(r), t_start=r.window.t_start, t_end=r.window.t_end, periods=r.window.periods,
                     notes="; ".join(r.notes))
            w.writerow([d[k] for k in keys])


def shape_lines(results, thesis):
    """The fig. 7.4.1 shape check (rise, then flatten) for our runs and, for reference, the thesis's."""
    lines = []
    for run in (1, 2):
        ours = [r for r in results.values() if r.run == run]
        if ours:
            rises, flattens, text = analysis.rises_then_flattens([r.velocity_ratio for r in ours],
                                                                 [r.draft_reduction for r in ours])
            if rises is None:
                verdict = "not judged"
            elif rises and flattens:
                verdict = "rises and then flattens"
            else:
                verdict = ("does NOT rise and then flatten" + ("" if rises else " (no rise)")
                           + ("" if flattens else " (no flattening)"))
            lines.append(f"- run {run} (ours, {len(ours)} cases): draft reduction vs velocity ratio {verdict}; {text}")
        x = [v["velocity_ratio"] for k, v in thesis.items() if k[0] == run]
        y = [v["draft_reduction_pct"] for k, v in thesis.items() if k[0] == run]
        rises, flattens, text = analysis.rises_then_flattens(x, y)
        lines.append(f"- run {run} (thesis): {'rises and then flattens' if rises and flattens else 'other'}; {text}")
    return lines


def summary_text(results, baseline, thesis, field, missing, unknown):
    out = ["# Subsoiler sweep summary", ""]
    if baseline is None:
        out.append("No no_vibration case: draft reductions and power ratios are not available.")
    for r in sorted(results.values(), key=lambda r: (r.run, r.frequency)):
        t = thesis.get((r.run, r.frequency if r.run else 0.0))
        ref = (f" | thesis {t['draft_N']:.1f} N, {t['draft_reduction_pct']:.2f} %, ratio {t['power_ratio']:.3f}"
               if t else "")
        out.append(f"- {r.name}: ratio {r.velocity_ratio:.3f}, window {r.window.t_start:.3f}-{r.window.t_end:.3f} s"
                   f" ({r.window.periods} periods), draft {r.draft:.1f} N, reduction {r.draft_reduction:.2f} %,"
                   f" torque {r.torque:.3f} N m, power {r.total_power:.1f} W, ratio {r.power_ratio:.3f}{ref}")
        out += [f"    note: {n}" for n in r.notes]
    out += ["", "Shape of fig. 7.4.1:"] + shape_lines(results, thesis)
    if field:
        out += ["", f"Field (12.7 Hz, ratio {field['velocity_ratio']}): reduction {field['reduction_pct']:g} % "
                f"(table 4.5.1), D.1.1 average {field['d11_average_pct']:g} % over {field['runs']} runs, "
                f"min-max {field['reduction_min_pct']:g}-{field['reduction_max_pct']:g} %. "
                "16.1 Hz field data are held out (D.1.2); no 8.71 Hz field data are tabulated."]
    if missing:
        out += ["", "Missing cases: " + ", ".join(missing)]
    if unknown:
        out += ["", "Ignored files (not a case name of cases.py): " + ", ".join(unknown)]
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep_dir")
    ap.add_argument("--out", help="report directory (default SWEEP_DIR/report)")
    ap.add_argument("--entry", type=float, help="m the share travels into the bin before the window (default 2 x depth)")
    ap.add_argument("--exit", type=float, dest="exit_margin", help="m before the far wall where the window ends (default 1 x depth)")
    ap.add_argument("--sphere", help="measurement sphere of fig. 7.6.2 (default: the name ending in 4)")
    ap.add_argument("--data-dir", help="transcribed thesis tables (default $DEM_DATA_DIR or ../shared/data)")
    ap.add_argument("--decks", default=os.path.join(os.path.dirname(os.path.dirname(HERE)), "inputs", "subsoiler"),
                    help="where <case>.toml lies, to merge its includes when no <case>.resolved.toml is present")
    ap.add_argument("--no-figures", action="store_true")
    a = ap.parse_args(argv)
    out = a.out or os.path.join(a.sweep_dir, "report")
    os.makedirs(out, exist_ok=True)
    data = a.data_dir or thesis_data.data_dir()
    if os.path.isdir(data):
        thesis = thesis_data.simulation_tables(data)
        field = thesis_data.field_12p7hz(data)
        no_data = None
    else:
        # A clone away from the project's shared/ folder: our numbers still stand; say why the thesis's are missing.
        thesis, field = {}, None
        no_data = (f"The thesis's and the field's values are left out: no data directory {data} "
                   "(give --data-dir or set DEM_DATA_DIR to the transcribed tables, ../shared/data of the project).")
        print(f"report.py: {no_data}", file=sys.stderr)
    files, unknown = find_case_files(a.sweep_dir)
    runs, results, baseline = analyse_all(files, a.entry, a.exit_margin, decks_dir=a.decks)
    missing = [c.name for c in cases.CASES if c.name not in results]
    for name, title, (cols, rows) in (
            ("table_E_1_1", "Table E.1.1: draft force, run 1 (30 mm)", tables.draft_table(1, thesis, results, field)),
            ("table_E_1_2", "Table E.1.2: draft force, run 2 (40 mm), relative to the one no-vibration run",
             tables.draft_table(2, thesis, results, field)),
            ("table_E_2_1", "Table E.2.1: power, run 1 (30 mm)", tables.power_table(1, thesis, results)),
            ("table_E_2_2", "Table E.2.2: power, run 2 (40 mm)", tables.power_table(2, thesis, results))):
        with open(os.path.join(out, name + ".md"), "w") as f:
            f.write(tables.markdown(title, cols, rows))
        tables.write_csv(os.path.join(out, name + ".csv"), cols, rows)
    results_csv(os.path.join(out, "results.csv"), results)
    if not a.no_figures and results:
        figures.all_figures(out, runs, results, thesis, field, a.sphere)
    text = summary_text(results, baseline, thesis, field, missing, unknown)
    if no_data:
        text += "\n" + no_data + "\n"
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write(text)
    print(text, end="")
    print(f"report written to {out}")
    return 0 if results else 1


if __name__ == "__main__":
    sys.exit(main())
