#!/usr/bin/env python3
"""The sweep on several independent beds (realisations): per case, the spread of the draft and of the draft
reduction between beds, and the shape of fig. 7.4.1 on the means.

    /usr/bin/python3 scripts/subsoiler/realisations.py docs/results/thesis_sweep_2026-12-25 \\
        runs/subsoiler_seed2027/report runs/subsoiler_seed2028/report --out OUT [--labels 2026,2027,2028]

Each argument is the results.csv of one report.py run (or a directory holding it, or holding report/results.csv);
each realisation's reduction is taken against its own bed's no-vibration run, as report.py computes it. A bed is
one realisation of the random pour (make_decks.py --seed), so the spread between beds is the uncertainty of one
case's number that one bed cannot show. Writes OUT/realisations.md, OUT/realisations.csv and
OUT/fig_7_4_1_realisations.png (mean and one standard deviation, each bed's points behind).

The step between neighbouring cases is compared with its standard error, sqrt(se1^2 + se2^2), se = sd / sqrt(n):
a step below two standard errors is not told apart from bed-to-bed scatter.
"""
import argparse
import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import analysis  # noqa: E402
import thesis_data  # noqa: E402

FIELDS = ("draft", "draft_reduction", "power_ratio")


def results_path(arg):
    for p in (arg, os.path.join(arg, "results.csv"), os.path.join(arg, "report", "results.csv")):
        if os.path.isfile(p):
            return p
    raise FileNotFoundError(f"{arg}: no results.csv there (run report.py on the sweep directory first)")


def read_results(path):
    """{case name: {run, velocity_ratio, draft, draft_reduction, power_ratio}} of one report's results.csv."""
    out = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            out[r["name"]] = {"run": int(r["run"]), "frequency": float(r["frequency"]),
                              "velocity_ratio": float(r["velocity_ratio"]),
                              **{k: float(r[k]) for k in FIELDS}}
    return out


def mean_sd(values):
    """Mean, sample standard deviation (nan for one value) and standard error of the mean."""
    n = len(values)
    m = sum(values) / n
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1)) if n > 1 else float("nan")
    return m, sd, sd / math.sqrt(n) if n > 1 else float("nan")


def combine(realisations):
    """realisations: [{case: row}] -> [{case, run, velocity_ratio, n, <field>_values, <field>_mean, _sd, _se}],
    the cases in order of run and ratio; a case enters with the beds that have it."""
    names = sorted({n for r in realisations for n in r},
                   key=lambda n: next((r[n]["run"], r[n]["velocity_ratio"]) for r in realisations if n in r))
    rows = []
    for name in names:
        have = [r[name] for r in realisations if name in r]
        row = {"case": name, "run": have[0]["run"], "frequency": have[0]["frequency"],
               "velocity_ratio": have[0]["velocity_ratio"], "n": len(have)}
        for k in FIELDS:
            vals = [h[k] for h in have]
            row[k + "_values"] = vals
            row[k + "_mean"], row[k + "_sd"], row[k + "_se"] = mean_sd(vals)
        rows.append(row)
    return rows


def steps(rows, run):
    """[(from case, to case, step of the mean reduction, its standard error)] between neighbouring cases."""
    r = [x for x in rows if x["run"] == run]
    out = []
    for a, b in zip(r, r[1:]):
        se = math.sqrt(a["draft_reduction_se"] ** 2 + b["draft_reduction_se"] ** 2)
        out.append((a["case"], b["case"], b["draft_reduction_mean"] - a["draft_reduction_mean"], se))
    return out


def shape(rows, run):
    r = [x for x in rows if x["run"] == run]
    rises, flattens, text = analysis.rises_then_flattens([x["velocity_ratio"] for x in r],
                                                         [x["draft_reduction_mean"] for x in r])
    if rises is None:
        return f"not judged; {text}"
    verdict = "rises and then flattens" if rises and flattens else (
        "does NOT rise and then flatten" + ("" if rises else " (no rise)") + ("" if flattens else " (no flattening)"))
    return f"{verdict}; {text}"


def fmt(x, digits=1):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def markdown(rows, labels, thesis):
    out = ["# The sweep on several beds", "",
           f"Beds (fill seeds or labels): {', '.join(labels)}. Each bed's reduction is against its own no-vibration "
           "run. sd: sample standard deviation between beds; se = sd / sqrt(n).", "",
           "| case | ratio | n | draft per bed (N) | draft mean ± sd | reduction per bed (%) | reduction mean ± sd (se) "
           "| thesis reduction | power ratio mean ± sd |",
           "|---|---|---|---|---|---|---|---|---|"]
    for x in rows:
        t = thesis.get((x["run"], x["frequency"] if x["run"] else 0.0))
        out.append(
            f"| {x['case']} | {x['velocity_ratio']:.2f} | {x['n']} | {', '.join(fmt(v) for v in x['draft_values'])} "
            f"| {fmt(x['draft_mean'])} ± {fmt(x['draft_sd'])} "
            f"| {', '.join(fmt(v) for v in x['draft_reduction_values'])} "
            f"| {fmt(x['draft_reduction_mean'])} ± {fmt(x['draft_reduction_sd'])} ({fmt(x['draft_reduction_se'])}) "
            f"| {fmt(t['draft_reduction_pct']) if t else '—'} "
            f"| {fmt(x['power_ratio_mean'], 3)} ± {fmt(x['power_ratio_sd'], 3)} |")
    for run in (1, 2):
        if not any(x["run"] == run for x in rows):
            continue
        out += ["", f"Run {run}: the mean reduction {shape(rows, run)}.", "",
                "| step | change of the mean reduction (points) | standard error | change / se |", "|---|---|---|---|"]
        for a, b, d, se in steps(rows, run):
            out.append(f"| {a} → {b} | {d:+.2f} | {fmt(se, 2)} | {fmt(d / se if se > 0 else float('nan'), 1)} |")
    return "\n".join(out) + "\n"


def write_csv(path, rows):
    keys = ["case", "run", "frequency", "velocity_ratio", "n"] + [f"{k}_{s}" for k in FIELDS for s in ("mean", "sd", "se")]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys + [k + "_values" for k in FIELDS])
        for x in rows:
            w.writerow([x[k] for k in keys] + [" ".join(repr(v) for v in x[k + "_values"]) for k in FIELDS])


def figure(path, rows, thesis):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import figures
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for run in (1, 2):
        r = [x for x in rows if x["run"] == run]
        if not r:
            continue
        colour, marker = figures.RUN_STYLE[run]
        for x in r:
            ax.plot([x["velocity_ratio"]] * x["n"], x["draft_reduction_values"], marker, color=colour, alpha=0.3, ms=4)
        ax.errorbar([x["velocity_ratio"] for x in r], [x["draft_reduction_mean"] for x in r],
                    yerr=[0.0 if math.isnan(x["draft_reduction_sd"]) else x["draft_reduction_sd"] for x in r],
                    marker=marker, color=colour, capsize=3, label=f"ours, run {run}: mean ± sd over beds")
        tx, ty = figures._thesis_points(thesis, run, "draft_reduction_pct")
        if tx:
            ax.plot(tx, ty, marker=marker, color=colour, ls="--", mfc="none", label=f"thesis, run {run}")
    ax.set_xlabel("velocity ratio (peak share speed / forward speed)")
    ax.set_ylabel("draft reduction (%)")
    ax.set_title("Fig. 7.4.1 over several beds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return figures._save(fig, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", nargs="+", help="results.csv of each bed's report (or its directory)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--labels", help="comma-separated names of the beds (default: the arguments)")
    ap.add_argument("--data-dir", help="transcribed thesis tables (default $DEM_DATA_DIR or ../shared/data)")
    ap.add_argument("--no-figures", action="store_true")
    a = ap.parse_args(argv)
    labels = a.labels.split(",") if a.labels else a.results
    if len(labels) != len(a.results):
        ap.error(f"--labels names {len(labels)} beds, {len(a.results)} results given")
    try:
        realisations = [read_results(results_path(p)) for p in a.results]
    except (FileNotFoundError, KeyError, ValueError) as e:
        print(f"realisations.py: {e}", file=sys.stderr)
        return 2
    data = a.data_dir or thesis_data.data_dir()
    thesis = thesis_data.simulation_tables(data) if os.path.isdir(data) else {}
    rows = combine(realisations)
    os.makedirs(a.out, exist_ok=True)
    text = markdown(rows, labels, thesis)
    with open(os.path.join(a.out, "realisations.md"), "w") as f:
        f.write(text)
    write_csv(os.path.join(a.out, "realisations.csv"), rows)
    if not a.no_figures:
        figure(os.path.join(a.out, "fig_7_4_1_realisations.png"), rows, thesis)
    print(text, end="")
    print(f"written to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
