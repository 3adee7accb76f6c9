#!/usr/bin/python3
"""Would a shorter end rule for the shear stage keep the peaks?

The shear stage ends once the bottom half's x force has fallen to 0.85 of its largest value ([stage.end_after_peak],
drop 0.15, tracked from 10 mm of travel). The rule tried here instead ends it HOLD mm of travel after the force
last set a new maximum. For every stored direct-shear curve (runs/calibration/*/runs/{shear,holdout,fresh}),
the curve is cut where that rule would have ended it, and its peak (shear_analysis.summary, as the calibration
takes it) is compared with the peak of the whole curve.

    /usr/bin/python3 docs/results/shear_resolution/end_rule.py [RUNS_ROOT]   (default runs/calibration)
"""
import glob
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
sys.path.insert(0, os.path.join(ROOT, "scripts", "lab"))
import shear_analysis  # noqa: E402

HOLDS_MM = (3.0, 5.0, 7.5, 10.0)
AFTER = 0.010  # m: the deck's end_after, where the watch starts


def stop_index(d, force, hold):
    """Rows kept by the hold rule: up to the first row `hold` past the last new maximum of |force|."""
    best, at = -1.0, None
    for i in range(len(d)):
        if d[i] < AFTER:
            continue
        if abs(force[i]) > best:
            best, at = abs(force[i]), d[i]
        elif d[i] - at >= hold:
            return i + 1
    return len(d)


def main(argv):
    root = argv[0] if argv else os.path.join(ROOT, "runs", "calibration")
    paths = sorted(p for kind in ("shear", "holdout", "fresh")
                   for p in glob.glob(os.path.join(root, "*", "runs", kind, "*", "*", "run.h5")))
    change = {h: [] for h in HOLDS_MM}
    kept = {h: [] for h in HOLDS_MM}
    for path in paths:
        run, _ = shear_analysis.read_run(path)
        d = run["displacement"]
        if run["metal"] or len(d) < 50:
            continue
        whole = shear_analysis.summary(run, which="tau_bottom")["peak"]
        for h in HOLDS_MM:
            k = stop_index(d, run["tau_bottom"], h / 1e3)
            cut = {key: (v[:k] if isinstance(v, np.ndarray) and len(v) == len(d) else v) for key, v in run.items()}
            change[h].append(shear_analysis.summary(cut, which="tau_bottom")["peak"] / whole - 1.0)
            kept[h].append(d[k - 1] / d[-1])
    print(f"{len(change[HOLDS_MM[0]])} direct-shear curves")
    print("| hold | peaks changed | largest change | mean change | shear travel kept (mean) |")
    print("|---|---|---|---|---|")
    for h in HOLDS_MM:
        e = np.array(change[h])
        print(f"| {h:g} mm | {int(np.sum(np.abs(e) > 1e-12))} | {100 * np.abs(e).max():.1f} % | {100 * e.mean():+.2f} % "
              f"| {100 * np.mean(kept[h]):.1f} % |")


if __name__ == "__main__":
    main(sys.argv[1:])
