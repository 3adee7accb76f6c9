#!/usr/bin/python3
"""The simulations behind a calibration: the lab tests of chapter 5, run by `dem`, measured as the thesis did.

Each method takes the whole particle parameter set (calibrate.py: the fixed values and the current ones of
the free parameters) and returns (measured value(s), extras). The decks are scripts/lab/lab_decks.py's; each
case runs in its own folder OUT/runs/<test>/<hash of its decks>/ (lab_runs.py: a finished case is not run
again, so a calibration killed during an evaluation redoes only the unfinished runs).

    stiffness(p)   confined compression (5.3), unbonded: mean slope of the loading branches, 15-45 kN (N/m)
    density(p)     settle, pre-compress to 10 kPa, release, trim, weigh (5.2): bulk density (kg/m3)
    shear(p)       direct shear (5.4) at each normal stress, all at once: Mohr-Coulomb phi (deg), c (Pa)
    soil_metal(p)  the same with a steel bottom of wall friction p["wall_friction"] (5.5): phi, adhesion
"""
import concurrent.futures
import hashlib
import json
import os
import sys
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
LAB = os.path.join(os.path.dirname(HERE), "lab")
sys.path.insert(0, LAB)

import compression  # noqa: E402
import density as density_test  # noqa: E402
import lab_decks  # noqa: E402
import lab_runs  # noqa: E402
import shear as shear_test  # noqa: E402
import shear_analysis  # noqa: E402
import mohr_coulomb  # noqa: E402  (scripts/calibration, this folder)
import spec as spec_mod  # noqa: E402  (scripts/calibration, this folder)


def lab_params(p, bonded=True):
    """The calibration's parameter names -> lab_decks.THESIS's (bonded=None: left to the test's own default)."""
    out = dict(radius_min=p["radius_min"], radius_max=p["radius_max"], density=p["density"], kn=p["kn"],
                ks=p["kn"] * p["ks_ratio"], friction=p["friction"], bond_strength=p["bond_strength"],
                bond_stiffness=p["bond_stiffness"], bond_radius_factor=p["bond_radius_factor"], viscous=p["viscous"],
                prep_friction=p["prep_friction"], rolling_friction=p.get("rolling_friction", 0.0))
    if bonded is not None:
        out["bonded"] = bonded
    return out


def _tag(decks):
    h = hashlib.sha1()
    for name in sorted(decks):
        h.update(name.encode() + b"\0" + decks[name].encode() + b"\0")
    return h.hexdigest()[:12]


def _recorded_seconds(case):
    """The wall time lab_runs wrote into a finished case's run.ok ("123.4 s")."""
    try:
        with open(os.path.join(case, "run.ok")) as fh:
            return float(fh.read().split()[0])
    except (OSError, ValueError, IndexError):
        return 0.0


FIRST_SEED = spec_mod.FIRST_SEED  # lab_decks.shear_box's own default: one sample gives the decks of earlier calibrations


def _cases(tests):
    """(case name, normal stress, fill seed) of one shear evaluation: each normal stress, and for each the samples
    of tests["shear_samples"] (fill seeds 11, 12, ..., or from tests["first_seed"]; seed 11 keeps the plain name,
    so one sample is the old set)."""
    first = tests.get("first_seed") or FIRST_SEED
    for s in tests["normal_stresses"]:
        for seed in range(first, first + (tests.get("shear_samples") or 1)):
            yield lab_decks.kpa_tag(s) + ("" if seed == FIRST_SEED else f"_seed{seed}"), s, seed


def holdout_tests(tests):
    """The tests of the held-out check: tests["holdout_samples"] samples per normal stress, with the fill seeds that
    follow the search's own (so none of them was seen by the search)."""
    return dict(tests, first_seed=FIRST_SEED + (tests.get("shear_samples") or 1), shear_samples=tests["holdout_samples"])


def evaluation_shear_speed(p, tests, metal, stress=None):
    """The shear speed of a test: tests["shear_speed"] in m/s, or with "quasi-static" the fastest speed whose
    inertial number I = (v / H) d sqrt(rho / sigma) (shear_analysis.inertial_number, as each run reports it) is at
    most tests["inertial_number_max"] in every test of the evaluation: at the smallest normal stress, with the
    particles' density and mean diameter, H the sheared sample's height (both halves; the top half alone over a
    steel bottom). With "quasi-static-each" the bound holds for each test at its own normal stress `stress`: I
    scales with 1 / sqrt(sigma), so a test at three times the stress shears sqrt(3) times as fast and is as
    quasi-static."""
    mode = tests["shear_speed"]
    if mode not in (spec_mod.QUASI_STATIC, spec_mod.QUASI_STATIC_EACH):
        return mode
    if mode == spec_mod.QUASI_STATIC_EACH and stress is None:
        raise ValueError("shear_speed = \"quasi-static-each\": the speed of a test needs its normal stress")
    sigma = min(tests["normal_stresses"]) if mode == spec_mod.QUASI_STATIC else stress
    H = lab_decks.SHEAR_HALF_HEIGHT * (1.0 if metal else 2.0)
    at_unit_speed = shear_analysis.inertial_number(1.0, H, p["radius_min"] + p["radius_max"], p["density"], sigma)
    return tests["inertial_number_max"] / at_unit_speed


def evaluation_speeds(p, tests, metal):
    """The speed of each test of an evaluation, in the order of _cases: one number when all are the same."""
    speeds = [evaluation_shear_speed(p, tests, metal, s) for _, s, _ in _cases(tests)]
    return speeds[0] if len(set(speeds)) == 1 else speeds


def shear_decks(p, tests, steel_bottom=None):
    """{case name: deck} of one shear (or soil/metal) evaluation (the cases of _cases).
    tests["shear_end_drop"]: each test ends once past its peak by that fraction (None: the whole displacement)."""
    rule = tests["steel_friction_rule"] if steel_bottom is not None else None
    metal = steel_bottom is not None
    return {name: lab_decks.shear_box(normal_stress=s, params=lab_params(p), speed=evaluation_shear_speed(p, tests, metal, s),
                                      displacement=tests["shear_displacement"], steel_bottom=steel_bottom,
                                      steel_friction_rule=rule, seed=seed, end_drop=tests.get("shear_end_drop"),
                                      servo_integral=tests.get("servo_integral_time"),
                                      rest_ratio=tests.get("shear_rest_ratio"))
            for name, s, seed in _cases(tests)}


SAMPLES_DIR = "samples"  # OUT/samples/<hash>/: prepared shear samples ([tests] shear_shared_samples)
CASE_DEPTH = 4           # a case runs in OUT/runs/<test>/<tag>/<case>/: four levels below OUT


def shared_sample_decks(p, tests, steel_bottom=None):
    """The decks of one shear evaluation whose samples are prepared once ([tests] shear_shared_samples = true; with
    a steel bottom, a soil/metal evaluation: [tests] soil_metal_shared_samples = true):
    ({case name: test deck}, {path below OUT: sample fragment}). Each normal stress and fill seed has one sample
    fragment (lab_decks.shear_split), named by the hash of its text, with a [bed] after stage "consolidate": the
    first evaluation that needs it prepares and saves it, and every later one whose preparation is the same (the
    same density, stiffness, radii, preparation friction, rolling friction and box) starts from the saved sample.
    The balls' friction and the bonds only enter at the bond stage, so a search over them reuses the samples. A
    soil/metal sample is prepared on the plate at the preparation friction (lab_decks.shear_split), so that every
    steel friction of the soil/metal stage starts from the same packings: fewer preparations, and the evaluations
    differ by the steel's friction only, not by their samples' scatter as well."""
    up = "/".join([".."] * CASE_DEPTH)
    decks, fragments = {}, {}
    metal = steel_bottom is not None
    for name, s, seed in _cases(tests):
        sample, test = lab_decks.shear_split(normal_stress=s, params=lab_params(p),
                                             speed=evaluation_shear_speed(p, tests, metal, s),
                                             displacement=tests["shear_displacement"], seed=seed,
                                             end_drop=tests.get("shear_end_drop"),
                                             servo_integral=tests.get("servo_integral_time"), steel_bottom=steel_bottom,
                                             rest_ratio=tests.get("shear_rest_ratio"),
                                             steel_friction_rule=tests["steel_friction_rule"] if metal else None)
        folder = f"{SAMPLES_DIR}/{hashlib.sha1(sample.encode()).hexdigest()[:16]}"
        fragments[f"{folder}/sample.toml"] = (
            sample + f'\n[bed]  # prepared once, by the first test that needs it\nfile = "{up}/{folder}/sample.bed"\n'
                     'after_stage = "consolidate"\n')
        decks[name] = test(f"{up}/{folder}/sample.toml")
    return decks, fragments


def _write_once(path, text):
    """Writes a sample fragment unless it is there (its name is its text's hash): atomically, never half-written."""
    if os.path.exists(path):
        return
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp.{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def sample_scatter(rows):
    """With several samples (case names "<stress>" for seed 11, "<stress>_seed<N>" for the others): the Mohr-Coulomb
    fit of each sample alone, and the standard errors of their mean (sd / sqrt(N)), which the one fit through all
    peaks shares to first order: how far the calibrated phi and c can be trusted. {} with one sample."""
    by_seed = {}
    for r in rows:
        name = os.path.basename(r["folder"].rstrip("/"))
        seed = int(name.rsplit("_seed", 1)[1]) if "_seed" in name else FIRST_SEED
        by_seed.setdefault(seed, []).append(r)
    if len(by_seed) < 2 or any(len(v) < 2 for v in by_seed.values()):
        return {}
    fits = {seed: mohr_coulomb.fit([r["sigma"] for r in v], [r["peak"] for r in v]) for seed, v in sorted(by_seed.items())}
    phis = np.array([f[0] for f in fits.values()])
    cs = np.array([f[1] for f in fits.values()])
    n = len(fits)
    return {"sample_seeds": list(fits), "phi_samples": phis.tolist(), "c_samples": cs.tolist(),
            "phi_se": float(phis.std(ddof=1) / np.sqrt(n)), "c_se": float(cs.std(ddof=1) / np.sqrt(n))}


def simulated_seconds(deck_text):
    """The simulated time a deck asks for, the sum of its stages' durations (a shared sample's preparation, in its
    fragment, is left out: every test of an evaluation prepares its own sample or none). The tests of one
    evaluation run at one time step, so this orders them by their cost; a test that ends after its peak
    ([stage.end_after_peak]) may end sooner."""
    return sum(float(st.get("duration", 0.0)) for st in tomllib.loads(deck_text).get("stage", []))


class LabBackend:
    overlap_measurements = True  # every test is its own process in its own folder: calibrate.run may overlap them

    def __init__(self, out, tests, jobs=2, dem=None, log=print):
        self.out, self.tests, self.jobs, self.log = out, tests, jobs, log
        self.dem = lab_runs.find_dem(dem)

    def _run(self, test, decks, params, jobs, ranks=1):
        """Runs the decks `jobs` at a time, each on `ranks` MPI ranks, the longest first (simulated_seconds): (folder,
        case folders in the order of `decks`, wall seconds)."""
        folder = os.path.join(self.out, "runs", test, _tag(decks))
        os.makedirs(folder, exist_ok=True)
        with open(os.path.join(folder, "params.json"), "w") as fh:
            json.dump(params, fh, indent=1, sort_keys=True)
        cases = {os.path.join(folder, name): text for name, text in decks.items()}
        longest_first = sorted(cases, key=lambda f: -simulated_seconds(cases[f]))
        t0 = time.monotonic()
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            futures = {f: pool.submit(lab_runs.run_case, self.dem, f, cases[f], ranks) for f in longest_first}
            ran = [futures[f].result()[1] for f in cases]
        if any(r is not None for r in ran):
            secs = time.monotonic() - t0
        else:  # every case finished before (a resumed calibration): about the wall time they took then, `jobs` at a time
            took = [_recorded_seconds(f) for f in cases]
            secs = max(max(took), sum(took) / max(1, jobs))
        return folder, list(cases), secs

    def stiffness(self, p):
        t = self.tests
        deck = lab_decks.compression(params=lab_params(p, bonded=None), period=t["compression_period"],
                                     cycles=int(t["compression_cycles"]))
        # A single run: on all the cores (ranks), which give it the same bits as one; 122-145 s on 2 ranks against
        # 221 s on 1 for the compression test at kn 1.45e6 (inputs/calibration/README.md, [search] jobs).
        folder, (case,), secs = self._run("compression", {"test": deck}, p, 1, self.jobs)
        slopes, _ = compression.loading_slopes(compression.read(os.path.join(case, "run.h5")))
        if not slopes:
            raise RuntimeError(f"{case}: no loading branch crossed 15-45 kN (is the lid reaching the sample?)")
        return float(np.mean(slopes)), {"slopes": [float(s) for s in slopes], "folder": folder, "seconds": secs}

    def density(self, p):
        deck = lab_decks.density(params=lab_params(p, bonded=None))
        folder, (case,), secs = self._run("density", {"test": deck}, p, 1, self.jobs)
        bulk, scatter = density_test.bulk_density(os.path.join(case, "run.h5"))
        return bulk, {"solid_fraction": bulk / p["density"], "floor_force_scatter": scatter, "folder": folder,
                      "seconds": secs}

    def _shear(self, p, steel_bottom, test, tests=None):
        t = tests or self.tests
        if t.get("soil_metal_shared_samples" if steel_bottom is not None else "shear_shared_samples"):
            decks, fragments = shared_sample_decks(p, t, steel_bottom)
            for rel, text in fragments.items():
                _write_once(os.path.join(self.out, rel), text)
        else:
            decks = shear_decks(p, t, steel_bottom)
        # As many at once as there are cores, the longest first. All of an evaluation's tests at once (9 or 24 on 2
        # cores) avoided a lone last test, but the time-shared cores lose their caches: 8 shear boxes at once took
        # 1.13 times as long as the same 8 run two at a time (docs/results/calibration_sandy_loam_3samples_pi3/).
        # Longest first, the last of the tests is a short one.
        folder, cases, secs = self._run(test, decks, p, self.jobs)
        rows, curves, (phi, c, r2) = shear_test.analyse(cases)
        shear_test.write_outputs(folder, rows, curves, (phi, c, r2), metal=steel_bottom is not None)
        extras = {"r2": r2, "folder": folder, "seconds": secs, "speed": evaluation_speeds(p, t, steel_bottom is not None),
                  "normal_stress": [r["sigma"] for r in rows], "peak_shear": [r["peak"] for r in rows],
                  "peak_displacement": [r["peak_displacement"] for r in rows],
                  "inertial_number": [r["inertial"] for r in rows],
                  # A maximum in the last 5 % of the displacement is no peak: the strength is not yet mobilised and
                  # the fitted phi and c are lower bounds (a soft sample needs a longer shear displacement).
                  "no_peak": [bool(r["peak_displacement"] >= 0.95 * t["shear_displacement"]) for r in rows]}
        extras["seeds"] = sorted({seed for _, _, seed in _cases(t)})
        extras.update(sample_scatter(rows))
        return phi, c, extras

    def shear(self, p):
        return self._shear(p, None, "shear")

    def shear_holdout(self, p):
        """The direct shear tests at p on the held-out samples (holdout_tests): (phi, c, extras)."""
        return self._shear(p, None, "holdout", holdout_tests(self.tests))

    def soil_metal(self, p):
        return self._shear(p, p["wall_friction"], "soil_metal")
