"""How finely the direct shear tests of a calibration can resolve phi and c: the scatter from sample to sample.

Each shear point of a calibration with several samples per normal stress fits one Mohr-Coulomb line per sample
(lab_backend.sample_scatter: "phi_samples", "c_samples"). Samples differ by their random packing, and that
scatter does not depend much on the parameters, so it is pooled over every point of the stage: the deviations of
each sample from its own point's mean, with sum(n_i - 1) degrees of freedom (the usual pooled variance). From it:

  half-width of the 95 % interval of a point's mean:  t(0.975, dof) * sd / sqrt(n)
  samples per normal stress that give a half-width of at most the tolerance:  ceil((1.96 * sd / tol)^2)

The second is a plan, made with the present sd (the normal quantile: the plan's own run will have many degrees
of freedom). A calibration whose half-width is wider than its tolerance can meet a target on its own samples and
miss it on new ones: its search has fitted the samples' own offset along with the parameters.
"""
import math

# Two-sided 95 % quantiles of Student's t (standard table values); above 30 degrees of freedom the normal's 1.96.
_T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262, 10: 2.228,
         11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131, 16: 2.120, 17: 2.110, 18: 2.101, 19: 2.093,
         20: 2.086, 21: 2.080, 22: 2.074, 23: 2.069, 24: 2.064, 25: 2.060, 26: 2.056, 27: 2.052, 28: 2.048,
         29: 2.045, 30: 2.042}
Z975 = 1.96


def t975(dof):
    if dof < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {dof}")
    return _T975.get(int(dof), Z975)


def pooled_sd(groups):
    """(sd, dof) of the values of several groups about their own group means; groups of fewer than 2 add nothing.
    (None, 0) without any degree of freedom."""
    ss, dof = 0.0, 0
    for g in groups:
        g = [float(v) for v in g]
        if len(g) < 2:
            continue
        m = sum(g) / len(g)
        ss += sum((v - m) ** 2 for v in g)
        dof += len(g) - 1
    return (math.sqrt(ss / dof), dof) if dof else (None, 0)


def half_width(sd, dof, n):
    """Half-width of the 95 % interval of the mean of n samples."""
    return t975(dof) * sd / math.sqrt(n)


def samples_needed(sd, tol):
    """Samples whose mean has a 95 % half-width of at most tol (normal quantile, this sd)."""
    if not tol > 0:
        raise ValueError(f"the tolerance must be > 0, got {tol}")
    return max(1, math.ceil((Z975 * sd / tol) ** 2))


def shear_points(stages, holdout=None):
    """The extras of every point of a calibration's shear stage (its stage records), and of its held-out samples."""
    points = [holdout["extras"]] if holdout else []
    for s in stages:
        if s and s["stage"] == "shear":
            corr = s.get("correction") or {}  # its points, and the held-out samples sheared again at its end
            points += [h["extras"] for h in s["history"] + corr.get("history", [])]
            rounds = corr.get("rounds") or [corr]  # a calibration.json from before the rounds: one check at the top
            points += [r["check"]["extras"] for r in rounds if r.get("check")]
    return points


def final_samples(tests, corrected):
    """Samples per normal stress behind the final phi and c: the held-out samples' where the held-out correction
    decided them, else the search's own."""
    return tests["holdout_samples"] if corrected else tests.get("shear_samples") or 1


def shear_resolution(points, n, tol_phi, tol_c):
    """points: the extras of the shear evaluations (each with phi_samples and c_samples); n: samples per normal
    stress of the final point. The pooled scatter, the final point's half-widths, the samples needed and the line
    that describes them, as a dict; None where no point has two samples."""
    groups = [(e["phi_samples"], e["c_samples"]) for e in points if e and len(e.get("phi_samples") or []) >= 2]
    sd_phi, dof = pooled_sd(g[0] for g in groups)
    sd_c, _ = pooled_sd(g[1] for g in groups)
    if not dof:
        return None
    hw_phi, hw_c = half_width(sd_phi, dof, n), half_width(sd_c, dof, n)
    r = dict(points=len(groups), dof=dof, samples=n, phi_sd=sd_phi, c_sd=sd_c, phi_half_width=hw_phi,
             c_half_width=hw_c, phi_samples_needed=samples_needed(sd_phi, tol_phi),
             c_samples_needed=samples_needed(sd_c, tol_c), resolved=hw_phi <= tol_phi and hw_c <= tol_c)
    r["line"] = describe(r, tol_phi, tol_c)
    return r


def describe(r, tol_phi, tol_c):
    """One line for the log, the summary and the report."""
    verdict = ("within the tolerances" if r["resolved"] else
               f"WIDER than the tolerances ({tol_phi:g} deg, {tol_c / 1e3:g} kPa): these samples cannot show the "
               "targets met")
    return (f"resolution of the shear tests: sample-to-sample sd phi {r['phi_sd']:.2f} deg, c {r['c_sd'] / 1e3:.2f} kPa "
            f"(pooled over {r['points']} points, {r['dof']} dof); with {r['samples']} samples per normal stress the 95 % "
            f"interval is +- {r['phi_half_width']:.2f} deg, +- {r['c_half_width'] / 1e3:.2f} kPa, {verdict}; "
            f"{max(r['phi_samples_needed'], r['c_samples_needed'])} samples per normal stress would resolve both "
            f"(phi {r['phi_samples_needed']}, c {r['c_samples_needed']})")


def from_calibration(result):
    """The resolution of a finished calibration (its calibration.json as a dict): the shear stage's points and the
    held-out samples, with the deck's samples per normal stress and tolerances. None without two samples a point."""
    tol = result["tolerances"]
    tol_phi, tol_c = (float(str(tol[k]).split()[0]) for k in ("friction_angle", "cohesion"))  # "1 deg", "1000 Pa"
    return shear_resolution(shear_points(result.get("stages") or [], result.get("holdout")),
                            final_samples(result["tests"], bool(result.get("correction"))), tol_phi, tol_c)


def main(argv=None):
    """usage: resolution.py CALIBRATION.json [...]: one line per calibration, with its kn."""
    import json
    import sys
    paths = sys.argv[1:] if argv is None else argv
    if not paths:
        print(main.__doc__, file=sys.stderr)
        return 2
    for path in paths:
        with open(path) as fh:
            result = json.load(fh)
        r = from_calibration(result)
        kn = result.get("parameters", {}).get("kn")
        print(f"{path} (kn {kn:g} N/m): " + (r["line"] if r else "fewer than two samples per point: no scatter to measure"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
