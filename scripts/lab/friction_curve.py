#!/usr/bin/python3
"""The friction angle against the particle friction coefficient (issue 5: "measure the curve of phi against the
particle friction coefficient"), from direct shear tests at three normal stresses per coefficient.

    /usr/bin/python3 scripts/lab/friction_curve.py [--mu 0,0.25,0.5,1.0,1.3] [--small | thesis box options]
                                                   [--param kn=3.2e4 ...] [--jobs N]

--small (default) uses the CI box (150 mm, unbonded, radii 6-9 mm, 5/10/20 kPa: seconds per run); without it the
thesis box (600 mm, radii 10-15 mm, the thesis's bonds unless --param bonded=false; minutes per run).
Prints, per coefficient, the Mohr-Coulomb phi and c through the peaks and the mean residual angle, and writes
OUT/friction_curve.csv and .png.
"""
import argparse
import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import lab_decks  # noqa: E402
import lab_runs  # noqa: E402
import shear  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description="friction angle against particle friction")
    ap.add_argument("--mu", default="0,0.25,0.5,1.0,1.3")
    ap.add_argument("--thesis-box", action="store_true", help="the 600 mm thesis box instead of the CI box")
    ap.add_argument("--param", action="append", default=[])
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--displacement", type=float, default=None, help="shear displacement m (shear.py's default)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--dem", default=None)
    a = ap.parse_args(argv)
    base = a.out or os.path.join(lab_runs.ROOT, "runs", "lab", "friction_curve" + ("_thesis" if a.thesis_box else "_small"))
    rows = []
    for mu in (float(m) for m in a.mu.split(",")):
        out = os.path.join(base, f"mu{mu:g}".replace(".", "p"))
        args = ["--out", out, "--jobs", str(a.jobs), "--param", f"friction={mu:g}"] + sum((["--param", p] for p in a.param), [])
        args += ([] if a.thesis_box else ["--small"]) + (["--dem", a.dem] if a.dem else [])
        args += ["--displacement", f"{a.displacement!r}"] if a.displacement else []
        shear.main(args)
        stresses = lab_decks.NORMAL_STRESSES if a.thesis_box else (5e3, 10e3, 20e3)
        res, _, (phi, c, r2) = shear.analyse([os.path.join(out, lab_decks.kpa_tag(s)) for s in stresses])
        phi_res = sum(r["phi_residual"] for r in res) / len(res)
        rows.append((mu, phi, c, phi_res))
    with open(os.path.join(base, "friction_curve.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["particle_friction", "phi_peak_fit_deg", "cohesion_kPa", "phi_residual_mean_deg"])
        for mu, phi, c, pr in rows:
            w.writerow([f"{mu:g}", f"{phi:.2f}", f"{c / 1e3:.3f}", f"{pr:.2f}"])
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([r[0] for r in rows], [r[1] for r in rows], "o-", label="peak (Mohr-Coulomb fit)")
    ax.plot([r[0] for r in rows], [r[3] for r in rows], "s--", label="residual (mean)")
    ax.set_xlabel("particle friction coefficient")
    ax.set_ylabel("friction angle (deg)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(base, "friction_curve.png"), dpi=120)
    print("friction curve:")
    for mu, phi, c, pr in rows:
        print(f"  mu {mu:5.2f}: phi {phi:5.1f} deg, c {c / 1e3:6.2f} kPa (peaks), residual {pr:5.1f} deg")
    print(f"wrote {base}/friction_curve.csv, friction_curve.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
