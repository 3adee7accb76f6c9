"""Unit tests for scripts/calibration (Mohr-Coulomb fit, bounded Nelder-Mead, targets).

Run: /usr/bin/python3 -m unittest discover -s scripts/tests -v   (standard library only)
"""
import contextlib
import io
import json
import math
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "calibration"))

import mohr_coulomb  # noqa: E402
import optimizer  # noqa: E402
import targets  # noqa: E402

DATA_DIR = os.environ.get("DEM_DATA_DIR", "/work/shared/data")
C12 = os.path.join(DATA_DIR, "table_C_1_2_direct_shear.csv")
C21 = os.path.join(DATA_DIR, "table_C_2_1_soil_metal_friction.csv")

# Thesis table C.1.2 fit as printed: 35.56 deg, 23.625 kPa.  Fitting the three measured
# points as transcribed gives 35.5641 deg / 23.6244 kPa.  Tolerances: half a unit of the
# last printed digit for phi (0.005 deg); 0.001 kPa for c (the residual is 0.0006 kPa,
# slightly more than half of the printed 0.001 kPa; the thesis presumably fitted
# unrounded values -- with the C.1 prose stresses 27.52/55.05/82.57 it would be 23.6275).
PHI_TOL_DEG, C_TOL_KPA = 0.005, 0.001


class MohrCoulombTest(unittest.TestCase):
    @unittest.skipUnless(os.path.exists(C12), f"{C12} not available")
    def test_reproduces_table_C_1_2(self):
        sig, tau, printed, _ = mohr_coulomb.read_points(C12)
        self.assertEqual(sig, [27.525, 55.049, 82.574])
        phi, c, r2 = mohr_coulomb.fit(sig, tau)
        self.assertAlmostEqual(phi, float(printed["friction_angle_deg"]), delta=PHI_TOL_DEG)
        self.assertAlmostEqual(c, float(printed["cohesion_kPa"]), delta=C_TOL_KPA)
        self.assertAlmostEqual(phi, 35.56, delta=PHI_TOL_DEG)
        self.assertAlmostEqual(c, 23.6, delta=0.05)  # table 4.2.1's rounded value
        self.assertGreater(r2, 0.98)

    @unittest.skipUnless(os.path.exists(C21), f"{C21} not available")
    def test_reproduces_table_C_2_1(self):
        sig, tau, printed, _ = mohr_coulomb.read_points(C21)
        phi, c, _ = mohr_coulomb.fit(sig, tau)
        self.assertAlmostEqual(phi, 38.23, delta=PHI_TOL_DEG)
        self.assertAlmostEqual(c, 0.8, delta=0.005)  # printed with one decimal

    @unittest.skipUnless(os.path.exists(C12), f"{C12} not available")
    def test_cli_prints_phi_and_c(self):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = mohr_coulomb.main([C12])
        self.assertEqual(rc, 0)
        out = buf.getvalue()
        self.assertIn("phi = 35.5641 deg", out)
        self.assertIn("c   = 23.6244 kPa", out)

    def test_exact_synthetic_line(self):
        phi0, c0 = 31.7, 12.5
        sig = [10.0, 25.0, 40.0, 80.0, 120.0]
        tau = [c0 + s * math.tan(math.radians(phi0)) for s in sig]
        phi, c, r2 = mohr_coulomb.fit(sig, tau)
        self.assertAlmostEqual(phi, phi0, places=9)
        self.assertAlmostEqual(c, c0, places=9)
        self.assertAlmostEqual(r2, 1.0, places=12)

    def test_bad_fit_inputs(self):
        with self.assertRaisesRegex(ValueError, "at least 2"):
            mohr_coulomb.fit([1.0], [2.0])
        with self.assertRaisesRegex(ValueError, "normal_stresses has 2"):
            mohr_coulomb.fit([1.0, 2.0], [1.0, 2.0, 3.0])
        with self.assertRaisesRegex(ValueError, "equal"):
            mohr_coulomb.fit([5.0, 5.0], [1.0, 2.0])


# Shifted, scaled 3-D quadratic with parameter ranges typical of the DEM calibration.
BOUNDS3 = {"kn": (1.0e4, 1.0e5), "mu": (0.1, 2.0), "bond": (1.0e3, 1.0e5)}
OPT3 = {"kn": 3.7e4, "mu": 0.7, "bond": 2.5e4}


def quad3(p):
    return (((p["kn"] - OPT3["kn"]) / 9.0e3) ** 2 + 3.0 * ((p["mu"] - OPT3["mu"]) / 0.19) ** 2
            + 0.5 * ((p["bond"] - OPT3["bond"]) / 9.9e3) ** 2 + 1.5)


def rosenbrock(p):
    return (1.0 - p["x"]) ** 2 + 100.0 * (p["y"] - p["x"] ** 2) ** 2


class Counted:
    """Objective wrapper that records every call."""

    def __init__(self, f):
        self.f, self.calls = f, []

    def __call__(self, p):
        self.calls.append(dict(p))
        v = self.f(p)
        return v, {"sim_time_s": 1.0, "echo_mu": p.get("mu", 0.0)}


class OptimizerTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def test_quadratic_3d_optimum(self):
        res = optimizer.minimize(quad3, BOUNDS3, None, self.path("q.jsonl"), max_evals=400, tol=1e-9)
        self.assertTrue(res.converged, res.message)
        for k, (lo, hi) in BOUNDS3.items():  # within 1e-4 of each parameter's range
            self.assertLess(abs(res.best_params[k] - OPT3[k]) / (hi - lo), 1e-4, k)
        self.assertLess(res.best_value - 1.5, 1e-7)

    def test_rosenbrock_inside_bounds(self):
        res = optimizer.minimize(rosenbrock, {"x": (-2.0, 2.0), "y": (-1.0, 3.0)}, {"x": -1.2, "y": 1.0},
                                 None, max_evals=1000, tol=1e-10)
        self.assertTrue(res.converged, res.message)
        self.assertAlmostEqual(res.best_params["x"], 1.0, delta=1e-3)
        self.assertAlmostEqual(res.best_params["y"], 1.0, delta=2e-3)
        self.assertLess(res.best_value, 1e-6)

    def test_optimum_on_bound_and_points_stay_inside(self):
        bounds = {"a": (0.0, 1.0), "b": (-1.0, 1.0)}
        f = Counted(lambda p: (p["a"] - 1.5) ** 2 + (p["b"] + 0.2) ** 2)  # a's optimum is outside -> a = 1
        res = optimizer.minimize(f, bounds, {"a": 0.9, "b": 0.0}, None, max_evals=300, tol=1e-9)
        for p in f.calls:
            for k, (lo, hi) in bounds.items():
                self.assertTrue(lo <= p[k] <= hi, (k, p[k]))
        self.assertAlmostEqual(res.best_params["a"], 1.0, delta=1e-4)
        self.assertAlmostEqual(res.best_params["b"], -0.2, delta=1e-4)

    def test_stop_and_resume_matches_uninterrupted_run(self):
        store = self.path("resume.jsonl")
        first = Counted(quad3)
        r1 = optimizer.minimize(first, BOUNDS3, OPT3 | {"kn": 8.0e4}, store, max_evals=15, tol=1e-6)
        self.assertFalse(r1.converged)
        self.assertEqual(len(first.calls), 15)
        with open(store) as fh:
            self.assertEqual(len(fh.readlines()), 15)

        second = Counted(quad3)
        r2 = optimizer.minimize(second, BOUNDS3, OPT3 | {"kn": 8.0e4}, store, max_evals=200, tol=1e-6)
        fresh = Counted(quad3)
        r3 = optimizer.minimize(fresh, BOUNDS3, OPT3 | {"kn": 8.0e4}, self.path("fresh.jsonl"),
                                max_evals=200, tol=1e-6)

        # (a) nothing stored was recomputed
        key = lambda p: optimizer._key(p, list(BOUNDS3))  # noqa: E731
        first_keys = {key(p) for p in first.calls}
        self.assertFalse(first_keys & {key(p) for p in second.calls})
        self.assertEqual(len(first.calls) + len(second.calls), len(fresh.calls))
        self.assertEqual(r2.new_evaluations, len(second.calls))
        self.assertEqual(sum(h["cached"] for h in r2.history), 15)
        with open(store) as fh:
            lines = [json.loads(ln) for ln in fh]
        self.assertEqual(len(lines), len(fresh.calls))
        self.assertEqual(len({key(rec["params"]) for rec in lines}), len(lines))
        self.assertEqual(lines[0]["extras"]["sim_time_s"], 1.0)
        # (b) same answer (and same search path) as one uninterrupted run
        self.assertEqual(r2.best_params, r3.best_params)
        self.assertEqual(r2.best_value, r3.best_value)
        self.assertEqual(r2.evaluations, r3.evaluations)
        self.assertEqual([h["params"] for h in r2.history], [h["params"] for h in r3.history])
        self.assertTrue(r3.converged, r3.message)  # 138 points: converges well inside max_evals=200
        self.assertEqual(r2.converged, r3.converged)
        self.assertLess(abs(r2.best_params["mu"] - OPT3["mu"]), 1e-4)
        # a third run on the finished store recomputes nothing
        third = Counted(quad3)
        r4 = optimizer.minimize(third, BOUNDS3, OPT3 | {"kn": 8.0e4}, store, max_evals=200, tol=1e-6)
        self.assertEqual(third.calls, [])
        self.assertEqual(r4.best_params, r3.best_params)

    def test_partial_last_line_is_dropped(self):
        store = self.path("killed.jsonl")
        optimizer.minimize(quad3, BOUNDS3, None, store, max_evals=6, tol=1e-9)
        with open(store, "a") as fh:
            fh.write('{"params": {"kn": 5')  # run killed mid-write
        f = Counted(quad3)
        res = optimizer.minimize(f, BOUNDS3, None, store, max_evals=10, tol=1e-9)
        self.assertEqual(len(f.calls), 4)
        self.assertEqual(res.evaluations, 10)
        with open(store) as fh:
            self.assertEqual(len([json.loads(ln) for ln in fh]), 10)

    def test_bad_inputs_name_the_key(self):
        f = lambda p: 0.0  # noqa: E731
        cases = [
            ({"kn": (2.0, 1.0), "mu": (0.0, 1.0)}, None, "kn.*inverted"),
            ({"kn": (1.0, 2.0), "mu": (0.0, 1.0)}, {"kn": 1.5, "mu": 1.2}, r"x0\['mu'\].*outside"),
            ({"kn": (1.0, 2.0)}, {"kn": 1.5, "mu": 0.5}, "'mu'.*no bound"),
            ({"kn": (1.0, 2.0), "mu": (0.0, 1.0)}, {"kn": 1.5}, "missing parameter 'mu'"),
            ({"kn": (1.0, float("inf"))}, None, "kn.*finite"),
            ({"kn": (1.0, 1.0)}, None, "kn.*empty"),
            ({}, None, "non-empty"),
        ]
        for bounds, x0, pattern in cases:
            with self.subTest(pattern=pattern):
                with self.assertRaisesRegex(ValueError, pattern):
                    optimizer.minimize(f, bounds, x0, None, max_evals=10, tol=1e-6)

    def test_non_finite_objective_raises_and_is_not_stored(self):
        store = self.path("nan.jsonl")
        calls = []

        def f(p):
            calls.append(p)
            return float("nan") if len(calls) == 3 else p["kn"]
        with self.assertRaisesRegex(ValueError, "non-finite.*'kn'"):
            optimizer.minimize(f, {"kn": (1.0, 2.0), "mu": (0.0, 1.0)}, None, store, max_evals=50, tol=1e-6)
        with open(store) as fh:
            self.assertEqual(len(fh.readlines()), 2)

    def test_store_with_other_parameters_is_refused(self):
        store = self.path("other.jsonl")
        optimizer.minimize(lambda p: p["a"], {"a": (0.0, 1.0)}, None, store, max_evals=3, tol=1e-6)
        with self.assertRaisesRegex(ValueError, "different parameter set"):
            optimizer.minimize(lambda p: p["b"], {"b": (0.0, 1.0)}, None, store, max_evals=3, tol=1e-6)


class TargetsTest(unittest.TestCase):
    def test_check_targets_names_unreachable_target(self):
        targets.check_targets({"phi": 35.56, "c": 23.6}, {"phi": (20.0, 45.0), "c": (0.0, 50.0)})
        with self.assertRaisesRegex(ValueError, "target 'c' = 23.6 is outside the reachable range"):
            targets.check_targets({"phi": 35.56, "c": 23.6}, {"phi": (20.0, 45.0), "c": (0.0, 10.0)})
        with self.assertRaisesRegex(ValueError, "'stiffness' has no reachable range"):
            targets.check_targets({"stiffness": 1.12e6}, {})

    def test_report_unmet_names_missed_target(self):
        tg = {"phi": 35.56, "c": 23.625, "k": 1.12e6}
        lines = targets.report_unmet({"phi": 35.58, "c": 21.0, "k": 1.15e6}, tg,
                                     {"phi": 0.1, "c": 0.5, "k": "5%"})
        self.assertEqual(lines[0], "1 OF 3 TARGETS MISSED: c")
        self.assertNotIn("ALL", lines[0])
        miss = [ln for ln in lines if ln.startswith("MISSED")]
        self.assertEqual(len(miss), 1)
        self.assertIn("MISSED c: got 21, target 23.625, off by -2.625", miss[0])
        self.assertTrue(any(ln.startswith("met k") for ln in lines))

    def test_report_unmet_missing_or_nan_result_is_a_miss(self):
        lines = targets.report_unmet({"phi": float("nan")}, {"phi": 35.56, "c": 23.6}, {"phi": 1.0, "c": 1.0})
        self.assertEqual(lines[0], "2 OF 2 TARGETS MISSED: phi, c")
        lines = targets.report_unmet({"phi": 35.56}, {"phi": 35.56}, {"phi": 0.01})
        self.assertEqual(lines[0], "ALL 1 TARGETS MET")

    @unittest.skipUnless(os.path.exists(C12), "thesis data not available")
    def test_thesis_targets(self):
        t = targets.thesis_targets(DATA_DIR)
        self.assertEqual(t, {"soil_friction_angle_deg": 35.56, "soil_cohesion_kPa": 23.625,
                             "soil_steel_friction_angle_deg": 38.23, "soil_steel_adhesion_kPa": 0.8,
                             "assembly_stiffness_N_per_m": 1.12e6})


if __name__ == "__main__":
    unittest.main()
