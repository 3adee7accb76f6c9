"""Tables E.1.1, E.1.2 (draft) and E.2.1, E.2.2 (power) with the thesis's values, the field's and ours side by side.

Each table is (columns, rows) where every row is a list of already formatted cells ("" = no value); the same
rows go to Markdown and CSV. Rows follow the thesis's order: E.x.1 = no vibration + run 1 (30 mm),
E.x.2 = run 2 (40 mm, no baseline row: its reductions and ratios are relative to the one no-vibration run, as
in the thesis; data README item 28). Field data exist only at 12.7 Hz (tables 4.5.1, D.1.1), so only that row
of E.1.1 (and the no-vibration row, for the field's no-vibration draft) has field cells.
"""
import csv

from cases import CASES

DRAFT_COLUMNS = ["Frequency", "Velocity ratio (thesis)", "Draft force (N) thesis", "Draft reduction (%) thesis",
                 "Velocity ratio (ours)", "Draft force (N) ours", "Draft reduction (%) ours",
                 "Window (s)", "Steady", "Field draft (N) mean [min-max]",
                 "Field reduction (%) 4.5.1 / D.1.1 avg [min-max]"]
POWER_COLUMNS = ["Frequency", "Velocity ratio (thesis)", "Torque (Nm) thesis", "Power cons. (W) thesis",
                 "Power ratio thesis", "Torque (Nm) ours", "Vibration power (W) ours", "Draft power (W) ours",
                 "Power cons. (W) ours", "Power ratio ours", "Tine work rate (W) ours"]


def _f(x, spec):
    return "" if x is None or x != x else format(x, spec)


def _label(case):
    return "No Vibration" if case.run == 0 else f"{case.frequency_hz:g} Hz"


def _cases(table_run):
    """Cases of E.x.1 (table_run 1: baseline + run 1) or E.x.2 (run 2)."""
    return [c for c in CASES if (c.run in (0, 1) if table_run == 1 else c.run == 2)]


def draft_table(table_run, thesis, results, field=None):
    """E.1.1 (table_run=1) or E.1.2 (table_run=2). thesis: thesis_data.simulation_tables(); results: {case: CaseResult}."""
    rows = []
    for c in _cases(table_run):
        t = thesis.get((c.run, c.frequency_hz))
        r = results.get(c.name)
        row = [_label(c),
               t["printed"]["velocity_ratio"] if t else "",
               t["printed"]["draft_N"] if t else "",
               t["printed"]["draft_reduction_pct"] if t else "",
               _f(r.velocity_ratio, ".3f") if r else "",
               _f(r.draft, ".3f") if r else "",
               _f(r.draft_reduction, ".2f") if r else "",
               f"{r.window.t_start:.3f}-{r.window.t_end:.3f}" if r else "",
               ("yes" if r.steady else "NO") if r else "", "", ""]
        if field and c.run == 0:
            row[9] = f"{field['draft_no_vib_N']:.0f} [{field['draft_no_vib_min_N']:.0f}-{field['draft_no_vib_max_N']:.0f}]"
        if field and c.run == 1 and abs(c.frequency_hz - field["frequency_Hz"]) < 1e-9:
            row[9] = f"{field['draft_vib_N']:.0f} [{field['draft_vib_min_N']:.0f}-{field['draft_vib_max_N']:.0f}]"
            row[10] = (f"{field['reduction_pct']:g} / {field['d11_average_pct']:g} "
                       f"[{field['reduction_min_pct']:g}-{field['reduction_max_pct']:g}]")
        rows.append(row)
    return DRAFT_COLUMNS, rows


def power_table(table_run, thesis, results):
    """E.2.1 (table_run=1) or E.2.2 (table_run=2)."""
    rows = []
    for c in _cases(table_run):
        t = thesis.get((c.run, c.frequency_hz))
        r = results.get(c.name)
        rows.append([_label(c),
                     t["printed"]["velocity_ratio"] if t else "",
                     t["printed"]["torque_Nm"] if t else "",
                     t["printed"]["power_W"] if t else "",
                     t["printed"]["power_ratio"] if t else "",
                     _f(r.torque, ".3f") if r else "",
                     _f(r.vibration_power, ".3f") if r else "",
                     _f(r.draft_power, ".3f") if r else "",
                     _f(r.total_power, ".3f") if r else "",
                     _f(r.power_ratio, ".3f") if r else "",
                     _f(r.work_rate, ".3f") if r else ""])
    return POWER_COLUMNS, rows


def markdown(title, columns, rows):
    lines = [f"**{title}**", "", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell if cell != "" else "—" for cell in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_csv(path, columns, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        w.writerows(rows)
