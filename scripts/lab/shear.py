#!/usr/bin/python3
"""Direct shear tests of thesis section 5.4 at three normal stresses, and their Mohr-Coulomb fit.

    /usr/bin/python3 scripts/lab/shear.py [--out runs/lab/shear/thesis] [--jobs N] [--speed 0.02]
                                          [--param friction=0.5 --param bonded=false ...] [--small] [--seed 11]

Writes one deck per normal stress (scripts/lab/lab_decks.py shear_box; the defaults are the thesis's particles,
tables 5.2.1, 5.3.2, 5.4.2) into OUT/<stress>/, runs them as separate `dem run` processes, N at a time
(default: the number of cores), skipping cases already finished (lab_runs.py), then
  - finds each peak shear stress (the bottom half's x force / area, as the thesis measured it, section 5.4),
  - fits tau = c + sigma tan(phi) through the peaks (scripts/calibration/mohr_coulomb.py),
  - writes OUT/shear.csv, OUT/shear.h5 (curves and fit), OUT/shear_curves.png, OUT/mohr_coulomb.png,
  - prints phi and c beside the thesis's targets (table C.1.2: 35.56 deg, 23.6 kPa) and each run's
    inertial number I (shear_analysis.py; I < 1e-3 is quasi-static).
--small runs the CI box instead (150 mm, unbonded, lab_decks.small_shear).
--seed sets the seed of the sample's fill (default 11, the calibration's): another seed is another sample of the
same soil, for the scatter of phi and c from sample to sample.
"""
import argparse
import csv
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "calibration"))

import lab_decks  # noqa: E402
import lab_runs  # noqa: E402
import mohr_coulomb  # noqa: E402
import shear_analysis  # noqa: E402

THESIS_PHI, THESIS_C = 35.56, 23.6  # table C.1.2 (23.625 kPa), table 4.2.1 (23.6)
MEASURED = os.path.join(lab_runs.ROOT, "..", "shared", "data", "table_C_1_2_direct_shear.csv")
METAL_PHI, METAL_C = 38.23, 0.8  # table C.2.1: soil/steel friction angle and adhesion (kPa)
MEASURED_METAL = os.path.join(lab_runs.ROOT, "..", "shared", "data", "table_C_2_1_soil_metal_friction.csv")


def parse_params(items):
    out = {}
    for it in items or []:
        k, _, v = it.partition("=")
        if k not in lab_decks.THESIS:
            raise SystemExit(f"--param {it}: unknown parameter {k!r} (known: {', '.join(lab_decks.THESIS)})")
        out[k] = v.lower() in ("1", "true", "yes") if isinstance(lab_decks.THESIS[k], bool) else float(v)
    return out


def analyse(folders, which="tau_bottom"):
    rows, curves = [], []
    for f in folders:
        run, _ = shear_analysis.read_run(os.path.join(f, "run.h5"))
        s = shear_analysis.summary(run, which=which)
        s["folder"], s["seconds"] = f, lab_runs.engine_seconds(f)
        rows.append(s)
        curves.append(run)
    if len(rows) < 2:  # one normal stress: curves and peak, no line
        return rows, curves, (math.nan, math.nan, math.nan)
    phi, c, r2 = mohr_coulomb.fit([r["sigma"] for r in rows], [r["peak"] for r in rows])
    return rows, curves, (phi, c, r2)


def write_outputs(out, rows, curves, fit, metal=False):
    import h5py
    import numpy as np
    phi, c, r2 = fit
    with open(os.path.join(out, "shear.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "normal_stress_target_kPa", "normal_stress_kPa", "peak_shear_stress_kPa", "peak_displacement_mm",
                    "residual_shear_stress_kPa", "phi_peak_deg", "inertial_number", "wall_seconds"])
        for r in rows:
            w.writerow([os.path.basename(r["folder"]), f"{r['target'] / 1e3:.3f}", f"{r['sigma'] / 1e3:.3f}", f"{r['peak'] / 1e3:.3f}",
                        f"{1e3 * r['peak_displacement']:.2f}", f"{r['residual'] / 1e3:.3f}", f"{r['phi_peak']:.2f}",
                        f"{r['inertial']:.3e}", "" if r["seconds"] is None else f"{r['seconds']:.1f}"])
        w.writerow(["mohr_coulomb_fit", "", "", "", "", "", f"{phi:.3f}", "", ""])
        w.writerow(["cohesion_kPa", "", "", "", "", "", f"{c / 1e3:.3f}", "", ""])
    with h5py.File(os.path.join(out, "shear.h5"), "w") as h:
        h.attrs["phi_deg"], h.attrs["cohesion_Pa"], h.attrs["r2"] = phi, c, r2
        h.attrs["thesis_phi_deg"], h.attrs["thesis_cohesion_Pa"] = THESIS_PHI, THESIS_C * 1e3
        for r, run in zip(rows, curves):
            g = h.create_group(os.path.basename(r["folder"]))
            for k in ("displacement", "tau_top", "tau_bottom", "sigma"):
                g.create_dataset(k, data=run[k]).attrs["units"] = "m" if k == "displacement" else "Pa"
            for k in ("peak", "peak_displacement", "residual", "sigma", "target", "inertial"):
                g.attrs[k] = r[k]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r, run in zip(rows, curves):
        ax.plot(1e3 * run["displacement"], run["tau_bottom"] / 1e3, lw=0.8, label=f"sigma = {r['target'] / 1e3:g} kPa")
        ax.plot(1e3 * r["peak_displacement"], r["peak"] / 1e3, "k.", ms=8)
    ax.set_xlabel("shear displacement (mm)")
    ax.set_ylabel("shear stress (kPa)")
    ax.set_title("direct shear (bottom half's force / area); dots: peaks")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "shear_curves.png"), dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    sig = np.array([r["sigma"] for r in rows]) / 1e3
    ax.plot(sig, [r["peak"] / 1e3 for r in rows], "o", label=f"simulated peaks: phi {phi:.1f} deg, c {c / 1e3:.1f} kPa")
    xs = np.linspace(0, 1.1 * max(sig.max(), 85), 10)
    ax.plot(xs, c / 1e3 + xs * math.tan(math.radians(phi)), "-", color="C0")
    try:
        ms, mt, _, _ = mohr_coulomb.read_points(MEASURED_METAL if metal else MEASURED)
        mp, mc, _ = mohr_coulomb.fit(ms, mt)
        ax.plot(ms, mt, "s", color="C3", label=f"measured (table {'C.2.1' if metal else 'C.1.2'}): phi {mp:.2f} deg, c {mc:.1f} kPa")
        ax.plot(xs, mc + xs * math.tan(math.radians(mp)), "--", color="C3")
    except (OSError, ValueError):
        pass
    ax.set_xlabel("normal stress (kPa)")
    ax.set_ylabel("peak shear stress (kPa)")
    ax.set_xlim(0, xs[-1])
    ax.set_ylim(0, None)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "mohr_coulomb.png"), dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description="direct shear tests (thesis 5.4) and their Mohr-Coulomb fit")
    ap.add_argument("--out", default=None, help="run folder (default runs/lab/shear/thesis, or .../small with --small)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="dem processes at once (default: cores)")
    ap.add_argument("--speed", type=float, default=None, help="shear speed m/s (default 0.02; the thesis used 0.0015)")
    ap.add_argument("--displacement", type=float, default=None, help="shear displacement m (default 0.045)")
    ap.add_argument("--stresses", default=None, help="normal stresses in kPa, comma-separated (default 27.5,55.05,82.6)")
    ap.add_argument("--param", action="append", help="particle parameter override, e.g. friction=0.5 bonded=false")
    ap.add_argument("--small", action="store_true", help="the small CI box (150 mm, unbonded)")
    ap.add_argument("--steel-bottom", type=float, default=None, metavar="MU",
                    help="soil/metal test (5.5): the bottom half is a steel plate with this wall friction")
    ap.add_argument("--dem", default=None, help="dem executable (default $DEM_EXE or build*/dem)")
    ap.add_argument("--analyse-only", action="store_true", help="do not run, analyse what is there")
    ap.add_argument("--seed", type=int, default=None, help="seed of the sample's fill (default 11): another sample")
    ap.add_argument("--end-drop", type=float, default=None, metavar="D",
                    help="end each test once its shear force has fallen the fraction D (0 < D < 1, e.g. 0.15) below "
                         "its peak ([stage.end_after_peak], tracked from 10 mm of travel); default: shear the whole "
                         "displacement")
    a = ap.parse_args(argv)
    out = a.out or os.path.join(lab_runs.ROOT, "runs", "lab", "shear", "small" if a.small else (
        f"steel_mu{a.steel_bottom:g}".replace(".", "p") if a.steel_bottom is not None else "thesis"))
    stresses = [1e3 * float(s) for s in a.stresses.split(",")] if a.stresses else (
        [5e3, 10e3, 20e3] if a.small else list(lab_decks.NORMAL_STRESSES))
    kw = {k: v for k, v in (("speed", a.speed), ("displacement", a.displacement)) if v is not None}
    params = parse_params(a.param)
    cases = {}
    for s in stresses:
        if a.small:
            text = lab_decks.small_shear(params.get("friction", 0.5), **kw).replace(
                "target_stress = 10000.0", f"target_stress = {float(s)!r}")
        else:
            sample = {} if a.seed is None else {"seed": a.seed}
            if a.end_drop is not None:
                sample["end_drop"] = a.end_drop
            text = lab_decks.shear_box(normal_stress=s, params=params, steel_bottom=a.steel_bottom, **kw, **sample)
        cases[os.path.join(out, lab_decks.kpa_tag(s))] = text
    if not a.analyse_only:
        dem = lab_runs.find_dem(a.dem)
        print(f"direct shear: {len(cases)} cases in {out}, {a.jobs} at a time, with {dem}", flush=True)
        lab_runs.run_all(dem, cases, a.jobs)
    rows, curves, fit = analyse(list(cases))
    write_outputs(out, rows, curves, fit, metal=a.steel_bottom is not None)
    phi, c, r2 = fit
    for r in rows:
        secs = "" if r["seconds"] is None else f", {r['seconds']:.0f} s wall"
        disp = a.displacement or (0.025 if a.small else 0.045)
        no_peak = "  NO PEAK: still rising at the end (a lower bound)" if r["peak_displacement"] >= 0.95 * disp else ""
        print(f"  sigma {r['sigma'] / 1e3:6.2f} kPa (target {r['target'] / 1e3:g}): peak tau {r['peak'] / 1e3:6.2f} kPa at "
              f"{1e3 * r['peak_displacement']:.1f} mm, residual {r['residual'] / 1e3:6.2f} kPa, I = {r['inertial']:.1e}{secs}{no_peak}")
    ref_phi, ref_c = (METAL_PHI, METAL_C) if a.steel_bottom is not None else (THESIS_PHI, THESIS_C)
    print(f"Mohr-Coulomb: phi = {phi:.2f} deg (measured {ref_phi}), c = {c / 1e3:.2f} kPa (measured {ref_c}), r2 = {r2:.3f}")
    print(f"wrote {out}/shear.csv, shear.h5, shear_curves.png, mohr_coulomb.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
