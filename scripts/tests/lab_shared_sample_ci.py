#!/usr/bin/python3
"""CI: a direct shear test run from a shared, prepared sample is the test of the single deck.

ctest entry py_lab_shared_sample runs this file with DEM_EXE set to the built `dem` (not named test_*.py, so the
py_calibration discovery, which has no dem, does not pick it up). Without DEM_EXE it fails.

A small bonded box (150 mm, radii 6-9 mm, 10 kPa, ball friction 0.5 prepared at 0.1) is run three ways:
  single  lab_decks.shear_box: one deck, the material's friction 0.5 from the bond stage on;
  first   lab_decks.shear_split: the sample fragment (settle + consolidate at the preparation friction, with a
          [bed] after consolidate) and the test deck (bonds, bond and shear stages at ball_friction 0.5). No bed
          file exists yet: this run prepares the sample and saves it;
  second  the same split decks again: it starts from the saved sample.
The three must give the same shear curves bit for bit (the wall forces of every output row of the shear stage),
so the calibration's shared samples ([tests] shear_shared_samples) change the cost of a shear point, not its
result. This fails if the bed were not used, if the split deck set the friction differently from the single
deck, or if the bed did not carry the state of the sample exactly.

The soil/metal box (the top half over a steel plate of friction 0.8, prepared on the plate at 0.1,
[[stage.wall_friction]]) is run the same three ways: its split test must be its single deck's bit for bit too.

The single deck runs once more on 2 MPI ranks the way the calibration runs a lone test (lab_runs.run_case with
ranks=2, under mpiexec): every column of its whole time series must equal the one-rank run's, bit for bit. Before
the energies took ghost copies back to the force time (energy.cpp), the contacts' strain energy differed on the
rows where a time-step estimate had refreshed the ghosts (233 of 497 rows, by up to 4e-4 J).
"""
import os
import subprocess
import sys
import tempfile
import unittest

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "lab"))

import lab_decks  # noqa: E402
import lab_runs  # noqa: E402

PARAMS = dict(radius_min=0.006, radius_max=0.009, density=2650.0, kn=1.0e5, ks=1.0e5, friction=0.5, bonded=True,
              viscous=0.3, prep_friction=0.1, skin_fraction=0.1, bond_strength=5e3)
BOX = dict(L=0.15, W=0.15, h=0.04, normal_stress=10e3, speed=0.02, displacement=0.02, params=PARAMS,
           solid_fraction=0.58, seed=3, settle=0.35, consolidate=0.25, bond_time=0.05, every=50, end_drop=0.15,
           end_after=0.005)


def run(folder, text):
    dem = os.environ.get("DEM_EXE")
    if not dem:
        raise RuntimeError("DEM_EXE is not set: run this through ctest (entry py_lab_shared_sample)")
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "deck.toml"), "w") as fh:
        fh.write(text)
    log = subprocess.run([dem, "run", "deck.toml", "--output", "run.h5"], cwd=folder, check=True,
                         capture_output=True, text=True).stdout
    with h5py.File(os.path.join(folder, "run.h5"), "r") as f:
        ts = f["/timeseries"]
        t = ts["time"][()]
        sel = t > BOX["settle"] + BOX["consolidate"]  # the bond and shear stages: what a run from the bed writes
        cols = {k: ts[k][()][sel] for k in ts if k.startswith("wall.")}
    return log, t[sel], cols


class SharedSample(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        root = cls.tmp.name
        cls.single = run(os.path.join(root, "single"), lab_decks.shear_box(**BOX))
        sample, test = lab_decks.shear_split(**BOX)
        with open(os.path.join(root, "sample.toml"), "w") as fh:
            fh.write(sample + '\n[bed]\nfile = "../sample.bed"\nafter_stage = "consolidate"\n')
        cls.first = run(os.path.join(root, "first"), test("../sample.toml"))
        cls.bed_written = os.path.exists(os.path.join(root, "sample.bed"))
        cls.second = run(os.path.join(root, "second"), test("../sample.toml"))
        metal = dict(BOX, steel_bottom=0.8, steel_friction_rule="wall")
        cls.metal_single = run(os.path.join(root, "metal_single"), lab_decks.shear_box(steel_prep_friction=True, **metal))
        sample, test = lab_decks.shear_split(**metal)
        with open(os.path.join(root, "metal_sample.toml"), "w") as fh:
            fh.write(sample + '\n[bed]\nfile = "../metal_sample.bed"\nafter_stage = "consolidate"\n')
        cls.metal_first = run(os.path.join(root, "metal_first"), test("../metal_sample.toml"))
        cls.metal_second = run(os.path.join(root, "metal_second"), test("../metal_sample.toml"))
        cls.two_ranks = os.path.join(root, "two_ranks")
        lab_runs.run_case(os.environ["DEM_EXE"], cls.two_ranks, lab_decks.shear_box(**BOX), ranks=2)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_the_first_run_prepares_the_sample_and_the_second_starts_from_it(self):
        self.assertTrue(self.bed_written)
        self.assertIn("bed saved to", self.first[0])
        self.assertIn("starting from the prepared bed", self.second[0])
        self.assertNotIn("starting from the prepared bed", self.first[0])

    def test_the_shear_curves_are_the_single_decks_bit_for_bit(self):
        _, t0, c0 = self.single
        self.assertGreater(len(t0), 50)
        self.assertGreater(np.abs(c0["wall.top.xmax.fx"]).max(), 1.0)  # the box really sheared
        for name, (_, t, c) in (("first", self.first), ("second", self.second)):
            np.testing.assert_array_equal(t, t0, err_msg=name)
            self.assertEqual(sorted(c), sorted(c0))
            for k in c0:
                np.testing.assert_array_equal(c[k], c0[k], err_msg=f"{name}: {k}")

    def test_the_soil_metal_curves_are_the_single_decks_bit_for_bit(self):
        self.assertIn("bed saved to", self.metal_first[0])
        self.assertIn("starting from the prepared bed", self.metal_second[0])
        _, t0, c0 = self.metal_single
        self.assertGreater(len(t0), 20)
        self.assertGreater(np.abs(c0["wall.bottom.floor.fx"]).max(), 1.0)  # the plate really pulled
        for name, (_, t, c) in (("first", self.metal_first), ("second", self.metal_second)):
            np.testing.assert_array_equal(t, t0, err_msg=name)
            for k in c0:
                np.testing.assert_array_equal(c[k], c0[k], err_msg=f"metal {name}: {k}")

    def test_two_ranks_write_the_one_rank_series_bit_for_bit(self):
        with open(os.path.join(self.two_ranks, "run.log")) as fh:
            self.assertIn("on 2 ranks", fh.read())
        with h5py.File(os.path.join(self.tmp.name, "single", "run.h5"), "r") as f1, \
                h5py.File(os.path.join(self.two_ranks, "run.h5"), "r") as f2:
            one, two = f1["/timeseries"], f2["/timeseries"]
            self.assertEqual(sorted(one), sorted(two))
            self.assertIn("energy.strain_contacts", one)
            self.assertGreater(len(one["time"]), 400)
            for k in one:
                np.testing.assert_array_equal(two[k][()], one[k][()], err_msg=k)


if __name__ == "__main__":
    unittest.main(verbosity=2)
