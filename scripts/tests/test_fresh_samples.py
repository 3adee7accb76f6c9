#!/usr/bin/python3
"""fresh_samples.py: the seeds of a check on fresh samples are none of the calibration's."""
import contextlib
import io
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "calibration"))

import fresh_samples  # noqa: E402
import lab_backend  # noqa: E402

TESTS = dict(normal_stresses=[27.5e3, 55.05e3, 82.6e3], shear_samples=3, holdout_samples=8)


class FreshSamplesTest(unittest.TestCase):
    def test_the_calibrations_seeds_are_refused(self):
        result = dict(tests=TESTS)
        self.assertEqual(fresh_samples.used_seeds(result), list(range(11, 22)))
        for first in (11, 14, 21, 5):  # 5..12 overlaps the search's 11, 12
            with self.assertRaises(ValueError):
                fresh_samples.fresh_tests(result, first, 8)
        t = fresh_samples.fresh_tests(result, 22, 8)
        seeds = sorted({seed for _, _, seed in lab_backend._cases(t)})
        self.assertEqual(seeds, list(range(22, 30)))
        self.assertEqual(len(list(lab_backend._cases(t))), 24)  # 8 samples at each of 3 normal stresses
        self.assertEqual(sorted({seed for _, _, seed in lab_backend._cases(lab_backend.holdout_tests(TESTS))}),
                         list(range(14, 22)))  # the held-out check's, which the fresh ones must follow

    def test_samples_that_joined_a_check_count_as_used(self):
        # [search] holdout_extra: seeds 22-29 joined round 2's check; the next fresh seeds start at 30
        result = dict(tests=TESTS, holdout=dict(seeds=list(range(14, 22))),
                      correction=dict(rounds=[dict(check=dict(seeds=list(range(14, 22)))), dict(check=None),
                                              dict(check=dict(seeds=list(range(14, 30))))]))
        self.assertEqual(fresh_samples.used_seeds(result), list(range(11, 30)))
        with self.assertRaises(ValueError):
            fresh_samples.fresh_tests(result, 25, 8)
        self.assertEqual(sorted({seed for _, _, seed in lab_backend._cases(fresh_samples.fresh_tests(result, 30, 4))}),
                         [30, 31, 32, 33])

    def test_a_clash_or_a_missing_calibration_exits_2(self):
        with tempfile.TemporaryDirectory() as d:
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                self.assertEqual(fresh_samples.main([d]), 2)
            self.assertIn("calibration.json", err.getvalue())
            with open(os.path.join(d, "calibration.json"), "w") as fh:
                json.dump(dict(tests=TESTS, parameters={}, targets={}), fh)
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                self.assertEqual(fresh_samples.main([d, "--first-seed", "20"]), 2)
            self.assertIn("seeds 20, 21 were used by the calibration", err.getvalue())


if __name__ == "__main__":
    unittest.main()
