#!/usr/bin/python3
"""What broyden.py and surrogate.py share: the search space (the unit cube of the bounds), the evaluations through
the append-only store (optimizer.EvaluationStore), the budget, and the result.

    space = UnitCube(evaluate, bounds, store_path, max_evals, residuals_of=None)
    r, h = space.ev(u)     residuals at u (clamped to the cube), from this search's history, the store, or evaluate
    space.result(status, message)
evaluate(params) -> (residuals list, extras dict); residuals r_i = (output_i - target_i) / tolerance_i.
"""
import math

import numpy as np

from optimizer import EvaluationStore, _key, _round_sig


class Budget(Exception):
    """Raised by UnitCube.ev when a new point would exceed max_evals."""


def met(r):
    """Every residual within its tolerance."""
    return bool(np.all(np.abs(np.asarray(r)) <= 1.0))


def unit_cube(bounds):
    """(names, lower bounds, upper bounds, u_of): u_of(params) is the point in the unit cube of the bounds."""
    names = list(bounds)
    lo = np.array([float(bounds[n][0]) for n in names])
    hi = np.array([float(bounds[n][1]) for n in names])

    def u_of(p):
        return (np.array([float(p[n]) for n in names]) - lo) / (hi - lo)
    return names, lo, hi, u_of


class UnitCube:
    def __init__(self, evaluate, bounds, store_path=None, max_evals=12, residuals_of=None):
        """residuals_of(extras, params) -> residuals, when given, recomputes the residuals of stored points (whose
        targets or tolerances may have been other ones) from their stored outputs."""
        self.names, self.lo, self.hi, self.u_of = unit_cube(bounds)
        if np.any(self.lo >= self.hi):
            raise ValueError("bounds inverted or empty")
        self.evaluate, self.max_evals, self.residuals_of = evaluate, max_evals, residuals_of
        self.store = EvaluationStore(store_path, self.names)
        self.history = []

    def params_of(self, u):
        return {n: _round_sig(self.lo[i] + u[i] * (self.hi[i] - self.lo[i])) for i, n in enumerate(self.names)}

    def seen(self, p):
        k = _key(p, self.names)
        return next((h for h in self.history if _key(h["params"], self.names) == k), None)

    def ev(self, u):
        p = self.params_of(np.clip(u, 0.0, 1.0))
        h = self.seen(p)
        if h is not None:
            return np.array(h["extras"]["residuals"]), h
        if len(self.history) >= self.max_evals:
            raise Budget

        def compute():
            r, extras = self.evaluate(dict(p))
            extras = dict(extras, residuals=[float(x) for x in r])
            if not all(math.isfinite(x) for x in extras["residuals"]):
                raise ValueError(f"non-finite residuals {extras['residuals']} at {p}")
            return float(np.sum(np.square(extras["residuals"]))), extras
        value, extras, cached = self.store.lookup_or_evaluate(p, compute)
        if cached and self.residuals_of is not None:
            extras = dict(extras, residuals=[float(x) for x in self.residuals_of(extras, p)])
            value = float(np.sum(np.square(extras["residuals"])))
        h = {"params": p, "value": value, "extras": extras, "cached": cached}
        self.history.append(h)
        return np.array(extras["residuals"]), h

    def result(self, status, message):
        """The search's result: the first point that met every target, else the one of least squared residuals."""
        best = min(self.history, key=lambda h: h["value"])
        if status == "met":
            best = next(h for h in self.history if met(h["extras"]["residuals"]))
        return dict(status=status, message=message, best=best, history=self.history)
