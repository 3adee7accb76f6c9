"""Tests of scripts/subsoiler/disturbance.py on synthetic particle-snapshot files (the layout of
src/parallel/particle_snapshots.hpp, written here with h5py).

The bed is a simple cubic lattice of balls (radius 10 mm, spacing 20 mm) bonded to its 6 neighbours. The final state
breaks every bond of the balls in a rectangular trench along x, so the loosened cross-section is the trench's
width x depth, which the 46-pin meter (pins 20 mm apart, on the lattice's columns) and eq. D.2.1 must return within
one pin interval times the depth; clods of known sizes are left bonded inside the trench.
Run: /usr/bin/python3 -m unittest discover -s scripts/tests -v   (needs Debian's numpy, h5py, matplotlib)
"""
import json
import math
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "subsoiler"))

try:
    import h5py
    import numpy as np
    HAVE_NUMPY = True
except ImportError:  # the pyenv python3 lacks them; /usr/bin/python3 has both
    HAVE_NUMPY = False

if HAVE_NUMPY:
    import disturbance  # noqa: E402

R = 0.01          # m, ball radius
S = 2 * R         # m, lattice spacing
NX, NY, NZ = 10, 60, 10   # x 0..0.2, y 0..1.2, z 0..0.2 m
TINE_Y = 0.60
DENSITY = 2650.0


def lattice():
    ix, iy, iz = np.meshgrid(np.arange(NX), np.arange(NY), np.arange(NZ), indexing="ij")
    idx = np.stack([ix.ravel(), iy.ravel(), iz.ravel()], axis=1)
    pos = (idx + 0.5) * S
    gid = np.arange(len(pos), dtype=np.uint64) * 3 + 7  # not 0..N-1: rows and gids differ
    return idx, pos, gid


def neighbour_bonds(idx):
    """(row, row) pairs of the 6-neighbour lattice bonds."""
    flat = lambda i: (i[:, 0] * NY + i[:, 1]) * NZ + i[:, 2]
    pairs = []
    for axis in range(3):
        step = np.zeros(3, int)
        step[axis] = 1
        ok = idx[:, axis] + 1 < (NX, NY, NZ)[axis]
        pairs.append(np.stack([flat(idx[ok]), flat(idx[ok] + step)], axis=1))
    return np.concatenate(pairs)


def write_file(path, snaps, deck_text):
    """snaps: list of dicts gid, position, bonds (gid pairs), time, step, label, stage."""
    with h5py.File(path, "w") as f:
        f.attrs["format"] = np.bytes_("subsoil-dem particles 1")
        f.create_dataset("run/deck", data=np.bytes_(deck_text))
        g0 = f.create_group("snapshots")
        for k, s in enumerate(snaps):
            g = g0.create_group(f"{k:06d}")
            g.attrs["time"] = float(s["time"])
            g.attrs["step"] = np.int64(s["step"])
            g.attrs["label"] = np.bytes_(s["label"])
            g.attrs["stage"] = np.bytes_(s["stage"])
            n = len(s["gid"])
            g["gid"] = s["gid"].astype(np.uint64)
            g["position"] = s["position"]
            g["velocity"] = np.zeros((n, 3))
            g["spin"] = np.zeros((n, 3))
            g["radius"] = np.full(n, R)
            g["mass"] = np.full(n, DENSITY * 4.0 / 3.0 * math.pi * R ** 3)
            b = np.asarray(s["bonds"], dtype=np.uint64).reshape(-1, 2)
            g["bonds"] = b
            g["bond_normal_force"] = np.zeros(len(b))
            g["contact_bonds"] = np.zeros((0, 2), dtype=np.uint64)


@unittest.skipUnless(HAVE_NUMPY, "needs numpy and h5py (/usr/bin/python3)")
class TrapeziumTest(unittest.TestCase):
    def test_eq_D_2_1(self):
        # A = h/2 (y0 + 2 y1 + ... + 2 y(n-1) + yn)
        self.assertAlmostEqual(disturbance.trapezium_area(0.02, [1.0, 2.0, 3.0, 4.0]), 0.01 * (1 + 4 + 6 + 4))
        self.assertEqual(disturbance.trapezium_area(0.02, [5.0]), 0.0)

    def test_pins_centred_on_the_tine(self):
        y = disturbance.pin_positions(0.5)
        self.assertEqual(len(y), 46)
        self.assertAlmostEqual(y.mean(), 0.5)
        self.assertAlmostEqual(y[-1] - y[0], 0.9)

    def test_components(self):
        edges = np.array([[0, 1], [2, 3], [3, 4], [6, 5], [1, 7]])
        lab = disturbance.components(8, edges)
        self.assertEqual(list(lab), [0, 0, 2, 2, 2, 5, 5, 0])

    def test_components_of_a_long_chain_in_shuffled_order(self):
        n = 5000
        order = np.random.default_rng(3).permutation(n)
        edges = np.stack([order[:-1], order[1:]], axis=1)
        self.assertTrue((disturbance.components(n, edges) == 0).all())

    def test_pin_on_a_ball(self):
        pos = np.array([[0.0, 0.0, 1.0]])
        rad = np.array([0.1])
        # On the axis: the top; 0.05 off with a 0.02 rod: gap 0.03, height 1 + sqrt(0.01 - 0.0009); beyond: floor.
        h = disturbance.pin_heights(pos, rad, 0.0, [0.0, 0.05, 0.2], 0.02, -5.0)
        self.assertAlmostEqual(h[0], 1.1)
        self.assertAlmostEqual(h[1], 1.0 + math.sqrt(0.01 - 0.0009))
        self.assertEqual(h[2], -5.0)


@unittest.skipUnless(HAVE_NUMPY, "needs numpy and h5py (/usr/bin/python3)")
class TrenchTest(unittest.TestCase):
    CLODS = (3, 5, 8)

    def build(self, half_width, depth, clods=True):
        idx, pos, gid = lattice()
        rows = neighbour_bonds(idx)
        ref_bonds = gid[rows]
        in_trench = (np.abs(pos[:, 1] - TINE_Y) < half_width) & (pos[:, 2] > NZ * S - depth)
        keep = ~(in_trench[rows[:, 0]] | in_trench[rows[:, 1]])
        # Clods: runs along x in the top layer of three trench columns, bonded among themselves only.
        clod_rows, expected = [], []
        if clods:
            cols = np.unique(idx[in_trench & (idx[:, 2] == NZ - 1), 1])
            for size, col in zip(self.CLODS, cols[[1, 4, 8]]):
                members = np.nonzero(in_trench & (idx[:, 2] == NZ - 1) & (idx[:, 1] == col) & (idx[:, 0] < size))[0]
                self.assertEqual(len(members), size)
                clod_rows.append(np.stack([members[:-1], members[1:]], axis=1))
                expected.append(size)
        fin_rows = np.concatenate([rows[keep]] + clod_rows)
        # The loose balls are thrown up and sideways (out of the section), so no pin can rest on them either.
        fin_pos = pos.copy()
        fin_pos[in_trench, 2] += 1.0
        deck = f'[tine]\ny = {TINE_Y}\nstart_stage = "tine"\n'
        snaps = [
            dict(gid=gid, position=pos, bonds=np.zeros((0, 2)), time=0.0, step=0, label="stage_start", stage="settle"),
            dict(gid=gid, position=pos, bonds=ref_bonds, time=0.1, step=100, label="stage_start", stage="tine"),
            dict(gid=gid, position=pos, bonds=ref_bonds, time=0.2, step=200, label="periodic", stage="tine"),
            dict(gid=gid, position=fin_pos, bonds=gid[fin_rows], time=0.3, step=300, label="stage_end", stage="tine"),
        ]
        return snaps, deck, in_trench, sorted(expected, reverse=True)

    def run_case(self, half_width, depth, clods=True, tine_y=None):
        snaps, deck, in_trench, expected = self.build(half_width, depth, clods)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "snap.h5")
            write_file(path, snaps, deck)
            summary, profile, found = disturbance.analyse(path, os.path.join(tmp, "out"), tine_y=tine_y, plots=False)
            with open(os.path.join(tmp, "out", "disturbance.json")) as fh:
                self.assertEqual(json.load(fh)["loosened_area_mm2"], summary["loosened_area_mm2"])
        return summary, profile, found, in_trench, expected

    def test_trench_on_the_pins_gives_its_area(self):
        # |y - 0.6| < 0.14 holds the columns 0.47 ... 0.73 (14 columns, 0.28 m); z > 0.1 the top 5 layers (0.10 m).
        summary, profile, found, in_trench, expected = self.run_case(0.14, 0.10)
        self.assertEqual(summary["reference"]["snapshot"], "000001")  # stage_start of [tine] start_stage
        self.assertEqual(summary["final"]["snapshot"], "000003")
        width, depth = 14 * S, 5 * S
        self.assertAlmostEqual(summary["loosened_area_mm2"], width * depth * 1e6, delta=1e-6)
        self.assertAlmostEqual(summary["loosened_area_std_mm2"], 0.0, delta=1e-6)
        for line in profile["lines"]:
            inside = np.abs(profile["pins_y"] - TINE_Y) < 0.14
            np.testing.assert_allclose(line["depth"][inside], depth, atol=1e-12)
            np.testing.assert_allclose(line["depth"][~inside], 0.0, atol=1e-12)
        self.assertEqual(summary["bed_balls_final"], NX * NY * NZ - int(in_trench.sum()))

    def test_trench_off_the_pins_is_within_the_pin_discretisation(self):
        # |y - 0.6| < 0.125 holds columns 0.49 ... 0.71 (12 columns, 0.24 m), depth 0.06 m; the pins, centred on
        # y = 0.61, stand between columns (0.48, 0.50, ...), so the meter sees the trench's edges only to a pin interval.
        summary, _, _, _, _ = self.run_case(0.125, 0.06, clods=False, tine_y=0.61)
        width, depth = 12 * S, 3 * S
        self.assertLessEqual(abs(summary["loosened_area_mm2"] - width * depth * 1e6), disturbance.PIN_SPACING * depth * 1e6 * (1 + 1e-9))
        self.assertGreater(summary["loosened_area_mm2"], 0.0)

    def test_clods_of_known_sizes_are_found(self):
        summary, _, found, in_trench, expected = self.run_case(0.14, 0.10)
        self.assertEqual([c["balls"] for c in found], expected)
        self.assertEqual(summary["free_balls"], int(in_trench.sum()) - sum(expected))
        v1 = 4.0 / 3.0 * math.pi * R ** 3
        for c in found:
            self.assertAlmostEqual(c["mass_kg"], c["balls"] * DENSITY * v1)
            self.assertAlmostEqual(c["equivalent_diameter_m"], (6.0 * c["balls"] * v1 / math.pi) ** (1.0 / 3.0))
        self.assertEqual(summary["bonds_broken"], summary["bonds_reference"] - summary["bonds_final"])  # every final bond was there

    def test_no_broken_bond_no_area(self):
        snaps, deck, _, _ = self.build(0.14, 0.10, clods=False)
        snaps[-1] = dict(snaps[1], time=0.3, step=300, label="stage_end")
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "snap.h5")
            write_file(path, snaps, deck)
            summary, _, found = disturbance.analyse(path, os.path.join(tmp, "out"), plots=False)
        self.assertEqual(summary["loosened_area_mm2"], 0.0)
        self.assertEqual(found, [])
        self.assertEqual(summary["free_balls"], 0)

    def test_pictures_are_written(self):
        snaps, deck, _, _ = self.build(0.14, 0.10)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "snap.h5")
            write_file(path, snaps, deck)
            disturbance.analyse(path, os.path.join(tmp, "out"), max_segments=2000)
            for name in ("top_view.png", "side_view.png", "cross_section.png", "clod_sizes.png", "profile.csv", "clods.csv"):
                self.assertGreater(os.path.getsize(os.path.join(tmp, "out", name)), 0, name)


if __name__ == "__main__":
    unittest.main()
