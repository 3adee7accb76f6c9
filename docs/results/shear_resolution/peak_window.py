#!/usr/bin/python3
"""Does a wider smoothing of the shear curve make one sample's Mohr-Coulomb line scatter less?

For every stored shear point with at least 3 samples of all three normal stresses (runs/calibration/*/runs/
{shear,holdout,fresh}/TAG/<stress>kPa[_seedN]/run.h5), the peak of each curve is taken as the calibration takes
it (shear_analysis.summary on the bottom half's force), smoothed over WINDOW mm of shear displacement, and one
line is fitted per sample. The scatter of those lines about their point's mean is pooled over the points.

    /usr/bin/python3 docs/results/shear_resolution/peak_window.py [RUNS_ROOT]   (default runs/calibration)
"""
import collections
import glob
import math
import os
import re
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
sys.path.insert(0, os.path.join(ROOT, "scripts", "lab"))
sys.path.insert(0, os.path.join(ROOT, "scripts", "calibration"))
import mohr_coulomb  # noqa: E402
import shear_analysis  # noqa: E402

WINDOWS_MM = (2.0, 4.0, 6.0, 10.0)  # 2 mm is the calibration's (shear_analysis.summary)
CASE = re.compile(r"(\d+p?\d*)kPa(?:_seed(\d+))?$")


def points(root):
    """{point folder: {seed: {stress tag: run.h5}}} of the points with >= 3 complete samples."""
    found = collections.defaultdict(dict)
    for kind in ("shear", "holdout", "fresh"):
        for path in glob.glob(os.path.join(root, "*", "runs", kind, "*", "*", "run.h5")):
            m = CASE.match(os.path.basename(os.path.dirname(path)))
            if m:
                found[os.path.dirname(os.path.dirname(path))].setdefault(int(m.group(2) or 11), {})[m.group(1)] = path
    out = {}
    for folder, seeds in found.items():
        full = {s: v for s, v in seeds.items() if len(v) == 3}
        if len(full) >= 3:
            out[folder] = full
    return out


def main(argv):
    root = argv[0] if argv else os.path.join(ROOT, "runs", "calibration")
    pts = points(root)
    fits = {w: collections.defaultdict(list) for w in WINDOWS_MM}
    for folder, seeds in sorted(pts.items()):
        for seed, cases in sorted(seeds.items()):
            runs = [shear_analysis.read_run(cases[k])[0] for k in sorted(cases)]
            for w in WINDOWS_MM:
                rows = [shear_analysis.summary(r, window=w / 1e3, which="tau_bottom") for r in runs]
                phi, c, _ = mohr_coulomb.fit([r["sigma"] for r in rows], [r["peak"] for r in rows])
                fits[w][folder].append((phi, c / 1e3))
    n = sum(len(v) for v in pts.values())
    print(f"{len(pts)} points, {n} samples (3 normal stresses each)")
    print("| smoothing window | pooled sd of one sample's phi | of its c | dof | mean change of phi | of c "
          "| samples per stress for 1 deg / 1 kPa |")
    print("|---|---|---|---|---|---|---|")
    base = fits[WINDOWS_MM[0]]
    for w in WINDOWS_MM:
        ss = np.zeros(2)
        dof = 0
        shift = []
        for folder, lines in fits[w].items():
            a = np.array(lines)
            ss += ((a - a.mean(axis=0)) ** 2).sum(axis=0)
            dof += len(a) - 1
            shift.extend(list(a - np.array(base[folder])))
        sd = np.sqrt(ss / dof)
        mean_shift = np.mean(np.array(shift), axis=0)
        need = [math.ceil((1.96 * s) ** 2) for s in sd]
        print(f"| {w:g} mm | {sd[0]:.2f} deg | {sd[1]:.2f} kPa | {dof} | {mean_shift[0]:+.2f} deg | "
              f"{mean_shift[1]:+.2f} kPa | {need[0]} / {need[1]} |")


if __name__ == "__main__":
    main(sys.argv[1:])
