#!/usr/bin/python3
"""The calibration deck: targets, tolerances, free parameters with bounds, fixed parameters, test settings.

Validated before anything runs. Every problem is reported as `FILE: KEY: REASON` (all of them, not only the
first) and the driver exits with status 2, as `dem` does for its decks. See inputs/calibration/README.md.

The stages, in the order the thesis calibrated (chapter 5), and what each fits:

    stiffness   kn (ks = kn x ks_ratio)          -> assembly_stiffness          (5.3, confined compression)
    density     density (particle)               -> bulk_density                (5.2)
    shear       friction, bond_strength [, bond_stiffness, rolling_friction] -> friction_angle, cohesion (5.4)
    soil_metal  wall_friction                    -> soil_metal_friction_angle   (5.5)

Every stage needs its targets, and its parameters free (with bounds). A one-parameter stage whose parameter is
in [fixed] but whose target is given only measures: it runs its test once with the fixed value and reports the
error (the thesis's choice of kn, say, against the assembly stiffness). Without target and free parameter a
stage is skipped and the fixed value used.
"""
import json
import math
import os
import tomllib

STAGES = (
    ("stiffness", ("kn",), ("assembly_stiffness",)),
    ("density", ("density",), ("bulk_density",)),
    ("shear", ("friction", "bond_strength", "bond_stiffness", "rolling_friction"), ("friction_angle", "cohesion")),
    ("soil_metal", ("wall_friction",), ("soil_metal_friction_angle",)),
)
# Parameters a stage must search (bond_stiffness and rolling_friction are optional in the shear stage: free if listed).
REQUIRED_FREE = {"stiffness": ("kn",), "density": ("density",), "shear": ("bond_strength",),
                 "soil_metal": ("wall_friction",)}

TARGETS = {  # name: (unit, physically admissible open range)
    "bulk_density": ("kg/m3", (0.0, math.inf)),
    "assembly_stiffness": ("N/m", (0.0, math.inf)),
    "friction_angle": ("deg", (0.0, 90.0)),
    "cohesion": ("Pa", (-1e-300, math.inf)),  # >= 0
    "soil_metal_friction_angle": ("deg", (0.0, 90.0)),
}
PARAMETERS = {  # name: (unit, admissible lower limit, inclusive?)
    "kn": ("N/m", 0.0, False), "density": ("kg/m3", 0.0, False), "friction": ("", 0.0, True),
    "bond_strength": ("Pa", 0.0, False), "bond_stiffness": ("Pa/m", 0.0, False), "wall_friction": ("", 0.0, True),
    "rolling_friction": ("", 0.0, True),
}
FIXED_DEFAULTS = dict(radius_min=0.010, radius_max=0.015, ks_ratio=1.0, bond_radius_factor=0.5, viscous=0.5,
                      prep_friction=0.1, bond_stiffness=5e7, rolling_friction=0.0)
# shear_samples: samples (fill seeds 11, 12, ...) per normal stress in a shear or soil/metal evaluation, all fitted
# by one Mohr-Coulomb line; None is one sample, and keeps the stores of earlier calibrations valid.
# shear_end_drop: end each shear or soil/metal test once its shear force has fallen this fraction below its peak
# ([stage.end_after_peak]; lab_decks.shear_box end_drop); None shears the whole shear_displacement.
# shear_rest_ratio: the shear and soil/metal tests' bond stage ends once the sample is at rest, kinetic energy <= this
# x strain energy and the lid within 0.5 % of its target for 0.02 s ([stage.end_at_rest], lab_decks.shear_box
# rest_ratio; the samples' preparation is not affected); None runs its whole duration, and keeps the stores of
# earlier calibrations valid.
# shear_shared_samples: prepare each direct-shear sample (settle + consolidate) once and start every shear
# evaluation with the same preparation from it (lab_backend.shared_sample_decks); None (false) prepares it in every test.
# soil_metal_shared_samples: the same for the soil/metal test, its samples prepared on the plate at the preparation
# friction (lab_decks.shear_split), so that every steel friction starts from the same packings; None (false): each
# evaluation prepares its own on the plate at the steel's friction, as the stored calibrations did.
# holdout_samples: after the search, the direct shear tests once more at the final parameters on this many new
# samples per normal stress (the fill seeds after those of shear_samples), never used by the search: phi and c on
# samples the calibration did not see (calibrate.py, the "holdout" check). None (0) skips it.
# shear_speed: m/s, or "quasi-static": the fastest speed whose inertial number stays at or below inertial_number_max
# (default 1e-3, the usual quasi-static bound) in every test of the evaluation (lab_backend.evaluation_shear_speed);
# "quasi-static-each": each test at the fastest speed whose inertial number at its own normal stress is at the bound.
# servo_integral_time: s; the direct shear and soil/metal tests' lid is a PI servo with that integral time
# (lab_decks.shear_box servo_integral), so it holds the normal stress while the sample dilates; None: proportional.
TEST_DEFAULTS = dict(shear_speed=0.02, shear_displacement=0.03, normal_stresses=[27.5e3, 55.05e3, 82.6e3],
                     compression_period=1.0, compression_cycles=4, steel_friction_rule=None, shear_samples=None,
                     shear_end_drop=None, shear_shared_samples=None, inertial_number_max=None,
                     holdout_samples=None, servo_integral_time=None, soil_metal_shared_samples=None,
                     shear_rest_ratio=None)
QUASI_STATIC = "quasi-static"
QUASI_STATIC_EACH = "quasi-static-each"  # each test at the fastest speed quasi-static at its own normal stress
INERTIAL_NUMBER_MAX = 1e-3  # GDR MiDi (2004), da Cruz et al. (2005): below it the response does not depend on the rate
# holdout_correction: after the held-out check, at most this many more shear points, on the search's own samples,
# towards the targets minus the held-out samples' offset from them (calibrate._corrected_shear); 0 (the default) leaves
# the search's result as it is. holdout_rounds: how many times the correction may go on when the held-out samples,
# sheared again at its point, still miss a target: each round models the offset as linear in the parameters through
# every point the held-out samples were sheared at, and searches at most holdout_correction more points.
# holdout_extra: records of scripts/calibration/fresh_samples.py (paths relative to the deck) whose samples join the
# held-out ones at the checked point of their parameters (calibrate._pool_extra); loaded here, see _extra_record.
# stiffness_refit: after the shear search, before the held-out check, kn is fitted again at the friction (and density)
# the search found, from the stiffness stage's kn (calibrate._refit_stiffness): the assembly stiffness depends on the
# balls' friction (docs/results/calibration_sandy_loam_3samples_pi3), which the thesis (5.3) assumed it did not.
# refit_shifted_points: after a refit that moved kn, the correction's surrogate takes the search's points at the old
# kn, shifted by what the search's final point changed by between the two kn, for the design steps it would make
# on the new kn's store (calibrate._corrected_shear): the slopes carry over, the level is the new kn's.
SEARCH_DEFAULTS = dict(jobs=2, max_evals_1d=6, max_evals_shear=12, shear_initial_step=0.25, shear_method="broyden",
                       shear_start={}, holdout_correction=0, holdout_rounds=1, holdout_extra=[], stiffness_refit=False,
                       refit_shifted_points=False)
FIRST_SEED = 11  # the fill seed of the shear stage's first sample (lab_backend); lab_decks.shear_box's own default
SHEAR_PARAMETERS = ("friction", "bond_strength", "bond_stiffness", "rolling_friction")


def calibration_seeds(tests):
    """The fill seeds the calibration itself shears: the search's samples (shear_samples from FIRST_SEED), then the
    held-out ones (lab_backend.holdout_tests)."""
    return range(FIRST_SEED, FIRST_SEED + (tests.get("shear_samples") or 1) + (tests.get("holdout_samples") or 0))


class SpecError(Exception):
    """All the problems of one calibration deck, each 'FILE: KEY: REASON'."""

    def __init__(self, problems):
        super().__init__("\n".join(problems))
        self.problems = problems


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _tolerance(path, name, tol, target, problems):
    key = f"tolerances.{name}"
    if isinstance(tol, str):
        t = tol.strip()
        try:
            frac = float(t[:-1]) / 100.0 if t.endswith("%") else None
        except ValueError:
            frac = None
        if frac is None or not (frac > 0 and math.isfinite(frac)):
            problems.append(f"{path}: {key}: '{tol}' is neither a positive number nor a percentage like \"1%\"")
            return None
        return frac * abs(target)
    if not _number(tol) or tol <= 0:
        problems.append(f"{path}: {key}: must be a positive number (absolute, in the target's unit) or \"N%\"")
        return None
    return float(tol)


def _extra_record(file, tests):
    """A record of fresh_samples.py for [search] holdout_extra: (dict(parameters, seeds, extras), None), or
    (None, the reason it cannot serve): unreadable, not such a record, other normal stresses, or fill seeds that the
    search's or the held-out samples use."""
    try:
        with open(file) as fh:
            rec = json.load(fh)
    except OSError as exc:
        return None, f"cannot read: {exc.strerror}"
    except ValueError as exc:
        return None, f"not valid JSON: {exc}"
    try:
        params, e = dict(rec["parameters"]), rec["extras"]
        seeds = [int(x) for x in e["sample_seeds"]]
        sig, tau = [float(x) for x in e["normal_stress"]], [float(x) for x in e["peak_shear"]]
        phis, cs = [float(x) for x in e["phi_samples"]], [float(x) for x in e["c_samples"]]
    except (KeyError, TypeError, ValueError):
        return None, ("not a record of scripts/calibration/fresh_samples.py (parameters; extras with sample_seeds, "
                      "normal_stress, peak_shear, phi_samples, c_samples)")
    if len(sig) != len(tau) or len(phis) != len(seeds) or len(cs) != len(seeds):
        return None, "its extras do not match up (one peak per normal stress and seed, one fit per seed)"
    stresses = tests.get("normal_stresses")
    if isinstance(stresses, list) and len(sig) != len(stresses) * len(seeds):
        return None, (f"{len(sig)} peaks, not one for each of the deck's {len(stresses)} normal stresses and each of "
                      f"its {len(seeds)} seeds")
    used = calibration_seeds(tests)
    clash = sorted(set(seeds) & set(used))
    if clash:
        return None, (f"fill seeds {', '.join(map(str, clash))} are the search's or the held-out samples' "
                      f"({used.start}-{used.stop - 1})")
    return dict(parameters=params, seeds=seeds, extras=e), None


def load(path):
    """The validated calibration deck as a dict; raises SpecError listing every problem."""
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except OSError as exc:
        raise SpecError([f"{path}: cannot read: {exc.strerror}"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError([f"{path}: not valid TOML: {exc}"]) from None
    problems = []
    known = {"title", "material_name", "targets", "tolerances", "free", "fixed", "tests", "search"}
    for k in raw:
        if k not in known:
            problems.append(f"{path}: {k}: unknown key (known: {', '.join(sorted(known))})")
    tables = {}
    for k in ("targets", "tolerances", "free", "fixed", "tests", "search"):
        v = raw.get(k, {})
        if not isinstance(v, dict):
            problems.append(f"{path}: {k}: must be a table")
            v = {}
        tables[k] = v

    targets = {}
    for name, v in tables["targets"].items():
        if name not in TARGETS:
            problems.append(f"{path}: targets.{name}: unknown target (known: {', '.join(TARGETS)})")
        elif not _number(v):
            problems.append(f"{path}: targets.{name}: must be a number ({TARGETS[name][0]})")
        else:
            lo, hi = TARGETS[name][1]
            if not (lo < float(v) < hi):
                problems.append(f"{path}: targets.{name}: {v} {TARGETS[name][0]} is not physically possible "
                                f"(must lie in ({max(lo, 0.0):g}, {hi:g}))")
            targets[name] = float(v)
    tolerances = {}
    for name, v in tables["tolerances"].items():
        if name not in TARGETS:
            problems.append(f"{path}: tolerances.{name}: no such target (known: {', '.join(TARGETS)})")
        elif name in targets:
            t = _tolerance(path, name, v, targets[name], problems)
            if t is not None:
                tolerances[name] = (t, v if isinstance(v, str) else f"{float(v):g} {TARGETS[name][0]}")

    free = {}
    for name, v in tables["free"].items():
        if name not in PARAMETERS:
            problems.append(f"{path}: free.{name}: unknown parameter (known: {', '.join(PARAMETERS)})")
            continue
        if not (isinstance(v, list) and len(v) == 3 and all(_number(x) for x in v)):
            problems.append(f"{path}: free.{name}: must be [lower, upper, start] numbers")
            continue
        lo, hi, x0 = (float(x) for x in v)
        unit, limit, inclusive = PARAMETERS[name]
        if lo >= hi:
            problems.append(f"{path}: free.{name}: bounds inverted or empty: lower {lo:g} >= upper {hi:g}")
            continue
        if lo < limit or (lo == limit and not inclusive):
            problems.append(f"{path}: free.{name}: lower bound {lo:g} must be {'>=' if inclusive else '>'} {limit:g} {unit}")
            continue
        if not (lo <= x0 <= hi):
            problems.append(f"{path}: free.{name}: start {x0:g} lies outside the bounds [{lo:g}, {hi:g}]")
            continue
        free[name] = (lo, hi, x0)

    fixed = dict(FIXED_DEFAULTS)
    for name, v in tables["fixed"].items():
        if name not in FIXED_DEFAULTS and name not in PARAMETERS:
            problems.append(f"{path}: fixed.{name}: unknown parameter (known: "
                            f"{', '.join(sorted(set(FIXED_DEFAULTS) | set(PARAMETERS)))})")
        elif name in free:
            problems.append(f"{path}: fixed.{name}: also listed in [free]; a parameter is either searched or fixed")
        elif not _number(v) or float(v) < 0:
            problems.append(f"{path}: fixed.{name}: must be a number >= 0")
        else:
            fixed[name] = float(v)
    if fixed["radius_min"] <= 0 or fixed["radius_max"] < fixed["radius_min"]:
        problems.append(f"{path}: fixed.radius_max: the radii must satisfy 0 < radius_min <= radius_max")

    stages = []
    for stage, params, stage_targets in STAGES:
        searched = [p for p in params if p in free]
        have_t = [t for t in stage_targets if t in targets]
        if not searched and not have_t:
            missing_fixed = [p for p in REQUIRED_FREE[stage] if p not in fixed]
            for p in missing_fixed:
                problems.append(f"{path}: free.{p}: missing: stage '{stage}' needs it free with bounds "
                                f"(and targets {', '.join(stage_targets)}), or a value in [fixed]")
            continue
        if stage != "shear" and not searched and all(p in fixed for p in REQUIRED_FREE[stage]):
            # The target given, the parameter fixed: the stage measures it once and reports the error.
            for t in stage_targets:
                if t not in tolerances and not any(p.startswith(f"{path}: tolerances.{t}") for p in problems):
                    problems.append(f"{path}: tolerances.{t}: missing tolerance of target {t}")
            stages.append(stage)
            continue
        for t in stage_targets:
            if t not in targets:
                problems.append(f"{path}: targets.{t}: missing target of stage '{stage}' (which fits "
                                f"{', '.join(REQUIRED_FREE[stage])})")
            elif t not in tolerances and not any(p.startswith(f"{path}: tolerances.{t}") for p in problems):
                problems.append(f"{path}: tolerances.{t}: missing tolerance of target {t}")
        for p in REQUIRED_FREE[stage]:
            if p not in free:
                problems.append(f"{path}: free.{p}: missing: stage '{stage}' fits {', '.join(stage_targets)} "
                                f"with it; give [lower, upper, start]")
        if stage == "shear" and "friction" not in free and "rolling_friction" not in free:
            problems.append(f"{path}: free.friction: missing: the shear stage fits the friction angle with friction "
                            "or rolling_friction; give one of them [lower, upper, start]")
        stages.append(stage)
    for p in ("kn", "density", "friction", "bond_strength", "wall_friction"):
        if p not in free and p not in fixed and not any(f"free.{p}:" in q for q in problems):
            problems.append(f"{path}: fixed.{p}: missing: the lab tests need a value (or make it free)")

    tests = dict(TEST_DEFAULTS)
    for name, v in tables["tests"].items():
        if name not in TEST_DEFAULTS:
            problems.append(f"{path}: tests.{name}: unknown key (known: {', '.join(TEST_DEFAULTS)})")
        elif name == "normal_stresses":
            if not (isinstance(v, list) and len(v) >= 2 and all(_number(x) and x > 0 for x in v)):
                problems.append(f"{path}: tests.normal_stresses: must be a list of two or more positive stresses (Pa)")
            else:
                tests[name] = [float(x) for x in v]
        elif name == "steel_friction_rule":
            if v not in ("smaller", "wall"):
                problems.append(f"{path}: tests.steel_friction_rule: must be \"smaller\" (PFC: the smaller of ball and "
                                f"wall friction) or \"wall\" (the wall's own coefficient), not {v!r}")
            else:
                tests[name] = v
        elif name in ("shear_end_drop", "shear_rest_ratio"):
            if not (_number(v) and 0.0 < v < 1.0):
                what = ("a fraction in (0, 1) of the peak shear force" if name == "shear_end_drop"
                        else "a ratio in (0, 1) of kinetic to strain energy")
                problems.append(f"{path}: tests.{name}: must be {what}, not {v!r}")
            else:
                tests[name] = float(v)
        elif name in ("shear_shared_samples", "soil_metal_shared_samples"):
            if not isinstance(v, bool):
                problems.append(f"{path}: tests.{name}: must be true or false, not {v!r}")
            else:
                tests[name] = True if v else None  # None (the default) keeps the stores of earlier calibrations
        elif name == "shear_speed" and isinstance(v, str):
            if v not in (QUASI_STATIC, QUASI_STATIC_EACH):
                problems.append(f"{path}: tests.shear_speed: must be a speed in m/s, \"{QUASI_STATIC}\" or "
                                f"\"{QUASI_STATIC_EACH}\", not {v!r}")
            else:
                tests[name] = v
        elif name == "inertial_number_max" and not (_number(v) and 0.0 < v < 1.0):
            problems.append(f"{path}: tests.inertial_number_max: must be an inertial number in (0, 1), not {v!r}")
        elif name in ("compression_cycles", "shear_samples"):
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                problems.append(f"{path}: tests.{name}: must be an integer >= 1")
            else:
                tests[name] = v
        elif name == "holdout_samples":
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
                problems.append(f"{path}: tests.holdout_samples: must be an integer >= 0 (new samples per normal "
                                f"stress for the check after the search), not {v!r}")
            elif v > 0 and "shear" not in stages:
                problems.append(f"{path}: tests.holdout_samples: needs the shear stage (it repeats its tests on new "
                                "samples)")
            else:
                tests[name] = v or None
        elif not _number(v) or v <= 0:
            problems.append(f"{path}: tests.{name}: must be a positive number")
        else:
            tests[name] = float(v)
    if tests["shear_speed"] in (QUASI_STATIC, QUASI_STATIC_EACH):
        if tests["inertial_number_max"] is None:
            tests["inertial_number_max"] = INERTIAL_NUMBER_MAX
    elif "inertial_number_max" in tables["tests"]:
        problems.append(f"{path}: tests.inertial_number_max: used only with shear_speed = \"{QUASI_STATIC}\" or "
                        f"\"{QUASI_STATIC_EACH}\" (shear_speed is {tests['shear_speed']!r})")
    search = dict(SEARCH_DEFAULTS)
    for name, v in tables["search"].items():
        if name not in SEARCH_DEFAULTS:
            problems.append(f"{path}: search.{name}: unknown key (known: {', '.join(SEARCH_DEFAULTS)})")
        elif name == "shear_method":
            if v not in ("broyden", "surrogate", "nelder-mead"):
                problems.append(f"{path}: search.shear_method: must be \"broyden\", \"surrogate\" or \"nelder-mead\", "
                                f"not {v!r}")
            else:
                search[name] = v
        elif name == "shear_start":
            # The shear stage's first point, where it should differ from the start values that the stages
            # before it use (the compression and density tests run with the start rolling friction).
            if not isinstance(v, dict):
                problems.append(f"{path}: search.shear_start: must be a table of shear parameters")
                continue
            start = {}
            for k, x in v.items():
                if k not in SHEAR_PARAMETERS or k not in tables["free"]:
                    problems.append(f"{path}: search.shear_start.{k}: not a free parameter of the shear stage "
                                    f"(free ones among {', '.join(SHEAR_PARAMETERS)})")
                elif not _number(x):
                    problems.append(f"{path}: search.shear_start.{k}: must be a number")
                elif isinstance(tables["free"][k], list) and len(tables["free"][k]) == 3 and all(
                        _number(b) for b in tables["free"][k][:2]) and not (
                        tables["free"][k][0] <= x <= tables["free"][k][1]):
                    problems.append(f"{path}: search.shear_start.{k}: {x!r} lies outside the bounds "
                                    f"[{tables['free'][k][0]!r}, {tables['free'][k][1]!r}]")
                else:
                    start[k] = float(x)
            search[name] = start
        elif name == "stiffness_refit":
            if not isinstance(v, bool):
                problems.append(f"{path}: search.stiffness_refit: must be true or false, not {v!r}")
            elif v and not ({"stiffness", "shear"} <= set(stages) and "kn" in free):
                problems.append(f"{path}: search.stiffness_refit: needs the stiffness and shear stages and kn free "
                                "(it fits kn again after the shear search)")
            else:
                search[name] = v
        elif name == "refit_shifted_points":
            if not isinstance(v, bool):
                problems.append(f"{path}: search.refit_shifted_points: must be true or false, not {v!r}")
            elif v and not (tables["search"].get("stiffness_refit") is True and
                            isinstance(tables["search"].get("holdout_correction"), int) and
                            tables["search"].get("holdout_correction") > 0):
                problems.append(f"{path}: search.refit_shifted_points: needs search.stiffness_refit = true and "
                                "search.holdout_correction >= 1 (it stands in for the correction's design after a refit)")
            else:
                search[name] = v
        elif name == "shear_initial_step":
            if not _number(v) or not (0 < v <= 1):
                problems.append(f"{path}: search.shear_initial_step: must be in (0, 1] (a fraction of each range)")
            else:
                search[name] = float(v)
        elif name == "holdout_correction":
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
                problems.append(f"{path}: search.holdout_correction: must be an integer >= 0 (shear points after the "
                                f"held-out check), not {v!r}")
            elif v > 0 and not tests.get("holdout_samples"):
                problems.append(f"{path}: search.holdout_correction: needs [tests] holdout_samples (the offset it "
                                "corrects is theirs)")
            else:
                search[name] = v
        elif name == "holdout_rounds":
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                problems.append(f"{path}: search.holdout_rounds: must be an integer >= 1 (rounds of the held-out "
                                f"correction), not {v!r}")
            elif v > 1 and not (isinstance(tables["search"].get("holdout_correction"), int) and
                                tables["search"].get("holdout_correction") > 0):
                problems.append(f"{path}: search.holdout_rounds: needs search.holdout_correction >= 1 (the points "
                                "each round may add)")
            else:
                search[name] = v
        elif name == "holdout_extra":
            if not (isinstance(v, list) and all(isinstance(f, str) for f in v)):
                problems.append(f"{path}: search.holdout_extra: must be a list of file names (records of "
                                "scripts/calibration/fresh_samples.py, relative to the deck)")
                continue
            if v and not (isinstance(tables["search"].get("holdout_correction"), int) and
                          tables["search"].get("holdout_correction") > 0):
                problems.append(f"{path}: search.holdout_extra: needs search.holdout_correction >= 1 (the extra "
                                "samples join the held-out checks of the correction)")
                continue
            records, seen = [], set()
            for f in v:
                rec, why = _extra_record(os.path.join(os.path.dirname(path), f), tests)
                if why:
                    problems.append(f"{path}: search.holdout_extra: {f}: {why}")
                elif seen & set(rec["seeds"]):
                    problems.append(f"{path}: search.holdout_extra: {f}: fill seeds "
                                    f"{', '.join(map(str, sorted(seen & set(rec['seeds']))))} are in an earlier file")
                else:
                    seen |= set(rec["seeds"])
                    records.append(dict(rec, file=f))
            search[name] = records
        elif not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
            problems.append(f"{path}: search.{name}: must be an integer >= 1")
        else:
            search[name] = v
    for k in ("title", "material_name"):
        if k in raw and not isinstance(raw[k], str):
            problems.append(f"{path}: {k}: must be a string")
    if problems:
        raise SpecError(problems)
    return dict(path=path, title=raw.get("title", ""), material_name=raw.get("material_name", "soil"),
                targets=targets, tolerances=tolerances, free=free, fixed=fixed, tests=tests, search=search,
                stages=stages)
