"""Steady-state results of one run (draft, torque, power) and their comparison with the no-vibration run."""
from dataclasses import dataclass, field
import math

import numpy as np

import power
import steady


@dataclass
class CaseResult:
    name: str
    run: int
    amplitude: float        # m
    frequency: float        # Hz
    speed: float            # m/s
    velocity_ratio: float
    window: steady.Window
    draft: float            # N, mean over the window
    vertical: float         # N
    moment: float           # N m, mean moment of the soil on the tine about the pivot
    torque: float           # N m, mean crank torque (0 without vibration)
    draft_power: float      # W
    vibration_power: float  # W
    total_power: float      # W
    work_rate: float        # W, mean d(tine work)/dt over the window (check: ~ total_power)
    drift: float            # relative drift of the draft over the window (steady.drift)
    draft_reduction: float = math.nan  # % vs the no-vibration run
    power_ratio: float = math.nan
    notes: list = field(default_factory=list)

    @property
    def steady(self):
        return abs(self.drift) <= steady.DRIFT_LIMIT


def analyse(name, run, s, entry=None, exit_margin=None, rotation_sign=1.0):
    """CaseResult of series.RunSeries s (run: 0 baseline, 1 or 2)."""
    p = s.params
    t = s.time
    w = steady.steady_window(t, p, entry, exit_margin)
    mean = lambda y: steady.window_mean(t, y, w.t_start, w.t_end)  # noqa: E731
    draft = mean(s.draft)
    torque = mean(power.crank_torque(t, s.moment_pivot, p, rotation_sign)) if p.vibrating else 0.0
    work = s.tine_work
    work_rate = (np.interp(w.t_end, t, work) - np.interp(w.t_start, t, work)) / w.duration
    rel_drift, _ = steady.drift(t, s.draft, w)
    r = CaseResult(name=name, run=run, amplitude=p.amplitude, frequency=p.frequency if p.vibrating else 0.0,
                   speed=p.speed, velocity_ratio=p.velocity_ratio, window=w, draft=draft, vertical=mean(s.vertical),
                   moment=mean(s.moment_pivot), torque=torque, draft_power=power.draft_power(draft, p.speed),
                   vibration_power=power.vibration_power(torque, p.frequency) if p.vibrating else 0.0,
                   total_power=math.nan, work_rate=float(work_rate), drift=rel_drift)
    r.total_power = r.draft_power + r.vibration_power
    if not r.steady:
        r.notes.append(f"draft drifts {100 * rel_drift:+.1f} % over the window (limit {100 * steady.DRIFT_LIMIT:.0f} %)")
    if w.reason_end == "end of data":
        r.notes.append("window ends at the end of the data, before the far-wall margin")
    if abs(r.work_rate - r.total_power) > 0.05 * max(abs(r.total_power), 1e-12):
        r.notes.append(f"tine work rate {r.work_rate:.1f} W differs from draft + vibration power {r.total_power:.1f} W "
                       "by more than 5 % (moment point, rotation sign or L?)")
    return r


def compare_with_baseline(results, baseline):
    """Fill draft_reduction and power_ratio of every result against the no-vibration result."""
    for r in results:
        if baseline is None:
            continue
        r.draft_reduction = power.draft_reduction_pct(r.draft, baseline.draft)
        r.power_ratio = power.power_ratio(r.total_power, baseline.total_power)
    return results


def rises_then_flattens(velocity_ratios, reductions, rise_min=1.0, flatten_factor=0.5):
    """Shape test of fig. 7.4.1 (draft reduction vs velocity ratio, sorted by ratio).

    Rises: the largest reduction is not at the lowest ratio and exceeds the first by more than rise_min
    percentage points. Flattens: the mean |slope| of the last two segments is below flatten_factor times the
    slope of the first segment. Returns (rises, flattens, text); (None, None, text) with fewer than 4 points."""
    order = np.argsort(velocity_ratios)
    x = np.asarray(velocity_ratios, dtype=float)[order]
    y = np.asarray(reductions, dtype=float)[order]
    if len(x) < 4 or not np.all(np.isfinite(y)):
        return None, None, f"{int(np.sum(np.isfinite(y)))} finite point(s), at least 4 needed: shape not judged"
    k = int(np.argmax(y))
    rises = k > 0 and y[k] - y[0] > rise_min
    first = (y[1] - y[0]) / (x[1] - x[0])
    last = np.mean(np.abs(np.diff(y[-3:]) / np.diff(x[-3:])))
    flattens = first > 0 and last < flatten_factor * first
    text = (f"first slope {first:.2f} %/unit, mean |slope| of the last two segments {last:.2f} %/unit, "
            f"max {y[k]:.2f} % at ratio {x[k]:.2f}")
    return bool(rises), bool(flattens), text
