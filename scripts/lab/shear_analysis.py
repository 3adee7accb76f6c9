#!/usr/bin/python3
"""Shear stress against shear displacement from a direct shear run's time series (lab_decks.shear_box).

    tau_top    = sum of wall.top.*.fx / (L W)          (balls push the fixed top half along +x)
    tau_bottom = -sum of wall.bottom.*.fx / (L W)      (and the moving bottom half back along -x)
    sigma      = wall.lid.fz / (L W)                   (the servo lid's load; its target is the normal stress)
    displacement = speed (t - t_start of the shear), from the deck's [wall.motion] of bottom.floor

Quasi-static check, the inertial number (GDR MiDi 2004, da Cruz et al. 2005):
    I = gamma_dot d sqrt(rho_p / p),  gamma_dot = v / H
with d the mean ball diameter, rho_p the particle density, p the normal stress and H the sample height
(the whole sample shears in a box only ~8 diameters high). I < 1e-3 is the usual quasi-static bound.
CLI: shear_analysis.py RUN.h5 prints the peak and residual stresses.
"""
import math
import os
import sys
import tomllib

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "subsoiler"))
import series  # noqa: E402  (scripts/subsoiler: the include merge the post-processing shares)


def deck_of(h5, folder="."):
    """The run's deck; a split test's (lab_decks.shear_split) with its sample fragment merged in as the engine
    merges it, the include path read relative to `folder` (the case folder, where the deck was run)."""
    raw = h5["/run/deck"][()]
    if isinstance(raw, np.ndarray):
        raw = raw.reshape(-1)[0]
    deck = tomllib.loads(raw.decode() if isinstance(raw, bytes) else str(raw))
    return series.merge_includes(deck, folder) if "include" in deck else deck


def test_friction(deck):
    """The balls' friction in the shear stage: its ball_friction (a split test), else the material's."""
    stage = next((s for s in deck.get("stage", []) if s.get("name") == "shear"), {})
    return float(stage.get("ball_friction", deck["material"][0]["friction"]))


def box_geometry(deck):
    """(L, W, H, speed, t_shear, metal) of a lab_decks.shear_box deck."""
    walls = {w["name"]: w for w in deck["wall"]}
    lid = np.array(walls["lid"]["vertices"])
    L, W = np.ptp(lid[:, 0]), np.ptp(lid[:, 1])
    floor = walls["bottom.floor"]
    metal = "bottom.xmin" not in walls
    h = np.array(walls["top.xmin"]["vertices"])[:, 2].min()
    H = h if metal else 2.0 * h  # sample height
    return L, W, H, float(floor["motion"]["velocity"][0]), float(floor["motion"]["start"]), metal


def read_run(path):
    """Curves of one run: dict of numpy arrays (displacement m, tau_top, tau_bottom, sigma Pa) and the deck."""
    with h5py.File(path, "r") as f:
        deck = deck_of(f, os.path.dirname(os.path.abspath(path)))
        ts = f["/timeseries"]
        t = ts["time"][()]
        L, W, H, speed, t0, metal = box_geometry(deck)
        area = L * W
        top = sum(ts[k][()] for k in ts if k.startswith("wall.top.") and k.endswith(".fx"))
        bottom = sum(ts[k][()] for k in ts if k.startswith("wall.bottom.") and k.endswith(".fx"))
        lid = ts["wall.lid.fz"][()]
    sel = t >= t0
    mat = deck["material"][0]
    rmin, rmax = (deck["fill"][0][k] for k in ("radius_min", "radius_max"))
    return dict(time=t[sel], displacement=speed * (t[sel] - t0), tau_top=top[sel] / area, tau_bottom=-bottom[sel] / area,
                sigma=lid[sel] / area, area=area, height=H, speed=speed, t_shear=t0, metal=metal,
                target=float(next(w for w in deck["wall"] if w["name"] == "lid")["servo"]["target_stress"]),
                density=float(mat["density"]), friction=test_friction(deck), diameter=rmin + rmax), deck


def inertial_number(speed, height, diameter, density, stress):
    """I = (v / H) d sqrt(rho / p)."""
    return speed / height * diameter * math.sqrt(density / stress)


def smooth(y, n):
    """Running mean over n samples (the series is sampled every few steps; contact chatter is averaged out)."""
    if n <= 1 or len(y) < n:
        return np.asarray(y, dtype=float)
    k = np.ones(n) / n
    return np.convolve(y, k, mode="same")


def summary(run, window=0.002, residual_from=0.6, which="tau_top"):
    """Peak and residual of the smoothed shear stress, the mean normal stress, and I.

    window: smoothing length in metres of shear displacement; residual: mean over displacements past
    residual_from x the largest displacement.
    """
    d = run["displacement"]
    step = np.median(np.diff(d)) if len(d) > 1 else 1.0
    tau = smooth(run[which], max(1, int(round(window / max(step, 1e-12)))))
    edge = max(1, int(round(window / max(step, 1e-12))) // 2)
    core = slice(edge, len(tau) - edge) if len(tau) > 2 * edge + 2 else slice(None)
    k = int(np.argmax(tau[core])) + (core.start or 0)
    late = d >= residual_from * d.max()
    sigma = float(np.mean(run["sigma"][d > 0])) if np.any(d > 0) else float(np.mean(run["sigma"]))
    res = float(np.mean(run[which][late]))
    return dict(peak=float(tau[k]), peak_displacement=float(d[k]), residual=res, sigma=sigma, target=run["target"],
                phi_peak=math.degrees(math.atan(tau[k] / sigma)), phi_residual=math.degrees(math.atan(res / sigma)),
                inertial=inertial_number(run["speed"], run["height"], run["diameter"], run["density"], run["target"]))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    for path in argv:
        run, _ = read_run(path)
        for which in ("tau_top", "tau_bottom"):
            s = summary(run, which=which)
            print(f"{path} {which}: sigma {s['sigma'] / 1e3:.2f} kPa (target {s['target'] / 1e3:.2f}), peak {s['peak'] / 1e3:.2f} kPa "
                  f"at {1e3 * s['peak_displacement']:.1f} mm (phi {s['phi_peak']:.1f} deg), residual {s['residual'] / 1e3:.2f} kPa "
                  f"(phi {s['phi_residual']:.1f} deg), I = {s['inertial']:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
