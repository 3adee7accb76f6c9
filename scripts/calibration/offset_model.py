#!/usr/bin/python3
"""The offset of the held-out samples' phi and c from the search's samples', as a function of the parameters.

The held-out correction (calibrate._corrected_shear) measures the offset d = (held-out phi, c) - (search's phi, c)
at each point where the held-out samples were sheared. With common random numbers (the same fill seeds at every
point) d would not depend on the parameters; on the calibration of docs/results/holdout_correction it moved from
(+3.77 deg, -3.87 kPa) to (+1.43 deg, -0.86 kPa) when the friction fell from 1.32 to 0.73. So d is modelled as
linear in the parameters (in the unit cube of their bounds), fitted through every measured point:

    d(u) = mean(d_i) + (u - mean(u_i)) G,    G the minimum-norm least-squares slope (numpy.linalg.lstsq)

One point gives a constant offset; two give a slope along the line through them and none across it; n + 1 points in
general position give the full linear model. Beyond the measured points the model extrapolates linearly, as the
search's own surrogate does (surrogate.py).

    d_of = fit(points, bounds)    points: [(params, (dphi, dc))]; bounds: {name: (lo, hi)}
    dphi, dc = d_of(params)
"""
import numpy as np

from residual_search import unit_cube


def fit(points, bounds):
    names, _, _, u_of = unit_cube(bounds)
    U = np.array([u_of(p) for p, _ in points])
    D = np.array([[float(x) for x in d] for _, d in points])
    u_mean, d_mean = U.mean(axis=0), D.mean(axis=0)
    slope = np.linalg.lstsq(U - u_mean, D - d_mean, rcond=1e-10)[0] if len(points) > 1 else np.zeros((len(names), 2))

    def d_of(p):
        return tuple(float(x) for x in d_mean + (u_of(p) - u_mean) @ slope)
    return d_of
