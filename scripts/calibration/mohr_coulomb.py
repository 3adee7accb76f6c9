#!/usr/bin/python3
"""Mohr-Coulomb failure-line fit for direct-shear (shear-box) results.

A least-squares straight line  tau = c + sigma * tan(phi)  is fitted through the
(normal stress, peak shear stress) points, as in thesis appendix C.1 / C.2.
Stresses may be in any unit; the cohesion (intercept) comes back in that unit.

Reproducing thesis table C.1.2 (/work/shared/data/table_C_1_2_direct_shear.csv):
  points fitted: the three *measured* rows as transcribed,
      sigma = 27.525, 55.049, 82.574 kPa;  tau = 44.679, 60.234, 84.038 kPa.
  result:  phi = 35.5641 deg, c = 23.6244 kPa, r2 = 0.9856
  thesis:  phi = 35.56 deg,  c = 23.625 kPa (table C.1.2; table 4.2.1 rounds to 35 / 23.6)
  residual to the thesis value: +0.0041 deg, -0.0006 kPa (i.e. within print rounding).
  The data README (item 21) notes the 55.3 kPa stress of section 5.4 is a probable
  typo for the physical 55.05 kPa; it is a *simulation* stress and is not in table
  C.1.2.  Fitting with 55.05 (the C.1 prose rounding) gives 35.5640 deg / 23.6242 kPa;
  substituting 55.3 would give 35.546 deg / 23.591 kPa, i.e. it would NOT reproduce the
  thesis, which confirms 55.049 is the stress the thesis fitted.
Table C.2.1 (soil/metal) with the same code: 38.230 deg, 0.799 kPa (thesis 38.23 / 0.8).

CLI:  /usr/bin/python3 scripts/calibration/mohr_coulomb.py FILE.csv
The CSV may start with '#' comment lines; it needs one column whose name starts with
'normal_stress' and one starting with 'shear_stress'.  If a 'row_type' column exists,
only rows with row_type == 'measurement' are fitted; otherwise every row with both
values.  A 'linear_fit_result' row, if present, is printed for comparison.
"""
import csv
import math
import sys


def fit(normal_stresses, shear_stresses):
    """Least-squares Mohr-Coulomb line through peak points.

    Returns (phi_degrees, cohesion, r2); cohesion is in the stress unit of the input.
    r2 is the coefficient of determination of the line (1.0 for a perfect fit).
    """
    sig = [float(s) for s in normal_stresses]
    tau = [float(t) for t in shear_stresses]
    if len(sig) != len(tau):
        raise ValueError(f"normal_stresses has {len(sig)} values but shear_stresses has {len(tau)}")
    if len(sig) < 2:
        raise ValueError(f"need at least 2 (normal, shear) points for a Mohr-Coulomb fit, got {len(sig)}")
    if not all(math.isfinite(v) for v in sig + tau):
        raise ValueError("normal_stresses and shear_stresses must all be finite numbers")
    n = len(sig)
    ms = sum(sig) / n
    mt = sum(tau) / n
    sxx = sum((s - ms) ** 2 for s in sig)
    if sxx == 0.0:
        raise ValueError("all normal stresses are equal; the friction angle is undetermined")
    sxy = sum((s - ms) * (t - mt) for s, t in zip(sig, tau))
    slope = sxy / sxx
    cohesion = mt - slope * ms
    ss_res = sum((t - (cohesion + slope * s)) ** 2 for s, t in zip(sig, tau))
    ss_tot = sum((t - mt) ** 2 for t in tau)
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0.0 else 1.0
    return math.degrees(math.atan(slope)), cohesion, r2


def _column(header, prefix, path):
    cols = [h for h in header if h.strip().startswith(prefix)]
    if len(cols) != 1:
        raise ValueError(f"{path}: expected exactly one column starting with '{prefix}', found {cols or 'none'}")
    return cols[0]


def read_points(path):
    """Read (sigma list, tau list, printed_fit dict or None, column names) from a shear CSV."""
    with open(path, newline="") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    rows = list(csv.DictReader(lines))
    if not rows:
        raise ValueError(f"{path}: no data rows")
    header = list(rows[0].keys())
    ncol = _column(header, "normal_stress", path)
    tcol = _column(header, "shear_stress", path)
    sig, tau, printed = [], [], None
    for row in rows:
        rtype = (row.get("row_type") or "").strip()
        if rtype == "linear_fit_result":
            printed = {k: v for k, v in row.items() if k not in ("row_type", ncol, tcol) and v and v.strip()}
            continue
        if "row_type" in row and rtype != "measurement":
            continue
        s, t = (row.get(ncol) or "").strip(), (row.get(tcol) or "").strip()
        if not s or not t:
            continue
        sig.append(float(s))
        tau.append(float(t))
    return sig, tau, printed, (ncol, tcol)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: mohr_coulomb.py FILE.csv", file=sys.stderr)
        return 2
    path = argv[0]
    sig, tau, printed, (ncol, tcol) = read_points(path)
    phi, c, r2 = fit(sig, tau)
    unit = ncol.rsplit("_", 1)[-1] if "_" in ncol else ""
    print(f"points: {len(sig)} ({ncol} vs {tcol})")
    for s, t in zip(sig, tau):
        print(f"  sigma = {s:g}  tau = {t:g}")
    print(f"phi = {phi:.4f} deg")
    print(f"c   = {c:.4f} {unit}")
    print(f"r2  = {r2:.4f}")
    if printed:
        print("printed fit in file: " + ", ".join(f"{k} = {v}" for k, v in printed.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
