#!/usr/bin/python3
"""CI: a small, fast direct shear test gives a friction angle inside a band from published DEM results.

ctest entry py_lab_shear runs this file with DEM_EXE set to the built `dem` (it is not named test_*.py, so
the py_calibration discovery, which has no dem, does not pick it up). Without DEM_EXE it fails.

The box (scripts/lab/lab_decks.py small_shear): 150 x 150 mm, halves of 40 mm, 568 unbonded spheres of radii
6-9 mm (about 8 diameters across, 2.7 per half), kn = ks = 1e5 N/m, normal stress 10 kPa held by a servo
lid, frictionless box walls, sheared 25 mm at 20 mm/s. Inertial number I = (v/H) d sqrt(rho/p) = 1.9e-3,
inside the quasi-static regime of mu(I) (the rise of the friction over its I -> 0 value is about
(mu2 - mus) I / I0 ~ 0.26 x 1.9e-3 / 0.28 ~ 0.002, GDR MiDi 2004 / Jop et al. 2006, i.e. 0.1 deg).

Bands (residual angle: the mean of tau/sigma over the last 40 % of the displacement):
  * Published values without walls (periodic quasi-static shear of rolling-free spheres, as recalled from
    these papers: check their figures before tightening a band): frictionless
    spheres mu* = 0.10 (5.7 deg, Peyneau & Roux, PRE 78, 011307, 2008); mu = 0.5 gives a critical-state
    mu* of about 0.36-0.40 (20-22 deg; Chialvo, Sun & Sundaresan, PRE 85, 021305, 2012; Thornton,
    Geotechnique 50, 43, 2000, about 23 deg in triaxial tests at mu = 0.3). These set the lower ends:
    a box cannot read less than the material's own critical-state friction.
  * A direct shear box reads higher than periodic shear (Zhang & Thornton, Geotechnique 57, 343, 2007:
    the boundary stress ratio exceeds that of the shear zone; the wall edges plough through the balls at
    the shear plane, the zone is forced and thin). This box reads about 12 deg at mu = 0 and 34 deg at
    mu = 0.5, i.e. the box adds some 6-12 deg. The upper ends allow intrinsic + 15 deg.
  * The difference mu = 0.5 minus mu = 0 is 14-16 deg in the published periodic values; it must be at
    least 12 deg here. This fails if the engine ignored the friction coefficient, capped the shear force
    wrongly, or if the box's own excess (which does not depend on mu) grew.
"""
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "lab"))

import lab_decks  # noqa: E402
import shear_analysis  # noqa: E402

BAND_MU05 = (20.0, 36.0)  # deg, residual, mu = 0.5
BAND_MU0 = (4.0, 15.0)    # deg, residual, mu = 0
MIN_DIFFERENCE = 12.0     # deg


def run_small(mu, folder):
    dem = os.environ.get("DEM_EXE")
    if not dem:
        raise RuntimeError("DEM_EXE is not set: run this through ctest (entry py_lab_shear)")
    deck = os.path.join(folder, f"mu{mu:g}.toml")
    with open(deck, "w") as fh:
        fh.write(lab_decks.small_shear(mu))
    out = os.path.join(folder, f"mu{mu:g}.h5")
    subprocess.run([dem, "run", deck, "--output", out, "--quiet"], check=True)
    run, _ = shear_analysis.read_run(out)
    return shear_analysis.summary(run, which="tau_bottom", residual_from=0.6)


class SmallShear(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.mu05 = run_small(0.5, cls.tmp.name)
        cls.mu0 = run_small(0.0, cls.tmp.name)
        for name, s in (("mu=0.5", cls.mu05), ("mu=0", cls.mu0)):
            print(f"{name}: sigma {s['sigma']:.0f} Pa, peak phi {s['phi_peak']:.1f} deg, residual phi "
                  f"{s['phi_residual']:.1f} deg, I = {s['inertial']:.1e}", file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_servo_holds_the_normal_stress(self):
        for s in (self.mu05, self.mu0):
            self.assertLess(abs(s["sigma"] - s["target"]) / s["target"], 0.05)

    def test_quasi_static(self):
        for s in (self.mu05, self.mu0):
            self.assertLess(s["inertial"], 1e-2)

    def test_frictional_spheres_in_band(self):
        lo, hi = BAND_MU05
        self.assertGreaterEqual(self.mu05["phi_residual"], lo)
        self.assertLessEqual(self.mu05["phi_residual"], hi)
        self.assertGreaterEqual(self.mu05["phi_peak"], self.mu05["phi_residual"] - 1.0)

    def test_frictionless_spheres_in_band(self):
        lo, hi = BAND_MU0
        self.assertGreaterEqual(self.mu0["phi_residual"], lo)
        self.assertLessEqual(self.mu0["phi_residual"], hi)

    def test_friction_raises_the_angle(self):
        self.assertGreaterEqual(self.mu05["phi_residual"] - self.mu0["phi_residual"], MIN_DIFFERENCE)


if __name__ == "__main__":
    unittest.main(verbosity=2)
