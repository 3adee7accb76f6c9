#!/usr/bin/python3
"""How many shear points the calibration's shear search needs, replayed on the measured response.

The shear stage is the calibration's expensive part (one point: 3 normal stresses x 3 samples, 7-9 min here), and
its outputs are noisy: phi of one point scatters by 0.5-2 deg. Which search settings reach the targets in the
fewest points cannot be found by running the calibration many times. This script fits the response instead --
phi and c as quadratic functions of the two shear parameters, by least squares through the stored shear points of
earlier calibrations (their calibration.json) -- and replays the search on that surface with Gaussian noise of
the fit's residual scatter, many times, from several starts:

    /usr/bin/python3 scripts/calibration/search_study.py RUN/calibration.json ... [--starts 1.0,100e3 1.3,130e3]
        [--fd-step 0.15,0.3] [--max-step 0.35] [--width 0.35] [--max-evals 8] [--trials 200] [--seed 1]

It prints, for each setting and start, the fraction of trials that met phi and c within 4, 5, ..., max_evals
points and the median number of points those needed. Only points of the same problem may be pooled: the caller passes runs
with the same fixed parameters (kn, radii, rolling friction, samples). The surface is a model of the measured
points, not the engine; the study ranks settings, and a real calibration checks the chosen one.
"""
import argparse
import itertools
import json
import sys
import os

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import surrogate  # noqa: E402


def shear_points(paths):
    """(params dicts, phi, c) of every shear-stage point in the given calibration.json files, duplicates dropped."""
    seen, P, phi, c = set(), [], [], []
    for path in paths:
        with open(path) as fh:
            run = json.load(fh)
        for stage in run["stages"]:
            if stage["stage"] != "shear":
                continue
            for h in stage["history"]:
                key = tuple(sorted((k, round(float(v), 9)) for k, v in h["params"].items()))
                if key in seen:
                    continue
                seen.add(key)
                P.append({k: float(v) for k, v in h["params"].items()})
                phi.append(float(h["extras"]["phi"]))
                c.append(float(h["extras"]["c"]))
    return P, np.array(phi), np.array(c)


def design(X):
    """Quadratic design matrix in the columns of X (already scaled to about unit range)."""
    cols = [np.ones(len(X))] + [X[:, i] for i in range(X.shape[1])]
    for i, j in itertools.combinations_with_replacement(range(X.shape[1]), 2):
        cols.append(X[:, i] * X[:, j])
    return np.column_stack(cols)


class Surface:
    """phi and c as least-squares quadratics of the parameters, scaled to the bounds' unit cube."""

    def __init__(self, P, phi, c, names, bounds):
        self.names, self.lo, self.hi = names, np.array([bounds[n][0] for n in names]), np.array([bounds[n][1] for n in names])
        U = self.unit(P)
        A = design(U)
        if A.shape[0] <= A.shape[1]:
            raise ValueError(f"{A.shape[0]} points cannot fit a quadratic in {len(names)} parameters "
                             f"({A.shape[1]} coefficients): pool more runs")
        self.coef_phi, *_ = np.linalg.lstsq(A, phi, rcond=None)
        self.coef_c, *_ = np.linalg.lstsq(A, c, rcond=None)
        dof = A.shape[0] - A.shape[1]
        self.sd_phi = float(np.sqrt(np.sum((A @ self.coef_phi - phi) ** 2) / dof))
        self.sd_c = float(np.sqrt(np.sum((A @ self.coef_c - c) ** 2) / dof))
        self.n = A.shape[0]

    def unit(self, P):
        return np.array([[(p[n] - self.lo[i]) / (self.hi[i] - self.lo[i]) for i, n in enumerate(self.names)] for p in P])

    def mean(self, p):
        A = design(self.unit([p]))
        return float((A @ self.coef_phi)[0]), float((A @ self.coef_c)[0])


def replay(surface, bounds, x0, targets, tolerances, rng, max_evals, fd_step, max_step, width):
    """One search on the noisy surface: (met, points used)."""
    (tp, tc), (ep, ec) = targets, tolerances

    def evaluate(q):
        phi, c = surface.mean(q)
        phi += rng.normal(0.0, surface.sd_phi)
        c += rng.normal(0.0, surface.sd_c)
        return [(phi - tp) / ep, (c - tc) / ec], {"phi": phi, "c": c}

    res = surrogate.minimize_residuals(evaluate, bounds, x0, None, max_evals, fd_step=fd_step, max_step=max_step,
                                       width=width)
    return res["status"] == "met", len(res["history"])


def _floats(text):
    return [float(v) for v in text.split(",")]


def main(argv=None):
    ap = argparse.ArgumentParser(description="replay the shear search on a surface fitted to stored shear points")
    ap.add_argument("runs", nargs="+", help="calibration.json files of the same problem")
    ap.add_argument("--bounds", nargs="+", default=["friction:0.3,2.0", "bond_strength:2e4,5e5"],
                    help="NAME:LO,HI for each shear parameter (the decks' [free] bounds)")
    ap.add_argument("--starts", nargs="+", default=["1.3,130e3", "1.0,100e3"], help="start points, in --bounds order")
    ap.add_argument("--targets", default="35.56,23.6e3", help="phi (deg), c (Pa)")
    ap.add_argument("--tolerances", default="1.0,1.0e3", help="phi (deg), c (Pa)")
    ap.add_argument("--fd-step", default="0.15", help="comma-separated values to compare")
    ap.add_argument("--max-step", default="0.35")
    ap.add_argument("--width", default="0.35")
    ap.add_argument("--noise-scale", type=float, default=1.0, help="multiplies the fit's residual scatter")
    ap.add_argument("--max-evals", type=int, default=8)
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)

    bounds = {}
    for item in a.bounds:
        name, rng_text = item.split(":")
        bounds[name] = _floats(rng_text)
    names = list(bounds)
    P, phi, c = shear_points(a.runs)
    keep = [k for k, p in enumerate(P) if set(p) == set(names)]  # the points of these shear parameters only
    P, phi, c = [P[k] for k in keep], phi[keep], c[keep]
    surface = Surface(P, phi, c, names, bounds)
    surface.sd_phi *= a.noise_scale
    surface.sd_c *= a.noise_scale
    print(f"surface: {surface.n} points; residual scatter phi {surface.sd_phi:.2f} deg, c {surface.sd_c / 1e3:.2f} kPa")
    targets, tolerances = _floats(a.targets), _floats(a.tolerances)
    starts = [dict(zip(names, _floats(s))) for s in a.starts]
    ks = list(range(4, a.max_evals + 1))
    print("| fd_step | max_step | width | start | " + " | ".join(f"met within {k}" for k in ks) + " | median points when met |")
    print("|---|---|---|---|" + "---|" * (len(ks) + 1))
    for fd, ms, w in itertools.product(_floats(a.fd_step), _floats(a.max_step), _floats(a.width)):
        for x0 in starts:
            rng = np.random.default_rng(a.seed)
            runs = [replay(surface, bounds, x0, targets, tolerances, rng, a.max_evals, fd, ms, w)
                    for _ in range(a.trials)]
            used = [n for ok, n in runs if ok]
            label = ", ".join(f"{v:g}" for v in x0.values())
            med = f"{np.median(used):.0f}" if used else "-"
            within = " | ".join(f"{sum(n <= k for n in used) / a.trials:.0%}" for k in ks)
            print(f"| {fd:g} | {ms:g} | {w:g} | {label} | {within} | {med} |")


if __name__ == "__main__":
    main()
