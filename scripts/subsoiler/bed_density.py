#!/usr/bin/env python3
"""Bulk density of a prepared bed, as section 5.2 measures it: the vertical force of the balls on the bin's
floor divided by g and by the bed's volume (the bin's floor area times the height the bed was trimmed to),
at the end of the bed's last preparation stage ([bed] after_stage). Reads the time series of the run that
prepared the bed and its resolved deck (`dem check DECK`, which sweep.py saves as <case>.resolved.toml).

    /usr/bin/python3 scripts/subsoiler/bed_density.py runs/demo/no_vibration.h5 [--deck runs/demo/no_vibration.resolved.toml]

Side walls hold vertical friction forces (Janssen's silo effect while the bed settles; after the release of the
pre-compression the rebounding bed is held down by them instead), so the floor force alone is not the weight:
the script also prints the density from the floor and side-wall forces together, which is the mass density
of a bed at rest.
"""
import argparse
import os
import sys
import tomllib

import h5py
import numpy as np

TARGET = 1690.0  # kg/m3, table 4.2.1


def bed_density(h5_path, deck_path):
    with open(deck_path, "rb") as f:
        deck = tomllib.load(f)
    bed = deck.get("bed")
    if not bed:
        raise SystemExit(f"{deck_path}: the deck has no [bed] section")
    stages = deck["stage"]
    t_end, surface = 0.0, None
    for st in stages:
        t_end += st["duration"]
        if "remove_above" in st:
            surface = st["remove_above"]
        if st["name"] == bed["after_stage"]:
            break
    if surface is None:
        raise SystemExit(f"{deck_path}: no stage up to {bed['after_stage']} trims the bed (remove_above)")
    floor = next(w for w in deck["wall"] if w["name"] == "bin.floor")
    front = next(w for w in deck["wall"] if w["name"] == "bin.front")
    back = next(w for w in deck["wall"] if w["name"] == "bin.back")
    far = next(w for w in deck["wall"] if w["name"] == "bin.far")
    length = far["vertices"][0][0]  # the bin spans x in [0, far wall]
    width = back["vertices"][0][1] - front["vertices"][0][1]
    g = abs(deck["simulation"]["gravity"][2])
    with h5py.File(h5_path, "r") as f:
        ts = f["timeseries"]
        t = ts["time"][:]
        k = int(np.argmin(np.abs(t - t_end)))
        if abs(t[k] - t_end) > 1e-3:
            raise SystemExit(f"{h5_path}: no row at the end of stage {bed['after_stage']} (t = {t_end} s); "
                             "the bed was not prepared in this run")
        fz_floor = -ts["wall.bin.floor.fz"][k]  # the balls push the floor down
        walls = [n[5:-3] for n in ts.keys() if n.startswith("wall.bin.") and n.endswith(".fz") and n != "wall.bin.floor.fz"]
        fz_walls = -sum(ts[f"wall.{w}.fz"][k] for w in walls)
        if k == 0 and fz_floor == 0.0 and fz_walls == 0.0:
            # The first row of a run that started from the bed file, written before any force was computed.
            raise SystemExit(f"{h5_path}: the run started from the bed file at t = {t[k]} s; the bed was not prepared in "
                             "this run")
    volume = length * width * surface
    rho = fz_floor / g / volume
    rho_all = (fz_floor + fz_walls) / g / volume
    return {"time": float(t[k]), "volume": volume, "floor_force": float(fz_floor), "wall_force": float(fz_walls),
            "bulk_density": float(rho), "bulk_density_with_walls": float(rho_all)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("h5")
    ap.add_argument("--deck", help="resolved deck (default: <h5 stem>.resolved.toml)")
    a = ap.parse_args()
    deck = a.deck or os.path.splitext(a.h5)[0] + ".resolved.toml"
    r = bed_density(a.h5, deck)
    err = 100.0 * (r["bulk_density"] - TARGET) / TARGET
    share = (f"the side walls carry {r['wall_force']:.1f} N of the weight" if r["wall_force"] >= 0 else
             f"the side walls push the bed down by {-r['wall_force']:.1f} N (friction locked in by the pre-compression)")
    print(f"bed at t = {r['time']:.4f} s: volume {r['volume']:.4f} m3, floor force {r['floor_force']:.1f} N; {share}")
    print(f"bulk density {r['bulk_density']:.1f} kg/m3 from the floor force ({err:+.2f} % against {TARGET:.0f}, table 4.2.1); "
          f"{r['bulk_density_with_walls']:.1f} kg/m3 counting the walls' share")
    return 0


if __name__ == "__main__":
    sys.exit(main())
