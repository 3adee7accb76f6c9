#!/usr/bin/python3
"""Calibration targets: pre-flight reachability check and an honest miss report.

targets:          {name: target value}, e.g. {"friction_angle_deg": 35.56, "cohesion_kPa": 23.625}
reachable_ranges: {name: (lo, hi)} -- the range of that output the parameter bounds can
                  produce (e.g. from simulations at the bound corners).  A target outside
                  it cannot be met by any search inside the bounds.
results:          {name: value achieved by the calibrated model}
tolerances:       {name: tol}; a number is an absolute tolerance in the target's unit,
                  a string "5%" is relative to |target|.
"""
import csv
import math
import os


def check_targets(targets, reachable_ranges):
    """Raise ValueError naming every target the bounds cannot reach; return None if all can."""
    problems = []
    for name, target in targets.items():
        t = float(target)
        if not math.isfinite(t):
            problems.append(f"target '{name}' = {target!r} is not a finite number")
            continue
        if name not in reachable_ranges:
            problems.append(f"target '{name}' has no reachable range (cannot tell whether the bounds reach it)")
            continue
        lo, hi = (float(v) for v in reachable_ranges[name])
        if lo > hi:
            problems.append(f"reachable range for '{name}' is inverted: ({lo}, {hi})")
        elif not (lo <= t <= hi):
            gap = lo - t if t < lo else t - hi
            problems.append(f"target '{name}' = {t:g} is outside the reachable range [{lo:g}, {hi:g}] "
                            f"(by {gap:g}); widen the parameter bounds")
    if problems:
        raise ValueError("; ".join(problems))


def _tolerance(name, tol, target):
    if isinstance(tol, str) and tol.strip().endswith("%"):
        frac = float(tol.strip()[:-1]) / 100.0
        return frac * abs(target), tol.strip()
    t = float(tol)
    return t, f"{t:g}"


def report_unmet(results, targets, tolerances):
    """Lines saying which targets are missed and by how much.

    Line 0 is a summary: "ALL n TARGETS MET" only if every target has a finite result
    within its tolerance, otherwise "k OF n TARGETS MISSED: a, b".  Then one line per
    target, "MISSED ..." or "met ...", with achieved value, target, signed error and
    relative error.  A target without a result or without a tolerance counts as missed.
    """
    lines, missed = [], []
    for name, target in targets.items():
        t = float(target)
        if name not in results or results[name] is None:
            missed.append(name)
            lines.append(f"MISSED {name}: no result (target {t:g})")
            continue
        r = float(results[name])
        if name not in tolerances:
            missed.append(name)
            lines.append(f"MISSED {name}: no tolerance given (got {r:g}, target {t:g})")
            continue
        tol, tol_txt = _tolerance(name, tolerances[name], t)
        if not math.isfinite(r):
            missed.append(name)
            lines.append(f"MISSED {name}: result {r!r} is not finite (target {t:g})")
            continue
        err = r - t
        rel = f" ({100.0 * err / abs(t):+.3g}%)" if t != 0 else ""
        if abs(err) <= tol:
            lines.append(f"met {name}: got {r:g}, target {t:g}, off by {err:+.4g}{rel}, tolerance {tol_txt}")
        else:
            missed.append(name)
            lines.append(f"MISSED {name}: got {r:g}, target {t:g}, off by {err:+.4g}{rel}, "
                         f"tolerance {tol_txt} exceeded by {abs(err) - tol:.4g}")
    n = len(targets)
    if missed:
        summary = f"{len(missed)} OF {n} TARGETS MISSED: {', '.join(missed)}"
    else:
        summary = f"ALL {n} TARGETS MET"
    return [summary] + lines


def _read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")))


def thesis_targets(data_dir="/work/shared/data"):
    """Lab targets of thesis chapter 5 / appendix C, read from the transcribed tables.

    Uses the printed fit rows of C.1.2 (soil internal friction angle, cohesion) and C.2.1
    (soil/steel friction angle, adhesion), and the required assembly stiffness of 5.3.1.
    """
    out = {}
    for fname, keys in (("table_C_1_2_direct_shear.csv", ("friction_angle_deg", "cohesion_kPa")),
                        ("table_C_2_1_soil_metal_friction.csv", ("friction_angle_deg", "adhesion_kPa"))):
        prefix = "soil_" if "C_1_2" in fname else "soil_steel_"
        rows = [r for r in _read_csv(os.path.join(data_dir, fname)) if r.get("row_type") == "linear_fit_result"]
        if len(rows) != 1:
            raise ValueError(f"{fname}: expected one linear_fit_result row, found {len(rows)}")
        for k in keys:
            out[prefix + k] = float(rows[0][k])
    rows = [r for r in _read_csv(os.path.join(data_dir, "table_5_3_1_stiffness_calibrated.csv"))
            if r.get("case") == "required_stiffness"]
    if len(rows) != 1:
        raise ValueError("table_5_3_1_stiffness_calibrated.csv: expected one required_stiffness row")
    out["assembly_stiffness_N_per_m"] = float(rows[0]["assembly_stiffness_N_per_m"])
    return out
