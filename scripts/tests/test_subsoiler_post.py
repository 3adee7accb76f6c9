"""Tests of scripts/subsoiler: time-series reading, steady-state window, torque and power (E.2), velocity ratios
(table 6.2.1), the E.x.x table writers, the report and the resumable sweep driver.

Synthetic HDF5 files carry closed-form signals (draft = D0 + a sin(w s), moment about the pivot = M0 cos(w s) + M1,
tine work = its exact integral), so every mean is known by hand. The sweep's runner is injected: no MPI.
Run: /usr/bin/python3 -m unittest discover -s scripts/tests -v   (needs Debian's numpy, h5py, matplotlib)
"""
import contextlib
import csv
import io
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
except ImportError:  # the pyenv python3 has neither; /usr/bin/python3 has both
    HAVE_NUMPY = False

if HAVE_NUMPY:
    import analysis  # noqa: E402
    import cases  # noqa: E402
    import make_decks  # noqa: E402
    import power  # noqa: E402
    import realisations  # noqa: E402
    import report  # noqa: E402
    import series  # noqa: E402
    import steady  # noqa: E402
    import sweep  # noqa: E402
    import tables  # noqa: E402
    import thesis_data  # noqa: E402

DATA_DIR = os.environ.get("DEM_DATA_DIR", "/work/shared/data")
HAVE_DATA = os.path.exists(os.path.join(DATA_DIR, "table_E_1_1_sim_draft_run1.csv"))

SPEED, DEPTH, START_X, T_SETTLE, T_END = 0.889, 0.3, -0.2, 0.5, 2.5
SHARE_LENGTH, RAKE_DEG = 0.15, 23.0
TIP_X0 = START_X + SHARE_LENGTH * math.cos(math.radians(RAKE_DEG))  # src/scenarios/tine.hpp
BIN = (0.0, 2.5)
SURFACE_Z = 1.0
PIVOT_H, ANGLE_DEG = 0.8, 16.7
DT = 1.0e-4


def deck_text(amplitude=0.0, frequency=0.0, crank=0.0, moment_point=None):
    vib = ""
    if frequency > 0:
        vib = (f"\n[tine.vibration]\namplitude = {amplitude}\nfrequency = {frequency}\nvibrating_angle = {ANGLE_DEG}\n"
               f"pivot_height = {PIVOT_H}\ncrank_amplitude = {crank}\n")
    out = f"\n[output]\nmoment_point = {list(moment_point)}\n" if moment_point is not None else ""
    return f"""title = "synthetic"
{out}
[[box]]
name = "bin"
min = [{BIN[0]}, 0.0, 0.0]
max = [{BIN[1]}, 1.0, {SURFACE_Z}]
kn = 1e8
ks = 1e8
[tine]
start_x = {START_X}
y = 0.5
depth = {DEPTH}
speed = {SPEED}
share_length = {SHARE_LENGTH}
rake_angle = {RAKE_DEG}
start_stage = "plough"
{vib}
[[stage]]
name = "settle"
duration = {T_SETTLE}
[[stage]]
name = "plough"
duration = {T_END - T_SETTLE}
"""


def write_h5(path, deck, columns, units=None):
    with h5py.File(path, "w") as f:
        f.create_dataset("/run/deck", data=np.bytes_(deck))
        for k, v in columns.items():
            ds = f.create_dataset(f"/timeseries/{k}", data=np.asarray(v, dtype=float))
            ds.attrs["units"] = np.bytes_((units or {}).get(k, ""))


class Synthetic:
    """Closed-form signals of one run; s = t - T_SETTLE is the tine's time."""

    def __init__(self, D0, a=0.0, frequency=0.0, amplitude=0.0, crank=0.0, M0=0.0, M1=0.0, Fz=250.0, Fz1=0.0,
                 bump_before=None, nv_freq=3.3, nv_amp=20.0, moment_point=None):
        self.t = np.arange(0.0, T_END + 0.5 * DT, DT)
        s = np.maximum(0.0, self.t - T_SETTLE)
        self.frequency, self.amplitude, self.crank = frequency, amplitude, crank
        self.D0, self.a, self.M0, self.M1, self.Fz, self.Fz1 = D0, a, M0, M1, Fz, Fz1
        vib = frequency > 0
        w = 2 * math.pi * (frequency if vib else nv_freq)
        self.w = w
        draft = D0 + (a * np.sin(w * s) if vib else nv_amp * np.sin(w * self.t))
        if bump_before is not None:  # a large transient that the steady window must exclude
            draft = draft + np.where(self.t < bump_before, 1000.0, 0.0)
        r = PIVOT_H / math.cos(math.radians(ANGLE_DEG))
        A = amplitude / r if vib else 0.0
        self.A = A
        m_pivot = (M0 * np.cos(w * s) + M1) if vib else np.full_like(self.t, M1)
        fz = Fz + Fz1 * np.cos(w * s)  # an in-phase part makes the moving-pivot correction matter
        # Engine's column: about the fixed point O (default the pivot at t = 0): M_O = M_P + (P - O) x F (y).
        tip0 = (TIP_X0, 0.5, SURFACE_Z - DEPTH)
        pivot0 = (tip0[0] - PIVOT_H * math.tan(math.radians(ANGLE_DEG)), tip0[2] + PIVOT_H)
        o = (pivot0[0], pivot0[1]) if moment_point is None else (moment_point[0], moment_point[2])
        d_x, d_z = pivot0[0] - o[0] + SPEED * s, pivot0[1] - o[1]
        m_stored = m_pivot - (d_x * fz - d_z * (-draft))
        # Tine work: integral of draft*v - M*Omega, Omega = A w cos(w s) (without the bump).
        if vib:
            work = (SPEED * (D0 * s + a * (1 - np.cos(w * s)) / w)
                    - M0 * A * w * (s / 2 + np.sin(2 * w * s) / (4 * w)) - M1 * A * np.sin(w * s))
        else:
            work = SPEED * D0 * s
        self.columns = {
            "time": self.t,
            "wall.tine.shank.front.fx": -0.3 * draft, "wall.tine.share.fx": -0.7 * draft,
            "wall.tine.shank.front.fz": 0.4 * fz, "wall.tine.share.fz": 0.6 * fz,
            "wall.tine.shank.front.moment": 0.5 * m_stored, "wall.tine.share.moment": 0.5 * m_stored,
            "wall.bin.xmax.fx": np.full_like(self.t, 12345.0), "wall.bin.xmax.fz": np.zeros_like(self.t),
            "wall.bin.xmax.moment": np.zeros_like(self.t),
            "work.tine.shank.front": 0.25 * work, "work.tine.share": 0.75 * work, "work.bin.xmax": np.ones_like(self.t),
            "energy.kinetic": 1.0 + 0.1 * self.t, "energy.kinetic_per_particle": (1.0 + 0.1 * self.t) / 1e5,
            "energy.friction": 2 * self.t, "energy.viscous": 3 * self.t, "intact_bonds": 1000 - self.t,
            "contacts": np.full_like(self.t, 5.0),
            # sphere 4's stress tensor, no tau_max column: eigenvalues -20, -40, -5 kPa -> tau_max 17.5 kPa
            "sphere.s4.sigma_xx": np.full_like(self.t, -30e3), "sphere.s4.sigma_yy": np.full_like(self.t, -30e3),
            "sphere.s4.sigma_zz": np.full_like(self.t, -5e3), "sphere.s4.sigma_xy": np.full_like(self.t, 10e3),
            "sphere.s4.sigma_xz": np.zeros_like(self.t), "sphere.s4.sigma_yz": np.zeros_like(self.t),
        }
        self.deck = deck_text(amplitude, frequency, crank, moment_point)

    def write(self, path):
        write_h5(path, self.deck, self.columns, {"time": "s"})
        return path


def expected_window(frequency):
    t_a = T_SETTLE + (BIN[0] + 2 * DEPTH - TIP_X0) / SPEED
    t_b = min(T_SETTLE + (BIN[1] - DEPTH - TIP_X0) / SPEED, T_END)
    if frequency > 0:
        t_b = t_a + math.floor((t_b - t_a) * frequency) / frequency
    return t_a, t_b


@unittest.skipUnless(HAVE_NUMPY, "needs /usr/bin/python3 with numpy and h5py")
class SeriesAndPowerTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)

    def vib_run(self, **kw):
        args = dict(D0=600.0, a=150.0, frequency=12.7, amplitude=0.030, crank=0.0075, M0=-300.0, M1=40.0,
                    Fz1=500.0, bump_before=1.2)
        args.update(kw)
        syn = Synthetic(**args)
        return syn, series.read_run(syn.write(os.path.join(self.tmp.name, "run1_12p7Hz.h5")))

    def test_reads_columns_and_deck_parameters(self):
        syn, s = self.vib_run()
        self.assertEqual(s.tine_walls, ["tine.shank.front", "tine.share"])  # not the bin's walls
        p = s.params
        self.assertEqual((p.speed, p.amplitude, p.frequency, p.crank_amplitude), (SPEED, 0.030, 12.7, 0.0075))
        self.assertAlmostEqual(p.start_time, T_SETTLE)  # [tine] start_stage = "plough" starts after "settle"
        self.assertEqual(p.bin_x, BIN)
        r = PIVOT_H / math.cos(math.radians(ANGLE_DEG))
        self.assertAlmostEqual(p.r, r, places=12)
        self.assertAlmostEqual(p.angle_amplitude, 0.030 / r, places=12)
        self.assertAlmostEqual(p.L, 0.0075 * r / 0.030, places=12)
        self.assertAlmostEqual(p.L * p.angle_amplitude, 0.0075, places=12)  # L A = crank amplitude
        self.assertAlmostEqual(p.tip_x0, TIP_X0, places=12)
        np.testing.assert_allclose(p.pivot0, (TIP_X0 - PIVOT_H * math.tan(math.radians(ANGLE_DEG)), 0.5,
                                              SURFACE_Z - DEPTH + PIVOT_H), atol=1e-12)
        np.testing.assert_allclose(p.moment_point, p.pivot0)  # the engine's default moment point
        i = 12345
        self.assertAlmostEqual(s.draft[i], -(syn.columns["wall.tine.shank.front.fx"][i] + syn.columns["wall.tine.share.fx"][i]))
        sv = max(0.0, s.time[i] - T_SETTLE)
        self.assertAlmostEqual(s.vertical[i], syn.Fz + syn.Fz1 * math.cos(syn.w * sv), places=9)
        self.assertAlmostEqual(s.moment_pivot[i], syn.M0 * math.cos(syn.w * sv) + syn.M1, places=9)
        self.assertAlmostEqual(s.tine_work[i], syn.columns["work.tine.shank.front"][i] + syn.columns["work.tine.share"][i])
        self.assertAlmostEqual(s.energy("kinetic_per_particle")[i], (1 + 0.1 * s.time[i]) / 1e5)
        self.assertAlmostEqual(s.tau_max("s4")[i], 17.5e3, places=6)
        self.assertAlmostEqual(s.friction[i], 2 * s.time[i])
        self.assertAlmostEqual(s.viscous[i], 3 * s.time[i])
        self.assertAlmostEqual(s.kinetic[i], 1 + 0.1 * s.time[i])
        self.assertAlmostEqual(s.intact_bonds[i], 1000 - s.time[i])

    def test_steady_window_rule_and_mean(self):
        syn, s = self.vib_run()
        w = steady.steady_window(s.time, s.params)
        t_a, t_b = expected_window(12.7)
        self.assertAlmostEqual(w.t_start, t_a, places=12)
        self.assertAlmostEqual(w.t_end, t_b, places=12)
        self.assertEqual(w.periods, round((t_b - t_a) * 12.7))
        self.assertEqual(w.periods, 15)
        self.assertEqual(w.reason_end, "end of data")
        self.assertLess(1.2, w.t_start)
        # Whole periods: the sine averages out, the 1000 N bump before t = 1.2 s is outside.
        self.assertAlmostEqual(steady.window_mean(s.time, s.draft, w.t_start, w.t_end), 600.0, delta=1e-3)
        rel, means = steady.drift(s.time, s.draft, w)
        self.assertEqual(len(means), 15)
        self.assertLess(abs(rel), 1e-5)

    def test_no_vibration_window_mean_is_the_exact_integral(self):
        syn = Synthetic(D0=1000.0)
        s = series.read_run(syn.write(os.path.join(self.tmp.name, "no_vibration.h5")))
        w = steady.steady_window(s.time, s.params)
        t_a, t_b = expected_window(0.0)
        self.assertAlmostEqual(w.t_start, t_a, places=12)
        self.assertAlmostEqual(w.t_end, t_b, places=12)
        self.assertEqual(w.periods, 0)
        exact = 1000.0 + 20.0 * (math.cos(syn.w * t_a) - math.cos(syn.w * t_b)) / (syn.w * (t_b - t_a))
        self.assertAlmostEqual(steady.window_mean(s.time, s.draft, t_a, t_b), exact, delta=1e-5)
        self.assertNotAlmostEqual(exact, 1000.0, delta=0.1)  # a non-trivial correction was checked

    def test_far_wall_ends_the_window(self):
        syn, s = self.vib_run()
        w = steady.steady_window(s.time, s.params, entry=0.3, exit_margin=1.2)
        t_a = T_SETTLE + (0.3 - TIP_X0) / SPEED
        t_b = T_SETTLE + (BIN[1] - 1.2 - TIP_X0) / SPEED
        self.assertEqual(w.reason_end, "far wall")
        self.assertAlmostEqual(w.t_start, t_a, places=12)
        self.assertAlmostEqual(w.t_end, t_a + math.floor((t_b - t_a) * 12.7) / 12.7, places=12)
        with self.assertRaises(ValueError):
            steady.steady_window(s.time, s.params, entry=2.0, exit_margin=0.45)  # empty

    def test_torque_and_power_against_hand_values(self):
        syn, s = self.vib_run()
        res = analysis.analyse("run1_12p7Hz", 1, s)
        r = PIVOT_H / math.cos(math.radians(ANGLE_DEG))
        L = 0.0075 * r / 0.030
        w = 2 * math.pi * 12.7
        # T = -(M/L) Ac cos(w s), M = M0 cos + M1: mean over whole periods -M0 Ac / (2 L) = 300*0.0075/(2L)
        torque = 300.0 * 0.0075 / (2 * L)
        self.assertAlmostEqual(res.torque, torque, delta=1e-6 * torque)
        self.assertAlmostEqual(res.torque, 300.0 * 0.030 / (2 * r), delta=1e-6 * torque)  # = -M0 A / 2
        self.assertAlmostEqual(res.vibration_power, torque * w, delta=1e-6 * torque * w)
        self.assertAlmostEqual(res.draft_power, 600.0 * SPEED, delta=1e-3)
        self.assertAlmostEqual(res.total_power, 600.0 * SPEED + torque * w, delta=1e-3)
        self.assertAlmostEqual(res.work_rate, res.total_power, delta=1e-3 * res.total_power)  # work = its integral
        self.assertEqual([n for n in res.notes if "end of the data" not in n], [])
        self.assertAlmostEqual(res.velocity_ratio, 0.030 * w / SPEED, places=12)
        nv = analysis.analyse("no_vibration", 0, series.read_run(Synthetic(D0=1000.0, nv_amp=0.0).write(
            os.path.join(self.tmp.name, "no_vibration.h5"))))
        self.assertEqual(nv.torque, 0.0)
        analysis.compare_with_baseline([res, nv], nv)
        self.assertAlmostEqual(res.draft_reduction, 40.0, delta=1e-4)
        self.assertAlmostEqual(res.power_ratio, (600.0 * SPEED + torque * w) / (1000.0 * SPEED), delta=1e-6)
        self.assertAlmostEqual(nv.power_ratio, 1.0)

    def test_wrong_moment_reference_is_flagged_by_the_work_check(self):
        syn, s = self.vib_run()
        s.moment_point_moves = True  # pretend the stored moment is already about the moving pivot
        res = analysis.analyse("run1_12p7Hz", 1, s)
        self.assertTrue(any("tine work rate" in n for n in res.notes), res.notes)

    def test_explicit_moment_point_is_translated_to_the_pivot(self):
        syn, s = self.vib_run(moment_point=(0.3, 0.5, 0.2))
        self.assertEqual(s.params.moment_point, (0.3, 0.5, 0.2))
        i = 15000
        sv = s.time[i] - T_SETTLE
        self.assertAlmostEqual(s.moment_pivot[i], syn.M0 * math.cos(syn.w * sv) + syn.M1, places=8)
        res = analysis.analyse("run1_12p7Hz", 1, s)
        self.assertAlmostEqual(res.torque, 300.0 * 0.030 / (2 * s.params.r), delta=1e-5)

    def test_defaults_and_resolved_sidecar(self):
        p = series.params_from_deck({"box": [{"name": "bin", "min": [0, 0, 0], "max": [2, 1, 1.2]}],
                                     "tine": {"vibration": {"frequency": 12.7}}})
        self.assertEqual((p.speed, p.depth, p.amplitude, p.crank_amplitude, p.pivot_height), (0.889, 0.3, 0.03, 0.0075, 0.7))
        self.assertAlmostEqual(p.tip_x0, -0.05)  # deck_tine.cpp: share tip 0.05 m behind the bin
        np.testing.assert_allclose(p.tip0[1:], (0.5, 0.9), atol=1e-12)
        self.assertEqual(series.params_from_deck({"tine": {}}).frequency, 0.0)
        self.assertFalse(series.params_from_deck({"tine": {}}).vibrating)
        # A resolved deck (boxes expanded into bin.* walls) next to the file wins over /run/deck.
        syn = Synthetic(D0=1000.0)
        path = syn.write(os.path.join(self.tmp.name, "no_vibration.h5"))
        resolved = syn.deck.replace("speed = 0.889", "speed = 0.5")
        with open(series.sidecar_deck_path(path), "w") as f:
            f.write(resolved)
        self.assertEqual(series.read_run(path).params.speed, 0.5)
        walls = {"wall": [{"name": "bin.xmin", "vertices": [[0.1, 0, 0], [0.1, 1, 0], [0.1, 1, 1]]},
                          {"name": "bin.xmax", "vertices": [[2.6, 0, 0], [2.6, 1, 0], [2.6, 1, 1]]}]}
        self.assertEqual(series.params_from_deck(walls).bin_x, (0.1, 2.6))

    def test_includes_are_merged_like_the_engine(self):
        d = self.tmp.name
        with open(os.path.join(d, "bed.toml"), "w") as f:
            f.write('[[wall]]\nname = "bin.rear"\nvertices = [[0.0, 0, 0], [0.0, 1, 0], [0.0, 1, 1]]\n'
                    '[[wall]]\nname = "bin.far"\nvertices = [[2.5, 0, 0], [2.5, 1, 0], [2.5, 1, 1]]\n'
                    '[[wall]]\nname = "bin.floor"\nvertices = [[-0.5, 0, 0], [2.5, 0, 0], [2.5, 1, 0]]\n'
                    '[[stage]]\nname = "settle"\nduration = 0.5\n')
        with open(os.path.join(d, "tine.toml"), "w") as f:
            f.write(f'[tine]\nstart_x = {START_X}\ndepth = {DEPTH}\nstart_stage = "plough"\nshare_length = {SHARE_LENGTH}\n')
        main = ('include = ["bed.toml", "tine.toml"]\n[tine.vibration]\namplitude = 0.03\nfrequency = 12.7\n'
                '[[stage]]\nname = "plough"\nduration = 2.0\n')
        with open(os.path.join(d, "run1_12p7Hz.toml"), "w") as f:
            f.write(main)
        syn = Synthetic(D0=600.0, a=150.0, frequency=12.7, amplitude=0.030, crank=0.0075, M0=-300.0)
        syn.deck = main  # /run/deck holds only the deck's own text
        path = syn.write(os.path.join(d, "run1_12p7Hz.h5"))
        with self.assertRaises(ValueError):
            series.read_run(path)  # an incomplete deck is refused, not guessed
        s = series.read_run(path, deck_path=os.path.join(d, "run1_12p7Hz.toml"))
        self.assertEqual([st["name"] for st in s.deck["stage"]], ["settle", "plough"])  # included first
        self.assertEqual(s.params.start_time, 0.5)
        self.assertEqual(s.params.bin_x, (0.0, 2.5))  # rear and far faces, not the longer floor
        self.assertEqual((s.params.frequency, s.params.start_x), (12.7, START_X))

    def test_crank_formulas_pointwise(self):
        p = series.RunParams(speed=SPEED, amplitude=0.04, frequency=9.53, crank_amplitude=0.010, pivot_height=0.8,
                             vibrating_angle_deg=16.7, start_time=0.5)
        t = np.array([0.5, 0.5 + 0.25 / 9.53, 0.6])
        np.testing.assert_allclose(power.crank_arm(t, p), 0.010 * np.cos(2 * math.pi * 9.53 * (t - 0.5)), atol=1e-15)
        self.assertAlmostEqual(power.connecting_rod_force(np.array([50.0]), p)[0], 50.0 / p.L)
        self.assertAlmostEqual(power.crank_torque(t, np.full(3, -50.0), p)[0], 50.0 / p.L * 0.010)
        self.assertAlmostEqual(power.vibration_power(20.224, 6.53), 20.224 * 2 * math.pi * 6.53)


@unittest.skipUnless(HAVE_NUMPY, "needs /usr/bin/python3 with numpy")
class VelocityRatioTest(unittest.TestCase):
    @unittest.skipUnless(HAVE_DATA, "thesis tables not available")
    def test_table_6_2_1_ratios(self):
        for run, amp_mm, vr, f in thesis_data.simulation_runs(DATA_DIR):
            got = power.velocity_ratio(amp_mm / 1000.0, f, 0.889)
            # 12.08 Hz gives 3.4152 (rounds to 3.42): the table used 0.75 x 16.1 = 12.075 Hz (data README item 27)
            self.assertAlmostEqual(got, vr, delta=0.006, msg=f"run {run} {f} Hz")
            f_exact = f if run == 1 else 0.75 * {6.53: 8.71, 9.53: 12.7, 12.08: 16.1, 15: 20, 18: 24}[f]
            self.assertEqual(round(power.velocity_ratio(amp_mm / 1000.0, f_exact, 0.889), 2), vr)
        self.assertAlmostEqual(power.velocity_ratio(0.040, 12.08, 0.889), 3.4152, delta=1e-4)

    def test_which_amplitude_gives_1_85(self):
        self.assertEqual(round(power.velocity_ratio(0.030, 8.71, 0.889), 2), 1.85)
        self.assertEqual(round(power.velocity_ratio(0.0306, 8.71, 0.889), 3), 1.884)  # the share amplitude of 4.4.1
        a = 1.85 * 0.889 / (2 * math.pi * 8.71)
        self.assertAlmostEqual(a, 0.030052, delta=1e-6)

    def test_case_names(self):
        self.assertEqual(len(cases.CASES), 11)
        self.assertEqual(cases.case_name(1, 12.7), "run1_12p7Hz")
        self.assertEqual(cases.case_name(2, 15.0), "run2_15Hz")
        self.assertEqual(cases.parse_case_name("run2_12p08Hz"), (2, 12.08))
        self.assertIsNone(cases.parse_case_name("run3_1Hz"))


@unittest.skipUnless(HAVE_NUMPY and HAVE_DATA, "needs numpy and the thesis tables")
class ThesisTablesTest(unittest.TestCase):
    def setUp(self):
        self.thesis = thesis_data.simulation_tables(DATA_DIR)
        self.field = thesis_data.field_12p7hz(DATA_DIR)

    def test_power_formulas_reproduce_table_E_2(self):
        base = self.thesis[(0, 0.0)]
        self.assertAlmostEqual(power.draft_power(base["draft_N"], 0.889), base["power_W"], delta=1e-3)
        for (run, f), row in self.thesis.items():
            if run == 0:
                continue
            f_exact = f if run == 1 else 0.75 * {6.53: 8.71, 9.53: 12.7, 12.08: 16.1, 15: 20, 18: 24}[f]
            p = power.total_power(row["draft_N"], 0.889, row["torque_Nm"], f_exact)
            if (run, f) == (1, 16.1):  # data README item 29: printed 2383.245 W is 11.6 W below the formula
                self.assertAlmostEqual(p - row["power_W"], 11.6, delta=0.1)
            else:
                self.assertAlmostEqual(p, row["power_W"], delta=0.2, msg=f"run {run} {f} Hz")
            self.assertAlmostEqual(power.power_ratio(row["power_W"], base["power_W"]), row["power_ratio"], delta=0.001)
            self.assertAlmostEqual(power.draft_reduction_pct(row["draft_N"], base["draft_N"]),
                                   row["draft_reduction_pct"], delta=0.01)

    def test_thesis_curves_rise_then_flatten_and_a_line_does_not(self):
        for run in (1, 2):
            x = [v["velocity_ratio"] for k, v in self.thesis.items() if k[0] == run]
            y = [v["draft_reduction_pct"] for k, v in self.thesis.items() if k[0] == run]
            rises, flattens, _ = analysis.rises_then_flattens(x, y)
            self.assertTrue(rises and flattens, f"run {run}")
        self.assertEqual(analysis.rises_then_flattens([1, 2, 3, 4, 5], [10, 20, 30, 40, 50])[:2], (True, False))
        self.assertEqual(analysis.rises_then_flattens([1, 2, 3, 4, 5], [50, 40, 30, 20, 10])[:2], (False, False))

    def test_field_values(self):
        f = self.field
        self.assertEqual((f["reduction_pct"], f["d11_average_pct"]), (66.0, 60.2))
        self.assertEqual((f["reduction_min_pct"], f["reduction_max_pct"]), (42.4, 78.0))
        self.assertAlmostEqual(f["draft_no_vib_N"], 5050.0)
        self.assertAlmostEqual(f["draft_vib_N"], 1955.0)
        self.assertEqual(f["velocity_ratio"], 2.69)

    def fake_result(self, name, run, f, draft, torque):
        w = steady.Window(1.0, 2.0, 10 if run else 0, "far wall")
        r = analysis.CaseResult(name, run, 0.03, f, SPEED, 1.0 + f / 10, w, draft, 0, 0, torque, draft * SPEED,
                                torque * 2 * math.pi * f, draft * SPEED + torque * 2 * math.pi * f, 0, 0)
        return r

    def test_report_says_when_the_reduction_does_not_rise_and_flatten(self):
        res = {}
        for i, (f, red) in enumerate(zip((8.71, 12.7, 16.1, 20.0, 24.0), (40.0, 35.0, 30.0, 25.0, 20.0))):
            r = self.fake_result(f"run1_{i}", 1, f, 500.0, 1.0)
            r.velocity_ratio, r.draft_reduction = power.velocity_ratio(0.03, f, SPEED), red
            res[r.name] = r
        lines = report.shape_lines(res, self.thesis)
        self.assertIn("does NOT rise and then flatten (no rise)", lines[0])
        self.assertIn("run 1 (thesis): rises and then flattens", lines[1])

    def test_table_writers_put_thesis_values_in_their_rows(self):
        res = {"no_vibration": self.fake_result("no_vibration", 0, 0.0, 900.0, 0.0),
               "run1_12p7Hz": self.fake_result("run1_12p7Hz", 1, 12.7, 500.0, 10.0)}
        analysis.compare_with_baseline(res.values(), res["no_vibration"])
        cols, rows = tables.draft_table(1, self.thesis, res, self.field)
        by_label = {r[0]: dict(zip(cols, r)) for r in rows}
        self.assertEqual([r[0] for r in rows], ["No Vibration", "8.71 Hz", "12.7 Hz", "16.1 Hz", "20 Hz", "24 Hz"])
        self.assertEqual(by_label["No Vibration"]["Draft force (N) thesis"], "1002.084")
        self.assertEqual(by_label["8.71 Hz"]["Draft force (N) thesis"], "670.370")
        self.assertEqual(by_label["12.7 Hz"]["Draft force (N) thesis"], "623.876")
        self.assertEqual(by_label["12.7 Hz"]["Draft reduction (%) thesis"], "37.74")
        self.assertEqual(by_label["12.7 Hz"]["Draft force (N) ours"], "500.000")
        self.assertEqual(by_label["12.7 Hz"]["Draft reduction (%) ours"], f"{100 * 400 / 900:.2f}")
        self.assertEqual(by_label["12.7 Hz"]["Field reduction (%) 4.5.1 / D.1.1 avg [min-max]"], "66 / 60.2 [42.4-78]")
        self.assertEqual(by_label["No Vibration"]["Field draft (N) mean [min-max]"], "5050 [4750-5350]")
        self.assertEqual(by_label["12.7 Hz"]["Field draft (N) mean [min-max]"], "1955 [1170-2740]")
        self.assertEqual(by_label["24 Hz"]["Draft force (N) ours"], "")
        self.assertEqual(by_label["24 Hz"]["Field reduction (%) 4.5.1 / D.1.1 avg [min-max]"], "")
        cols, rows = tables.draft_table(2, self.thesis, res, self.field)
        self.assertEqual([r[0] for r in rows], ["6.53 Hz", "9.53 Hz", "12.08 Hz", "15 Hz", "18 Hz"])
        self.assertEqual(dict(zip(cols, rows[1]))["Draft force (N) thesis"], "541.382")
        cols, rows = tables.power_table(1, self.thesis, res)
        by_label = {r[0]: dict(zip(cols, r)) for r in rows}
        self.assertEqual(by_label["16.1 Hz"]["Torque (Nm) thesis"], "18.503")
        self.assertEqual(by_label["16.1 Hz"]["Power cons. (W) thesis"], "2383.245")
        self.assertEqual(by_label["16.1 Hz"]["Power ratio thesis"], "2.675")
        self.assertEqual(by_label["12.7 Hz"]["Torque (Nm) ours"], "10.000")
        self.assertEqual(by_label["No Vibration"]["Power cons. (W) thesis"], "890.853")
        cols, rows = tables.power_table(2, self.thesis, res)
        self.assertEqual(dict(zip(cols, rows[4]))["Torque (Nm) thesis"], "25.192")
        md = tables.markdown("E.2.2", cols, rows)
        self.assertIn("| 18 Hz | 5.09 | 25.192 | 3341.630 | 3.751 |", md)


def write_run1_sweep(d):
    """The no-vibration case (1000 N) and run 1 at 12.7 Hz (600 N) as synthetic series in directory d."""
    Synthetic(D0=1000.0).write(os.path.join(d, "no_vibration.h5"))
    Synthetic(D0=600.0, a=150.0, frequency=12.7, amplitude=0.03, crank=0.0075, M0=-300.0).write(
        os.path.join(d, "run1_12p7Hz.h5"))


@unittest.skipUnless(HAVE_NUMPY and HAVE_DATA, "needs numpy, h5py, matplotlib and the thesis tables")
class ReportTest(unittest.TestCase):
    def test_report_on_a_synthetic_sweep(self):
        with tempfile.TemporaryDirectory() as d:
            write_run1_sweep(d)
            Synthetic(D0=550.0, a=150.0, frequency=9.53, amplitude=0.04, crank=0.010, M0=-300.0).write(
                os.path.join(d, "run2_9p53Hz.h5"))
            Synthetic(D0=1.0).write(os.path.join(d, "scratch.h5"))  # not a case name: ignored
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                rc = report.main([d, "--data-dir", DATA_DIR])
            self.assertEqual(rc, 0)
            out = os.path.join(d, "report")
            for f in ("table_E_1_1.md", "table_E_1_1.csv", "table_E_1_2.csv", "table_E_2_1.csv", "table_E_2_2.md",
                      "results.csv", "summary.md", "fig_7_4_1_draft_reduction.png", "fig_7_4_2_power_ratio.png",
                      "fig_7_5_1_tine_work.png", "fig_7_6_1_kinetic_energy.png", "fig_7_6_2_tau_max_sphere4.png",
                      "fig_E_1_1_draft_vs_time.png"):
                self.assertTrue(os.path.getsize(os.path.join(out, f)) > 0, f)
            with open(os.path.join(out, "table_E_1_1.csv")) as f:
                rows = list(csv.reader(f))
            row = dict(zip(rows[0], rows[3]))  # header, No Vibration, 8.71, 12.7
            self.assertEqual(row["Frequency"], "12.7 Hz")
            self.assertEqual(row["Draft force (N) ours"], "600.000")
            text = buf.getvalue()
            self.assertIn("Missing cases: run1_8p71Hz", text)
            self.assertIn("scratch", text)
            self.assertIn("shape not judged", text)  # one case per run is not enough to judge fig. 7.4.1's shape


@unittest.skipUnless(HAVE_NUMPY, "needs numpy, h5py and matplotlib")
class ReportWithoutDataTest(unittest.TestCase):
    def test_missing_data_directory_leaves_out_the_thesis_and_says_so(self):
        # A clone that is not beside the project's shared/ folder: our numbers, and the reason the thesis's are absent.
        with tempfile.TemporaryDirectory() as d:
            write_run1_sweep(d)
            missing = os.path.join(d, "no_such_data")
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                rc = report.main([d, "--data-dir", missing, "--no-figures"])
            self.assertEqual(rc, 0)
            self.assertIn(missing, err.getvalue())
            with open(os.path.join(d, "report", "summary.md")) as f:
                self.assertIn("left out: no data directory " + missing, f.read())
            with open(os.path.join(d, "report", "table_E_1_1.csv")) as f:
                rows = list(csv.reader(f))
            row = dict(zip(rows[0], rows[3]))  # header, No Vibration, 8.71, 12.7
            self.assertEqual(row["Draft force (N) ours"], "600.000")
            self.assertEqual(row["Draft force (N) thesis"], "")  # the CSV leaves what is unknown empty


@unittest.skipUnless(HAVE_NUMPY, "needs /usr/bin/python3")
class SweepTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)
        self.decks = os.path.join(self.tmp.name, "decks")
        self.out = os.path.join(self.tmp.name, "out")
        os.makedirs(self.decks)
        os.makedirs(self.out)
        for name in ("no_vibration", "run1_12p7Hz", "run2_9p53Hz"):
            with open(os.path.join(self.decks, name + ".toml"), "w") as f:
                f.write(f'title = "{name}"\n')
        self.calls = []
        self.rc = {}

    def runner(self, cmd, env, log_path, cwd):
        self.assertEqual(cwd, sweep.REPO)
        self.calls.append(cmd)
        self.assertEqual(env.get("OMPI_ALLOW_RUN_AS_ROOT") == "1", os.geteuid() == 0)
        restart = cmd[cmd.index("--restart") + 1] if "--restart" in cmd else None
        return self.rc.get(restart, 0)

    def resolver(self, dem, deck, env, cwd):
        self.assertEqual(dem, "/x/DEM")
        with open(deck) as f:
            text = f.read()
        return (2, "bad deck") if "bad" in text else (0, "# resolved\n" + text)

    def sweep(self, *extra):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            rc = sweep.main(["--decks", self.decks, "--out", self.out, "--ranks", "3", "--dem", "/x/DEM", *extra],
                            runner=self.runner, report_main=lambda argv: self.calls.append(["report", *argv]),
                            resolver=self.resolver)
        return rc, buf.getvalue()

    def test_skips_done_resumes_newest_and_starts_fresh(self):
        deck = os.path.join(self.decks, "no_vibration.toml")
        with open(os.path.join(self.out, "no_vibration.done"), "w") as f:
            json.dump({"deck_sha256": sweep.deck_hash(deck)}, f)
        ck = os.path.join(self.out, "run1_12p7Hz.ckpt")
        os.makedirs(ck)
        for step, mtime in ((100, 3000), (300, 1000), (200, 2000)):  # newest by step, not by mtime
            p = os.path.join(ck, f"dem-{step:09d}.ckpt")
            open(p, "w").close()
            os.utime(p, (mtime, mtime))
        open(os.path.join(ck, "dem-000000400.ckpt.tmp"), "w").close()  # a half-written one is not a checkpoint
        rc, text = self.sweep("--cases", "no_vibration,run1_12p7Hz,run2_9p53Hz")
        self.assertEqual(rc, 0)
        runs = [c for c in self.calls if c[0] != "report"]
        self.assertEqual(len(runs), 2)
        self.assertIn("no_vibration: done already", text)
        resumed, fresh = runs
        self.assertEqual(resumed[:6], ["mpiexec", "-n", "3", "--oversubscribe", "/x/DEM", "run"])
        self.assertEqual(resumed[resumed.index("--restart") + 1], os.path.join(ck, "dem-000000300.ckpt"))
        self.assertEqual(resumed[resumed.index("--output") + 1], os.path.join(self.out, "run1_12p7Hz.h5"))
        self.assertEqual(resumed[resumed.index("--checkpoint-dir") + 1], ck)
        self.assertNotIn("--restart", fresh)
        self.assertEqual(fresh[6], os.path.join(self.decks, "run2_9p53Hz.toml"))
        for name in ("run1_12p7Hz", "run2_9p53Hz"):
            with open(os.path.join(self.out, name + ".done")) as f:
                self.assertEqual(json.load(f)["deck_sha256"], sweep.deck_hash(os.path.join(self.decks, name + ".toml")))
        self.assertEqual(self.calls[-1], ["report", self.out, "--decks", self.decks])
        with open(os.path.join(self.out, "run2_9p53Hz.resolved.toml")) as f:  # read by series.read_run
            self.assertEqual(f.read(), '# resolved\ntitle = "run2_9p53Hz"\n')
        # Second pass: everything selected is done, nothing runs.
        self.calls.clear()
        rc, text = self.sweep()
        self.assertEqual(rc, 1)  # without --cases all 11 are selected, and 8 decks are missing
        self.assertIn("run1_24Hz: no deck", text)
        self.assertEqual([c for c in self.calls if c[0] != "report"], [])

    def test_failed_run_leaves_no_marker_and_refused_checkpoint_falls_back(self):
        ck = os.path.join(self.out, "run1_12p7Hz.ckpt")
        os.makedirs(ck)
        newest, older = os.path.join(ck, "dem-000000200.ckpt"), os.path.join(ck, "dem-000000100.ckpt")
        open(newest, "w").close()
        open(older, "w").close()
        self.rc = {newest: 2, older: 137}  # newest refused (corrupt); the older one is killed
        rc, _ = self.sweep("--cases", "run1_12p7Hz", "--no-report")
        self.assertEqual(rc, 1)
        self.assertEqual([c[c.index("--restart") + 1] for c in self.calls], [newest, older])
        self.assertFalse(os.path.exists(os.path.join(self.out, "run1_12p7Hz.done")))
        self.calls.clear()
        self.rc = {newest: 2, older: 2}  # both refused: a fresh start
        rc, _ = self.sweep("--cases", "run1_12p7Hz", "--no-report")
        self.assertEqual(rc, 0)
        self.assertEqual(len(self.calls), 3)
        self.assertNotIn("--restart", self.calls[-1])

    def test_changed_deck_reruns_and_sets_stale_checkpoints_aside(self):
        deck = os.path.join(self.decks, "run2_9p53Hz.toml")
        with open(os.path.join(self.out, "run2_9p53Hz.done"), "w") as f:
            json.dump({"deck_sha256": "old"}, f)
        with open(os.path.join(self.out, "run2_9p53Hz.started"), "w") as f:
            json.dump({"deck_sha256": "old"}, f)
        ck = os.path.join(self.out, "run2_9p53Hz.ckpt")
        os.makedirs(ck)
        open(os.path.join(ck, "dem-000000100.ckpt"), "w").close()
        rc, _ = self.sweep("--cases", "run2_9p53Hz", "--no-report", "--checkpoint-every", "500")
        self.assertEqual(rc, 0)
        self.assertEqual(len(self.calls), 1)
        self.assertNotIn("--restart", self.calls[0])
        self.assertEqual(self.calls[0][self.calls[0].index("--checkpoint-every") + 1], "500")
        self.assertTrue(os.path.exists(os.path.join(ck + ".stale", "dem-000000100.ckpt")))
        with open(os.path.join(self.out, "run2_9p53Hz.done")) as f:
            self.assertEqual(json.load(f)["deck_sha256"], sweep.deck_hash(deck))

    def test_a_deck_that_fails_dem_check_is_not_run(self):
        with open(os.path.join(self.decks, "run1_12p7Hz.toml"), "w") as f:
            f.write('title = "bad"\n')
        rc, text = self.sweep("--cases", "run1_12p7Hz", "--no-report")
        self.assertEqual(rc, 1)
        self.assertEqual(self.calls, [])
        self.assertIn("bad deck", text)
        self.assertFalse(os.path.exists(os.path.join(self.out, "run1_12p7Hz.done")))

    def test_decks_are_matched_by_run_and_frequency(self):
        for stem in ("run1_20p0Hz", "bed_thesis", "tine_thesis"):
            with open(os.path.join(self.decks, stem + ".toml"), "w") as f:
                f.write("title = 'x'\n")
        listed = dict(sweep.list_decks(self.decks))
        self.assertEqual(len(listed), 11)
        self.assertEqual(listed["run1_20p0Hz"], os.path.join(self.decks, "run1_20p0Hz.toml"))
        self.assertNotIn("bed_thesis", listed)
        self.assertIsNone(listed["run1_24Hz"])
        self.assertEqual(sweep.list_decks(self.decks, ["run1_20Hz"]), [("run1_20p0Hz", os.path.join(self.decks, "run1_20p0Hz.toml"))])
        self.assertEqual(cases.case_of("run2_15p0Hz").name, "run2_15Hz")

    def test_unknown_case_is_refused(self):
        with self.assertRaises(SystemExit):
            self.sweep("--cases", "run3_1Hz")


def write_results_csv(path, rows):
    """A report.py results.csv with the columns realisations.py reads: rows of (name, run, frequency, ratio, draft,
    reduction, power ratio)."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["name", "run", "amplitude", "frequency", "velocity_ratio", "draft", "draft_reduction", "power_ratio"])
        for name, run, freq, ratio, draft, red, pr in rows:
            w.writerow([name, run, 0.0, freq, ratio, draft, red, pr])


@unittest.skipUnless(HAVE_NUMPY, "needs numpy and matplotlib")
class RealisationsTest(unittest.TestCase):
    # Three beds; run 2's reductions are a rising-then-flat curve plus a known offset per bed (-1, 0, +1 points),
    # so the mean is the curve and the sample sd is exactly 1 at every case.
    CURVE = [(6.53, 1.85, 30.0), (9.53, 2.69, 38.0), (12.08, 3.41, 41.0), (15.0, 4.24, 41.5), (18.0, 5.09, 41.2)]

    def beds(self, d):
        paths = []
        for i, off in enumerate((-1.0, 0.0, 1.0)):
            rows = [("no_vibration", 0, 0.0, 0.0, 900.0 + 10 * i, 0.0, 1.0)]
            rows += [(f"run2_{cases.frequency_tag(f)}Hz", 2, f, r, 600.0 - red + 3 * off, red + off, 1.5 + 0.1 * off)
                     for f, r, red in self.CURVE]
            paths.append(os.path.join(d, f"seed{i}", "report", "results.csv"))
            write_results_csv(paths[-1], rows)
        return [os.path.dirname(os.path.dirname(p)) for p in paths]  # the sweep directories: report/ is looked in

    def test_mean_sd_and_steps_are_those_of_the_construction(self):
        with tempfile.TemporaryDirectory() as d:
            rows = realisations.combine([realisations.read_results(realisations.results_path(p)) for p in self.beds(d)])
            self.assertEqual([x["case"] for x in rows][0], "no_vibration")
            run2 = [x for x in rows if x["run"] == 2]
            self.assertEqual(len(run2), 5)
            for x, (_, _, red) in zip(run2, self.CURVE):
                self.assertEqual(x["n"], 3)
                self.assertAlmostEqual(x["draft_reduction_mean"], red, places=12)
                self.assertAlmostEqual(x["draft_reduction_sd"], 1.0, places=12)
                self.assertAlmostEqual(x["draft_reduction_se"], 1.0 / math.sqrt(3.0), places=12)
                self.assertAlmostEqual(x["draft_sd"], 3.0, places=12)
            st = realisations.steps(rows, 2)
            self.assertAlmostEqual(st[0][2], 8.0, places=12)
            self.assertAlmostEqual(st[0][3], math.sqrt(2.0 / 3.0), places=12)
            self.assertIn("rises and then flattens", realisations.shape(rows, 2))

    def test_report_files_and_a_missing_bed(self):
        with tempfile.TemporaryDirectory() as d:
            dirs = self.beds(d)
            out = os.path.join(d, "out")
            buf = io.StringIO()
            with contextlib.redirect_stdout(buf):
                rc = realisations.main(dirs + ["--out", out, "--labels", "a,b,c", "--data-dir", DATA_DIR])
            self.assertEqual(rc, 0)
            for f in ("realisations.md", "realisations.csv", "fig_7_4_1_realisations.png"):
                self.assertTrue(os.path.getsize(os.path.join(out, f)) > 0, f)
            self.assertIn("| run2_9p53Hz | 2.69 | 3 | ", buf.getvalue())
            with open(os.path.join(out, "realisations.csv")) as f:
                got = {r["case"]: r for r in csv.DictReader(f)}
            self.assertAlmostEqual(float(got["run2_15Hz"]["draft_reduction_mean"]), 41.5, places=9)
            err = io.StringIO()
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
                rc = realisations.main([dirs[0], os.path.join(d, "nowhere"), "--out", out, "--no-figures"])
            self.assertEqual(rc, 2)
            self.assertIn("nowhere", err.getvalue())


@unittest.skipUnless(HAVE_NUMPY, "needs /usr/bin/python3")
class MakeDecksTest(unittest.TestCase):
    INPUTS = os.path.join(os.path.dirname(os.path.dirname(HERE)), "inputs", "subsoiler")

    def test_the_checked_in_thesis_decks_are_what_the_script_writes(self):
        with tempfile.TemporaryDirectory() as d:
            make_decks.write_thesis(d, make_decks.THESIS_SEED, "runs/beds/thesis.bed", "runs/subsoiler",
                                    "soil_thesis.toml")
            for name in sorted(os.listdir(d)):
                with open(os.path.join(d, name)) as a, open(os.path.join(self.INPUTS, name)) as b:
                    self.assertEqual(a.read(), b.read(), name)
            self.assertEqual(len(os.listdir(d)), 13)  # bed, tine and the 11 cases

    def test_another_seed_changes_the_pour_the_bed_file_and_the_outputs_only(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "seed7")
            with contextlib.redirect_stdout(io.StringIO()):
                self.assertEqual(make_decks.main(["--seed", "7", "--out", out]), 0)
            for name in ("bed_thesis.toml", "tine_thesis.toml", "run2_9p53Hz.toml"):
                with open(os.path.join(out, name)) as a, open(os.path.join(self.INPUTS, name)) as b:
                    new, old = a.read().splitlines(), b.read().splitlines()
                self.assertEqual(len(new), len(old))
                changed = [(o, n) for o, n in zip(old, new) if o != n]
                for o, n in changed:
                    self.assertTrue(n.startswith(("seed = 7", "file = \"runs/beds/thesis_seed7.bed\"", "include = ",
                                                  "file = \"runs/subsoiler_seed7/", "snapshot_file = \"runs/subsoiler_seed7/",
                                                  "checkpoint_dir = \"runs/checkpoints_seed7/")), (o, n))
                if name == "tine_thesis.toml":
                    self.assertEqual(changed, [])
            with open(os.path.join(out, "bed_thesis.toml")) as f:
                include = next(line for line in f if line.startswith("include = "))
            soil = include.split('"')[1]
            self.assertTrue(os.path.samefile(os.path.join(out, soil), os.path.join(self.INPUTS, "soil_thesis.toml")))
            with contextlib.redirect_stderr(io.StringIO()), self.assertRaises(SystemExit):
                make_decks.main(["--seed", "2026", "--out", out])  # the checked-in bed's seed


if __name__ == "__main__":
    unittest.main()
