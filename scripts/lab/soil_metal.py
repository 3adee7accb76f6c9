#!/usr/bin/python3
"""Soil/metal friction of thesis section 5.5: the wall friction coefficient that gives the measured 38.23 deg.

    /usr/bin/python3 scripts/lab/soil_metal.py [--mu 1.5] [--mu 0.8 ...] [--jobs N]

For each wall friction coefficient, the shear test with the bottom half replaced by a steel plate (fig. 5.5.1;
shear.py --steel-bottom MU, thesis particles and bonds in the top half) at the three normal stresses, and the
Mohr-Coulomb fit of the peaks: the soil/metal friction angle and adhesion, against table C.2.1 (38.23 deg,
0.8 kPa; the adhesion cannot be modelled: there are no ball-wall bonds, as in the thesis). With two or more
coefficients, the one giving 38.23 deg is interpolated linearly in tan(phi) (the thesis found 1.5).
"""
import argparse
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import shear  # noqa: E402

TARGET = 38.23  # deg, table C.2.1


def main(argv=None):
    ap = argparse.ArgumentParser(description="soil/metal friction (thesis 5.5)")
    ap.add_argument("--mu", type=float, action="append", help="wall friction coefficient(s) (default 1.5)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--dem", default=None)
    a = ap.parse_args(argv)
    results = []
    for mu in a.mu or [1.5]:
        args = ["--steel-bottom", f"{mu:g}", "--jobs", str(a.jobs)] + (["--dem", a.dem] if a.dem else [])
        shear.main(args)
        out = os.path.join(shear.lab_runs.ROOT, "runs", "lab", "shear", f"steel_mu{mu:g}".replace(".", "p"))
        _, _, (phi, c, _) = shear.analyse([os.path.join(out, shear.lab_decks.kpa_tag(s)) for s in shear.lab_decks.NORMAL_STRESSES])
        results.append((mu, phi, c))
        print(f"wall friction {mu:g}: soil/metal phi {phi:.2f} deg (measured {TARGET}), adhesion {c / 1e3:.2f} kPa (measured 0.8)")
    results.sort()
    for (m0, p0, _), (m1, p1, _) in zip(results, results[1:]):
        t0, t1, tt = (math.tan(math.radians(p)) for p in (p0, p1, TARGET))
        if (t0 - tt) * (t1 - tt) <= 0 and t1 != t0:
            print(f"wall friction for {TARGET} deg: {m0 + (tt - t0) * (m1 - m0) / (t1 - t0):.3f} (interpolated; thesis 1.5)")
            break
    else:
        if len(results) > 1:
            print(f"{TARGET} deg is not between the simulated angles: widen the --mu range")
    return 0


if __name__ == "__main__":
    sys.exit(main())
