"""Tests of the calibration driver (scripts/calibration/calibrate.py) on a synthetic lab.

The synthetic lab replaces the simulations by closed forms with known solutions, so the driver's logic is
checked exactly and fast: the stages find the known parameters, a stopped calibration resumes without
repeating an evaluation and ends where an uninterrupted one does, a target the model cannot reach is reported
as missed with the amount, and bad decks are refused with FILE: KEY: REASON and exit status 2.

Run: /usr/bin/python3 -m unittest discover -s scripts/tests -v
"""
import contextlib
import hashlib
import json
import io
import math
import os
import sys
import tempfile
import threading
import time
import tomllib
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "calibration"))

import broyden  # noqa: E402
import calibrate  # noqa: E402
import mohr_coulomb  # noqa: E402
import offset_model  # noqa: E402
import resolution  # noqa: E402
import root_1d  # noqa: E402
import spec as spec_mod  # noqa: E402
import surrogate  # noqa: E402

DECK = """
title = "synthetic"
[targets]
assembly_stiffness = 1.12e6
bulk_density = 1690.0
friction_angle = 35.56
cohesion = 23.6e3
soil_metal_friction_angle = 30.0
[tolerances]
assembly_stiffness = "5%"
bulk_density = "1%"
friction_angle = 1.0
cohesion = 1.0e3
soil_metal_friction_angle = 0.5
[free]
kn = [1.0e4, 1.0e6, 3.2e5]
density = [2000.0, 4000.0, 2960.0]
friction = [0.3, 3.0, 1.3]
bond_strength = [2.0e4, 5.0e5, 130e3]
wall_friction = [0.1, 3.0, 1.5]
"""


class Killed(Exception):
    pass


class SyntheticLab:
    """Closed-form lab: stiffness = 3e3 kn^0.6, bulk = 0.56 rho, phi = 20 + 14 ln(1 + mu), c = 0.18 s_b,
    soil/metal angle = atan(0.6 min(wall friction, friction)) (contact friction is the smaller one)."""

    def __init__(self, kill_after=None):
        self.calls, self.kill_after = 0, kill_after

    def _count(self):
        self.calls += 1
        if self.kill_after is not None and self.calls > self.kill_after:
            raise Killed

    def stiffness(self, p):
        self._count()
        return 3e3 * p["kn"] ** 0.6, {"seconds": 1.0}

    def density(self, p):
        self._count()
        return 0.56 * p["density"], {"seconds": 1.0}

    SIGMAS = (27.5e3, 55.05e3, 82.6e3)

    @classmethod
    def peaks(cls, phi, c):
        """The peaks of a Mohr-Coulomb line at the three normal stresses, as the lab backend lists them."""
        return {"normal_stress": list(cls.SIGMAS), "peak_shear": [c + s * math.tan(math.radians(phi)) for s in cls.SIGMAS]}

    def shear(self, p):
        self._count()
        phi, c = 20.0 + 14.0 * math.log(1.0 + p["friction"]), 0.18 * p["bond_strength"]
        return phi, c, dict(self.peaks(phi, c), seconds=3.0)

    def soil_metal(self, p):
        self._count()
        return math.degrees(math.atan(0.6 * min(p["wall_friction"], p["friction"]))), 0.0, {"seconds": 1.0}

    HOLDOUT_OFFSET = (0.4, 3e3)  # new samples read 0.4 deg and 3 kPa above the search's: c beyond its 1 kPa tolerance

    def shear_holdout(self, p):
        self._count()
        self.holdout_params = dict(p)
        phi, c, _ = self.shear(p)
        self.calls -= 1  # counted once
        phi, c = phi + self.HOLDOUT_OFFSET[0], c + self.HOLDOUT_OFFSET[1]
        return phi, c, dict(self.peaks(phi, c), seconds=3.0, seeds=[12, 13])


def expected():
    kn = (1.12e6 / 3e3) ** (1 / 0.6)
    mu = math.exp((35.56 - 20.0) / 14.0) - 1.0
    return dict(kn=kn, density=1690.0 / 0.56, friction=mu, bond_strength=23.6e3 / 0.18,
                wall_friction=math.tan(math.radians(30.0)) / 0.6)


class KnShearLab(SyntheticLab):
    """The assembly stiffness grows with friction (so a stiffness refit moves kn), and c falls with kn (the samples
    are prepared at it); kn_of_shear lists the kn of every shear evaluation."""

    def stiffness(self, p):
        self._count()
        return 3e3 * p["kn"] ** 0.6 * (p["friction"] / 1.3) ** 0.4, {"seconds": 1.0}

    def shear(self, p):
        self._count()
        phi, c = 20.0 + 14.0 * math.log(1.0 + p["friction"]), 0.18 * p["bond_strength"] * (p["kn"] / 2e5) ** -0.5
        self.kn_of_shear = getattr(self, "kn_of_shear", []) + [p["kn"]]
        return phi, c, dict(self.peaks(phi, c), seconds=3.0)


class DriftingHoldout:
    """Mixin for a synthetic lab: the held-out samples' phi offset grows with the friction, 4 (mu - 1.25) deg, as on
    the real calibration (docs/results/holdout_correction), in place of the constant HOLDOUT_OFFSET[0]."""

    def shear_holdout(self, p):
        phi, c, extras = super().shear_holdout(p)
        phi += 4.0 * (p["friction"] - 1.25) - self.HOLDOUT_OFFSET[0]
        return phi, c, dict(extras, **self.peaks(phi, c))


class DriverTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)

    def deck(self, text=DECK, name="cal.toml"):
        path = os.path.join(self.tmp.name, name)
        with open(path, "w") as fh:
            fh.write(text)
        return path

    def run_driver(self, lab, deck=None, out="out", log=lambda s: None):
        spec = spec_mod.load(deck or self.deck())
        out = os.path.join(self.tmp.name, out)
        with contextlib.redirect_stdout(io.StringIO()):
            result = calibrate.run(spec, lab, out, log=log)
            calibrate.finish(result, spec, out)
        return result, out

    def test_finds_the_known_parameters(self):
        result, out = self.run_driver(SyntheticLab())
        self.assertTrue(result["all_met"], result["summary"])
        exp, got = expected(), result["parameters"]
        self.assertAlmostEqual(got["density"] * 0.56, 1690.0, delta=16.9)
        self.assertAlmostEqual(3e3 * got["kn"] ** 0.6, 1.12e6, delta=0.05 * 1.12e6)
        self.assertLess(abs(got["friction"] - exp["friction"]), 0.15)  # phi within 1 deg <=> mu within ~0.15
        self.assertAlmostEqual(got["bond_strength"], exp["bond_strength"], delta=1e3 / 0.18)
        self.assertAlmostEqual(got["wall_friction"], exp["wall_friction"], delta=0.03)
        shear = next(s for s in result["stages"] if s["stage"] == "shear")
        self.assertLessEqual(shear["evaluations"], 8)  # Broyden: a start, two differences and a few steps
        with open(os.path.join(out, "material.toml"), "rb") as fh:
            frag = tomllib.load(fh)
        self.assertEqual(frag["material"][0]["density"], got["density"])
        self.assertEqual(frag["bonds"]["parallel"]["normal_strength"], got["bond_strength"])
        for f in ("report.md", "calibration.json", "search_path.png"):
            self.assertTrue(os.path.exists(os.path.join(out, f)), f)

    def test_resumes_after_being_stopped(self):
        whole, _ = self.run_driver(SyntheticLab(), out="whole")
        total = sum(s["evaluations"] for s in whole["stages"]) + (1 if whole["verify"] else 0)
        for kill in (2, 7, total - 1):
            out = f"resumed{kill}"
            with self.assertRaises(Killed):
                self.run_driver(SyntheticLab(kill_after=kill), out=out)
            lab = SyntheticLab()
            resumed, _ = self.run_driver(lab, out=out)
            self.assertEqual(resumed["parameters"], whole["parameters"])
            self.assertEqual(lab.calls, total - kill, f"killed after {kill}: evaluations repeated")
            again = SyntheticLab()
            self.run_driver(again, out=out)
            self.assertEqual(again.calls, 0)

    def test_report_only_during_the_verification(self):
        whole, _ = self.run_driver(SyntheticLab(), out="whole")
        total = sum(s["evaluations"] for s in whole["stages"]) + 1  # the verification is the last evaluation
        with self.assertRaises(Killed):
            self.run_driver(SyntheticLab(kill_after=total - 1), out="verifying")
        result, out = self.run_driver(calibrate.ReplayOnly(), out="verifying")
        self.assertTrue(result["summary"][0].startswith("NOT FINISHED"))
        self.assertIsNone(result["verify"])
        self.assertEqual([s["stage"] for s in result["stages"]], [s["stage"] for s in whole["stages"]])
        self.assertTrue(os.path.exists(os.path.join(out, "report.md")))

    def test_report_only_reports_a_stopped_calibration_without_simulating(self):
        for kill, stage in ((1, "stiffness"), (6, "shear")):  # stopped in a one-parameter stage, and in the shear stage
            out = f"partial{kill}"
            with self.assertRaises(Killed):
                self.run_driver(SyntheticLab(kill_after=kill), out=out)
            result, out = self.run_driver(calibrate.ReplayOnly(), out=out)
            self.assertTrue(result["summary"][0].startswith("NOT FINISHED"))
            self.assertFalse(result["all_met"])
            self.assertEqual((result["stages"][-1]["stage"], result["stages"][-1]["status"]), (stage, "not finished"))
            self.assertEqual(sum(s["evaluations"] for s in result["stages"]), kill)
            self.assertTrue(os.path.exists(os.path.join(out, "report.md")))

    def test_holdout_is_reported_beside_the_search_and_stored(self):
        deck = self.deck(DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[free]"))
        lab = SyntheticLab()
        result, out = self.run_driver(lab, deck=deck)
        self.assertTrue(result["all_met"])  # the search's own samples decide; the held-out check is reported beside
        p = result["parameters"]
        # at the final parameters of the shear stage, which it ends (the steel's friction is fitted after it)
        self.assertEqual({k: v for k, v in lab.holdout_params.items() if k != "wall_friction"},
                         {k: v for k, v in p.items() if k != "wall_friction"})
        phi, c, _ = SyntheticLab().shear(p)
        h = result["holdout"]
        self.assertAlmostEqual(h["phi_error"], phi + 0.4 - 35.56, places=9)
        self.assertAlmostEqual(h["c_error"], c + 3e3 - 23.6e3, places=6)
        self.assertFalse(h["met"])
        self.assertEqual(h["seeds"], [12, 13])
        # both sets at the same normal stresses: the pooled least-squares line is the mean of the two lines
        t1, t2 = math.tan(math.radians(phi)), math.tan(math.radians(phi + 0.4))
        self.assertAlmostEqual(h["pooled"]["phi"], math.degrees(math.atan(0.5 * (t1 + t2))), places=9)
        self.assertAlmostEqual(h["pooled"]["c"], c + 1.5e3, places=5)
        self.assertEqual(h["pooled"]["met"], abs(c + 1.5e3 - 23.6e3) <= 1e3 and
                         abs(h["pooled"]["phi"] - 35.56) <= 1.0)
        with open(os.path.join(out, "report.md")) as fh:
            report = fh.read()
        self.assertIn("**outside the tolerances**", report)
        self.assertIn("### held-out samples", report)
        self.assertIn("One Mohr-Coulomb fit through the peaks of both sets of samples", report)
        again = SyntheticLab()
        result2, _ = self.run_driver(again, deck=deck)
        self.assertEqual(again.calls, 0)  # stored: not simulated again
        self.assertEqual(result2["holdout"]["c_error"], h["c_error"])
        plain, _ = self.run_driver(SyntheticLab(), out="plain")
        self.assertIsNone(plain["holdout"])

    def test_holdout_correction_brings_the_new_samples_to_the_targets(self):
        # The synthetic held-out samples read 0.4 deg and 3 kPa above the search's at every point: an offset that does
        # not depend on the parameters, as the correction assumes. Corrected, the search's samples must end near
        # phi 35.16 and c 20.6 kPa, so that new samples -- the lab's holdout at the corrected parameters -- meet both
        # targets; the stages after it use the corrected friction.
        deck = self.deck(DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nshear_method = \"surrogate\"\n"
                                                "max_evals_shear = 12\nholdout_correction = 3\n[free]"))
        class Recording(SyntheticLab):
            def soil_metal(self, p):
                self.soil_metal_friction = p["friction"]
                return super().soil_metal(p)
        lab = Recording()
        result, out = self.run_driver(lab, deck=deck)
        corr = result["correction"]
        self.assertAlmostEqual(corr["offset_phi"], 0.4, places=9)
        self.assertAlmostEqual(corr["offset_c"], 3e3, places=6)
        self.assertEqual(corr["status"], "met")
        self.assertGreaterEqual(len(corr["history"]), 1)  # the uncorrected point misses c by 3 kPa: it had to move
        self.assertLessEqual(len(corr["history"]), 3)
        p = result["parameters"]
        phi_new, c_new, _ = SyntheticLab().shear_holdout(p)
        self.assertLessEqual(abs(phi_new - 35.56), 1.0)
        self.assertLessEqual(abs(c_new - 23.6e3), 1e3)
        # the held-out samples sheared again at the new point decide; with a constant offset they read as expected
        self.assertAlmostEqual(result["achieved"]["friction_angle"], phi_new, places=9)
        self.assertAlmostEqual(result["achieved"]["cohesion"], c_new, places=6)
        self.assertAlmostEqual(corr["expected_phi"], phi_new, places=9)
        self.assertAlmostEqual(corr["expected_c"], c_new, places=6)
        self.assertEqual(corr["check"]["phi"], corr["phi"])
        self.assertTrue(result["all_met"], result["summary"][0])
        self.assertIn("estimated for new samples", result["summary"][0])
        self.assertEqual(p["friction"], corr["best"]["friction"])  # the later stages start from the correction
        self.assertEqual(lab.soil_metal_friction, p["friction"])
        self.assertEqual(result["verify"]["friction"], p["friction"])
        with open(os.path.join(out, "report.md")) as fh:
            report = fh.read()
        self.assertIn("### correction for the held-out offset", report)
        self.assertIn("The correction for their offset moved the friction and bond strength", report)
        # The shear stage's own store is untouched, and a rerun simulates nothing and ends where this one did.
        shear = next(s for s in result["stages"] if s["stage"] == "shear")
        again = SyntheticLab()
        result2, _ = self.run_driver(again, deck=deck)
        self.assertEqual(again.calls, 0)
        self.assertEqual(result2["parameters"], p)
        self.assertEqual(result2["summary"], result["summary"])
        self.assertEqual(next(s for s in result2["stages"] if s["stage"] == "shear")["evaluations"], shear["evaluations"])
        # The replay counts the correction's points at the times they took, as every stage's replay does.
        self.assertGreater(len(corr["rounds"][0]["history"]), 0)
        self.assertEqual(result2["correction"]["simulation_seconds"], result["correction"]["simulation_seconds"])
        self.assertEqual(result2["simulation_seconds"], result["simulation_seconds"])
        # Without the correction the same deck ends at the search's point, whose new samples miss c by about 3 kPa.
        plain, _ = self.run_driver(SyntheticLab(), deck=self.deck(DECK.replace(
            "[free]", "[tests]\nholdout_samples = 2\n[search]\nshear_method = \"surrogate\"\nmax_evals_shear = 12\n[free]")),
            out="uncorrected")
        self.assertIsNone(plain["correction"])
        self.assertFalse(plain["holdout"]["met"])

    def test_holdout_rounds_follow_an_offset_that_moves_with_the_friction(self):
        # Here the held-out samples' phi offset grows with the friction, 4 (mu - 1.25) deg, as on the real
        # calibration (docs/results/holdout_correction): a constant offset overshoots, and the first round's check
        # misses phi. The second round models the offset through both checked points and must end within both
        # tolerances on new samples; with one round the same deck ends outside them.
        class Drifting(DriftingHoldout, SyntheticLab):
            pass
        text = DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nshear_method = \"surrogate\"\n"
                                      "max_evals_shear = 12\nholdout_correction = 3\nholdout_rounds = 3\n[free]")
        result, out = self.run_driver(Drifting(), deck=self.deck(text))
        corr = result["correction"]
        rounds = corr["rounds"]
        self.assertGreaterEqual(len(rounds), 2)
        self.assertFalse(rounds[0]["check"]["met"])  # the constant offset of round 1 is not enough
        self.assertLess(rounds[0]["check"]["phi_error"], -1.0)  # it overshoots downwards, as the drift says
        self.assertTrue(rounds[-1]["check"]["met"])
        p = result["parameters"]
        phi_new, c_new, _ = Drifting().shear_holdout(p)
        self.assertLessEqual(abs(phi_new - 35.56), 1.0)
        self.assertLessEqual(abs(c_new - 23.6e3), 1e3)
        self.assertAlmostEqual(result["achieved"]["friction_angle"], phi_new, places=9)
        self.assertTrue(result["all_met"], result["summary"][0])
        self.assertIn("in round", next(s for s in result["stages"] if s["stage"] == "shear")["status"])
        # The second round's offset at the first round's point is what the held-out samples measured there.
        lab = Drifting()
        at = dict(p, **rounds[0]["best"])
        phi_h, c_h, _ = lab.shear_holdout(at)
        phi_s, c_s, _ = lab.shear(at)
        model_at_1 = offset_model.fit([(rounds[0]["at"], (rounds[0]["offset_phi"], rounds[0]["offset_c"])),
                                       (rounds[0]["best"], (phi_h - phi_s, c_h - c_s))],
                                      {n: (0.3, 3.0) if n == "friction" else (2e4, 5e5) for n in rounds[0]["best"]})
        self.assertAlmostEqual(rounds[1]["offset_phi"], model_at_1(rounds[1]["at"])[0], places=9)
        self.assertAlmostEqual(rounds[1]["offset_phi"], phi_h - phi_s, places=9)
        with open(os.path.join(out, "report.md")) as fh:
            self.assertIn("| 2 |", fh.read())
        again = Drifting()
        result2, _ = self.run_driver(again, deck=self.deck(text))
        self.assertEqual(again.calls, 0)  # every round replays from its store
        self.assertEqual(result2["parameters"], p)
        one, _ = self.run_driver(Drifting(), deck=self.deck(text.replace("holdout_rounds = 3", "holdout_rounds = 1")),
                                 out="one_round")
        self.assertEqual(len(one["correction"]["rounds"]), 1)
        self.assertFalse(one["all_met"])

    def test_holdout_extra_samples_join_the_check_at_their_point(self):
        # [search] holdout_extra: a fresh_samples.py record taken at round 1's point of the drifting lab above. Its
        # three samples read 2 deg below the held-out ones there; they join round 1's check (one fit through every
        # peak), and round 2's offset model goes through that pooled value instead of the held-out samples' alone.
        class Drifting(SyntheticLab):
            def shear_holdout(self, p):
                phi, c, extras = super().shear_holdout(p)
                phi += 4.0 * (p["friction"] - 1.25) - self.HOLDOUT_OFFSET[0]
                return phi, c, dict(extras, **self.peaks(phi, c), sample_seeds=[12, 13], phi_samples=[phi - 0.5, phi + 0.5],
                                    c_samples=[c - 500.0, c + 500.0])
        text = DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nshear_method = \"surrogate\"\n"
                                      "max_evals_shear = 12\nholdout_correction = 3\nholdout_rounds = 2\n[free]")
        one, _ = self.run_driver(Drifting(), deck=self.deck(text.replace("holdout_rounds = 2", "holdout_rounds = 1")),
                                 out="one_round")
        r1 = one["correction"]["rounds"][0]
        at = dict(one["parameters"], **r1["best"])
        phi_h, c_h = r1["check"]["phi"], r1["check"]["c"]
        peaks = [SyntheticLab.peaks(phi_h - 2.0 + d, c_h + 100.0 * d) for d in (-1.0, 0.0, 1.0)]
        record = dict(parameters=at, first_seed=20, samples=3, phi=phi_h - 2.0, c=c_h, extras=dict(
            normal_stress=[x for q in peaks for x in q["normal_stress"]], peak_shear=[x for q in peaks for x in q["peak_shear"]],
            sample_seeds=[20, 21, 22], phi_samples=[phi_h - 3.0, phi_h - 2.0, phi_h - 1.0],
            c_samples=[c_h - 100.0, c_h, c_h + 100.0]))
        with open(os.path.join(self.tmp.name, "fresh-20-3.json"), "w") as fh:
            json.dump(record, fh)
        deck = self.deck(text.replace("holdout_rounds = 2", "holdout_rounds = 2\nholdout_extra = [\"fresh-20-3.json\"]"),
                         name="extra.toml")
        result, out = self.run_driver(Drifting(), deck=deck)
        rounds = result["correction"]["rounds"]
        k = rounds[0]["check"]
        self.assertEqual(k["extra_files"], ["fresh-20-3.json"])
        self.assertEqual(k["samples"], 5)
        self.assertEqual(k["seeds"], [12, 13, 20, 21, 22])
        self.assertAlmostEqual(k["held_out"]["phi"], phi_h, places=9)
        held = SyntheticLab.peaks(phi_h, c_h)
        phi_all, c_all, _ = mohr_coulomb.fit(held["normal_stress"] + record["extras"]["normal_stress"],
                                             held["peak_shear"] + record["extras"]["peak_shear"])
        self.assertAlmostEqual(k["phi"], phi_all, places=9)
        self.assertAlmostEqual(k["c"], c_all, places=6)
        self.assertLess(k["phi"], phi_h - 1.0)  # the extra samples pull it down, and round 1's check misses more
        # Round 2's offset at round 1's point is the pooled one, not the held-out samples' alone.
        self.assertAlmostEqual(rounds[1]["offset_phi"], k["phi"] - rounds[0]["searched"]["phi"], places=9)
        two, _ = self.run_driver(Drifting(), deck=self.deck(text), out="no_extra")
        self.assertLess(rounds[1]["offset_phi"] - two["correction"]["rounds"][1]["offset_phi"], -1.0)
        with open(os.path.join(out, "report.md")) as fh:
            self.assertIn("joined the 2 held-out samples there", fh.read())
        again = Drifting()
        result2, _ = self.run_driver(again, deck=deck)
        self.assertEqual(again.calls, 0)
        self.assertEqual(result2["parameters"], result["parameters"])
        # Refused: seeds the search or the held-out samples use, a file that is not there, no correction to join.
        record["extras"]["sample_seeds"] = [13, 21, 22]
        with open(os.path.join(self.tmp.name, "clash.json"), "w") as fh:
            json.dump(record, fh)
        for extra, why in (("clash.json", "fill seeds 13 are the search's or the held-out samples' (11-13)"),
                           ("missing.json", "missing.json: cannot read")):
            bad = self.deck(text.replace("holdout_rounds = 2", f"holdout_rounds = 2\nholdout_extra = [\"{extra}\"]"),
                            name="bad.toml")
            with self.assertRaises(spec_mod.SpecError) as e:
                spec_mod.load(bad)
            self.assertIn(why, str(e.exception))
        bad = self.deck(DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nholdout_extra = [\"fresh-20-3.json\"]"
                                               "\n[free]"), name="bad.toml")
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(bad)
        self.assertIn("search.holdout_extra: needs search.holdout_correction >= 1", str(e.exception))

    def test_stiffness_refit_fits_kn_again_at_the_found_friction(self):
        class FrictionStiff(SyntheticLab):
            """The assembly stiffness grows with the balls' friction, as the lab's compression test does
            (docs/results/calibration_sandy_loam_3samples_pi3: +6.7 % from friction 1.3 to 0.705 there)."""

            def stiffness(self, p):
                self._count()
                return 3e3 * p["kn"] ** 0.6 * (p["friction"] / 1.3) ** 0.4, {"seconds": 1.0}

        def stiffness_of(p):
            return 3e3 * p["kn"] ** 0.6 * (p["friction"] / 1.3) ** 0.4
        tests = "[tests]\nholdout_samples = 2\n"
        plain, _ = self.run_driver(FrictionStiff(), deck=self.deck(DECK.replace("[free]", tests + "[free]"), "plain.toml"),
                                   out="plain")
        self.assertFalse(plain["all_met"])  # kn fitted at the start friction 1.3; the search ends near 2.04
        self.assertIn("assembly_stiffness", plain["summary"][0])
        self.assertGreater(plain["verify"]["value"], 1.05 * 1.12e6)
        deck = self.deck(DECK.replace("[free]", tests + "[search]\nstiffness_refit = true\n[free]"))
        lab = FrictionStiff()
        result, out = self.run_driver(lab, deck=deck)
        self.assertTrue(result["all_met"], result["summary"])
        p = result["parameters"]
        self.assertAlmostEqual(stiffness_of(p), 1.12e6, delta=0.05 * 1.12e6)
        self.assertAlmostEqual(result["achieved"]["assembly_stiffness"], stiffness_of(p), delta=1e-6 * 1.12e6)
        self.assertLess(p["kn"], plain["parameters"]["kn"])
        self.assertEqual(lab.holdout_params["kn"], p["kn"])  # the held-out check ran at the refitted kn
        shear = next(s for s in result["stages"] if s["stage"] == "shear")
        self.assertIn("friction", shear["refit"]["changed"])
        self.assertEqual(shear["refit"]["history"][0]["params"]["kn"],  # from the stiffness stage's kn
                         next(s for s in result["stages"] if s["stage"] == "stiffness")["best"]["kn"])
        self.assertIsNone(result["verify"])  # nothing the compression test depends on moved after the refit
        with open(os.path.join(out, "report.md")) as fh:
            self.assertIn("### stiffness refit", fh.read())
        again = FrictionStiff()
        result2, _ = self.run_driver(again, deck=deck)
        self.assertEqual(again.calls, 0)  # stored: not simulated again
        self.assertEqual(result2["parameters"], p)
        for text, why in (("stiffness_refit = 1", "search.stiffness_refit: must be true or false"),):
            with self.assertRaises(spec_mod.SpecError) as e:
                spec_mod.load(self.deck(DECK.replace("[free]", f"[search]\n{text}\n[free]"), "bad.toml"))
            self.assertIn(why, str(e.exception))
        fixed_kn = DECK.replace("kn = [1.0e4, 1.0e6, 3.2e5]\n", "").replace("[free]", "[fixed]\nkn = 3.2e5\n[search]\n"
                                                                            "stiffness_refit = true\n[free]")
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(self.deck(fixed_kn, "bad2.toml"))
        self.assertIn("search.stiffness_refit: needs the stiffness and shear stages and kn free", str(e.exception))

    def test_after_a_refit_the_held_out_offset_is_measured_at_one_kn(self):
        # The stiffness grows with friction (so the refit moves kn) and c falls with kn (the samples are prepared at
        # it). The held-out samples read HOLDOUT_OFFSET above the search's at any one kn; the search ran at the kn
        # before the refit, the held-out check at the one after. Without the search's point sheared again at the new
        # kn the offset was HOLDOUT_OFFSET plus c's change with kn (+3.7 kPa here), and the correction aimed at it.
        # The new kn's store then holds one point: the correction's round must still make its N model steps.
        deck = self.deck(DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nstiffness_refit = true\n"
                                                "shear_method = \"surrogate\"\nholdout_correction = 2\n[free]"))
        lab = KnShearLab()
        result, out = self.run_driver(lab, deck=deck)
        shear = next(s for s in result["stages"] if s["stage"] == "shear")
        kn_search, kn_refit = shear["refit"]["history"][0]["params"]["kn"], result["parameters"]["kn"]
        self.assertLess(kn_refit, 0.9 * kn_search)  # the refit moved kn
        self.assertEqual(lab.holdout_params["kn"], kn_refit)
        corr = shear["correction"]
        self.assertAlmostEqual(corr["offset_phi"], KnShearLab.HOLDOUT_OFFSET[0], places=9)
        self.assertAlmostEqual(corr["offset_c"], KnShearLab.HOLDOUT_OFFSET[1], delta=1e-6)
        again = shear["refit"]["searched_again"]
        self.assertEqual(again["params"], corr["rounds"][0]["at"])  # the search's final point
        first = corr["rounds"][0]
        self.assertGreater(len(first["history"]), 2)  # the design's two steps, and model steps after them
        self.assertTrue(first["check"] and first["check"]["met"])
        self.assertTrue(all(kn in (kn_search, kn_refit) for kn in lab.kn_of_shear))
        self.assertTrue(result["all_met"], result["summary"])
        with open(os.path.join(out, "report.md")) as fh:
            self.assertIn("again at the refitted kn", fh.read())

    def test_after_a_refit_the_shifted_search_points_stand_in_for_the_design(self):
        # As above, with [search] refit_shifted_points: the correction's round starts from the new kn's store of one
        # point, and the search's points at the old kn, shifted by that point's change, give the surrogate its
        # slopes: no design steps, at most holdout_correction new points, and the targets met all the same.
        base = DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nstiffness_refit = true\n"
                                      "shear_method = \"surrogate\"\nholdout_correction = 2\n[free]")
        plain, _ = self.run_driver(KnShearLab(), deck=self.deck(base, "plain.toml"), out="plain")
        lines = []
        result, out = self.run_driver(KnShearLab(), deck=self.deck(base.replace("holdout_correction = 2\n",
                                                                            "holdout_correction = 2\nrefit_shifted_points = true\n")),
                                      log=lines.append)
        first = next(s for s in result["stages"] if s["stage"] == "shear")["correction"]["rounds"][0]
        first_plain = next(s for s in plain["stages"] if s["stage"] == "shear")["correction"]["rounds"][0]
        self.assertGreater(len(first_plain["history"]), 2)  # design steps, then model steps
        self.assertLessEqual(len(first["history"]), 2)      # model steps only
        self.assertTrue(first["check"] and first["check"]["met"])
        self.assertTrue(result["all_met"], result["summary"])
        self.assertTrue(any("stand in for its design" in l for l in lines), lines)
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(self.deck(base.replace("stiffness_refit = true\n", "refit_shifted_points = true\n"), "bad.toml"))
        self.assertIn("search.refit_shifted_points: needs search.stiffness_refit = true", str(e.exception))

    def test_after_a_refit_the_shifted_points_serve_every_round(self):
        # The refit moves kn, and the held-out phi offset drifts with the friction (as in the rounds test above), so
        # round 1's check misses and round 2 starts from a new kn store that still has too few points of its own (one
        # point per round): the
        # shifted search points serve it as well (the first lab run with them stopped there: the round's own flag of
        # a moved point had taken the refit's record's name), and the rounds end within both tolerances.
        class DriftingKn(DriftingHoldout, KnShearLab):
            pass
        deck = self.deck(DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nstiffness_refit = true\n"
                                                "shear_method = \"surrogate\"\nholdout_correction = 1\nholdout_rounds = 3\n"
                                                "refit_shifted_points = true\n[free]"))
        lines = []
        result, _ = self.run_driver(DriftingKn(), deck=deck, log=lines.append)
        rounds = result["correction"]["rounds"]
        self.assertGreaterEqual(len(rounds), 2)
        self.assertFalse(rounds[0]["check"]["met"])
        self.assertTrue(rounds[-1]["check"]["met"])
        # phi and c met on new samples (the rounds moved the friction from 1.3 by more than the refit's friction,
        # so this lab's verification reads the stiffness 6 % low: the verification, not the rounds, reports that)
        self.assertTrue(all(any(l.startswith(f"met {t}:") for l in result["summary"]) for t in ("friction_angle", "cohesion")),
                        result["summary"])
        self.assertTrue(any(l.startswith("[correction] round 2") and "stand in for its design" in l for l in lines), lines)

    def test_a_held_out_check_within_the_tolerances_keeps_the_point_and_says_so(self):
        # New samples 0.2 deg and 0.3 kPa off the search's: within the tolerances, so the correction adds no point and
        # the report must not claim that it moved the parameters.
        deck = self.deck(DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nshear_method = \"surrogate\"\n"
                                                "max_evals_shear = 12\nholdout_correction = 2\n[free]"))

        class Close(SyntheticLab):
            HOLDOUT_OFFSET = (0.2, 300.0)
        result, out = self.run_driver(Close(), deck=deck)
        corr = result["correction"]
        self.assertEqual(corr["history"], [])
        self.assertEqual(corr["best"], corr["rounds"][0]["at"])
        with open(os.path.join(out, "report.md")) as fh:
            report = fh.read()
        self.assertIn("so the correction kept the point", report)
        self.assertNotIn("moved the friction", report)

    def test_holdout_rounds_need_the_correction(self):
        deck = self.deck(DECK.replace("[free]", "[tests]\nholdout_samples = 2\n[search]\nholdout_rounds = 2\n[free]"))
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(deck)
        self.assertIn("search.holdout_rounds: needs search.holdout_correction >= 1", str(e.exception))

    def test_holdout_correction_needs_holdout_samples(self):
        deck = self.deck(DECK.replace("[free]", "[search]\nholdout_correction = 2\n[free]"))
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(deck)
        self.assertIn("search.holdout_correction: needs [tests] holdout_samples", str(e.exception))

    def test_shear_resolution_pools_the_sample_scatter(self):
        # Every shear point's three samples lie 2 deg and 0.5 kPa either side of its mean: a pooled sd of exactly 2 deg
        # and 0.5 kPa with 2 degrees of freedom a point, whatever the parameters.
        class ScatteredLab(SyntheticLab):
            def shear(self, p):
                phi, c, extras = super().shear(p)
                return phi, c, dict(extras, phi_samples=[phi - 2.0, phi, phi + 2.0], c_samples=[c - 500.0, c, c + 500.0])
        deck = self.deck(DECK.replace("[free]", "[tests]\nshear_samples = 3\n[free]"))
        result, out = self.run_driver(ScatteredLab(), deck=deck)
        r = result["shear_resolution"]
        points = next(s for s in result["stages"] if s["stage"] == "shear")["evaluations"]
        self.assertEqual((r["points"], r["dof"], r["samples"]), (points, 2 * points, 3))
        self.assertAlmostEqual(r["phi_sd"], 2.0, places=9)
        self.assertAlmostEqual(r["c_sd"], 500.0, places=6)
        self.assertAlmostEqual(r["phi_half_width"], resolution.t975(2 * points) * 2.0 / math.sqrt(3.0), places=9)
        self.assertEqual(r["phi_samples_needed"], 16)  # (1.96 * 2 / 1)^2 = 15.4
        self.assertEqual(r["c_samples_needed"], 1)     # (1.96 * 0.5 / 1)^2 = 0.96
        self.assertFalse(r["resolved"])                 # +- 2.3 deg or more against 1 deg
        self.assertTrue(result["all_met"])              # the targets are met on the samples; the lines say what that is worth
        self.assertIn("cannot resolve the phi and c tolerances", result["summary"][0])
        self.assertIn(r["line"], result["summary"])
        with open(os.path.join(out, "report.md")) as fh:
            self.assertIn("### resolution of the shear tests", fh.read())
        with open(os.path.join(out, "calibration.json")) as fh:  # the command line's path: from the written file
            self.assertEqual(resolution.from_calibration(json.load(fh))["line"], r["line"])
        plain, _ = self.run_driver(SyntheticLab(), out="plain")  # one sample a point: no scatter to measure
        self.assertIsNone(plain["shear_resolution"])

    def test_unreachable_target_is_reported_with_its_gap(self):
        text = DECK.replace("soil_metal_friction_angle = 30.0", "soil_metal_friction_angle = 60.0")
        result, out = self.run_driver(SyntheticLab(), deck=self.deck(text))
        self.assertFalse(result["all_met"])
        sm = next(s for s in result["stages"] if s["stage"] == "soil_metal")
        self.assertEqual(sm["status"], "unreachable")
        best = math.degrees(math.atan(0.6 * result["parameters"]["friction"]))
        self.assertAlmostEqual(result["achieved"]["soil_metal_friction_angle"], best, delta=1e-6)
        self.assertIn("MISSED soil_metal_friction_angle", "\n".join(result["summary"]))
        self.assertIn(f"{60.0 - best:.4g}", sm["message"])
        with open(os.path.join(out, "report.md")) as fh:
            self.assertIn("1 OF 5 TARGETS MISSED", fh.read())

    def test_fixed_parameter_is_measured_and_reported(self):
        text = DECK.replace("kn = [1.0e4, 1.0e6, 3.2e5]\n", "").replace("[free]", "[fixed]\nkn = 3.2e5\n[free]")
        result, _ = self.run_driver(SyntheticLab(), deck=self.deck(text))
        st = result["stages"][0]
        self.assertEqual((st["stage"], st["evaluations"]), ("stiffness", 1))
        self.assertEqual(st["status"], "missed (parameter fixed)")
        self.assertAlmostEqual(result["achieved"]["assembly_stiffness"], 3e3 * 3.2e5 ** 0.6, delta=1.0)
        self.assertIn("MISSED assembly_stiffness", "\n".join(result["summary"]))
        self.assertEqual(result["parameters"]["kn"], 3.2e5)

    def test_a_deck_of_the_soil_metal_stage_alone_runs_and_reports(self):
        # Only the soil/metal target and its parameter: the other stages are skipped, and the report has no shear
        # resolution (it once failed there, looking up the shear tolerances).
        text = ('title = "soil/metal alone"\n[targets]\nsoil_metal_friction_angle = 30.0\n[tolerances]\n'
                'soil_metal_friction_angle = 0.5\n[free]\nwall_friction = [0.1, 3.0, 1.5]\n[fixed]\nkn = 3.2e5\n'
                'density = 2960.0\nfriction = 1.3\nbond_strength = 130e3\n')
        result, _ = self.run_driver(SyntheticLab(), deck=self.deck(text))
        self.assertEqual([s["stage"] for s in result["stages"]], ["soil_metal"])
        self.assertIsNone(result["shear_resolution"])
        self.assertTrue(result["all_met"], result["summary"][0])
        self.assertLessEqual(abs(result["achieved"]["soil_metal_friction_angle"] - 30.0), 0.5)

    def test_overlapped_measurements_give_the_sequential_result(self):
        # kn fixed: the stiffness stage only measures, so it may run beside the density stage, and the verification
        # beside the soil/metal stage. A lab that says so must get the sequential run's result, and the overlap must
        # happen: its stiffness call waits for a density call, its verification call for a soil/metal call, and
        # would time out (and fail) run one after the other.
        import threading
        text = DECK.replace("kn = [1.0e4, 1.0e6, 3.2e5]\n", "").replace("[free]", "[fixed]\nkn = 3.2e5\n[free]")
        deck = self.deck(text)
        sequential, _ = self.run_driver(SyntheticLab(), deck=deck, out="sequential")

        class Overlapping(SyntheticLab):
            overlap_measurements = True

            def __init__(self):
                super().__init__()
                self.density_started, self.soil_metal_started = threading.Event(), threading.Event()
                self.stiffness_calls, self.overlapped = 0, []

            def stiffness(self, p):
                self.stiffness_calls += 1
                other = self.density_started if self.stiffness_calls == 1 else self.soil_metal_started
                self.overlapped.append(other.wait(timeout=10.0))
                return super().stiffness(p)

            def density(self, p):
                self.density_started.set()
                return super().density(p)

            def soil_metal(self, p):
                self.soil_metal_started.set()
                return super().soil_metal(p)
        lab = Overlapping()
        overlapped, _ = self.run_driver(lab, deck=deck, out="overlapped")
        self.assertEqual(lab.overlapped, [True, True])
        for key in ("parameters", "achieved", "summary", "all_met"):
            self.assertEqual(overlapped[key], sequential[key], key)
        self.assertEqual([s["stage"] for s in overlapped["stages"]], [s["stage"] for s in sequential["stages"]])
        self.assertEqual(overlapped["verify"]["value"], sequential["verify"]["value"])
        again = Overlapping()  # resumed: everything is in the stores (the waits are not reached)
        self.run_driver(again, deck=deck, out="overlapped")
        self.assertEqual(again.calls + again.stiffness_calls, 0)
        # --report-only runs nothing beside anything: it looks the verification up after the soil/metal stage, with
        # the final steel friction, and must find the one the live run stored beside that stage at its start value.
        replayed, _ = self.run_driver(calibrate.ReplayOnly(), deck=deck, out="overlapped")
        self.assertFalse(replayed["summary"][0].startswith("NOT FINISHED"), replayed["summary"][0])
        self.assertEqual(replayed["verify"]["value"], overlapped["verify"]["value"])
        self.assertEqual(replayed["summary"], overlapped["summary"])

    def test_bad_decks_exit_2_naming_file_and_key(self):
        cases = {
            "kn = [1.0e4, 1.0e6, 3.2e5]": ("kn = [1.0e6, 1.0e4, 3.2e5]", "free.kn: bounds inverted"),
            "bulk_density = 1690.0\n": ("", "targets.bulk_density: missing target"),
            "friction = [0.3, 3.0, 1.3]": ("friction = [0.3, 3.0, 4.0]", "free.friction: start 4 lies outside"),
            'cohesion = 1.0e3': ('cohesion = "x%"', "tolerances.cohesion"),
            "title": ("titel", "titel: unknown key"),
            "friction_angle = 35.56": ("friction_angle = 95.0", "targets.friction_angle: 95.0 deg is not physically"),
            "wall_friction = [0.1, 3.0, 1.5]\n": ("wall_friction = [0.1, 3.0, 1.5]\n[search]\nshear_start = { friction = 5.0 }\n",
                                                 "search.shear_start.friction: 5.0 lies outside the bounds"),
            "wall_friction = [0.1, 3.0, 1.5]": ("wall_friction = [0.1, 3.0, 1.5]\n[search]\nshear_start = { kn = 1e5 }",
                                              "search.shear_start.kn: not a free parameter of the shear stage"),
            "soil_metal_friction_angle = 0.5": ("soil_metal_friction_angle = 0.5\n[tests]\nshear_samples = 0",
                                                "tests.shear_samples: must be an integer >= 1"),
        }
        for old, (new, message) in cases.items():
            path = self.deck(DECK.replace(old, new, 1), "bad.toml")
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                rc = calibrate.main([path, "--check"])
            self.assertEqual(rc, 2, message)
            self.assertIn(f"{path}: {message}", err.getvalue())
        bad_tests = [("shear_end_drop", v, "must be a fraction in (0, 1)") for v in ("1.0", "0.0", '"x"')]
        bad_tests += [("servo_integral_time", v, "must be a positive number") for v in ("0.0", "-0.02")]
        bad_tests += [("shear_rest_ratio", v, "must be a ratio in (0, 1)") for v in ("0.0", "1.5", '"x"')]
        for key, value, message in bad_tests:
            path = self.deck(DECK.replace("soil_metal_friction_angle = 0.5",
                                          f"soil_metal_friction_angle = 0.5\n[tests]\n{key} = {value}", 1), "bad.toml")
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                self.assertEqual(calibrate.main([path, "--check"]), 2, (key, value))
            self.assertIn(f"{path}: tests.{key}: {message}", err.getvalue())
        with contextlib.redirect_stdout(io.StringIO()):
            self.assertEqual(calibrate.main([self.deck(), "--check"]), 0)

    def test_checked_in_decks_are_valid(self):
        folder = os.path.join(os.path.dirname(os.path.dirname(HERE)), "inputs", "calibration")
        decks = sorted(f for f in os.listdir(folder) if f.endswith(".toml"))
        self.assertIn("sandy_loam_3samples_quasi_static.toml", decks)
        for name in decks:
            spec = spec_mod.load(os.path.join(folder, name))  # raises SpecError, naming the key, if one is not
            self.assertEqual(spec["stages"], ["stiffness", "density", "shear", "soil_metal"], name)


class ShearSamplesTest(unittest.TestCase):
    """[tests] shear_samples: the decks of one shear evaluation (scripts/calibration/lab_backend.py shear_decks)."""

    def setUp(self):
        import lab_backend
        import lab_decks
        self.backend, self.decks = lab_backend, lab_decks
        self.p = dict(spec_mod.FIXED_DEFAULTS, kn=3.2e5, density=2960.0, friction=1.3, bond_strength=130e3)
        self.tests = dict(spec_mod.TEST_DEFAULTS)

    def test_one_sample_is_the_set_of_earlier_calibrations(self):
        got = self.backend.shear_decks(self.p, self.tests)
        t = self.tests
        old = {self.decks.kpa_tag(s): self.decks.shear_box(normal_stress=s, params=self.backend.lab_params(self.p),
                                                           speed=t["shear_speed"], displacement=t["shear_displacement"],
                                                           steel_bottom=None, steel_friction_rule=None)
               for s in t["normal_stresses"]}
        self.assertEqual(got, old)  # the same names and texts: the same store tags

    def test_end_drop_ends_every_test_after_its_peak(self):
        plain = self.backend.shear_decks(self.p, self.tests)
        got = self.backend.shear_decks(self.p, dict(self.tests, shear_samples=2, shear_end_drop=0.15))
        self.assertEqual(len(got), 6)
        for name, text in got.items():
            self.assertIn("[stage.end_after_peak]", text)
            self.assertIn("drop = 0.15\n", text)
        self.assertNotIn("end_after_peak", plain["55p05kPa"])
        metal = self.backend.shear_decks(self.p, dict(self.tests, shear_end_drop=0.15), steel_bottom=1.5)
        self.assertIn('walls = ["bottom.floor"]', metal["55p05kPa"])

    def test_rest_ratio_reaches_every_test_and_its_sample(self):
        t = dict(self.tests, shear_samples=2, shear_end_drop=0.15, shear_rest_ratio=1e-4)
        for text in self.backend.shear_decks(self.p, t).values():
            self.assertEqual(text.count("[stage.end_at_rest]"), 1)  # the bond stage
        decks, fragments = self.backend.shared_sample_decks(self.p, t)
        self.assertEqual(len(fragments), 6)
        for text in decks.values():
            self.assertEqual(text.count("[stage.end_at_rest]"), 1)  # the bond stage
        plain, plain_fragments = self.backend.shared_sample_decks(self.p, dict(t, shear_rest_ratio=None))
        self.assertNotIn("end_at_rest", "".join(plain.values()))
        self.assertEqual(fragments, plain_fragments)  # the same samples: their preparation does not take the rule

    def test_tests_run_as_many_at_once_as_cores_the_longest_first(self):
        # quasi-static-each: the 27.5 kPa tests shear slowest, so they are the longest; 9 cases on 2 cores, listed
        # shortest first
        t = dict(self.tests, shear_speed=spec_mod.QUASI_STATIC_EACH, inertial_number_max=3e-3, shear_samples=3,
                 normal_stresses=[82.6e3, 55.05e3, 27.5e3])
        decks = self.backend.shear_decks(self.p, t)
        for name, s, _ in self.backend._cases(t):  # settle 0.8 s, consolidate 0.8 s, bond 0.15 s, then the shear
            want = 0.8 + 0.8 + 0.15 + t["shear_displacement"] / self.backend.evaluation_shear_speed(self.p, t, False, s)
            self.assertAlmostEqual(self.backend.simulated_seconds(decks[name]), want, places=9)
        started, running, most = [], [0], [0]
        lock = threading.Lock()

        def fake_run_case(dem, folder, text, ranks=1):
            with lock:
                started.append(os.path.basename(folder))
                running[0] += 1
                most[0] = max(most[0], running[0])
            time.sleep(0.02)
            with lock:
                running[0] -= 1
            return folder, 0.02

        import lab_runs
        real = lab_runs.run_case
        lab_runs.run_case = fake_run_case
        try:
            with tempfile.TemporaryDirectory() as out:
                b = self.backend.LabBackend(out, t, jobs=2, dem="/x/dem")
                folder, cases, _ = b._run("shear", decks, self.p, b.jobs)
        finally:
            lab_runs.run_case = real
        self.assertEqual([os.path.basename(c) for c in cases], list(decks))  # results in the decks' order
        self.assertEqual(most[0], 2)
        self.assertEqual(started[:3], ["27p5kPa", "27p5kPa_seed12", "27p5kPa_seed13"])
        self.assertEqual(started[-3:], ["82p6kPa", "82p6kPa_seed12", "82p6kPa_seed13"])

    def test_a_finished_evaluation_replays_its_time_as_run_jobs_at_a_time(self):
        # Every case done before (a resumed calibration): 4 cases of 10, 30, 10, 10 s two at a time took at least
        # 30 s (the longest) and about 60 / 2 s; all at once, the old order, it was the longest alone.
        decks = {f"case{i}": f"duration = {i}\n" for i in range(4)}
        with tempfile.TemporaryDirectory() as out:
            b = self.backend.LabBackend(out, self.tests, jobs=2, dem="/x/dem")
            folder = os.path.join(out, "runs", "shear", self.backend._tag(decks))
            for (name, text), took in zip(decks.items(), (10.0, 30.0, 10.0, 10.0)):
                os.makedirs(os.path.join(folder, name))
                with open(os.path.join(folder, name, "deck.toml"), "w") as fh:
                    fh.write(text)
                with open(os.path.join(folder, name, "run.ok"), "w") as fh:
                    fh.write(f"{took:.1f} s\n")
            self.assertEqual(b._run("shear", decks, self.p, 2)[2], 30.0)
            self.assertEqual(b._run("shear", decks, self.p, 1)[2], 60.0)
            with open(os.path.join(folder, "case1", "run.ok"), "w") as fh:
                fh.write("8.0 s\n")
            self.assertEqual(b._run("shear", decks, self.p, 2)[2], 19.0)

    def test_a_pi_lid_reaches_every_test_and_sample_and_the_stores_names(self):
        import calibrate
        pi = dict(self.tests, servo_integral_time=0.02, shear_end_drop=0.15)
        for text in self.backend.shear_decks(self.p, pi).values():
            self.assertIn("integral_time = 0.02\n", text)
        decks, fragments = self.backend.shared_sample_decks(self.p, pi)
        self.assertTrue(fragments and all("integral_time = 0.02\n" in f for f in fragments.values()))
        self.assertTrue(all("integral_time" not in d for d in decks.values()))  # the lid lives in the sample
        self.assertNotIn("integral_time", "".join(self.backend.shear_decks(self.p, self.tests).values()))
        for stage in ("shear", "soil_metal", "holdout"):  # a PI lid's results go to another store
            self.assertNotEqual(calibrate._context(stage, self.p, (), pi),
                                calibrate._context(stage, self.p, (), dict(pi, servo_integral_time=None)))

    def test_sample_scatter_fits_each_sample_alone(self):
        # Three samples on exact lines tan(phi) sigma + c: phi 30, 35, 40 deg and c 20, 24, 28 kPa.
        rows = []
        for seed, phi, c in ((11, 30.0, 20e3), (12, 35.0, 24e3), (13, 40.0, 28e3)):
            for s in (27.5e3, 55.05e3, 82.6e3):
                name = self.decks.kpa_tag(s) + ("" if seed == 11 else f"_seed{seed}")
                rows.append({"folder": f"/x/{name}", "sigma": s, "peak": c + s * math.tan(math.radians(phi))})
        sc = self.backend.sample_scatter(rows)
        self.assertEqual(sc["sample_seeds"], [11, 12, 13])
        for got, want in zip(sc["phi_samples"], (30.0, 35.0, 40.0)):
            self.assertAlmostEqual(got, want, places=9)
        self.assertAlmostEqual(sc["phi_se"], 5.0 / math.sqrt(3.0), places=9)  # sd 5 deg over 3 samples
        self.assertAlmostEqual(sc["c_se"], 4e3 / math.sqrt(3.0), places=4)
        self.assertEqual(self.backend.sample_scatter([r for r in rows if "_seed" not in r["folder"]]), {})  # one sample

    def test_samples_differ_only_in_the_fill_seed(self):
        got = self.backend.shear_decks(self.p, dict(self.tests, shear_samples=3))
        self.assertEqual(sorted(got), sorted(["27p5kPa", "27p5kPa_seed12", "27p5kPa_seed13", "55p05kPa", "55p05kPa_seed12",
                                              "55p05kPa_seed13", "82p6kPa", "82p6kPa_seed12", "82p6kPa_seed13"]))
        self.assertIn("seed = 11\n", got["55p05kPa"])
        self.assertIn("seed = 13\n", got["55p05kPa_seed13"])
        self.assertEqual(got["55p05kPa_seed13"].replace("seed = 13\n", "seed = 11\n"), got["55p05kPa"])


    def test_shared_samples_do_not_depend_on_the_shear_parameters(self):
        tests = dict(self.tests, shear_samples=3, shear_shared_samples=True)
        decks, fragments = self.backend.shared_sample_decks(self.p, tests)
        self.assertEqual(len(decks), 9)
        self.assertEqual(len(fragments), 9)  # one sample per normal stress and seed
        for rel, text in fragments.items():
            # named by the hash of the fragment without its [bed] section; the bed lies beside it
            body = text[:text.index("\n[bed]")]
            self.assertEqual(rel, f"samples/{hashlib.sha1(body.encode()).hexdigest()[:16]}/sample.toml")
            bed = tomllib.loads(text)["bed"]
            self.assertEqual(bed["after_stage"], "consolidate")
            # the bed path is read from the case folder OUT/runs/shear/<tag>/<case>/, the include from the deck beside it
            case = os.path.join("OUT", "runs", "shear", "tag", "case")
            self.assertEqual(os.path.normpath(os.path.join(case, bed["file"])),
                             os.path.normpath(os.path.join("OUT", os.path.dirname(rel), "sample.bed")))
        for name, deck in decks.items():
            (inc,) = tomllib.loads(deck)["include"]
            self.assertIn(os.path.relpath(os.path.normpath(os.path.join("OUT/runs/shear/tag/case", inc)), "OUT"), fragments)
        # a shear point with another friction and bond strength: the same samples, other tests
        other = dict(self.p, friction=0.9, bond_strength=200e3)
        decks2, fragments2 = self.backend.shared_sample_decks(other, tests)
        self.assertEqual(fragments2, fragments)
        self.assertNotEqual(decks2, decks)
        self.assertIn("ball_friction = 0.9\n", decks2["55p05kPa"])
        # what the preparation does use makes new samples: the particle density
        _, fragments3 = self.backend.shared_sample_decks(dict(self.p, density=2900.0), tests)
        self.assertFalse(set(fragments3) & set(fragments))

    def test_soil_metal_shared_samples_serve_every_steel_friction(self):
        tests = dict(self.tests, shear_samples=3, soil_metal_shared_samples=True, steel_friction_rule="wall",
                     shear_speed="quasi-static", inertial_number_max=1e-3)
        decks, fragments = self.backend.shared_sample_decks(self.p, tests, steel_bottom=1.5)
        self.assertEqual(len(decks), 9)
        self.assertEqual(len(fragments), 9)
        decks2, fragments2 = self.backend.shared_sample_decks(self.p, tests, steel_bottom=3.0)
        self.assertEqual(fragments2, fragments)  # another steel friction: the same samples
        self.assertIn("wall = \"bottom.floor\"\nfriction = 3.0\n", decks2["27p5kPa_seed12"])
        # the top half's height sets the speed, as for the soil/metal test's own decks
        v = self.backend.evaluation_shear_speed(self.p, tests, True)
        self.assertTrue(all(f"velocity = [{v!r}, 0.0, 0.0]" in text for text in fragments.values()))
        # not the direct shear's samples: the box has no bottom half
        _, direct = self.backend.shared_sample_decks(self.p, dict(tests, shear_shared_samples=True))
        self.assertFalse(set(direct) & set(fragments))

    def test_quasi_static_speed_puts_the_largest_inertial_number_at_the_bound(self):
        import shear_analysis
        tests = dict(self.tests, shear_speed="quasi-static", inertial_number_max=1e-3)
        d = self.p["radius_min"] + self.p["radius_max"]
        for metal, H in ((False, 0.2), (True, 0.1)):
            v = self.backend.evaluation_shear_speed(self.p, tests, metal)
            inertial = [shear_analysis.inertial_number(v, H, d, self.p["density"], s) for s in tests["normal_stresses"]]
            self.assertAlmostEqual(max(inertial), 1e-3, delta=1e-12)
        # closed form at 27.5 kPa: v = I H / (d sqrt(rho / sigma))
        self.assertAlmostEqual(self.backend.evaluation_shear_speed(self.p, tests, False),
                               1e-3 * 0.2 / (0.025 * math.sqrt(2960.0 / 27.5e3)), delta=1e-12)
        self.assertEqual(self.backend.evaluation_shear_speed(self.p, self.tests, False), 0.02)  # a number stays itself
        decks = self.backend.shear_decks(self.p, tests)
        v = self.backend.evaluation_shear_speed(self.p, tests, False)
        self.assertIn(f"velocity = [{v!r}, 0.0, 0.0]", decks["27p5kPa"])

    def test_quasi_static_each_puts_every_test_at_the_bound(self):
        import shear_analysis
        tests = dict(self.tests, shear_speed="quasi-static-each", inertial_number_max=1e-3)
        d = self.p["radius_min"] + self.p["radius_max"]
        for metal, H in ((False, 0.2), (True, 0.1)):
            speeds = self.backend.evaluation_speeds(self.p, tests, metal)
            self.assertEqual(len(speeds), len(tests["normal_stresses"]))
            for v, s in zip(speeds, tests["normal_stresses"]):
                self.assertAlmostEqual(shear_analysis.inertial_number(v, H, d, self.p["density"], s), 1e-3, delta=1e-12)
            # the smallest stress shears as fast as under "quasi-static", the others faster by sqrt(sigma / sigma_min)
            v_all = self.backend.evaluation_shear_speed(self.p, dict(tests, shear_speed="quasi-static"), metal)
            self.assertAlmostEqual(speeds[0], v_all, delta=1e-15)
            self.assertAlmostEqual(speeds[2] / speeds[0], math.sqrt(82.6 / 27.5), delta=1e-12)
        with self.assertRaises(ValueError):
            self.backend.evaluation_shear_speed(self.p, tests, False)  # which test's?
        decks = self.backend.shear_decks(self.p, tests)
        speeds = self.backend.evaluation_speeds(self.p, tests, False)
        self.assertIn(f"velocity = [{speeds[0]!r}, 0.0, 0.0]", decks["27p5kPa"])
        self.assertIn(f"velocity = [{speeds[2]!r}, 0.0, 0.0]", decks["82p6kPa"])
        # A shared sample holds its walls' shear velocity: the smallest stress's samples serve both modes, the others'
        # are prepared anew for the faster tests.
        _, each = self.backend.shared_sample_decks(self.p, dict(tests, shear_shared_samples=True))
        _, one = self.backend.shared_sample_decks(self.p, dict(tests, shear_speed="quasi-static", shear_shared_samples=True))
        self.assertEqual(len(set(each) & set(one)), 1)
        self.assertIn("target_stress = 27500.0\n", each[next(iter(set(each) & set(one)))])

    def deck_with_tests(self, lines):
        """The synthetic DECK with a [tests] table of `lines`, in a folder removed after the test."""
        tmp = tempfile.TemporaryDirectory()
        self.addCleanup(tmp.cleanup)
        path = os.path.join(tmp.name, "d.toml")
        with open(path, "w") as fh:
            fh.write(DECK.replace("soil_metal_friction_angle = 0.5", f"soil_metal_friction_angle = 0.5\n[tests]\n{lines}", 1))
        return path

    def test_quasi_static_keys(self):
        deck = self.deck_with_tests
        self.assertEqual(spec_mod.load(deck('shear_speed = "quasi-static"'))["tests"]["inertial_number_max"], 1e-3)
        self.assertEqual(spec_mod.load(deck('shear_speed = "quasi-static"\ninertial_number_max = 5e-4'))
                         ["tests"]["inertial_number_max"], 5e-4)
        self.assertIsNone(spec_mod.load(deck("shear_speed = 0.03"))["tests"]["inertial_number_max"])
        self.assertEqual(spec_mod.load(deck('shear_speed = "quasi-static-each"'))["tests"]["inertial_number_max"], 1e-3)
        for lines, message in (('shear_speed = "fast"', 'tests.shear_speed: must be a speed in m/s, "quasi-static" or'),
                               ("shear_speed = 0.03\ninertial_number_max = 1e-3",
                                "tests.inertial_number_max: used only with shear_speed"),
                               ('shear_speed = "quasi-static"\ninertial_number_max = 2.0',
                                "tests.inertial_number_max: must be an inertial number in (0, 1)")):
            with self.assertRaises(spec_mod.SpecError) as e:
                spec_mod.load(deck(lines))
            self.assertIn(message, str(e.exception))

    def test_holdout_samples_key_and_seeds(self):
        self.assertIsNone(spec_mod.load(self.deck_with_tests("holdout_samples = 0"))["tests"]["holdout_samples"])
        self.assertEqual(spec_mod.load(self.deck_with_tests("holdout_samples = 3"))["tests"]["holdout_samples"], 3)
        for value in ("-1", "true", "1.5"):
            with self.assertRaises(spec_mod.SpecError) as e:
                spec_mod.load(self.deck_with_tests(f"holdout_samples = {value}"))
            self.assertIn("tests.holdout_samples: must be an integer >= 0", str(e.exception))
        no_shear = (DECK.replace("friction_angle = 35.56\n", "", 1).replace("cohesion = 23.6e3\n", "", 1)
                    .replace("friction_angle = 1.0\n", "", 1).replace("cohesion = 1.0e3\n", "", 1)
                    .replace("friction = [0.3, 3.0, 1.3]\n", "").replace("bond_strength = [2.0e4, 5.0e5, 130e3]\n", "")
                    + "[fixed]\nfriction = 1.3\nbond_strength = 130e3\n[tests]\nholdout_samples = 2\n")
        tmp = tempfile.TemporaryDirectory()
        self.addCleanup(tmp.cleanup)
        path = os.path.join(tmp.name, "n.toml")
        with open(path, "w") as fh:
            fh.write(no_shear)
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(path)
        self.assertIn("tests.holdout_samples: needs the shear stage", str(e.exception))
        # the held-out samples take the fill seeds after the search's: 14-16 after 11-13, 12 after 11
        tests = dict(self.tests, shear_samples=3, holdout_samples=3)
        held = self.backend.shear_decks(self.p, self.backend.holdout_tests(tests))
        self.assertEqual(sorted(held), sorted(f"{self.decks.kpa_tag(s)}_seed{k}" for s in self.tests["normal_stresses"]
                                             for k in (14, 15, 16)))
        self.assertIn("seed = 16\n", held["82p6kPa_seed16"])
        one = self.backend.shear_decks(self.p, self.backend.holdout_tests(dict(self.tests, holdout_samples=1)))
        self.assertEqual(sorted(one), sorted(f"{self.decks.kpa_tag(s)}_seed12" for s in self.tests["normal_stresses"]))
        self.assertFalse(set(one) & set(self.backend.shear_decks(self.p, self.tests)))

    def test_shared_samples_key(self):
        self.assertIsNone(spec_mod.TEST_DEFAULTS["shear_shared_samples"])

        def deck(value):
            return self.deck_with_tests(f"shear_shared_samples = {value}")
        self.assertIs(spec_mod.load(deck("true"))["tests"]["shear_shared_samples"], True)
        # false is the default, None: a deck that says false keeps the stores of one that says nothing
        self.assertIsNone(spec_mod.load(deck("false"))["tests"]["shear_shared_samples"])
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(deck("1"))
        self.assertIn("tests.shear_shared_samples: must be true or false", str(e.exception))
        self.assertIsNone(spec_mod.TEST_DEFAULTS["soil_metal_shared_samples"])
        self.assertIs(spec_mod.load(self.deck_with_tests("soil_metal_shared_samples = true"))["tests"]
                      ["soil_metal_shared_samples"], True)
        with self.assertRaises(spec_mod.SpecError) as e:
            spec_mod.load(self.deck_with_tests("soil_metal_shared_samples = \"yes\""))
        self.assertIn("tests.soil_metal_shared_samples: must be true or false", str(e.exception))


class ResolutionTest(unittest.TestCase):
    def test_pooled_sd_is_about_each_group_mean(self):
        sd, dof = resolution.pooled_sd([[1.0, 3.0], [10.0, 13.0, 16.0], [7.0]])
        self.assertEqual(dof, 3)  # (2 - 1) + (3 - 1); a group of one adds nothing
        self.assertAlmostEqual(sd, math.sqrt((2.0 + 18.0) / 3.0), places=12)
        self.assertEqual(resolution.pooled_sd([[5.0]]), (None, 0))

    def test_interval_and_samples_needed(self):
        self.assertAlmostEqual(resolution.half_width(2.0, 4, 4), 2.776 * 1.0, places=12)
        self.assertEqual(resolution.t975(200), 1.96)
        self.assertEqual(resolution.samples_needed(2.0, 1.0), 16)
        self.assertEqual(resolution.samples_needed(0.1, 1.0), 1)
        with self.assertRaises(ValueError):
            resolution.t975(0)


class SolverTest(unittest.TestCase):
    def test_broyden_two_targets(self):
        def f(p):  # coupled, nonlinear; the solution is x = 0.7, y = 2.0
            a, b = p["x"] ** 2 + 0.3 * p["y"], math.log(1 + p["y"]) + 0.2 * p["x"]
            return [(a - (0.49 + 0.6)) / 0.01, (b - (math.log(3.0) + 0.14)) / 0.01], {}
        res = broyden.minimize_residuals(f, {"x": (0.0, 2.0), "y": (0.0, 5.0)}, {"x": 1.5, "y": 0.5}, None, 20)
        self.assertEqual(res["status"], "met")
        self.assertAlmostEqual(res["best"]["params"]["x"], 0.7, delta=0.02)
        self.assertAlmostEqual(res["best"]["params"]["y"], 2.0, delta=0.05)

    @staticmethod
    def noisy(calls):
        """Two outputs, smooth and coupled, plus a fixed pseudo-random scatter of up to 0.8 tolerance per point
        (the Mohr-Coulomb fit's scatter); the noise-free solution is x = 0.3, y = 0.6."""
        def f(p):
            calls.append(dict(p))
            h = hashlib.sha1(json.dumps(p, sort_keys=True).encode()).digest()
            e1, e2 = (h[0] / 255.0 - 0.5) * 1.6, (h[1] / 255.0 - 0.5) * 1.6
            a = 10 * (p["x"] - 0.3) + 4 * (p["y"] - 0.6) + 3 * (p["x"] - 0.3) ** 2
            b = -6 * (p["x"] - 0.3) + 8 * (p["y"] - 0.6)
            return [a + e1, b + e2], {}
        return f

    def test_surrogate_meets_noisy_targets_and_resumes(self):
        bounds, x0 = {"x": (0.0, 1.0), "y": (0.0, 1.0)}, {"x": 0.8, "y": 0.1}
        with tempfile.TemporaryDirectory() as d:
            calls = []
            res = surrogate.minimize_residuals(self.noisy(calls), bounds, x0, os.path.join(d, "a.jsonl"), 15)
            self.assertEqual(res["status"], "met")
            self.assertTrue(all(abs(r) <= 1.0 for r in res["best"]["extras"]["residuals"]))
            self.assertAlmostEqual(res["best"]["params"]["x"], 0.3, delta=0.15)
            self.assertAlmostEqual(res["best"]["params"]["y"], 0.6, delta=0.15)
            n = len(calls)
            # Stopped after 3 points, then resumed with the full budget: the stored points are not simulated
            # again, and the search ends where the uninterrupted one did.
            calls2 = []
            stopped = surrogate.minimize_residuals(self.noisy(calls2), bounds, x0, os.path.join(d, "b.jsonl"), 3)
            self.assertEqual(stopped["status"], "budget")
            calls3 = []
            resumed = surrogate.minimize_residuals(self.noisy(calls3), bounds, x0, os.path.join(d, "b.jsonl"), 15)
            self.assertEqual(len(calls3), n - 3)
            self.assertEqual(resumed["best"]["params"], res["best"]["params"])

    def test_shear_start_moves_only_the_shear_stage_start(self):
        deck = DECK + '[search]\nshear_method = "surrogate"\nshear_start = { friction = 2.5 }\n'
        lab = SyntheticLab()
        with tempfile.TemporaryDirectory() as d, contextlib.redirect_stdout(io.StringIO()):
            path = os.path.join(d, "deck.toml")
            with open(path, "w") as fh:
                fh.write(deck)
            result = calibrate.run(spec_mod.load(path), lab, os.path.join(d, "out"), log=lambda *a: None)
        shear = next(st for st in result["stages"] if st["stage"] == "shear")
        self.assertEqual(shear["history"][0]["params"]["friction"], 2.5)
        self.assertEqual(shear["status"], "met")

    def test_surrogate_uses_points_another_method_stored(self):
        bounds, x0 = {"x": (0.0, 1.0), "y": (0.0, 1.0)}, {"x": 0.8, "y": 0.1}
        with tempfile.TemporaryDirectory() as d:
            store = os.path.join(d, "s.jsonl")
            broyden.minimize_residuals(self.noisy([]), bounds, x0, store, 4)
            calls = []
            res = surrogate.minimize_residuals(self.noisy(calls), bounds, x0, store, 16)
            self.assertEqual(res["status"], "met")
            self.assertGreaterEqual(len(res["history"]) - len(calls), 4)  # the 4 stored points, none simulated again
            self.assertFalse(any(c in [h["params"] for h in res["history"][:4]] for c in calls))

    def test_root_1d_unreachable_and_met(self):
        g = lambda p: (math.degrees(math.atan(0.5 * min(p["mu"], 1.3))), {})  # noqa: E731
        r = root_1d.solve(g, "mu", (0.1, 3.0), 1.5, 38.23, 1.0, scale="tan")
        self.assertEqual(r["status"], "unreachable")
        self.assertAlmostEqual(r["y"], math.degrees(math.atan(0.65)), delta=1e-9)
        r = root_1d.solve(lambda p: (3e3 * p["kn"] ** 0.6, {}), "kn", (1e4, 1e6), 3.2e5, 1.12e6, 1e3, scale="log")
        self.assertEqual(r["status"], "met")
        self.assertLessEqual(len(r["history"]), 5)


if __name__ == "__main__":
    unittest.main()
