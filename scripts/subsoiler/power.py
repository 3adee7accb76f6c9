"""Velocity ratio, crank torque and power of the vibratory subsoiler (thesis eq. 2.1.1, appendix E.2).

E.2: F_cr = M_t / L                       (E.2.1)  force in the connecting rod
     R_crank = A_c cos(omega s)           (E.2.2)  crank moment arm, A_c = crank amplitude (7.5 / 10 mm)
     T = F_cr R_crank                      crank-shaft torque; "multiplying the average torque by the rotational
     P_vib = mean(T) * omega               velocity of the crank yielded the power required to oscillate the tine"
     P_total = mean(draft) * speed + P_vib (7.4.1; data README item 29: 890.853 W = 1002.084 N x 0.889 m/s)
     power ratio = P_total / P_total(no vibration)
Sign: E.2 prints no sign; its torques are positive. We take T = -(M/L) R_crank with M the moment of the soil ON
the tine about the pivot (+y, the axis the tine rotates about at Omega = A omega cos(omega s), eq. 6.2.1), so
T omega = -M Omega: positive T means the crank drives the tine against the soil. With L = A_c / A
(series.RunParams.L), mean(T) omega is exactly the mean rate of work of the tine's rotation on the soil, so
mean(d tine_work / dt) = draft power + P_vib is a check on the columns (report.py prints it).
"""
import math

import numpy as np


def velocity_ratio(amplitude, frequency, speed):
    """Eq. 2.1.1: a omega / V (amplitude in m, frequency in Hz, speed in m/s)."""
    return amplitude * 2.0 * math.pi * frequency / speed


def crank_arm(t, params):
    """R_crank(t) = A_c cos(omega s), s = t - start_time (E.2.2; the tine starts vertical, arm at its maximum)."""
    s = np.asarray(t, dtype=float) - params.start_time
    return params.crank_amplitude * np.cos(params.omega * s)


def connecting_rod_force(moment, params):
    """F_cr = M_t / L (E.2.1)."""
    return np.asarray(moment, dtype=float) / params.L


def crank_torque(t, moment, params, rotation_sign=1.0):
    """T(t) = -F_cr R_crank (sign: see the module docstring; rotation_sign=-1 if the tine rotates about -y)."""
    return -rotation_sign * connecting_rod_force(moment, params) * crank_arm(t, params)


def vibration_power(mean_torque, frequency):
    """P_vib = mean torque x crank angular velocity 2 pi f (E.2)."""
    return mean_torque * 2.0 * math.pi * frequency


def draft_power(mean_draft, speed):
    return mean_draft * speed


def total_power(mean_draft, speed, mean_torque, frequency):
    return draft_power(mean_draft, speed) + vibration_power(mean_torque, frequency)


def draft_reduction_pct(draft, baseline_draft):
    return 100.0 * (baseline_draft - draft) / baseline_draft


def power_ratio(total, baseline_total):
    return total / baseline_total
