#!/usr/bin/python3
"""Automatic calibration of the particle parameters against the measured soil (thesis chapter 5, issue 5).

    /usr/bin/python3 scripts/calibration/calibrate.py DECK.toml [--out runs/calibration/NAME] [--jobs N]
                                                     [--check] [--dem build/dem]

DECK is a calibration deck (inputs/calibration/README.md): targets with tolerances, the free parameters with
[lower, upper, start], fixed values, test settings. It is validated first (errors `FILE: KEY: REASON`, exit 2;
--check stops there). Then the stages run in the thesis's order (chapter 5), each fitting its own parameters
to its own targets with the values found before it:

    stiffness   kn               -> assembly stiffness   root_1d (log-log secant), confined compression
    density     particle density -> bulk density         root_1d (bulk density = solid fraction x density)
    shear       friction, bond strength [, bond stiffness] -> phi, c
                                                         bounded Broyden on (error / tolerance) (broyden.py;
                                                         or [search] shear_method = "surrogate": a local
                                                         linear model fitted to every point, surrogate.py,
                                                         for outputs that scatter; or "nelder-mead":
                                                         optimizer.py on the sum of their squares), stopped
                                                         as soon as both are within tolerance; one point =
                                                         a shear test at each normal stress, run at once
    [refit]     kn again at the shear search's friction and the density, from the stiffness stage's kn, before
                the held-out check ([search] stiffness_refit; part of the shear stage)
    soil_metal  wall friction    -> soil/metal angle     root_1d (tan secant), steel-bottom shear
    verify      the compression test again with the final friction (the stiffness was fitted with the
                start friction; the thesis assumed it does not depend on friction: this measures it)

Every evaluation is appended to OUT/evaluations/<stage>-<context>.jsonl, where the context hashes everything
else the stage's simulations depend on (the other parameters, the test settings): a rerun replays what is
stored and only simulates what is new, so a stopped calibration resumes, and a changed deck does not reuse
evaluations of another problem.

Outputs in OUT: material.toml (the calibrated material and bonds: a fragment for the subsoiler decks'
`include`), report.md (the search path, the final values and errors, the times), calibration.json,
search_path.png. Exit status 0 only if every target is met; 1 if any is missed (the report says which and by
how much); 2 for a bad deck.
"""
import argparse
import concurrent.futures
import hashlib
import json
import math
import os
import shutil
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import broyden  # noqa: E402
import mohr_coulomb  # noqa: E402
import surrogate  # noqa: E402
import offset_model  # noqa: E402
import optimizer  # noqa: E402
import root_1d  # noqa: E402
import resolution  # noqa: E402
import spec as spec_mod  # noqa: E402
import targets as targets_mod  # noqa: E402

UNITS = {k: v[0] for k, v in spec_mod.TARGETS.items()}
ONE_D = {  # stage: (parameter, target, backend method, secant scale)
    "stiffness": ("kn", "assembly_stiffness", "stiffness", "log"),
    "density": ("density", "bulk_density", "density", "log"),
    "soil_metal": ("wall_friction", "soil_metal_friction_angle", "soil_metal", "tan"),
}


TEST_KEYS = {"stiffness": ("compression_period", "compression_cycles"), "verify": ("compression_period", "compression_cycles"),
             "density": (), "shear": ("normal_stresses", "shear_speed", "shear_displacement", "shear_samples",
                                      "shear_end_drop", "shear_shared_samples", "inertial_number_max",
                                      "servo_integral_time", "shear_rest_ratio"),
             "soil_metal": ("normal_stresses", "shear_speed", "shear_displacement", "steel_friction_rule",
                            "shear_samples", "shear_end_drop", "inertial_number_max", "servo_integral_time",
                            "soil_metal_shared_samples", "shear_rest_ratio"),
             "holdout": ("normal_stresses", "shear_speed", "shear_displacement", "shear_samples", "shear_end_drop",
                         "shear_shared_samples", "inertial_number_max", "holdout_samples", "servo_integral_time",
                         "shear_rest_ratio")}


# Parameters a stage's tests do not depend on, left out of its store's name. The compression test of the verification
# and the held-out direct-shear tests have no steel in them; with the steel's friction in their names, a verification
# run beside the soil/metal stage (at its start value) was not found after it (at its final value). The stages before
# the soil/metal one keep it in theirs, at its start value, so that their stores keep their names.
CONTEXT_LEAVES_OUT = {"verify": ("wall_friction",), "holdout": ("wall_friction",)}


def _context(stage, current, searched, tests):
    """A hash of what a stage's simulations depend on besides its searched parameters: the store's name."""
    left_out = set(searched) | set(CONTEXT_LEAVES_OUT.get(stage, ()))
    others = {k: v for k, v in sorted(current.items()) if k not in left_out}
    # A setting left at None (the engine's default) is left out, so that adding a setting keeps older stores valid.
    blob = json.dumps({"stage": stage, "others": others,
                       "tests": {k: tests[k] for k in TEST_KEYS[stage] if tests.get(k) is not None}},
                      sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()[:10]


def _seconds(history):
    return sum(float(h["extras"].get("seconds", 0.0)) for h in history)


class NotSimulated(Exception):
    """Raised by ReplayOnly: the search needs a point that is not in the store."""


class ReplayOnly:
    """A backend that simulates nothing (--report-only): a calibration in progress, reported from its stores."""

    overlap_measurements = False  # found before __getattr__: nothing runs, so nothing runs beside anything

    def __getattr__(self, name):
        def refuse(*args, **kwargs):
            raise NotSimulated(name)
        return refuse


def _partial_stage(stage, store, targets):
    """The record of a stage stopped by --report-only, from its store: every point so far, and the best one."""
    history = []
    if store and os.path.exists(store):
        with open(store) as fh:
            for ln in fh:
                if ln.strip():
                    rec = json.loads(ln)
                    history.append(dict(params=rec["params"], value=rec["value"], extras=rec.get("extras", {}), cached=True))
    names = list(history[0]["params"]) if history else []
    rec = dict(stage=stage, parameters=names, status="not finished", history=history,
               message=f"stopped after {len(history)} points (--report-only): the search goes on when rerun")
    if stage == "shear":
        rec["targets"] = ["friction_angle", "cohesion"]
        best = min(history, key=lambda h: h["value"]) if history else None
        rec["values"] = {"friction_angle": best["extras"]["phi"], "cohesion": best["extras"]["c"]} if best else {}
    else:
        target = ONE_D[stage][1]
        rec["targets"] = [target]
        best = min(history, key=lambda h: abs(h["value"] - targets[target])) if history else None
        rec["values"] = {target: best["value"]} if best else {}
    rec["best"] = best["params"] if best else {}
    return rec


def _one_d_store(stage, current, spec, out):
    return os.path.join(out, "evaluations", f"{stage}-{_context(stage, current, [ONE_D[stage][0]], spec['tests'])}.jsonl")


def _one_d_stage(stage, current, spec, backend, store, log, start=None):
    """A one-parameter stage (ONE_D) at the parameters `current` (not changed), its evaluations kept in `store`:
    (record, fitted or fixed parameter value, measured value). start: the search's first point (default: the
    deck's start value)."""
    free, tgt, tol = spec["free"], spec["targets"], spec["tolerances"]
    name, target, method, scale = ONE_D[stage]
    fn = getattr(backend, method)

    def evaluate(q):
        r = fn(dict(current, **q))
        return (r[0], r[-1]) if len(r) == 2 else (r[0], dict(r[-1], second=r[1]))
    if name in free:
        x0 = free[name][2] if start is None else start
        log(f"[{stage}] fitting {name} in [{free[name][0]:g}, {free[name][1]:g}] from {x0:g} "
            f"to {target} = {tgt[target]:g} +- {tol[target][0]:.4g} {UNITS[target]}")
        r = root_1d.solve(evaluate, name, free[name][:2], x0, tgt[target], tol[target][0], store,
                          spec["search"]["max_evals_1d"], scale)
    else:  # fixed: measured once and reported (a one-point "search" through the same store)
        x = current[name]
        log(f"[{stage}] measuring {target} at the fixed {name} = {x:g} (target {tgt[target]:g})")
        r = root_1d.solve(evaluate, name, (x * (1 - 1e-9), x * (1 + 1e-9)), x, tgt[target], tol[target][0],
                          store, 1, scale)
        r["x"] = x
        r["status"] = "met" if abs(r["y"] - tgt[target]) <= tol[target][0] else "missed (parameter fixed)"
        r["message"] = f"{name} fixed at {x:g}: {target} = {r['y']:.6g} (target {tgt[target]:g} +- {tol[target][0]:.4g})"
    rec = dict(stage=stage, parameters=[name], targets=[target], status=r["status"], message=r["message"],
               history=r["history"], best={name: r["x"]}, values={target: r["y"]})
    return rec, r["x"], r["y"]


def _close_stage(rec, t0, log):
    rec["wall_seconds_this_run"] = time.monotonic() - t0
    # The stiffness refit is part of the shear stage: its time counts there, its evaluations in its own record.
    refit = rec.get("refit") or {}
    rec["simulation_seconds"] = (_seconds(rec["history"]) + _seconds(refit.get("history", [])) +
                                 _seconds(refit.get("searched_again", {}).get("history", [])))
    rec["evaluations"] = len(rec["history"])
    rec["new_evaluations"] = sum(1 for h in rec["history"] if not h["cached"])
    log(f"[{rec['stage']}] {rec['status']}: {rec['message']} ({rec['evaluations']} evaluations, "
        f"{rec['new_evaluations']} new, {rec['simulation_seconds']:.0f} s of simulation wall time)")
    return rec


# The compression test's inputs that stages after the stiffness stage may fit (kn is the stiffness stage's own).
VERIFY_INPUTS = ("friction", "density", "prep_friction", "rolling_friction")


def _fitted(stage, free):
    """The parameters a stage may change: its free ones."""
    names = [ONE_D[stage][0]] if stage in ONE_D else spec_mod.SHEAR_PARAMETERS
    return {n for n in names if n in free}


def _moved_inputs(current, at_stiffness):
    """The compression test's inputs that have moved since kn was fitted at `at_stiffness`."""
    return [k for k in VERIFY_INPUTS if current[k] != at_stiffness[k]]


def _verify(spec, backend, out, current, at_stiffness, log):
    """The compression test again with the final friction, density, ... where they differ from the stiffness stage's
    (the thesis assumed the stiffness does not depend on friction: this measures it). None if nothing changed."""
    changed = _moved_inputs(current, at_stiffness)
    if not changed:
        return None
    t0 = time.monotonic()
    names = ["kn"] + changed
    vstore = optimizer.EvaluationStore(
        os.path.join(out, "evaluations", f"verify-{_context('verify', current, names, spec['tests'])}.jsonl"), names)
    y, extras, _ = vstore.lookup_or_evaluate({n: current[n] for n in names}, lambda: backend.stiffness(dict(current)))
    log(f"[verify] assembly stiffness with the final {', '.join(changed)}: {y:.4g} N/m (at kn {current['kn']:.4g})")
    return dict(value=y, extras=extras, friction=current["friction"], changed=changed,
                wall_seconds=float(extras.get("seconds", time.monotonic() - t0)))


def _refit_stiffness(spec, backend, out, current, at_stiffness, log):
    """[search] stiffness_refit: kn fitted again, from its present value, at the parameters the stages after the
    stiffness stage found (the assembly stiffness depends on the balls' friction). (record, kn, stiffness), or None
    where none of the compression test's inputs has moved."""
    changed = _moved_inputs(current, at_stiffness)
    if not changed:
        return None
    store = os.path.join(out, "evaluations", f"stiffness_refit-{_context('stiffness', current, ['kn'], spec['tests'])}.jsonl")
    log(f"[refit] kn again, at the found {', '.join(f'{k} {current[k]:.4g}' for k in changed)}")
    rec, kn, y = _one_d_stage("stiffness", current, spec, backend, store, log, start=current["kn"])
    rec.update(stage="refit", changed=changed)
    log(f"[refit] {rec['status']}: {rec['message']} ({len(rec['history'])} evaluations)")
    return rec, kn, y


def _shear_store(out, stage, current, names, tests):
    """The store of the shear points at `current`'s other parameters (kn among them: the samples depend on it)."""
    return os.path.join(out, "evaluations", f"shear-{_context(stage, current, names, tests)}.jsonl")


def _search_point_again(store, measure, bounds, params, residuals_of, kn, log):
    """After a stiffness refit that moved kn: the shear search's final point `params` sheared again, on its samples
    (the same fill seeds) prepared at the new kn `kn`, into that kn's `store`, as a one-point search so that it is
    stored as the search's points are. The search's points and samples were at the kn before; the held-out samples
    are prepared at the new one. Their offset from the search's samples would otherwise carry the kn's change as
    well, and a correction's surrogate would mix points of two kn (the first lab run with the refit did both: an
    offset of -0.90 deg and +2.07 kPa where the two sets at one kn differ by about +0.8 deg and -0.1 kPa).
    Returns (the point's extras there, its history)."""
    log(f"[refit] the search's point again at kn {kn:.6g}, on its samples prepared at that kn")
    res = surrogate.minimize_residuals(measure, bounds, dict(params), store, 1, residuals_of=residuals_of)
    extras = res["best"]["extras"]
    log(f"[refit] the search's samples at the new kn: phi {extras['phi']:.2f} deg, c {extras['c'] / 1e3:.2f} kPa")
    return extras, res["history"]


def _phi_c_against_targets(spec, phi, c):
    """(phi error, c error, both within their tolerances) of a shear result against the deck's targets."""
    tgt, tol = spec["targets"], spec["tolerances"]
    dphi, dc = phi - tgt["friction_angle"], c - tgt["cohesion"]
    return dphi, dc, abs(dphi) <= tol["friction_angle"][0] and abs(dc) <= tol["cohesion"][0]


def _pooled_fit(*evaluations):
    """One Mohr-Coulomb line through the peaks of several shear evaluations (their extras' normal_stress and
    peak_shear): (phi, c, r2), or None where one of them does not list its peaks."""
    sig, tau = [], []
    for e in evaluations:
        if not e or not e.get("normal_stress") or not e.get("peak_shear"):
            return None
        sig += list(e["normal_stress"])
        tau += list(e["peak_shear"])
    return mohr_coulomb.fit(sig, tau)


def _holdout(spec, backend, out, current, log, searched=None):
    """The direct shear tests once more at the final parameters, on [tests] holdout_samples new samples per normal
    stress (lab_backend.holdout_tests: the fill seeds after the search's): phi and c of samples the search never
    saw, against the targets. Stored like every evaluation, so a rerun does not simulate it again."""
    t0 = time.monotonic()
    tests = spec["tests"]
    names = [n for n in spec_mod.SHEAR_PARAMETERS if n in current]
    store = optimizer.EvaluationStore(os.path.join(
        out, "evaluations", f"holdout-{_context('holdout', current, names, tests)}.jsonl"), names)

    def compute():
        phi, c, extras = backend.shear_holdout(dict(current))
        return phi, dict(extras, phi=phi, c=c)
    _, extras, _ = store.lookup_or_evaluate({n: current[n] for n in names}, compute)
    phi_err, c_err, met = _phi_c_against_targets(spec, extras["phi"], extras["c"])
    seeds = [int(x) for x in extras.get("seeds", [])]  # the backend's fill seeds of these samples
    log(f"[holdout] phi {extras['phi']:.2f} deg ({phi_err:+.2f}), c {extras['c'] / 1e3:.2f} kPa ({c_err / 1e3:+.2f}) on "
        f"{tests['holdout_samples']} new samples per normal stress (fill seeds {', '.join(map(str, seeds))}): "
        f"{'within' if met else 'OUTSIDE'} the tolerances")
    result = dict(phi=extras["phi"], c=extras["c"], phi_error=phi_err, c_error=c_err, met=met, seeds=seeds,
                  samples=tests["holdout_samples"], extras=extras,
                  wall_seconds=float(extras.get("seconds", time.monotonic() - t0)))
    extra = [r for r in spec["search"].get("holdout_extra", []) if _same_point(r["parameters"], current)]
    if extra:
        result = _pool_extra(spec, result, extra, log)
        extras = result["extras"]
    # searched: the extras of the search's final shear point. Its peaks and these in one fit: the estimate from
    # every sample tested at the final parameters.
    pooled = _pooled_fit(searched, extras)
    if pooled:
        phi_all, c_all, _ = pooled
        dphi, dc, both = _phi_c_against_targets(spec, phi_all, c_all)
        result["pooled"] = dict(phi=phi_all, c=c_all, phi_error=dphi, c_error=dc, met=both)
        log(f"[holdout] with the search's samples, one fit through all peaks: phi {phi_all:.2f} deg, "
            f"c {c_all / 1e3:.2f} kPa")
    return result


def _same_point(recorded, current):
    """Whether a record's parameters are those of `current`, leaving out what the held-out check does not depend on
    (CONTEXT_LEAVES_OUT: the wall friction)."""
    keys = [k for k in current if k not in CONTEXT_LEAVES_OUT["holdout"]]
    return all(k in recorded and math.isclose(float(recorded[k]), float(current[k]), rel_tol=1e-12, abs_tol=0.0)
               for k in keys)


def _pool_extra(spec, held, records, log):
    """[search] holdout_extra: the held-out check at a point joined by the samples of fresh_samples.py records taken
    at the same point. phi and c are one Mohr-Coulomb fit through every peak, and the per-sample fits of all sets
    give the standard errors: the same estimate the check would give with all these seeds as held-out samples. The
    held-out samples' own record stays in `held_out`."""
    e = held["extras"]
    sets = [e] + [r["extras"] for r in records]

    def joined(key):
        return [x for s in sets for x in s.get(key, [])]
    phi, c, r2 = _pooled_fit(*sets)
    phis, cs, seeds = joined("phi_samples"), joined("c_samples"), joined("sample_seeds")
    n = len(phis)
    extras = dict(e, normal_stress=joined("normal_stress"), peak_shear=joined("peak_shear"), phi_samples=phis,
                  c_samples=cs, sample_seeds=seeds, seeds=seeds, phi=phi, c=c, r2=r2, no_peak=joined("no_peak"),
                  phi_se=statistics.stdev(phis) / math.sqrt(n), c_se=statistics.stdev(cs) / math.sqrt(n))
    phi_err, c_err, met = _phi_c_against_targets(spec, phi, c)
    files = [r["file"] for r in records]
    log(f"[holdout] with the samples of {', '.join(files)} (fill seeds "
        f"{', '.join(str(s) for r in records for s in r['seeds'])}) at the same point: phi {phi:.2f} deg "
        f"({phi_err:+.2f}), c {c / 1e3:.2f} kPa ({c_err / 1e3:+.2f}) on {n} samples per normal stress: "
        f"{'within' if met else 'OUTSIDE'} the tolerances")
    return dict(held, phi=phi, c=c, phi_error=phi_err, c_error=c_err, met=met, seeds=seeds, samples=n, extras=extras,
                extra_files=files, held_out={k: held[k] for k in ("phi", "c", "phi_error", "c_error", "met", "seeds",
                                                                   "samples")})


def _shifted_points(kn_move, names, residuals_of):
    """[search] refit_shifted_points: the search's points at the kn before the refit, each shifted by what the search's
    final point changed by between the two kn (its phi and c at the new kn minus at the old), as (params, residuals)
    for the correction's surrogate (surrogate.minimize_residuals prior). The point itself is left out: the new kn's
    store holds it, measured."""
    if not kn_move:
        return []
    dphi, dc = kn_move["new"]["phi"] - kn_move["old"]["phi"], kn_move["new"]["c"] - kn_move["old"]["c"]
    at = optimizer._key(kn_move["at"], names)
    out = []
    for rec in optimizer.EvaluationStore(kn_move["store"], names).records.values():
        if optimizer._key(rec["params"], names) == at:
            continue
        e = dict(rec["extras"], phi=rec["extras"]["phi"] + dphi, c=rec["extras"]["c"] + dc)
        out.append((dict(rec["params"]), residuals_of(e, rec["params"])))
    return out


def _corrected_shear(spec, backend, out, measure, store, bounds, current, names, searched, holdout, log, kn_move=None):
    """[search] holdout_correction = N: the search's samples are the same at every point, so their Mohr-Coulomb line
    differs from that of the material by an offset that changes little with the parameters (common random numbers),
    and the search fits that offset along with the parameters. The held-out samples measure it at the final point:
    d = (held-out phi, c) - (search's phi, c). The search then goes on, on its own samples and from every point it
    has, towards the targets minus d, with at most N new points. New samples are expected at the search's samples'
    values at the new point plus d. Where the search moved, the held-out samples are sheared again at the new point:
    what they read there is measured, not expected, and the expectation holds only as far as d stays put.

    [search] holdout_rounds = R > 1: while the held-out samples at the round's point still miss a target, another
    round follows, with d modelled as linear in the parameters through every point the held-out samples were sheared
    at (offset_model.py), at most N more points and a check at its point. The result is the checked point whose
    held-out samples come nearest the targets (least sum of squared errors over tolerances).

    kn_move (a stiffness refit that moved kn; [search] refit_shifted_points): {store, at, old, new}: the search's store at
    the old kn, its final point, and that point's extras at the old and the new kn. Where the round's store is too
    small for the surrogate's model, the search's points at the old kn, shifted by new - old, stand in for the
    design steps (_shifted_points): a change of kn by a few per cent moves phi and c by a level more than by a slope.

    Each round's points go to a store of its own (`-corrected.jsonl`, then `-corrected2.jsonl`, ...), which starts
    as a copy of the store before it: the shear stage, and every round before, replay exactly as before. Returns the
    record of the correction: the final point's values at the top, each round's in `rounds`."""
    tgt, tol = spec["targets"], spec["tolerances"]
    tp, tc = tgt["friction_angle"], tgt["cohesion"]
    ep, ec = tol["friction_angle"][0], tol["cohesion"][0]
    n_new, n_rounds = spec["search"]["holdout_correction"], spec["search"]["holdout_rounds"]
    start = {n: current[n] for n in names}

    def key(p):
        return optimizer._key(p, names)

    def miss(phi, c):
        return ((phi - tp) / ep) ** 2 + ((c - tc) / ec) ** 2
    # Every point the held-out samples were sheared at: its parameters, the search's samples' values there, the
    # held-out record (the first is the held-out check of the stage's final point).
    checked = [dict(params=start, searched=searched, check=holdout)]
    rounds, history = [], []
    before, point = store, start
    for k in range(1, n_rounds + 1):
        path = store.replace(".jsonl", "-corrected.jsonl" if k == 1 else f"-corrected{k}.jsonl")
        if not os.path.exists(path):  # copied whole or not at all
            shutil.copyfile(before, f"{path}.tmp")
            os.replace(f"{path}.tmp", path)
        # The points before this round: the store it was copied from (on a rerun, this round's own points are in
        # the copy too, and count as this round's).
        known = set(optimizer.EvaluationStore(before, names).records)
        d_of = offset_model.fit([(h["params"], (h["check"]["phi"] - h["searched"]["phi"],
                                                h["check"]["c"] - h["searched"]["c"])) for h in checked], bounds)
        dphi, dc = d_of(point)
        # A store with too few points for the surrogate's linear model (after a stiffness refit the new kn's store
        # holds the search's final point alone) first gets the surrogate's design, a step along each parameter:
        # those steps do not count against the round's N, which would otherwise be spent on them and leave the
        # round where it started, with nothing to check.
        def residuals_of(e, p):
            d = d_of(p)
            return [(e["phi"] + d[0] - tp) / ep, (e["c"] + d[1] - tc) / ec]
        shifted = _shifted_points(kn_move, names, residuals_of) if len(known) < len(names) + 1 else []
        design = max(0, len(names) + 1 - len(known) - len(shifted))
        log(f"[correction] round {k}: the held-out samples read phi {dphi:+.2f} deg and c {dc / 1e3:+.2f} kPa off the "
            f"search's at " + ", ".join(f"{n} {v:.5g}" for n, v in point.items()) +
            (" (offset linear in the parameters through the {} checked points)".format(len(checked)) if k > 1 else "") +
            f": searching on for phi = {tp - dphi:.2f}, c = {(tc - dc) / 1e3:.2f} kPa on the search's samples "
            f"there (at most {n_new} new points" + (f", after the {design} of the surrogate's design)" if design else ")") +
            (f"; the search's {len(shifted)} points at kn {kn_move['old_kn']:.6g}, shifted by "
             f"{kn_move['new']['phi'] - kn_move['old']['phi']:+.2f} deg and {(kn_move['new']['c'] - kn_move['old']['c']) / 1e3:+.2f} kPa, "
             "stand in for its design" if shifted else ""))

        res = surrogate.minimize_residuals(lambda q: measure(q, d_of(q)), bounds, point, path,
                                           len(known) + design + n_new, residuals_of=residuals_of, prior=shifted)
        best = res["best"]
        d_best = d_of(best["params"])
        est_phi, est_c = best["extras"]["phi"] + d_best[0], best["extras"]["c"] + d_best[1]
        new = [h for h in res["history"] if key(h["params"]) not in known]
        history += new
        log(f"[correction] round {k}: {res['status']}: " + ", ".join(f"{n} {v:.5g}" for n, v in best["params"].items()) +
            f": phi {est_phi:.2f} deg, c {est_c / 1e3:.2f} kPa expected for new samples (the search's samples read "
            f"{best['extras']['phi']:.2f} deg, {best['extras']['c'] / 1e3:.2f} kPa); {len(new)} new points")
        # Where the search moved, the held-out samples are sheared once more at the new point: what they read there
        # is measured, and its change from the expectation shows how far the offset moved with the parameters.
        moved = key(best["params"]) not in {key(h["params"]) for h in checked}
        check = _holdout(spec, backend, out, dict(current, **best["params"]), log, best["extras"]) if moved else None
        if check:
            log(f"[correction] round {k}: the held-out samples at the new point: phi {check['phi']:.2f} deg, "
                f"c {check['c'] / 1e3:.2f} kPa, {check['phi'] - est_phi:+.2f} deg and {(check['c'] - est_c) / 1e3:+.2f} "
                "kPa from the expectation")
            checked.append(dict(params=dict(best["params"]), searched=best["extras"], check=check))
        rounds.append(dict(round=k, status=res["status"], message=res["message"], offset_phi=dphi, offset_c=dc,
                           at=dict(point), best=dict(best["params"]), searched=best["extras"], expected_phi=est_phi,
                           expected_c=est_c, check=check, history=new, store=path,
                           simulation_seconds=_seconds(new) +
                           (check["wall_seconds"] if check else 0.0)))
        if not check or check["met"]:
            break
        before, point = path, dict(best["params"])
    final = min(checked, key=lambda h: miss(h["check"]["phi"], h["check"]["c"]))
    proposed = next((r for r in rounds if r["check"] and key(r["best"]) == key(final["params"])), None)
    e = holdout["extras"]
    last = rounds[-1]
    return dict(status=last["status"], message=last["message"], offset_phi=rounds[0]["offset_phi"],
                offset_c=rounds[0]["offset_c"], se_phi=e.get("phi_se"), se_c=e.get("c_se"), best=dict(final["params"]),
                searched=final["searched"], expected_phi=proposed["expected_phi"] if proposed else holdout["phi"],
                expected_c=proposed["expected_c"] if proposed else holdout["c"], phi=final["check"]["phi"],
                c=final["check"]["c"], samples=final["check"].get("samples"),
                check=proposed["check"] if proposed else None, rounds=rounds, history=history,
                store=last["store"], simulation_seconds=sum(r["simulation_seconds"] for r in rounds))


def run(spec, backend, out, log=print):
    """Runs the stages of a validated spec with a backend (lab_backend.LabBackend or a synthetic one).

    A backend with `overlap_measurements = True` (LabBackend: each test is its own process) runs the measurements
    that no later stage depends on beside the stages that follow them: the stiffness stage with kn fixed (it fits
    nothing; the density stage's single runs leave a core free) beside the next stage, and the verification beside
    the stages that fit none of its inputs (the soil/metal stage: the wall friction). The results are those of the
    sequential order.

    Returns the result dict that calibration.json holds."""
    os.makedirs(os.path.join(out, "evaluations"), exist_ok=True)
    free, tgt, tol = spec["free"], spec["targets"], spec["tolerances"]
    current = dict(spec["fixed"])
    current.update({k: v[2] for k, v in free.items()})
    stages, achieved = [], {}
    stopped = False
    t_start = time.monotonic()
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=2) if getattr(backend, "overlap_measurements", False) else None
    beside = []          # (index of its record, target, future, start time) of measurements run beside later stages
    verify_future = None
    at_stiffness = None
    shear_final = None  # the extras of the shear stage's final point
    kn_move = None  # a stiffness refit that moved kn, for [search] refit_shifted_points (_corrected_shear)
    holdout = correction = None  # the held-out check and its correction, both part of the shear stage
    order = spec["stages"]
    for i, stage in enumerate(order):
        t0 = time.monotonic()
        store = None
        if (pool and verify_future is None and at_stiffness is not None
                and not any(_fitted(s, free) & {"kn", *VERIFY_INPUTS} for s in order[i:])):  # nothing left moves it
            verify_future = pool.submit(_verify, spec, backend, out, dict(current), at_stiffness, log)
        try:
            if stage in ONE_D:
                name, target = ONE_D[stage][:2]
                store = _one_d_store(stage, current, spec, out)
                if pool and name not in free and i + 1 < len(order):  # a pure measurement: beside the next stage
                    snapshot = dict(current)
                    beside.append((len(stages), target,
                                   pool.submit(_one_d_stage, stage, snapshot, spec, backend, store, log), t0))
                    stages.append(None)  # its record, once joined
                    if stage == "stiffness":
                        at_stiffness = snapshot
                    continue
                rec, x, y = _one_d_stage(stage, current, spec, backend, store, log)
                current[name] = x
                achieved[target] = y
            else:  # shear
                names = [n for n in spec_mod.SHEAR_PARAMETERS if n in free]
                store = _shear_store(out, stage, current, names, spec["tests"])
                tp, tc = tgt["friction_angle"], tgt["cohesion"]
                ep, ec = tol["friction_angle"][0], tol["cohesion"][0]

                def residuals_of(e, p):  # a stored point's residuals from its outputs
                    return [(e["phi"] - tp) / ep, (e["c"] - tc) / ec]

                def measure(q, offset=(0.0, 0.0)):
                    phi, c, extras = backend.shear(dict(current, **q))
                    no_peak = [s for s, flag in zip(extras.get("normal_stress", []), extras.get("no_peak", [])) if flag]
                    warn = (f" (no peak within the shear displacement at {', '.join(f'{s / 1e3:.1f}' for s in no_peak)} kPa: "
                            "lower bounds)") if no_peak else ""
                    # With several samples: the standard errors from their scatter (lab_backend.sample_scatter).
                    se = (f" (+- {extras['phi_se']:.2f} deg, +- {extras['c_se'] / 1e3:.2f} kPa over "
                          f"{len(extras['phi_samples'])} samples)") if "phi_se" in extras else ""
                    log(f"  [shear] " + ", ".join(f"{k} {v:.5g}" for k, v in q.items()) +
                        f": phi {phi:.2f} deg, c {c / 1e3:.2f} kPa{se}{warn}")
                    return [(phi + offset[0] - tp) / ep, (c + offset[1] - tc) / ec], dict(extras, phi=phi, c=c)

                def met(value, extras):
                    return _phi_c_against_targets(spec, extras["phi"], extras["c"])[2]
                method = spec["search"]["shear_method"]
                log(f"[shear] fitting {', '.join(names)} to phi = {tp:g} +- {ep:g} deg, c = {tc / 1e3:g} +- {ec / 1e3:g} kPa "
                    f"({method})")
                bounds = {n: free[n][:2] for n in names}
                x0 = {n: spec["search"]["shear_start"].get(n, free[n][2]) for n in names}
                if method == "broyden":
                    res = broyden.minimize_residuals(measure, bounds, x0, store, spec["search"]["max_evals_shear"])
                    best, history, message = res["best"], res["history"], res["message"]
                elif method == "surrogate":
                    res = surrogate.minimize_residuals(
                        measure, bounds, x0, store, spec["search"]["max_evals_shear"], residuals_of=residuals_of)
                    best, history, message = res["best"], res["history"], res["message"]
                else:
                    def objective(q):
                        r, extras = measure(q)
                        return r[0] ** 2 + r[1] ** 2, extras
                    store = store.replace(".jsonl", "-nm.jsonl")
                    res = optimizer.minimize(objective, bounds, x0, store,
                                             max_evals=spec["search"]["max_evals_shear"], tol=1e-3,
                                             initial_step=spec["search"]["shear_initial_step"], stop=met)
                    best = dict(params=res.best_params, value=res.best_value, extras=res.best_extras)
                    history, message = res.history, res.message
                current.update(best["params"])
                shear_final = best["extras"]
                achieved["friction_angle"], achieved["cohesion"] = best["extras"]["phi"], best["extras"]["c"]
                status = "met" if met(best["value"], best["extras"]) else (
                    "budget" if "max_evals" in message else "unmet")
                rec = dict(stage=stage, parameters=names, targets=["friction_angle", "cohesion"], status=status,
                           message=message, history=history, best=best["params"],
                           values={"friction_angle": best["extras"]["phi"], "cohesion": best["extras"]["c"]})
                if spec["search"]["stiffness_refit"] and at_stiffness is not None:
                    # Before the held-out check, so that it checks phi and c at the final kn.
                    refit = _refit_stiffness(spec, backend, out, current, at_stiffness, log)
                    if refit:
                        rec["refit"], kn, achieved["assembly_stiffness"] = refit
                        if kn != current["kn"]:
                            if spec["search"]["refit_shifted_points"]:
                                kn_move = dict(store=store, at=dict(best["params"]), old=dict(best["extras"]),
                                             old_kn=current["kn"])
                            current["kn"] = kn
                            store = _shear_store(out, stage, current, names, spec["tests"])
                            shear_final, again = _search_point_again(store, measure, bounds, best["params"],
                                                                     residuals_of, kn, log)
                            rec["refit"]["searched_again"] = dict(params=dict(best["params"]), store=store,
                                                                  phi=shear_final["phi"], c=shear_final["c"],
                                                                  kn=current["kn"], history=again)
                            achieved["friction_angle"], achieved["cohesion"] = shear_final["phi"], shear_final["c"]
                            if kn_move:
                                kn_move["new"] = dict(shear_final)
                            rec["values"] = {"friction_angle": shear_final["phi"], "cohesion": shear_final["c"]}
                        at_stiffness = dict(current)  # the verification measures what moves after this
                if spec["tests"].get("holdout_samples"):
                    # Part of the shear stage, so that a correction of friction and bond strength reaches the
                    # stages after it (the soil/metal test and the verification depend on the friction).
                    try:
                        holdout = _holdout(spec, backend, out, current, log, shear_final)
                    except NotSimulated:
                        log("[holdout] not in the store (--report-only): not run")
                        if spec["search"]["holdout_correction"]:
                            raise  # the stages after it would start from the corrected parameters
                    if holdout and spec["search"]["holdout_correction"]:
                        correction = _corrected_shear(spec, backend, out, measure, store, bounds, current, names,
                                                      shear_final, holdout, log, kn_move)
                        rec["correction"] = correction
                        current.update(correction["best"])
                        shear_final = correction["searched"]
                        achieved["friction_angle"], achieved["cohesion"] = correction["phi"], correction["c"]
                        rec["values"] = {"friction_angle": correction["phi"], "cohesion": correction["c"]}
                        rec["best"] = dict(correction["best"])
                        # Both verdicts: the search's (on its own samples) and the correction's (towards the targets
                        # minus the offset); the table of targets gives what the held-out samples read.
                        rec["status"] = f"search {status}; correction {correction['status']}" + (
                            f" in round {len(correction['rounds'])}" if len(correction["rounds"]) > 1 else "")
        except NotSimulated:  # --report-only: the stage as far as its store goes, and the stages after it not run
            rec = _partial_stage(stage, store, tgt)
            stopped = True
        if stage == "stiffness":
            at_stiffness = dict(current)
        stages.append(_close_stage(rec, t0, log))
        for k, target, fut, tb in beside:  # a measurement run beside this stage is joined when the stage ends
            r, _, y = fut.result()
            achieved[target] = y
            stages[k] = _close_stage(r, tb, log)
        beside = []
        if stopped:
            for k, v in rec["values"].items():
                achieved[k] = v
            log(f"[{stage}] stopped: --report-only and the next point is not in the store; later stages not run")
            break
    verify = None
    if at_stiffness is not None and not stopped:
        try:
            verify = verify_future.result() if verify_future else _verify(spec, backend, out, current, at_stiffness, log)
        except NotSimulated:  # --report-only while the verification is still running
            log("[verify] not in the store (--report-only): the verification is still to run")
            stopped = True
        if verify:
            achieved["assembly_stiffness"] = verify["value"]
    if pool:
        pool.shutdown()
    lines = targets_mod.report_unmet(achieved, tgt, {k: v[0] for k, v in tol.items()})
    if stopped:
        lines[0] = "NOT FINISHED (--report-only, the search is still going): so far " + lines[0]
    corrected = correction is not None
    n_final = (corrected and correction.get("samples")) or resolution.final_samples(spec["tests"], corrected)
    scatter = resolution.shear_resolution(resolution.shear_points(stages, holdout), n_final,
                                          tol["friction_angle"][0], tol["cohesion"][0]) if "shear" in spec["stages"] else None
    unresolved = scatter is not None and not scatter["resolved"]
    if lines[0].startswith("ALL"):
        if corrected:
            lines[0] += (f" (phi and c estimated for new samples by {n_final} held-out samples per normal stress at the "
                         "corrected parameters" +
                         (", which cannot resolve the phi and c tolerances (resolution below)" if unresolved else "") + ")")
        elif unresolved:
            lines[0] += " on the search's own samples, which cannot resolve the phi and c tolerances (resolution below)"
    if scatter:
        lines.append(scatter["line"])
        log(f"[shear] {scatter['line']}")
    result = dict(deck=spec["path"], title=spec["title"], parameters={k: current[k] for k in sorted(current)},
                  free={k: list(v) for k, v in free.items()}, targets=tgt, tolerances={k: v[1] for k, v in tol.items()},
                  achieved=achieved, summary=lines, stages=stages, verify=verify, holdout=holdout, correction=correction,
                  shear_resolution=scatter,
                  tests=dict(spec["tests"]), wall_seconds_this_run=time.monotonic() - t_start,
                  simulation_seconds=sum(s["simulation_seconds"] for s in stages) + (verify["wall_seconds"] if verify else 0.0)
                  + (holdout["wall_seconds"] if holdout else 0.0) + (correction["simulation_seconds"] if correction else 0.0),
                  all_met=lines[0].startswith("ALL"))
    return result


def material_fragment(result, name="soil"):
    p, deck = result["parameters"], result["deck"]
    head = [f"# Calibrated material, written by scripts/calibration/calibrate.py from {deck}.",
            f"# {result['summary'][0]}" + ("" if result["all_met"] else " (see report.md: this is the best found, not a match)")]
    head += [f"#   {ln}" for ln in result["summary"][1:]]
    rolling = f"rolling_friction = {p['rolling_friction']!r}\n" if p.get("rolling_friction", 0.0) > 0.0 else ""
    if "wall_friction" in p:
        rule = result.get("tests", {}).get("steel_friction_rule")
        how = f' and friction_rule = "{rule}"' if rule else ""
        head.append(f"# Tine (steel) wall friction found: {p['wall_friction']:.6g} (set [tine] friction{how}; soil/metal stage)")
    return "\n".join(head) + f"""
[[material]]
name = "{name}"
density = {p['density']!r}   # kg/m3
kn = {p['kn']!r}   # N/m
ks = {p['kn'] * p['ks_ratio']!r}
friction = {p['friction']!r}
{rolling}
[bonds]
install_gap = 0.0

[bonds.parallel]
kn = {p['bond_stiffness']!r}   # Pa/m
ks = {p['bond_stiffness']!r}
normal_strength = {p['bond_strength']!r}   # Pa
shear_strength = {p['bond_strength']!r}
radius_multiplier = {p['bond_radius_factor']!r}
"""


def _fmt(k, v):
    if k in ("cohesion",):
        return f"{v / 1e3:.3f} kPa"
    return f"{v:.5g} {UNITS.get(k, '')}".strip()


def write_report(result, out):
    L = [f"# Calibration report: {result['title'] or result['deck']}", "",
         f"Deck: `{result['deck']}`. **{result['summary'][0]}.**", ""]
    held = result.get("holdout")
    n_held = result["tests"].get("holdout_samples")
    if held and result.get("correction"):
        L += [f"At the search's final point, {n_held} new samples per normal stress, which the search never saw "
              f"(held-out check, below), read φ {held['phi']:.2f}° ({held['phi_error']:+.2f}°), c {held['c'] / 1e3:.2f} kPa "
              f"({held['c_error'] / 1e3:+.2f} kPa). " + (
                  "The correction for their offset moved the friction and bond strength; φ and c in the table are "
                  "those of the held-out samples at the corrected point (below)."
                  if any(r["best"] != r["at"] for r in result["correction"]["rounds"]) else
                  "Within the tolerances, so the correction kept the point; φ and c in the table are these."), ""]
    elif held:
        L += [f"On {n_held} new samples per normal stress, which the search never saw (held-out check, below): "
              f"φ {held['phi']:.2f}° ({held['phi_error']:+.2f}°), c {held['c'] / 1e3:.2f} kPa ({held['c_error'] / 1e3:+.2f} kPa): "
              f"**{'within' if held['met'] else 'outside'} the tolerances**.", ""]
    L += ["| target | measured (lab) | achieved | error | tolerance | |", "|---|---|---|---|---|---|"]
    for k, t in result["targets"].items():
        a = result["achieved"].get(k)
        err = "" if a is None else (f"{(a - t) / 1e3:+.3f} kPa" if k == "cohesion" else f"{a - t:+.4g} {UNITS[k]}")
        rel = "" if a is None or t == 0 else f" ({100 * (a - t) / abs(t):+.2f} %)"
        line = next((ln for ln in result["summary"][1:] if ln.split(" ")[1].rstrip(":") == k), "")
        L.append(f"| {k} | {_fmt(k, t)} | {'—' if a is None else _fmt(k, a)} | {err}{rel} | {result['tolerances'][k]} | "
                 f"{'met' if line.startswith('met') else 'MISSED'} |")
    L += ["", "| parameter | start | bounds | final |", "|---|---|---|---|"]
    for k, (lo, hi, x0) in result["free"].items():
        L.append(f"| {k} | {x0:.5g} | [{lo:.5g}, {hi:.5g}] | {result['parameters'][k]:.6g} |")
    fixed = {k: v for k, v in result["parameters"].items() if k not in result["free"]}
    L += ["", "Fixed: " + ", ".join(f"{k} = {v:.6g}" for k, v in sorted(fixed.items())) + "."]
    L += ["", "## Stages", ""]
    for s in result["stages"]:
        L += [f"### {s['stage']}: {s['status']}", "", s["message"], "",
              f"{s['evaluations']} evaluations ({s['new_evaluations']} simulated in this run, the rest replayed from the "
              f"store); {s['simulation_seconds']:.0f} s of simulation wall time in all.", "",
              "| # | " + " | ".join(s["parameters"]) + " | " + " | ".join(s["targets"]) + " | s |",
              "|---|" + "---|" * (len(s["parameters"]) + len(s["targets"]) + 1)]
        for i, h in enumerate(s["history"], 1):
            if s["stage"] in ("shear", "soil_metal") and any(h["extras"].get("no_peak", [])):
                flag = " (no peak at " + ", ".join(f"{x / 1e3:.0f}" for x, f in zip(h["extras"]["normal_stress"],
                                                                                     h["extras"]["no_peak"]) if f) + " kPa)"
            else:
                flag = ""
            if s["stage"] == "shear":
                vals = [f"{h['extras']['phi']:.2f} deg{flag}", f"{h['extras']['c'] / 1e3:.2f} kPa"]
            else:
                vals = [_fmt(s["targets"][0], h["value"]) + flag]
            L.append(f"| {i} | " + " | ".join(f"{h['params'][p]:.5g}" for p in s["parameters"]) + " | " + " | ".join(vals) +
                     f" | {float(h['extras'].get('seconds', 0)):.0f} |")
        L.append("")
    refit = next((s["refit"] for s in result["stages"] if s and s.get("refit")), None)
    if refit:
        L += ["### stiffness refit", "", f"kn fitted again after the shear search, at its {', '.join(refit['changed'])} "
              f"([search] stiffness_refit): {refit['status']}: {refit['message']} "
              f"({len(refit['history'])} evaluations, {_seconds(refit['history']):.0f} s).", "",
              "| # | kn | assembly_stiffness | s |", "|---|---|---|---|"]
        for i, h in enumerate(refit["history"], 1):
            L.append(f"| {i} | {h['params']['kn']:.5g} | {_fmt('assembly_stiffness', h['value'])} | "
                     f"{float(h['extras'].get('seconds', 0)):.0f} |")
        L.append("")
        a = refit.get("searched_again")
        if a:
            L += [f"The search's final point ({', '.join(f'{k} {v:.5g}' for k, v in a['params'].items())}) sheared again "
                  f"at the refitted kn {a['kn']:.6g}, on its samples prepared at that kn: φ {a['phi']:.2f}°, "
                  f"c {a['c'] / 1e3:.2f} kPa ({_seconds(a['history']):.0f} s). The held-out offset and the correction start "
                  "from these, so that both sets of samples are at one kn.", ""]
    if result["verify"]:
        v = result["verify"]
        L += ["### verify", "", f"The compression test again with the final {', '.join(v['changed'])} (friction "
              f"{v['friction']:.4g}): {v['value']:.4g} N/m ({v['wall_seconds']:.0f} s); the table above uses this value.", ""]
    if held:
        e = held["extras"]
        se = (f" (± {e['phi_se']:.2f}°, ± {e['c_se'] / 1e3:.2f} kPa over the samples)") if "phi_se" in e else ""
        L += ["### held-out samples", "", f"The direct shear tests at the search's final point on fill seeds "
              f"{', '.join(map(str, held['seeds']))} ({n_held} per normal stress; the search used the seeds "
              f"before them): φ {held['phi']:.2f}°, c {held['c'] / 1e3:.2f} kPa{se}; errors {held['phi_error']:+.2f}° and "
              f"{held['c_error'] / 1e3:+.2f} kPa, {'within' if held['met'] else 'outside'} the tolerances "
              f"({held['wall_seconds']:.0f} s" + (f"; `{e['folder']}`" if e.get("folder") else "") +
              "). " + ("The table above gives what the held-out samples read at the corrected point (correction, "
                       "below)." if result.get("correction") else "The table above gives the search's own samples."),
              ""]
        if held.get("pooled"):
            q = held["pooled"]
            L += [f"One Mohr-Coulomb fit through the peaks of both sets of samples: φ {q['phi']:.2f}° "
                  f"({q['phi_error']:+.2f}°), c {q['c'] / 1e3:.2f} kPa ({q['c_error'] / 1e3:+.2f} kPa), "
                  f"{'within' if q['met'] else 'outside'} the tolerances.", ""]
    corr = result.get("correction")
    if corr:
        se = (f" (standard errors of the offset ± {corr['se_phi']:.2f}°, ± {corr['se_c'] / 1e3:.2f} kPa)"
              if corr.get("se_phi") is not None else "")
        L += ["### correction for the held-out offset", "",
              f"The search's samples are the same at every point, so the search fits their offset from the material "
              f"along with the parameters. At its final point the held-out samples read φ {corr['offset_phi']:+.2f}° and "
              f"c {corr['offset_c'] / 1e3:+.2f} kPa off the search's samples{se}. The search went on, on its own samples, "
              f"towards the targets minus that offset" +
              (" (from the second round on, an offset linear in the parameters through every point the held-out "
               "samples were sheared at)" if len(corr.get("rounds", [])) > 1 else "") + ".", "",
              "| round | offset φ at its start | offset c at its start | search | new points | point | search's samples | expected | "
              "held-out samples | s |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in corr.get("rounds", []):
            b, k = r["searched"], r["check"]
            L.append(f"| {r['round']} | {r['offset_phi']:+.2f}° | {r['offset_c'] / 1e3:+.2f} kPa | {r['status']} | "
                     f"{len(r['history'])} | " + ", ".join(f"{n} {v:.5g}" for n, v in r["best"].items()) +
                     f" | {b['phi']:.2f}°, {b['c'] / 1e3:.2f} kPa | {r['expected_phi']:.2f}°, "
                     f"{r['expected_c'] / 1e3:.2f} kPa | " +
                     (f"{k['phi']:.2f}° ({k['phi_error']:+.2f}°), {k['c'] / 1e3:.2f} kPa ({k['c_error'] / 1e3:+.2f} kPa)"
                      if k else "not sheared again (the search did not move)") +
                     (f"; {k['samples']} samples, with {', '.join(k['extra_files'])}" if k and k.get("extra_files") else "")
                     + f" | {r['simulation_seconds']:.0f} |")
        L.append("")
        for r in corr.get("rounds", []):
            k = r["check"]
            if k and k.get("extra_files"):
                h = k["held_out"]
                L += [f"Round {r['round']}'s point: the samples of {', '.join(f'`{f}`' for f in k['extra_files'])} "
                      f"(`[search] holdout_extra`, fill seeds {', '.join(map(str, k['seeds'][h['samples']:]))}) "
                      f"joined the {h['samples']} held-out samples there, which alone read φ {h['phi']:.2f}° "
                      f"({h['phi_error']:+.2f}°) and c {h['c'] / 1e3:.2f} kPa ({h['c_error'] / 1e3:+.2f} kPa); the table "
                      f"gives one fit through all {k['samples']} samples per normal stress, and the later rounds and the "
                      "choice of the result use it.", ""]
        if corr.get("check"):
            k = corr["check"]
            L += [f"The result is the checked point nearest the targets, " +
                  ", ".join(f"{n} {v:.6g}" for n, v in corr["best"].items()) +
                  f": the held-out samples read **φ {k['phi']:.2f}° ({k['phi_error']:+.2f}°), c {k['c'] / 1e3:.2f} kPa "
                  f"({k['c_error'] / 1e3:+.2f} kPa)** there, {corr['phi'] - corr['expected_phi']:+.2f}° and "
                  f"{(corr['c'] - corr['expected_c']) / 1e3:+.2f} kPa from the expectation (how far the offset moved "
                  "with the parameters); the table of targets gives these.", ""]
        else:
            L += ["No round's point was nearer the targets on the held-out samples than the search's own final point, "
                  "so the held-out check above is the result; the table of targets gives it.", ""]
    r = result.get("shear_resolution")
    if r:
        L += ["### resolution of the shear tests", "", r["line"][0].upper() + r["line"][1:] + ".", "",
              "The scatter is that of the samples' Mohr-Coulomb fits about their point's mean, pooled over the shear "
              "points (and the held-out samples); the interval is Student's t at 95 %. Where it is wider than a "
              "tolerance, a target met on the search's samples can be missed on new ones (`resolution.py`).", ""]
    L += ["## Times", "", f"This run of the driver: {result['wall_seconds_this_run']:.0f} s "
          f"({result['wall_seconds_this_run'] / 60:.1f} min). The evaluations' wall times add up to "
          f"{result['simulation_seconds']:.0f} s ({result['simulation_seconds'] / 60:.1f} min): more than the run's own "
          "where measurements ran beside other stages, less where evaluations were replayed from the stores.", "",
          "Figures: `search_path.png` (every evaluation of every stage against its target); the final shear and "
          "soil/metal tests' curves and Mohr-Coulomb plots are in their run folders (listed in calibration.json).", ""]
    _write_whole(os.path.join(out, "report.md"), "\n".join(L))


def plot_search(result, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = [(s, t) for s in result["stages"] for t in s["targets"]]
    if not panels:
        return
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.2), squeeze=False)
    for ax, (s, t) in zip(axes[0], panels):
        if s["stage"] == "shear":
            ys = [h["extras"]["phi"] if t == "friction_angle" else h["extras"]["c"] for h in s["history"]]
        else:
            ys = [h["value"] for h in s["history"]]
        scale = 1e-3 if t == "cohesion" else 1.0
        ax.plot(range(1, len(ys) + 1), [y * scale for y in ys], "o-", ms=4)
        target, tl = result["targets"][t], None
        ax.axhline(target * scale, color="k", lw=0.8)
        ax.set_title(f"{s['stage']}: {t}", fontsize=9)
        ax.set_xlabel("evaluation")
        ax.set_ylabel("kPa" if t == "cohesion" else UNITS[t])
    fig.tight_layout()
    fig.savefig(os.path.join(out, "search_path.png.tmp"), dpi=110, format="png")
    os.replace(os.path.join(out, "search_path.png.tmp"), os.path.join(out, "search_path.png"))
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("deck")
    ap.add_argument("--out", default=None, help="output folder (default runs/calibration/<deck name>)")
    ap.add_argument("--jobs", type=int, default=None, help="simulations at once (default: [search] jobs)")
    ap.add_argument("--check", action="store_true", help="validate the deck and stop")
    ap.add_argument("--report-only", action="store_true",
                    help="simulate nothing: report a calibration (in progress) from its stores")
    ap.add_argument("--dem", default=None, help="dem executable (default $DEM_EXE or build*/dem)")
    a = ap.parse_args(argv)
    try:
        spec = spec_mod.load(a.deck)
    except spec_mod.SpecError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return 2
    if a.check:
        print(f"{a.deck}: valid; stages {', '.join(spec['stages'])}")
        return 0
    out = a.out or os.path.join(os.path.dirname(HERE), "..", "runs", "calibration",
                                os.path.splitext(os.path.basename(a.deck))[0])
    out = os.path.normpath(out)
    import lab_backend
    backend = ReplayOnly() if a.report_only else lab_backend.LabBackend(out, spec["tests"], a.jobs or spec["search"]["jobs"], a.dem)
    def log(line):  # one write per line: measurements run beside a stage log from their own threads
        sys.stdout.write(line + "\n")
        sys.stdout.flush()
    result = run(spec, backend, out, log=log)
    finish(result, spec, out)
    return 0 if result["all_met"] else 1


def _write_whole(path, text):
    """Written beside and renamed into place: a crash leaves the old file or the new one, never half of one."""
    with open(f"{path}.tmp", "w") as fh:
        fh.write(text)
    os.replace(f"{path}.tmp", path)


def finish(result, spec, out):
    _write_whole(os.path.join(out, "calibration.json"), json.dumps(result, indent=1, default=float))
    _write_whole(os.path.join(out, "material.toml"), material_fragment(result, spec["material_name"]))
    write_report(result, out)
    plot_search(result, out)
    for ln in result["summary"]:
        print(ln)
    print(f"wrote {out}/material.toml, report.md, calibration.json, search_path.png")


if __name__ == "__main__":
    sys.exit(main())
