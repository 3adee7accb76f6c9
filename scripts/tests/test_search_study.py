"""Tests of scripts/calibration/search_study.py: the surface fit against a known quadratic, and the replay's count.

Run: /usr/bin/python3 -m unittest discover -s scripts/tests -v
"""
import json
import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "calibration"))

import search_study  # noqa: E402

BOUNDS = {"friction": [0.3, 2.0], "bond_strength": [2e4, 5e5]}


def quadratic(p):
    """A known response in the unit cube of BOUNDS (u, v): phi and c."""
    u = (p["friction"] - 0.3) / 1.7
    v = (p["bond_strength"] - 2e4) / 4.8e5
    return 20 + 12 * u + 30 * v - 25 * v * v + 3 * u * v, 10e3 + 1e3 * u + 40e3 * v - 8e3 * u * u


def store(path, points):
    """A calibration.json whose shear stage holds `points`, with the known response as its outputs."""
    history = []
    for p in points:
        phi, c = quadratic(p)
        history.append({"params": p, "extras": {"phi": phi, "c": c}})
    with open(path, "w") as fh:
        json.dump({"stages": [{"stage": "density", "history": []}, {"stage": "shear", "history": history}]}, fh)


class SearchStudyTest(unittest.TestCase):
    def test_surface_recovers_a_known_quadratic_and_zero_scatter(self):
        rng = np.random.default_rng(3)
        points = [{"friction": float(f), "bond_strength": float(b)}
                  for f, b in zip(rng.uniform(0.3, 2.0, 12), rng.uniform(2e4, 5e5, 12))]
        with tempfile.TemporaryDirectory() as d:
            store(os.path.join(d, "a.json"), points[:7])
            store(os.path.join(d, "b.json"), points[5:])  # two duplicates, dropped
            P, phi, c = search_study.shear_points([os.path.join(d, "a.json"), os.path.join(d, "b.json")])
        self.assertEqual(len(P), 12)
        s = search_study.Surface(P, phi, c, list(BOUNDS), BOUNDS)
        self.assertLess(s.sd_phi, 1e-9)
        self.assertLess(s.sd_c, 1e-6)
        probe = {"friction": 1.1, "bond_strength": 3.3e5}
        for got, want in zip(s.mean(probe), quadratic(probe)):
            self.assertAlmostEqual(got, want, delta=1e-9 * max(1.0, abs(want)))

    def test_too_few_points_are_refused(self):
        P = [{"friction": 1.0 + 0.1 * k, "bond_strength": 1e5 + 1e4 * k} for k in range(6)]
        with self.assertRaises(ValueError):
            search_study.Surface(P, np.zeros(6), np.zeros(6), list(BOUNDS), BOUNDS)

    def test_replay_without_noise_meets_a_reachable_target(self):
        rng = np.random.default_rng(5)
        points = [{"friction": float(f), "bond_strength": float(b)}
                  for f, b in zip(rng.uniform(0.3, 2.0, 10), rng.uniform(2e4, 5e5, 10))]
        phi, c = zip(*(quadratic(p) for p in points))
        s = search_study.Surface(points, np.array(phi), np.array(c), list(BOUNDS), BOUNDS)
        target = quadratic({"friction": 1.2, "bond_strength": 1.6e5})
        ok, used = search_study.replay(s, BOUNDS, {"friction": 1.0, "bond_strength": 1e5}, target, (1.0, 1e3),
                                       np.random.default_rng(0), 12, 0.15, 0.35, 0.35)
        self.assertTrue(ok)
        self.assertLessEqual(used, 8)


if __name__ == "__main__":
    unittest.main()
