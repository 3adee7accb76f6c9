#!/usr/bin/python3
"""Bounded Broyden (secant Gauss-Newton) search for parameters that bring several outputs to their targets.

For the expensive stage of a calibration (three direct shear tests per point), where Nelder-Mead needs
10-20 points for two parameters: here the outputs (phi, c) respond smoothly and almost separably to the
parameters (friction, bond strength), so a Jacobian estimated once by forward differences and then kept up
to date by Broyden's rank-one update (each new point corrects it) reaches the targets in a few points.

Residuals r_i = (output_i - target_i) / tolerance_i; the search stops as soon as every |r_i| <= 1 (all targets
within tolerance). Parameters are searched in the unit cube (u = (x - lo) / (hi - lo)); a step is the
least-squares (minimum-norm) solution of J s = -r, shortened to at most `max_step` in the cube and clamped to
the bounds. A step that does not reduce |r| is halved once from the best point before the Jacobian is
re-estimated by differences there. Evaluations are kept in the same append-only store as optimizer.py:
a rerun replays them (the search is deterministic given the values) and continues where it stopped.

    minimize_residuals(evaluate, bounds, x0, store_path, max_evals, fd_step=0.15, max_step=0.5)
    evaluate(params) -> (residuals list, extras dict)
"""
import numpy as np

from residual_search import Budget, UnitCube, met


def minimize_residuals(evaluate, bounds, x0, store_path=None, max_evals=12, fd_step=0.15, max_step=0.5):
    space = UnitCube(evaluate, bounds, store_path, max_evals)
    names, ev = space.names, space.ev

    def jacobian(u, r):
        J = np.zeros((len(r), len(names)))
        for j in range(len(names)):
            du = fd_step if u[j] + fd_step <= 1.0 else -fd_step
            v = u.copy()
            v[j] += du
            rj, _ = ev(v)
            if met(rj):
                return None, v, rj
            J[:, j] = (rj - r) / du
        return J, None, None

    u = space.u_of(x0)
    status, message = "budget", f"max_evals={max_evals} reached before every target was within tolerance"
    best_u, fresh_at = u, set()
    try:
        r, _ = ev(u)
        best_u, best_r = u, r
        J = None
        while not met(best_r):
            if J is None:
                key = tuple(np.round(best_u, 12))
                if key in fresh_at:  # a fresh Jacobian here already failed: nothing new to learn
                    status, message = "stalled", "no step from the best point reduces the residuals (noise?)"
                    break
                fresh_at.add(key)
                J, u_met, r_met = jacobian(best_u, best_r)
                if J is None:
                    best_u, best_r = u_met, r_met
                    break
            s, *_ = np.linalg.lstsq(J, -best_r, rcond=None)
            n = float(np.linalg.norm(s, np.inf))
            if n > max_step:
                s *= max_step / n
            u_new = np.clip(best_u + s, 0.0, 1.0)
            s = u_new - best_u
            if float(np.linalg.norm(s, np.inf)) < 1e-6:
                status, message = "stalled", "the step inside the bounds vanished: the targets lie beyond a bound"
                break
            r_new, _ = ev(u_new)
            J = J + np.outer(r_new - best_r - J @ s, s) / float(s @ s)  # Broyden's update
            if np.linalg.norm(r_new) < np.linalg.norm(best_r):
                best_u, best_r = u_new, r_new
                continue
            u_half = np.clip(best_u + 0.5 * s, 0.0, 1.0)  # one halving, then a fresh Jacobian at the best point
            r_half, _ = ev(u_half)
            if np.linalg.norm(r_half) < np.linalg.norm(best_r):
                best_u, best_r = u_half, r_half
            else:
                J = None
        else:
            status, message = "met", "every target within its tolerance"
        if met(best_r):
            status, message = "met", "every target within its tolerance"
    except Budget:
        pass
    return space.result(status, message)
