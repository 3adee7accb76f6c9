"""The thesis's transcribed tables (../shared/data, see its README) that the subsoiler report compares with.

Field data at 12.7 Hz only: table 4.5.1 (66 % average reduction) and D.1.1 (two paired runs). D.1.2 and D.2.2
(16.1 Hz) are held out for validation and are not read or invented here; 8.71 Hz has no tabulated field data.
"""
import csv
import os

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_DATA_DIR = os.path.normpath(os.path.join(HERE, "..", "..", "..", "shared", "data"))


def data_dir():
    return os.environ.get("DEM_DATA_DIR", DEFAULT_DATA_DIR)


def read_csv(name, directory=None):
    """Rows (dicts of str) of one transcribed table; its first line is a '# Source:' comment."""
    path = os.path.join(directory or data_dir(), name)
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    return list(csv.DictReader(lines))


def _num(x):
    return float(x) if x not in (None, "") else None


def simulation_tables(directory=None):
    """{(run, frequency_Hz): row} from E.1.1/E.1.2 joined with E.2.1/E.2.2; the baseline is (0, 0.0)."""
    out = {}
    for draft_csv, power_csv in (("table_E_1_1_sim_draft_run1.csv", "table_E_2_1_sim_power_run1.csv"),
                                 ("table_E_1_2_sim_draft_run2.csv", "table_E_2_2_sim_power_run2.csv")):
        powers = {(r["run"], r["frequency_Hz"]): r for r in read_csv(power_csv, directory)}
        for r in read_csv(draft_csv, directory):
            key = (0, 0.0) if r["case"] == "no_vibration" else (int(r["run"]), float(r["frequency_Hz"]))
            p = powers[(r["run"], r["frequency_Hz"])]
            out[key] = {
                "table_run": int(r["run"]),
                "frequency_Hz": float(r["frequency_Hz"]),
                "velocity_ratio": float(r["velocity_ratio"]),
                "draft_N": float(r["draft_force_N"]),
                "draft_reduction_pct": float(r["draft_reduction_pct"]),
                "torque_Nm": float(p["crank_torque_Nm"]),
                "power_W": float(p["power_consumption_W"]),
                "power_ratio": float(p["power_ratio"]),
                # printed as in the source (keeps trailing zeros, e.g. 670.370)
                "printed": {"draft_N": r["draft_force_N"], "draft_reduction_pct": r["draft_reduction_pct"],
                            "torque_Nm": p["crank_torque_Nm"], "power_W": p["power_consumption_W"],
                            "power_ratio": p["power_ratio"], "frequency_Hz": r["frequency_Hz"],
                            "velocity_ratio": r["velocity_ratio"]},
            }
    return out


def simulation_runs(directory=None):
    """Table 6.2.1 rows: [(run, amplitude_mm, velocity_ratio, frequency_Hz)]."""
    return [(int(r["run"]), float(r["amplitude_mm"]), float(r["velocity_ratio"]), float(r["frequency_Hz"]))
            for r in read_csv("table_6_2_1_simulation_runs.csv", directory)]


def field_12p7hz(directory=None):
    """Field results at 12.7 Hz (velocity ratio 2.69, table 4.4.1).

    reduction_pct: table 4.5.1 (66 %); d11_average_pct: D.1.1's printed average (60.2 %); min/max over D.1.1's
    runs (42.4 / 78.0 %) for the error bars of fig. 7.4.1; drafts in N (D.1.1 is in kN)."""
    summary = {float(r["frequency_Hz"]): _num(r["average_draft_reduction_pct"])
               for r in read_csv("table_4_5_1_draft_summary.csv", directory)}
    runs = [r for r in read_csv("table_D_1_1_draft_12p7Hz.csv", directory) if r["test_run"] != "average"]
    avg = [r for r in read_csv("table_D_1_1_draft_12p7Hz.csv", directory) if r["test_run"] == "average"]
    red = [float(r["draft_reduction_pct"]) for r in runs]
    nv = [1000.0 * float(r["draft_no_vib_kN"]) for r in runs]
    wv = [1000.0 * float(r["draft_vib_kN"]) for r in runs]
    vr = [r for r in read_csv("table_4_4_1_test_parameters.csv", directory)
          if r["parameter"] == "velocity_ratio" and float(r["at_frequency_Hz"]) == 12.7]
    return {
        "frequency_Hz": 12.7,
        "velocity_ratio": float(vr[0]["value"]) if vr else 2.69,
        "reduction_pct": summary.get(12.7),
        "d11_average_pct": float(avg[0]["draft_reduction_pct"]) if avg else sum(red) / len(red),
        "reduction_min_pct": min(red), "reduction_max_pct": max(red),
        "draft_no_vib_N": sum(nv) / len(nv), "draft_no_vib_min_N": min(nv), "draft_no_vib_max_N": max(nv),
        "draft_vib_N": sum(wv) / len(wv), "draft_vib_min_N": min(wv), "draft_vib_max_N": max(wv),
        "runs": len(runs),
    }
