#!/usr/bin/python3
"""Bounded Nelder-Mead minimiser with a resumable, append-only evaluation store.

Intended for calibrating DEM particle parameters, where one objective evaluation is a
whole simulation (minutes to hours), so that

* every evaluation is appended to a JSON-lines file as soon as it is done
  (one line: {"params": {...}, "value": float, "extras": {...}}), and
* a rerun with the same file replays the search from the start, taking stored
  evaluations from the file instead of recomputing them.  Because Nelder-Mead is
  deterministic given the objective values, a search that was stopped (killed, or
  run with a small max_evals) continues exactly where it left off and ends with the
  same answer as one uninterrupted run.

Parameters are searched in the unit cube: u = (x - lo) / (hi - lo).  Trial points
that leave [0, 1] are mirrored back at the violated face (u -> -u, u -> 2 - u) and then
clamped, so the objective is never called outside the bounds.

Points are identified by their parameter values rounded to 12 significant digits; the
objective is called with those rounded values, and they are what is stored, so the
stored parameters are exactly the ones that were simulated.

The objective takes a dict {name: float} and returns either
  * a float,
  * a tuple (value, extras_dict), or
  * a dict with key "objective" (the value); the other keys are stored as extras.
Extras must be JSON-serialisable (numpy scalars/arrays are converted).

Convergence (parameter `tol`): stop when, over the simplex, both the spread of
objective values max(f) - min(f) <= tol and the largest coordinate distance from the
best vertex, measured in the unit cube (fraction of each parameter's range), <= tol.
`max_evals` counts distinct points evaluated in the run, replayed ones included, so
`max_evals` has the same meaning for a fresh and for a resumed run.
"""
import json
import math
import os
from dataclasses import dataclass, field

ALPHA, GAMMA, RHO, SIGMA = 1.0, 2.0, 0.5, 0.5  # standard Nelder-Mead coefficients
SIG_DIGITS = 12


@dataclass
class Result:
    best_params: dict
    best_value: float
    evaluations: int  # distinct points in this run (stored ones replayed + new ones)
    history: list  # one dict per distinct point, in order: params, value, extras, cached
    new_evaluations: int = 0  # objective calls made by this run
    converged: bool = False
    message: str = ""
    best_extras: dict = field(default_factory=dict)


class _BudgetExhausted(Exception):
    pass


class _StopRequested(Exception):
    pass


def _round_sig(v):
    r = float(f"{float(v):.{SIG_DIGITS}g}")
    return 0.0 if r == 0.0 else r  # fold -0.0 into 0.0


def _key(params, names):
    return tuple(f"{_round_sig(params[n]):.{SIG_DIGITS}g}" for n in names)


def _jsonable(o):
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"extra output of type {type(o).__name__} is not JSON-serialisable")


class EvaluationStore:
    """Append-only JSON-lines file of evaluations, keyed by rounded parameters."""

    def __init__(self, path, names):
        self.path = path
        self.names = list(names)
        self.records = {}
        self._needs_newline = False
        if path is not None and os.path.exists(path):
            self._load()

    def _load(self):
        with open(self.path, "rb") as fh:
            data = fh.read()
        pos, lineno = 0, 0
        while pos < len(data):
            nl = data.find(b"\n", pos)
            complete = nl >= 0  # a line without newline can only be the file's last fragment
            end = nl if complete else len(data)
            raw, start, pos = data[pos:end], pos, end + 1
            lineno += 1
            if not raw.strip():
                continue
            try:
                rec = json.loads(raw.decode("utf-8"))
                params, value = rec["params"], float(rec["value"])
                if not isinstance(params, dict):
                    raise TypeError("'params' is not an object")
            except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
                if not complete:
                    # A run killed mid-write leaves a partial last line: drop it.
                    with open(self.path, "r+b") as fh:
                        fh.truncate(start)
                    break
                raise ValueError(f"{self.path}: line {lineno} is not a valid evaluation record ({exc})") from None
            if set(params) != set(self.names):
                raise ValueError(
                    f"{self.path}: line {lineno} has parameters {sorted(params)}, but this search uses "
                    f"{sorted(self.names)}; use a separate store for a different parameter set")
            if not math.isfinite(value):
                raise ValueError(f"{self.path}: line {lineno} has a non-finite objective value {value!r}")
            self.records.setdefault(_key(params, self.names), rec)
            if not complete:
                self._needs_newline = True  # complete record without trailing newline

    def get(self, key):
        return self.records.get(key)

    def lookup_or_evaluate(self, params, compute):
        """(value, extras, cached) of `params`: the stored record, or compute() -> (value, extras), appended."""
        key = _key(params, self.names)
        rec = self.get(key)
        if rec is not None:
            return float(rec["value"]), rec.get("extras", {}), True
        value, extras = compute()
        self.append(key, {"params": dict(params), "value": float(value), "extras": extras})
        return float(value), extras, False

    def append(self, key, rec):
        self.records[key] = rec
        if self.path is None:
            return
        text = json.dumps(rec, sort_keys=True, default=_jsonable)
        with open(self.path, "a") as fh:
            if self._needs_newline:
                fh.write("\n")
                self._needs_newline = False
            fh.write(text + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def _validate(bounds, x0, max_evals, tol):
    if not isinstance(bounds, dict) or not bounds:
        raise ValueError("bounds must be a non-empty dict {name: (lo, hi)}")
    clean = {}
    for name, b in bounds.items():
        try:
            lo, hi = (float(v) for v in b)
        except (TypeError, ValueError):
            raise ValueError(f"bound for '{name}' must be a pair (lo, hi) of numbers, got {b!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"bound for '{name}' must be finite, got ({lo}, {hi})")
        if lo > hi:
            raise ValueError(f"bound for '{name}' is inverted: lo={lo} > hi={hi}")
        if lo == hi:
            raise ValueError(f"bound for '{name}' is empty (lo == hi == {lo}); fix that parameter outside the search")
        clean[name] = (lo, hi)
    if x0 is not None:
        if not isinstance(x0, dict):
            raise ValueError("x0 must be a dict {name: value} or None")
        for name in x0:
            if name not in clean:
                raise ValueError(f"x0 has parameter '{name}' with no bound; bounds are for {sorted(clean)}")
        for name, (lo, hi) in clean.items():
            if name not in x0:
                raise ValueError(f"x0 is missing parameter '{name}' (missing start value for a bounded parameter)")
            v = float(x0[name])
            if not (lo <= v <= hi):
                raise ValueError(f"x0['{name}'] = {v} is outside its bounds [{lo}, {hi}]")
    if int(max_evals) != max_evals or max_evals < 1:
        raise ValueError(f"max_evals must be a positive integer, got {max_evals!r}")
    if not (tol >= 0 and math.isfinite(tol)):
        raise ValueError(f"tol must be a finite number >= 0, got {tol!r}")
    return clean


def _fold(v):
    if v < 0.0:
        v = -v
    if v > 1.0:
        v = 2.0 - v
    return min(1.0, max(0.0, v))


def minimize(objective, bounds, x0=None, store_path=None, max_evals=200, tol=1e-6, initial_step=0.25, stop=None):
    """Minimise objective(params_dict) inside bounds; see the module docstring.

    bounds: {name: (lo, hi)}; x0: {name: value} or None (centre of the box);
    store_path: JSON-lines evaluation store (None: in memory only);
    initial_step: initial simplex edge as a fraction of each parameter's range;
    stop: optional stop(value, extras) -> bool, asked after every evaluation: True ends the search at once
    with that point as the result (a calibration stops when every target is within its tolerance).
    """
    bounds = _validate(bounds, x0, max_evals, tol)
    if not (0.0 < initial_step <= 1.0):
        raise ValueError(f"initial_step must be in (0, 1], got {initial_step!r}")
    names = list(bounds)
    n = len(names)
    store = EvaluationStore(store_path, names)
    seen = {}  # key -> value, this run
    history = []
    counters = {"new": 0}

    def to_params(u):
        return {nm: _round_sig(bounds[nm][0] + ui * (bounds[nm][1] - bounds[nm][0])) for nm, ui in zip(names, u)}

    def evaluate(u):
        params = to_params(u)
        key = _key(params, names)
        if key in seen:
            return seen[key]
        if len(history) >= max_evals:
            raise _BudgetExhausted
        rec = store.get(key)
        cached = rec is not None
        if cached:
            value, extras = float(rec["value"]), rec.get("extras", {})
        else:
            out = objective(dict(params))
            counters["new"] += 1
            if isinstance(out, dict):
                if "objective" not in out:
                    raise ValueError("objective returned a dict without an 'objective' key")
                extras = {k: v for k, v in out.items() if k != "objective"}
                out = out["objective"]
            elif isinstance(out, tuple):
                if len(out) != 2 or not isinstance(out[1], dict):
                    raise ValueError("objective returned a tuple that is not (value, extras_dict)")
                out, extras = out
            else:
                extras = {}
            try:
                value = float(out)
            except (TypeError, ValueError):
                raise ValueError(f"objective returned a non-numeric value {out!r} at parameters {params}") from None
            if not math.isfinite(value):
                raise ValueError(f"objective returned a non-finite value {value!r} at parameters {params}")
            store.append(key, {"params": params, "value": value, "extras": extras})
        seen[key] = value
        history.append({"params": params, "value": value, "extras": extras, "cached": cached})
        if stop is not None and stop(value, extras):
            raise _StopRequested
        return value

    if x0 is None:
        u0 = [0.5] * n
    else:
        u0 = [(float(x0[nm]) - bounds[nm][0]) / (bounds[nm][1] - bounds[nm][0]) for nm in names]
    converged, message, stopped = False, "", False
    try:
        simplex = [list(u0)]
        for i in range(n):
            u = list(u0)
            u[i] = u0[i] + initial_step if u0[i] + initial_step <= 1.0 else u0[i] - initial_step
            simplex.append(u)
        fvals = [evaluate(u) for u in simplex]
        while True:
            order = sorted(range(n + 1), key=lambda i: (fvals[i], i))
            simplex = [simplex[i] for i in order]
            fvals = [fvals[i] for i in order]
            fspread = fvals[-1] - fvals[0]
            xspread = max(abs(a - b) for v in simplex[1:] for a, b in zip(v, simplex[0]))
            if fspread <= tol and xspread <= tol:
                converged, message = True, f"converged: f spread {fspread:.3g}, x spread {xspread:.3g} <= tol {tol:g}"
                break
            cen = [sum(v[j] for v in simplex[:-1]) / n for j in range(n)]
            worst = simplex[-1]
            xr = [_fold(c + ALPHA * (c - w)) for c, w in zip(cen, worst)]
            fr = evaluate(xr)
            if fr < fvals[0]:
                xe = [_fold(c + GAMMA * (c - w)) for c, w in zip(cen, worst)]
                fe = evaluate(xe)
                simplex[-1], fvals[-1] = (xe, fe) if fe < fr else (xr, fr)
                continue
            if fr < fvals[-2]:
                simplex[-1], fvals[-1] = xr, fr
                continue
            if fr < fvals[-1]:  # outside contraction
                xc = [_fold(c + RHO * ALPHA * (c - w)) for c, w in zip(cen, worst)]
                fc = evaluate(xc)
                accept = fc <= fr
            else:  # inside contraction
                xc = [c + RHO * (w - c) for c, w in zip(cen, worst)]
                fc = evaluate(xc)
                accept = fc < fvals[-1]
            if accept:
                simplex[-1], fvals[-1] = xc, fc
                continue
            best = simplex[0]
            for i in range(1, n + 1):
                simplex[i] = [b + SIGMA * (x - b) for b, x in zip(best, simplex[i])]
                fvals[i] = evaluate(simplex[i])
    except _BudgetExhausted:
        message = f"stopped: max_evals={max_evals} reached before convergence"
    except _StopRequested:
        converged, message, stopped = True, "stopped: the stop criterion was met", True

    ibest = len(history) - 1 if stopped else min(range(len(history)), key=lambda i: (history[i]["value"], i))
    best = history[ibest]
    return Result(best_params=dict(best["params"]), best_value=best["value"], evaluations=len(history),
                  history=history, new_evaluations=counters["new"], converged=converged, message=message,
                  best_extras=dict(best["extras"]))
