#!/usr/bin/python3
"""Surrogate search for parameters that bring several noisy, expensive outputs to their targets.

For the shear stage of a calibration: one point is three direct shear tests, and the Mohr-Coulomb line through
their three peaks scatters from one sample to the next (a 1-2 kPa scatter of one peak moves phi by 1.5-3 deg).
A secant method (broyden.py) takes each difference of two noisy points as a derivative and can walk away
from the targets. Here every output is modelled instead as a linear function of the parameters, fitted by
weighted least squares to every point evaluated so far (weights exp(-(d / h)^2) by the distance d from the best
point in the unit cube, so that the model is local where the search has converged and global before), which
averages the scatter over the points. The next point solves the model for the targets (least squares,
minimum norm), shortened to at most `max_step` from the best point and clamped to the bounds. The search stops
when a point meets every target, when the model proposes a point already evaluated (nothing more to learn),
or after max_evals points.

Residuals r_i = (output_i - target_i) / tolerance_i, as in broyden.py. Parameters are searched in the unit
cube (u = (x - lo) / (hi - lo)). The first point is x0. Every point of the store, also one written by another
method, is data for the model; while there are fewer points than parameters + 1, the next ones are a forward
step of `fd_step` from x0 along each parameter (the points of broyden.py's first Jacobian).

    minimize_residuals(evaluate, bounds, x0, store_path, max_evals, fd_step=0.15, max_step=0.35, width=0.35,
                       residuals_of=None, prior=())
    evaluate(params) -> (residuals list, extras dict)
"""
import numpy as np

from residual_search import Budget, UnitCube, met


def fit_linear(U, R, centre, width):
    """Weighted least-squares fit R ~ a + U B^T around `centre`; returns (a, B, weights)."""
    d2 = np.sum((U - centre) ** 2, axis=1)
    w = np.exp(-d2 / (width * width))
    A = np.hstack([np.ones((len(U), 1)), U]) * np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(A, R * np.sqrt(w)[:, None], rcond=1e-10)
    return coef[0], coef[1:].T, w


def minimize_residuals(evaluate, bounds, x0, store_path=None, max_evals=12, fd_step=0.15, max_step=0.35, width=0.35,
                       residuals_of=None, prior=()):
    """residuals_of(extras, params) -> residuals, when given, recomputes the residuals of stored points (whose targets
    or tolerances may have been other ones, or depend on the point) from their stored outputs.
    prior: (params, residuals) of points that are data for the model but not evaluations of this problem (the
    search's points at another kn, shifted to this one: calibrate._corrected_shear). They join every fit, count
    towards the points the model needs before it replaces the design, and never become the result."""
    space = UnitCube(evaluate, bounds, store_path, max_evals, residuals_of)
    names, ev, seen, u_of, history = space.names, space.ev, space.seen, space.u_of, space.history

    status, message = "budget", f"max_evals={max_evals} reached before every target was within tolerance"
    u0 = u_of(x0)
    try:
        r, _ = ev(u0)
        # Points the store holds from earlier searches of the same problem join the data (re-evaluated
        # through the store: nothing is simulated for them).
        for rec in list(space.store.records.values()):
            if seen(rec["params"]) is None and len(history) < max_evals:
                ev(u_of(rec["params"]))
        # Too few points for the model: the first design, a forward step from x0 along each parameter
        # (backwards at an upper bound).
        if not met(r) and len(history) + len(prior) <= len(names):
            for j in range(len(names)):
                v = u0.copy()
                v[j] += fd_step if u0[j] + fd_step <= 1.0 else -fd_step
                if met(ev(v)[0]):
                    break
        while not any(met(h["extras"]["residuals"]) for h in history):
            U = np.array([u_of(h["params"]) for h in history] + [u_of(q) for q, _ in prior])
            R = np.array([h["extras"]["residuals"] for h in history] + [list(res) for _, res in prior])
            best = min(history, key=lambda h: h["value"])
            centre = u_of(best["params"])
            a, B, _ = fit_linear(U, R, centre, width)
            target_u, *_ = np.linalg.lstsq(B, -a, rcond=1e-10)  # the model's zero of every residual
            s = target_u - centre
            n = float(np.linalg.norm(s, np.inf))
            if n > max_step:
                s *= max_step / n
            u_new = np.clip(centre + s, 0.0, 1.0)
            if seen(space.params_of(u_new)) is not None:
                status, message = "stalled", ("the model proposes a point already evaluated: the targets lie beyond a "
                                              "bound, or the scatter of the outputs exceeds the tolerances there")
                break
            ev(u_new)
        else:
            status, message = "met", "every target within its tolerance"
    except Budget:
        pass
    return space.result(status, message)
