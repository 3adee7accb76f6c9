#!/usr/bin/python3
"""One parameter fitted to one measured target: a bounded secant search with a resumable evaluation store.

For the stages where one particle parameter sets one assembly property (stiffness -> assembly stiffness,
particle density -> bulk density, wall friction -> soil/metal friction angle), as the thesis calibrated them
one at a time (chapter 5). The secant works in transformed coordinates where the response is close to
proportional, so that the first step from the start value is already good:

    scale "log":  log y against log x (assembly stiffness ~ kn^b; bulk density = solid fraction x density, b = 1)
    scale "tan":  tan y against x     (a friction angle: tan(angle) grows about linearly with the coefficient)

The first step assumes y proportional to x (b = 1); later steps use the two evaluations that bracket the
target (or, before any bracket, the two nearest it). The responses are taken to rise with their parameter. A step that leaves the bounds is clamped to the bound;
when the bound was already evaluated and still lies short of the target, the target is out of reach inside
these bounds: the search stops and says by how much, instead of claiming success.

Evaluations go to an append-only JSON-lines store (optimizer.EvaluationStore): a rerun replays them and
continues where a stopped search left off.
"""
import math

from optimizer import EvaluationStore, _round_sig


def _t(v, scale):
    if scale == "log":
        return math.log(v)
    if scale == "tan":
        return math.tan(math.radians(v))
    return v


def solve(evaluate, name, bounds, x0, target, tol, store_path=None, max_evals=6, scale="log"):
    """Fit parameter `name` in bounds (lo, hi), from x0, so that evaluate({name: x})[0] is within tol of target.

    evaluate(params) -> (y, extras dict). Returns a dict: status ("met", "unreachable", "budget", "stalled"),
    x, y (the evaluation closest to the target), history [{params, value, extras, cached}], message.
    """
    lo, hi = (float(b) for b in bounds)
    if not (lo < hi):
        raise ValueError(f"bounds of {name} inverted or empty: ({lo}, {hi})")
    if not (lo <= x0 <= hi):
        raise ValueError(f"start {x0} of {name} outside its bounds [{lo}, {hi}]")
    if scale == "log" and (lo <= 0 or target <= 0):
        raise ValueError(f"scale 'log' needs positive bounds and target ({name})")
    store = EvaluationStore(store_path, [name])
    history, pts = [], []

    def ev(x):
        x = _round_sig(x)

        def compute():
            y, extras = evaluate({name: x})
            if not math.isfinite(float(y)):
                raise ValueError(f"{name} = {x:g} gave a non-finite result {y!r}")
            return float(y), extras
        y, extras, cached = store.lookup_or_evaluate({name: x}, compute)
        history.append({"params": {name: x}, "value": y, "extras": extras, "cached": cached})
        pts.append((x, y))
        return y

    def result(status, message):
        x, y = min(pts, key=lambda p: abs(p[1] - target))
        return dict(status=status, x=x, y=y, history=history, message=message)

    tt = _t(target, scale)
    x = x0
    for _ in range(max_evals):
        y = ev(x)
        if abs(y - target) <= tol:
            return result("met", f"{name} = {x:.6g} gives {y:.6g} (target {target:g} +- {tol:g})")
        below = [p for p in pts if p[1] < target]
        above = [p for p in pts if p[1] > target]
        if below and above:  # bracketed: the nearest evaluation on each side
            a = min(below, key=lambda p: target - p[1])
            b = min(above, key=lambda p: p[1] - target)
        elif len(pts) >= 2:
            a, b = sorted(pts, key=lambda p: abs(p[1] - target))[:2]
        else:
            a = b = None
        if a is None:  # the first step: y proportional to x (in the scale's coordinates)
            ty, t_target = (y, target) if scale == "log" else (_t(y, scale), tt)
            xn = x * t_target / ty if ty > 0 else (hi if y < target else lo)
        else:
            xa, xb = (math.log(p[0]) if scale == "log" else p[0] for p in (a, b))
            ya, yb = _t(a[1], scale), _t(b[1], scale)
            slope = (yb - ya) / (xb - xa) if xb != xa else 0.0
            if slope > 0:
                xt = xa + (tt - ya) / slope
                xn = math.exp(xt) if scale == "log" else xt
            else:
                # No rising slope (flat, or noise): the responses here rise with their parameter, so go to the
                # bound the target lies toward; either it is reached there or it cannot be inside the bounds.
                xn = hi if y < target else lo
        xn = min(hi, max(lo, xn))
        xn = _round_sig(xn)
        done = {p[0] for p in pts}
        if xn in done:
            at_bound = xn in (lo, hi)
            yb = next(p[1] for p in pts if p[0] == xn)
            if at_bound and not (below and above):
                gap = abs(yb - target)
                return result("unreachable", f"target {target:g} is out of reach inside the bounds of {name} "
                                             f"[{lo:g}, {hi:g}]: at {name} = {xn:g} it is {yb:.6g}, short by {gap:.4g}")
            return result("stalled", f"the secant returned to {name} = {xn:g} (noise larger than the tolerance?)")
        x = xn
    return result("budget", f"{max_evals} evaluations used before {name} met the target {target:g} +- {tol:g}")
