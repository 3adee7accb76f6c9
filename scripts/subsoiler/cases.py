"""The 11 simulated cases of thesis table 6.2.1 and how their files are named.

Case id = deck stem = output stem:
    no_vibration                       the baseline (no [tine.vibration], or frequency 0)
    run1_<f>Hz   (30 mm amplitude)     f = 8p71, 12p7, 16p1, 20, 24
    run2_<f>Hz   (40 mm amplitude)     f = 6p53, 9p53, 12p08, 15, 18
The frequency is written as printed in table 6.2.1 with "." -> "p" (12.7 Hz -> 12p7Hz). A file name is matched
to its case by run and frequency, so run1_20p0Hz and run1_20Hz both name the 20 Hz case of run 1.
Deck:  <decks>/<stem>.toml      Outputs: <out>/<stem>.h5, <out>/<stem>.ckpt/, <out>/<stem>.done (stem = deck's)
"""
from dataclasses import dataclass
import re


@dataclass(frozen=True)
class Case:
    name: str
    run: int              # 0 for the baseline
    amplitude_mm: float   # at the share (table 6.2.1); 0 for the baseline
    frequency_hz: float   # 0 for the baseline
    velocity_ratio: float  # as printed in table 6.2.1; 0 for the baseline


def frequency_tag(f):
    """12.7 -> '12p7', 20.0 -> '20' (as printed in table 6.2.1)."""
    text = f"{f:g}"
    return text.replace(".", "p")


def case_name(run, frequency_hz):
    if run == 0:
        return "no_vibration"
    return f"run{run}_{frequency_tag(frequency_hz)}Hz"


# Table 6.2.1 (velocity ratio, run-1 frequency, run-2 frequency).
_TABLE_6_2_1 = [(1.85, 8.71, 6.53), (2.69, 12.7, 9.53), (3.41, 16.1, 12.08), (4.24, 20.0, 15.0), (5.09, 24.0, 18.0)]
RUN_AMPLITUDE_MM = {1: 30.0, 2: 40.0}

CASES = [Case("no_vibration", 0, 0.0, 0.0, 0.0)]
for _run in (1, 2):
    for _vr, _f1, _f2 in _TABLE_6_2_1:
        _f = _f1 if _run == 1 else _f2
        CASES.append(Case(case_name(_run, _f), _run, RUN_AMPLITUDE_MM[_run], _f, _vr))
BY_NAME = {c.name: c for c in CASES}

_NAME_RE = re.compile(r"^(no_vibration|run([12])_([0-9]+(?:p[0-9]+)?)Hz)$")


def parse_case_name(name):
    """'run2_9p53Hz' -> (2, 9.53); 'no_vibration' -> (0, 0.0); anything else -> None."""
    m = _NAME_RE.match(name)
    if not m:
        return None
    if m.group(1) == "no_vibration":
        return 0, 0.0
    return int(m.group(2)), float(m.group(3).replace("p", "."))


def case_of(name):
    """The Case a file stem names (by run and frequency), or None."""
    key = parse_case_name(name)
    if key is None:
        return None
    for c in CASES:
        if c.run == key[0] and abs(c.frequency_hz - key[1]) < 1e-9:
            return c
    return None
