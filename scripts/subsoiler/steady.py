"""Steady-state window of a tine run and time averages over it.

Rule (thesis 7.4.1 / E.1 average "the steady state portion" without saying how it was chosen; this is ours):
  1. The share tip's nominal position is x_s(t) = x_tip0 + speed * (t - start_time), x_tip0 = start_x +
     share_length cos(rake_angle) (src/scenarios/tine.hpp; the vibration's +-amplitude is left out).
  2. The window opens when the share has travelled ENTRY into the bin, x_s = bin_xmin + ENTRY, by which time the
     failure zone in front of the tine is fully formed (default ENTRY = 2 x working depth: the rupture
     distance ahead of a narrow tine is about 1-2 depths); it closes EXIT before the far wall,
     x_s = bin_xmax - EXIT (default EXIT = 1 x working depth, so the failure zone does not reach the far
     wall), or at the last row of the file, whichever is first.
  3. For a vibrating tine the window is cut back to a whole number of vibration periods from its start,
     so the periodic parts of draft, torque and power average out exactly (t_end = t_start + n / f).
  4. Means are time averages (trapezoidal rule on the rows, linearly interpolated at the window's ends),
     since the automatic time step makes the rows unevenly spaced.
  5. Plateau check: the window is split into segments (one per vibration period, or 10 equal ones without
     vibration); a straight line through the segment means gives the drift over the window. |drift| above
     10 % of the mean marks the window "not steady" in the report (the numbers are still given).
"""
from dataclasses import dataclass
import math

import numpy as np

DRIFT_LIMIT = 0.10


@dataclass
class Window:
    t_start: float
    t_end: float
    periods: int          # whole vibration periods in the window; 0 without vibration
    reason_end: str       # "far wall" or "end of data"

    @property
    def duration(self):
        return self.t_end - self.t_start


def default_distances(depth):
    d = depth if math.isfinite(depth) and depth > 0 else 0.3  # thesis 6.2.1: 300 mm working depth
    return 2.0 * d, 1.0 * d


def steady_window(t, params, entry=None, exit_margin=None):
    """The window of the rule above for one run (t: its time column; params: series.RunParams)."""
    d_entry, d_exit = default_distances(params.depth)
    entry = d_entry if entry is None else entry
    exit_margin = d_exit if exit_margin is None else exit_margin
    x0, x1 = params.bin_x
    if not (params.speed > 0 and math.isfinite(x0) and math.isfinite(x1) and math.isfinite(params.start_x)):
        raise ValueError("steady window needs [tine] speed > 0, start_x and a soil bin ([[box]] or [[fill]])")
    t_a = params.start_time + (x0 + entry - params.tip_x0) / params.speed
    t_b = params.start_time + (x1 - exit_margin - params.tip_x0) / params.speed
    reason = "far wall"
    if t_b > t[-1]:
        t_b, reason = float(t[-1]), "end of data"
    t_a = max(t_a, float(t[0]))
    if t_b <= t_a:
        raise ValueError(f"empty steady window: [{t_a:.4f}, {t_b:.4f}] s (data end {t[-1]:.4f} s)")
    periods = 0
    if params.vibrating:
        periods = int(math.floor((t_b - t_a) * params.frequency + 1e-9))
        if periods < 1:
            raise ValueError(f"steady window [{t_a:.4f}, {t_b:.4f}] s is shorter than one vibration period")
        t_b = t_a + periods / params.frequency
    return Window(t_a, t_b, periods, reason)


def window_mean(t, y, t_start, t_end):
    """Time average of y over [t_start, t_end] (trapezoid; ends linearly interpolated)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    inside = (t > t_start) & (t < t_end)
    tt = np.concatenate(([t_start], t[inside], [t_end]))
    yy = np.concatenate(([np.interp(t_start, t, y)], y[inside], [np.interp(t_end, t, y)]))
    return float(np.sum(0.5 * (yy[1:] + yy[:-1]) * np.diff(tt)) / (t_end - t_start))


def drift(t, y, window):
    """(relative drift over the window, segment means): rule 5 of the module docstring."""
    n = window.periods if window.periods >= 2 else 10
    edges = np.linspace(window.t_start, window.t_end, n + 1)
    means = np.array([window_mean(t, y, a, b) for a, b in zip(edges[:-1], edges[1:])])
    centres = 0.5 * (edges[:-1] + edges[1:])
    slope = np.polyfit(centres, means, 1)[0]
    mean = window_mean(t, y, window.t_start, window.t_end)
    rel = slope * window.duration / abs(mean) if mean != 0 else math.inf
    return float(rel), means
