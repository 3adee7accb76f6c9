#!/usr/bin/python3
"""Bulk density of thesis section 5.2, and the loop that adjusts the particle density to the target.

    /usr/bin/python3 scripts/lab/density.py [--out runs/lab/density] [--rho 2960] [--calibrate] [--tol 0.005]

One run (scripts/lab/lab_decks.py density()): the 600 x 600 mm box, balls of radii 10-15 mm settled under gravity,
pre-compressed to 10 kPa by a servo lid and released slowly (one servo load cycle), the balls whose centre lies
above 150 mm deleted (stage key remove_above), rested; the bulk density is the floor's force / (g x 0.36 m2 x
0.15 m), averaged over the last 40 % of the final stage (the box walls are frictionless, so the floor carries
the whole weight). The thesis found 2960 kg/m3 gives 1690 kg/m3 (table 5.2.1).
--calibrate repeats the run with rho_p <- rho_p x 1690 / bulk (the bulk density is proportional to the particle
density for a given packing) until within --tol; each run is kept (resumable, lab_runs.py).
Writes OUT/density.csv.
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

TARGET = 1690.0  # kg/m3, table 4.2.1
THESIS_RHO = 2960.0  # kg/m3, table 5.2.1 (radii 10-15 mm)
G = 9.81


def bulk_density(path, area=0.36, trim=0.15):
    import h5py
    from shear_analysis import deck_of
    with h5py.File(path, "r") as f:
        ts = f["/timeseries"]
        t, fz = ts["time"][()], ts["wall.box.zmin.fz"][()]
        deck = deck_of(f)
    last = deck["stage"][-1]
    t_end = sum(s["duration"] for s in deck["stage"])
    sel = t >= t_end - 0.4 * last["duration"]
    g = abs(deck.get("simulation", {}).get("gravity", [0, 0, -G])[2])
    return float(-np.mean(fz[sel])) / (g * area * trim), float(np.std(fz[sel]) / max(1e-9, abs(np.mean(fz[sel]))))


def main(argv=None):
    ap = argparse.ArgumentParser(description="bulk density (thesis 5.2)")
    ap.add_argument("--out", default=os.path.join(lab_runs.ROOT, "runs", "lab", "density"))
    ap.add_argument("--rho", type=float, default=THESIS_RHO, help="particle density to start from, kg/m3")
    ap.add_argument("--calibrate", action="store_true", help="adjust the particle density to 1690 kg/m3 bulk")
    ap.add_argument("--tol", type=float, default=0.005, help="relative tolerance of the calibration")
    ap.add_argument("--max-runs", type=int, default=4)
    ap.add_argument("--dem", default=None)
    a = ap.parse_args(argv)
    dem = lab_runs.find_dem(a.dem)
    rho, rows = a.rho, []
    for _ in range(a.max_runs if a.calibrate else 1):
        folder = os.path.join(a.out, f"rho{rho:.1f}".replace(".", "p"))
        lab_runs.run_all(dem, {folder: lab_decks.density(params=dict(density=rho))}, 1)
        bulk, scatter = bulk_density(os.path.join(folder, "run.h5"))
        rows.append((rho, bulk, bulk / rho, lab_runs.engine_seconds(folder)))
        print(f"  particle density {rho:.1f} kg/m3: bulk density {bulk:.1f} kg/m3 (target {TARGET:g}), solid fraction "
              f"{bulk / rho:.3f}, floor force scatter {100 * scatter:.2f} %", flush=True)
        if abs(bulk - TARGET) / TARGET <= a.tol:
            break
        rho = round(rho * TARGET / bulk, 1)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "density.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["particle_density_kg_per_m3", "bulk_density_kg_per_m3", "solid_fraction", "target_kg_per_m3",
                    "thesis_particle_density_kg_per_m3", "wall_seconds"])
        for rho_p, bulk, frac, secs in rows:
            w.writerow([f"{rho_p:.1f}", f"{bulk:.1f}", f"{frac:.4f}", f"{TARGET:g}", f"{THESIS_RHO:g}",
                        "" if secs is None else f"{secs:.0f}"])
    last = rows[-1]
    met = abs(last[1] - TARGET) / TARGET <= a.tol
    print(f"{'met' if met else 'NOT met'}: particle density {last[0]:.1f} kg/m3 gives {last[1]:.1f} kg/m3 "
          f"(target {TARGET:g}; the thesis needed {THESIS_RHO:g} kg/m3); wrote {a.out}/density.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
