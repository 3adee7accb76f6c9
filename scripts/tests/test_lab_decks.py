#!/usr/bin/python3
"""The lab-test decks in inputs/lab/ are what scripts/lab/lab_decks.py writes, and its post-processing
(shear_analysis.py, compression.py) gets known answers from synthetic curves."""
import math
import os
import sys
import tempfile
import unittest

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts", "lab"))

import compression  # noqa: E402
import lab_decks  # noqa: E402
import lab_runs  # noqa: E402
import shear_analysis  # noqa: E402


class LabRunCommand(unittest.TestCase):
    """lab_runs.command: a lone lab test runs on all the cores under mpiexec (same bits: lab_shared_sample_ci)."""

    def test_one_rank_runs_dem_itself(self):
        argv, env = lab_runs.command("/x/dem", 1)
        self.assertEqual(argv, ["/x/dem", "run", "deck.toml", "--output", "run.h5"])
        self.assertIsNone(env)

    def test_several_ranks_run_under_mpiexec_and_yield_while_waiting(self):
        old = os.environ.pop("MPIEXEC", None)
        try:
            argv, env = lab_runs.command("/x/dem", 2)
            self.assertEqual(argv, ["mpiexec", "-n", "2", "--oversubscribe", "/x/dem", "run", "deck.toml", "--output",
                                    "run.h5"])
            self.assertEqual(env["OMPI_MCA_mpi_yield_when_idle"], "1")
            if os.geteuid() == 0:
                self.assertEqual(env["OMPI_ALLOW_RUN_AS_ROOT"], "1")
            os.environ["MPIEXEC"] = "/opt/mpi/bin/mpirun"
            self.assertEqual(lab_runs.command("/x/dem", 3)[0][:3], ["/opt/mpi/bin/mpirun", "-n", "3"])
        finally:
            os.environ.pop("MPIEXEC", None)
            if old is not None:
                os.environ["MPIEXEC"] = old

    def test_a_dem_path_is_made_absolute_since_cases_run_in_their_folders(self):
        old = os.environ.pop("DEM_EXE", None)
        try:
            self.assertEqual(lab_runs.find_dem("build/dem"), os.path.join(os.getcwd(), "build", "dem"))
            self.assertEqual(lab_runs.find_dem("/x/dem"), "/x/dem")
            self.assertEqual(lab_runs.find_dem("dem"), "dem")  # a bare name: looked up on PATH
            os.environ["DEM_EXE"] = "bin/dem"
            self.assertEqual(lab_runs.find_dem(), os.path.join(os.getcwd(), "bin", "dem"))
        finally:
            os.environ.pop("DEM_EXE", None)
            if old is not None:
                os.environ["DEM_EXE"] = old


class CheckedInDecks(unittest.TestCase):
    def test_inputs_lab_match_the_generator(self):
        with tempfile.TemporaryDirectory() as tmp:
            names = lab_decks.write_all(tmp)
            for n in names:
                with open(os.path.join(tmp, n)) as a, open(os.path.join(ROOT, "inputs", "lab", n)) as b:
                    self.assertEqual(a.read(), b.read(), f"inputs/lab/{n} differs from lab_decks.py: regenerate it")

    def test_fill_count_is_the_solid_volume(self):
        # <r^3> of radii uniform in [a, b] is (b^4 - a^4) / (4 (b - a)); for 10-15 mm: 2031.25 mm^3
        n = lab_decks.fill_count(1.0, 0.5, 0.010, 0.015)
        self.assertEqual(n, round(0.5 / (4.0 / 3.0 * math.pi * 2031.25e-9)))

    def test_shear_box_has_no_opening_along_the_shear(self):
        # the rims reach farther than the displacement: bottom.rim ends at x = 0, top.rim starts at x = L
        deck = lab_decks.shear_box(displacement=0.045)
        import tomllib
        walls = {w["name"]: np.array(w["vertices"]) for w in tomllib.loads(deck)["wall"]}
        self.assertGreater(-walls["bottom.rim"][:, 0].min(), 0.045)
        self.assertGreater(walls["top.rim"][:, 0].max() - 0.6, 0.045)
        self.assertAlmostEqual(walls["bottom.rim"][:, 2].max(), walls["top.xmin"][:, 2].min())


class EndAfterPeak(unittest.TestCase):
    def test_split_shear_is_shear_box_with_the_friction_set_by_the_stages(self):
        import tomllib
        sys.path.insert(0, os.path.join(ROOT, "scripts", "subsoiler"))
        import series
        params = dict(friction=0.9, prep_friction=0.1, bond_strength=177e3)
        kw = dict(normal_stress=55.05e3, params=params, speed=0.02, displacement=0.09, seed=12, end_drop=0.15)
        single = tomllib.loads(lab_decks.shear_box(**kw))
        sample, test = lab_decks.shear_split(**kw)
        with tempfile.TemporaryDirectory() as tmp:
            with open(os.path.join(tmp, "sample.toml"), "w") as fh:
                fh.write(sample)
            merged = series.merge_includes(tomllib.loads(test("sample.toml")), tmp)
        prep = tomllib.loads(sample)
        self.assertNotIn("bonds", prep)  # the preparation has no bonds and ends with stage consolidate
        self.assertEqual([s["name"] for s in prep["stage"]], ["settle", "consolidate"])
        self.assertEqual(prep["material"][0]["friction"], 0.1)  # the preparation friction, used by those stages
        for s in merged["stage"][2:]:  # bond and shear: the balls' own friction
            self.assertEqual(s.pop("ball_friction"), 0.9)
        merged["material"][0]["friction"] = 0.9
        self.assertEqual(merged, single)
        with self.assertRaises(TypeError):
            lab_decks.shear_split(normal_stres=1.0)

    def test_shear_box_ends_after_its_peak_only_when_asked(self):
        import tomllib
        plain = tomllib.loads(lab_decks.shear_box())
        self.assertNotIn("end_after_peak", plain["stage"][-1])
        deck = tomllib.loads(lab_decks.shear_box(end_drop=0.15, end_after=0.01, speed=0.02))
        rule = deck["stage"][-1]["end_after_peak"]
        self.assertEqual(deck["stage"][-1]["name"], "shear")
        # The moving bottom half, every one of its walls and nothing else: shear_analysis.py's tau_bottom.
        bottom = sorted(w["name"] for w in deck["wall"] if w["name"].startswith("bottom."))
        self.assertEqual(sorted(rule["walls"]), bottom)
        self.assertEqual(len(bottom), 6)
        self.assertEqual(rule["component"], "x")
        self.assertEqual(rule["drop"], 0.15)
        self.assertAlmostEqual(rule["after"], 0.5)  # 10 mm at 20 mm/s
        # The soil/metal box: the steel plate alone.
        metal = tomllib.loads(lab_decks.shear_box(steel_bottom=1.5, end_drop=0.15))
        self.assertEqual(metal["stage"][-1]["end_after_peak"]["walls"], ["bottom.floor"])


class RestRatio(unittest.TestCase):
    def test_consolidation_and_bond_stage_end_at_rest_only_when_asked(self):
        import tomllib
        rests = lambda deck: {st["name"]: st.get("end_at_rest") for st in tomllib.loads(deck)["stage"]}
        self.assertEqual(set(rests(lab_decks.shear_box()).values()), {None})  # earlier decks and stores unchanged
        got = rests(lab_decks.shear_box(rest_ratio=1e-4, end_drop=0.15))
        rule = dict(kinetic_ratio=1e-4, servo_tolerance=lab_decks.REST_SERVO_TOLERANCE, hold=lab_decks.REST_HOLD)
        self.assertEqual(got, dict(settle=None, consolidate=None, bond=rule, shear=None))
        # The bond stage alone: the samples (their preparation, their bed files) are those without the rule.
        plain, plain_test = lab_decks.shear_split()
        sample, test = lab_decks.shear_split(rest_ratio=1e-4)
        self.assertEqual(plain, sample)
        self.assertIn("[stage.end_at_rest]", test("sample.toml"))
        self.assertNotIn("end_at_rest", plain_test("sample.toml"))
        metal, metal_test = lab_decks.shear_split(steel_bottom=1.5, rest_ratio=1e-4)
        self.assertEqual(metal, lab_decks.shear_split(steel_bottom=1.5)[0])
        self.assertIn("[stage.end_at_rest]", metal_test("sample.toml"))

    def test_dem_accepts_the_deck(self):
        dem = os.environ.get("DEM_EXE") or os.path.join(ROOT, "build", "dem")
        if not os.path.exists(dem):
            self.skipTest("no dem built")
        import subprocess
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "shear.toml")
            with open(path, "w") as fh:
                fh.write(lab_decks.shear_box(rest_ratio=1e-4, end_drop=0.15, steel_bottom=None))
            r = subprocess.run([dem, "check", path], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)


class SoilMetalSample(unittest.TestCase):
    def test_the_sample_does_not_depend_on_the_steel_and_the_test_sets_it(self):
        import tomllib
        sys.path.insert(0, os.path.join(ROOT, "scripts", "subsoiler"))
        import series
        params = dict(friction=0.7, prep_friction=0.1, bond_strength=200e3)
        kw = dict(normal_stress=27.5e3, params=params, speed=0.04, displacement=0.09, seed=12, end_drop=0.15,
                  steel_friction_rule="wall")
        sample, test = lab_decks.shear_split(steel_bottom=1.5, **kw)
        other, _ = lab_decks.shear_split(steel_bottom=3.0, **kw)
        self.assertEqual(sample, other)  # one prepared sample for every steel friction
        prep = tomllib.loads(sample)
        plate = next(w for w in prep["wall"] if w["name"] == "bottom.floor")
        self.assertEqual(plate["friction"], 0.1)  # the preparation friction, as the balls'
        self.assertEqual(plate["friction_rule"], "wall")
        self.assertNotIn("wall_friction", prep["stage"][0])
        with tempfile.TemporaryDirectory() as tmp:
            with open(os.path.join(tmp, "sample.toml"), "w") as fh:
                fh.write(sample)
            merged = series.merge_includes(tomllib.loads(test("sample.toml")), tmp)
        for st in merged["stage"][2:]:  # bond and shear: the steel's own friction on the plate
            self.assertEqual(st["wall_friction"], [{"wall": "bottom.floor", "friction": 1.5}])
        # The single deck with steel_prep_friction is the same test; without it the plate has the steel's friction
        # throughout, as the soil/metal decks of the stored calibrations.
        single = tomllib.loads(lab_decks.shear_box(steel_bottom=1.5, steel_prep_friction=True, **kw))
        for st in merged["stage"][2:]:
            st.pop("ball_friction")
        merged["material"][0]["friction"] = 0.7
        self.assertEqual(merged, single)
        old = tomllib.loads(lab_decks.shear_box(steel_bottom=1.5, **kw))
        self.assertEqual(next(w for w in old["wall"] if w["name"] == "bottom.floor")["friction"], 1.5)
        self.assertTrue(all("wall_friction" not in st for st in old["stage"]))


class PiLid(unittest.TestCase):
    def test_the_lid_is_pi_only_when_asked_and_the_sample_holds_it(self):
        import tomllib
        lid = lambda deck: next(w for w in tomllib.loads(deck)["wall"] if w["name"] == "lid")["servo"]
        self.assertNotIn("integral_time", lid(lab_decks.shear_box()))  # earlier decks and their stores unchanged
        self.assertEqual(lid(lab_decks.shear_box(servo_integral=0.02))["integral_time"], 0.02)
        self.assertEqual(lid(lab_decks.shear_box(steel_bottom=1.5, servo_integral=0.02))["integral_time"], 0.02)
        # The lid consolidates the sample, so a PI sample is another preparation (another bed file).
        plain, _ = lab_decks.shear_split()
        pi, _ = lab_decks.shear_split(servo_integral=0.02)
        self.assertNotEqual(plain, pi)
        self.assertEqual(lid(pi)["integral_time"], 0.02)


class Analysis(unittest.TestCase):
    def test_inertial_number(self):
        # I = (v / H) d sqrt(rho / p): 0.02 m/s over 0.2 m, d = 25 mm, rho 2960, p 27.5 kPa
        self.assertAlmostEqual(shear_analysis.inertial_number(0.02, 0.2, 0.025, 2960.0, 27.5e3),
                               0.1 * 0.025 * math.sqrt(2960.0 / 27.5e3), places=12)

    def test_peak_and_residual_of_a_known_curve(self):
        d = np.linspace(0.0, 0.05, 2001)
        tau = np.where(d < 0.01, 30e3 * d / 0.01, 30e3 - 10e3 * np.minimum(1.0, (d - 0.01) / 0.01))
        run = dict(displacement=d, tau_top=tau, sigma=np.full_like(d, 50e3), target=50e3, speed=0.02, height=0.2,
                   diameter=0.025, density=2960.0)
        s = shear_analysis.summary(run, window=0.0005)
        self.assertAlmostEqual(s["peak"], 30e3, delta=300.0)  # the smoothing window rounds the corner a little
        self.assertAlmostEqual(s["peak_displacement"], 0.01, delta=0.0005)
        self.assertAlmostEqual(s["residual"], 20e3, delta=1.0)
        self.assertAlmostEqual(s["phi_residual"], math.degrees(math.atan(0.4)), places=3)

    def test_loading_slopes_of_a_known_loop(self):
        # four triangle cycles; loading branches F = k u with k = 2e6 N/m after a plastic offset of 1 mm per cycle
        t = np.linspace(0.0, 8.0, 8001)
        phase = (t / 2.0) % 1.0
        target = 50e3 * (1.0 - np.abs(1.0 - 2.0 * phase))
        cycle = np.floor(t / 2.0)
        u = 1e-3 * cycle + np.where(phase < 0.5, target / 2e6, 50e3 / 2e6 - (50e3 - target) / 4e6)
        slopes, _ = compression.loading_slopes({"wall.lid.fz": target, "wall.lid.servo_offset": u,
                                                "wall.lid.servo_target": target, "time": t})
        self.assertEqual(len(slopes), 4)
        for k in slopes:
            self.assertAlmostEqual(k / 2e6, 1.0, places=6)


if __name__ == "__main__":
    unittest.main()
