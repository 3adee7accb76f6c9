"""One subsoiler run's time series (HDF5 written by src/parallel/parallel_run.cpp) and its deck parameters.

    s = read_run("out/run1_12p7Hz.h5")
    s.time, s.draft, s.vertical, s.moment_pivot, s.tine_work, s.params.velocity_ratio, ...

Conventions (thesis E.1 and the engine's columns):
- Tine walls are the walls named "tine" or "tine.<anything>". Column wall.<name>.fx is the force of the balls
  ON the wall (src/core/wall_contacts.cpp). The tine travels in +x, so the soil pushes it in -x:
  draft = -sum(wall.tine*.fx), positive like the thesis's tables E.1.1/E.1.2 (E.1 "sum of the forces in the x
  direction"; the thesis gives no sign). vertical = sum(wall.tine*.fz) as stored (+z up).
- wall.<name>.moment is about the deck's FIXED [output] moment_point O (by default the pivot's position when the
  tine starts, src/deck/deck_tine.cpp) and moment_axis (+y). The pivot travels with the tine, so the moment about
  the pivot's current position P(t) (E.1 "moment around an axis running through the point resembling the pivot
  point") is, from M_P = M_O - (P - O) x F (y component), d = P(t) - O:
      M_pivot(t) = M_stored(t) + d_x(t) * Fz(t) - d_z(t) * Fx(t),   P(t) = pivot0 + (speed * s, 0, 0),
  s = max(0, t - start_time). Pass moment_point_moves=True if the engine ever reports the moment about the
  moving pivot itself.
- tine_work = sum(work.tine*), the work done BY the tine on the balls (J).

Which deck: /run/deck is the deck's own text; a deck that `include`s fragments, or leaves [tine] keys at their
defaults, is only complete in its resolved form. read_run therefore prefers, in order: the resolved_deck argument,
a sidecar <file stem>.resolved.toml next to the HDF5 file (sweep.py writes it with `dem check`), a /run/deck_resolved
dataset, and /run/deck. A /run/deck that `include`s fragments is merged with them (merge_includes, the rules of
src/deck/deck_include.hpp) when deck_path says where the deck file is; otherwise it is refused. Keys still missing
take the engine's defaults (TINE_DEFAULTS, from TineSpec in src/core/spec.hpp; a resolved deck needs none).
"""
from dataclasses import dataclass, field
import math
import os
import tomllib

import numpy as np

try:
    import h5py
except ImportError as err:  # pyenv python3 ahead of /usr/bin/python3
    raise SystemExit(f"error: {err}; run with /usr/bin/python3 (Debian python3-h5py)")


def _text(value):
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bytes, np.bytes_)):
        return value.decode("utf-8", errors="replace")
    return str(value)


# TineSpec defaults (src/core/spec.hpp) for a deck that is not resolved.
TINE_DEFAULTS = {"depth": 0.30, "speed": 0.889, "share_length": 0.15, "rake_angle": 23.0, "start": 0.0}
VIBRATION_DEFAULTS = {"amplitude": 0.030, "frequency": 0.0, "vibrating_angle": 16.7, "pivot_height": 0.70,
                      "crank_amplitude": 0.0075}
START_CLEARANCE = 0.05  # m, deck_tine.cpp kStartClearance: default gap between the share tip and the bin


@dataclass
class RunParams:
    """[tine] and [tine.vibration] of one deck, with the derived quantities of the team's convention."""
    speed: float = 0.0              # m/s, [tine] speed (+x)
    amplitude: float = 0.0          # m, share-tip amplitude ([tine.vibration] amplitude)
    frequency: float = 0.0          # Hz
    crank_amplitude: float = math.nan  # m, crank moment-arm amplitude of E.2.2 (7.5 mm run 1, 10 mm run 2)
    pivot_height: float = math.nan  # m, pivot above the share tip
    vibrating_angle_deg: float = math.nan
    start_time: float = 0.0         # s, when the tine starts moving: s = t - start_time is the phase origin
    start_x: float = math.nan       # m, x of the shank's front face at t = 0 ([tine] start_x)
    share_length: float = 0.15      # m
    rake_angle_deg: float = 23.0
    depth: float = math.nan         # m, working depth
    tip0: tuple = (math.nan, math.nan, math.nan)    # share tip at t = 0
    moment_point: tuple = (math.nan, math.nan, math.nan)  # [output] moment_point (default: the pivot at t = 0)
    bin_x: tuple = (math.nan, math.nan)  # m, soil bin's x extent

    @property
    def vibrating(self):
        return self.frequency > 0.0 and self.amplitude > 0.0

    @property
    def omega(self):
        return 2.0 * math.pi * self.frequency

    @property
    def r(self):
        """Pivot-to-share distance r = pivot_height / cos(vibrating_angle)."""
        return self.pivot_height / math.cos(math.radians(self.vibrating_angle_deg))

    @property
    def angle_amplitude(self):
        """A of eq. 6.2.1 (rad) = amplitude / r."""
        return self.amplitude / self.r if self.vibrating else 0.0

    @property
    def L(self):
        """Pivot to connecting-rod pivot (E.2.1): L = crank_amplitude * r / amplitude, so L * A = crank_amplitude."""
        return self.crank_amplitude * self.r / self.amplitude if self.vibrating else math.nan

    @property
    def velocity_ratio(self):
        """Eq. 2.1.1: peak share speed of the vibration over forward speed, amplitude * omega / speed."""
        return self.amplitude * self.omega / self.speed if self.vibrating else 0.0

    @property
    def tip_x0(self):
        """Share tip's x at t = 0: start_x + share_length cos(rake) (src/scenarios/tine.hpp)."""
        return self.start_x + self.share_length * math.cos(math.radians(self.rake_angle_deg))

    @property
    def pivot0(self):
        """Pivot at t = 0: tip + (-pivot_height tan(angle), 0, pivot_height) (src/scenarios/tine.hpp)."""
        a = math.radians(self.vibrating_angle_deg)
        return (self.tip0[0] - self.pivot_height * math.tan(a), self.tip0[1], self.tip0[2] + self.pivot_height)

    def share_x(self, t):
        """Nominal share-tip x (the vibration's +-amplitude left out)."""
        return self.tip_x0 + self.speed * np.maximum(0.0, np.asarray(t, dtype=float) - self.start_time)


def _stage_start(deck, stage_name):
    """Start time of [[stage]] stage_name: the sum of the earlier stages' durations."""
    t = 0.0
    for st in deck.get("stage", []):
        if st.get("name") == stage_name:
            return t
        t += float(st.get("duration", 0.0))
    raise ValueError(f"[tine] start_stage = {stage_name!r}: the deck has no such [[stage]]")


def _bin_box(deck):
    """The [[box]] named "bin", or in a resolved deck (boxes expanded) the bounding box of walls bin.*; else None."""
    for b in deck.get("box", []):
        if b.get("name") == "bin":
            return b
    verts = [v for w in deck.get("wall", []) if str(w.get("name", "")).startswith("bin.") for v in w.get("vertices", [])]
    if verts:
        v = np.asarray(verts, dtype=float)
        return {"name": "bin", "min": list(v.min(axis=0)), "max": list(v.max(axis=0))}
    return None


def _bin_walls_x(deck):
    """(min, max) x of the walls named bin.* whose vertices all share one x (the rear and far faces), or None."""
    xs = []
    for w in deck.get("wall", []):
        v = np.asarray(w.get("vertices", []), dtype=float)
        if str(w.get("name", "")).startswith("bin.") and len(v) and np.ptp(v[:, 0]) < 1e-12:
            xs.append(float(v[0, 0]))
    return (min(xs), max(xs)) if len(set(xs)) >= 2 else None


def _bin_x(deck):
    """x extent of the soil bin: the [[box]] named "bin"; else the rear and far faces among the walls bin.*
    (inputs/subsoiler/bed_thesis.toml); else the union of the [[fill]]s; else the largest [[box]]; else the
    bounding box of the walls bin.*."""
    def extent(bs):
        return (min(float(b["min"][0]) for b in bs), max(float(b["max"][0]) for b in bs))
    boxes = deck.get("box", [])
    named = [b for b in boxes if b.get("name") == "bin"]
    if named:
        return extent(named)
    walls = _bin_walls_x(deck)
    if walls:
        return walls
    if deck.get("fill"):
        return extent(deck["fill"])
    if boxes:
        return extent([max(boxes, key=lambda b: np.prod(np.subtract(b["max"], b["min"])))])
    b = _bin_box(deck)
    return extent([b]) if b else (math.nan, math.nan)


def params_from_deck(deck):
    """RunParams of a parsed deck; [tine] keys it leaves out take the engine's defaults (deck_tine.cpp)."""
    tine = dict(TINE_DEFAULTS, **deck.get("tine", {}))
    vib = dict(VIBRATION_DEFAULTS, **deck.get("tine", {}).get("vibration", {}))
    p = RunParams()
    p.speed = float(tine["speed"])
    p.depth = float(tine["depth"])
    p.share_length = float(tine["share_length"])
    p.rake_angle_deg = float(tine["rake_angle"])
    p.start_time = _stage_start(deck, tine["start_stage"]) if "start_stage" in tine else float(tine["start"])
    p.bin_x = _bin_x(deck)
    b = _bin_box(deck)
    if "start_x" in tine:
        p.start_x = float(tine["start_x"])
    elif b:
        p.start_x = float(b["min"][0]) - START_CLEARANCE - p.share_length * math.cos(math.radians(p.rake_angle_deg))
    y = float(tine.get("y", 0.5 * (b["min"][1] + b["max"][1]) if b else math.nan))
    surface = float(tine.get("surface_z", b["max"][2] if b else math.nan))
    p.tip0 = (p.tip_x0, y, surface - p.depth)
    p.frequency = float(vib["frequency"])
    p.amplitude = float(vib["amplitude"]) if p.frequency > 0 else 0.0
    p.crank_amplitude = float(vib["crank_amplitude"])
    p.pivot_height = float(vib["pivot_height"])
    p.vibrating_angle_deg = float(vib["vibrating_angle"])
    mp = deck.get("output", {}).get("moment_point")
    p.moment_point = tuple(float(c) for c in mp) if mp is not None else p.pivot0
    return p


def is_tine_wall(name):
    return name == "tine" or name.startswith("tine.")


@dataclass
class RunSeries:
    path: str
    deck_text: str
    deck: dict
    params: RunParams
    columns: dict                    # every /timeseries column, cut to a common length
    units: dict
    tine_walls: list
    moment_point_moves: bool = False
    spheres: dict = field(default_factory=dict)  # sphere name -> {quantity: array}

    def col(self, name):
        return self.columns[name]

    def _sum(self, suffix, prefix="wall."):
        total = np.zeros_like(self.time)
        for w in self.tine_walls:
            total = total + self.columns[f"{prefix}{w}{suffix}"]
        return total

    @property
    def time(self):
        return self.columns["time"]

    @property
    def fx(self):
        return self._sum(".fx")

    @property
    def draft(self):
        return -self.fx

    @property
    def vertical(self):
        return self._sum(".fz")

    @property
    def moment_stored(self):
        return self._sum(".moment")

    @property
    def moment_pivot(self):
        """Moment of the soil on the tine about the pivot's current position (see the module docstring)."""
        m = self.moment_stored
        if self.moment_point_moves:
            return m
        p = self.params
        pivot0, o = p.pivot0, p.moment_point
        dx = pivot0[0] - o[0] + p.speed * np.maximum(0.0, self.time - p.start_time)
        dz = pivot0[2] - o[2]
        return m + dx * self.vertical - dz * self.fx

    @property
    def tine_work(self):
        names = [f"work.{w}" for w in self.tine_walls if f"work.{w}" in self.columns]
        return sum((self.columns[n] for n in names), np.zeros_like(self.time))

    def energy(self, name):
        """energy.<name> (kinetic, kinetic_per_particle, friction, viscous, local_damping, ...)."""
        return self.columns[f"energy.{name}"]

    @property
    def kinetic(self):
        return self.energy("kinetic")

    @property
    def kinetic_per_particle(self):
        return self.energy("kinetic_per_particle")

    @property
    def friction(self):
        """Energy dissipated by contact slip (J, cumulative)."""
        return self.energy("friction")

    @property
    def viscous(self):
        """Energy dissipated by the viscous dashpots (J, cumulative)."""
        return self.energy("viscous")

    @property
    def intact_bonds(self):
        return self.columns["intact_bonds"]

    def tau_max(self, sphere):
        """tau_max = (sigma_1 - sigma_3)/2 (E.3.3) at a measurement sphere; from the tensor if the column is absent."""
        q = self.spheres[sphere]
        if "tau_max" in q:
            return q["tau_max"]
        if "sigma_1" in q and "sigma_3" in q:
            return 0.5 * (q["sigma_1"] - q["sigma_3"])
        s = np.empty((len(self.time), 3, 3))
        for i, a in enumerate("xyz"):
            for j, b in enumerate("xyz"):
                key = f"sigma_{a}{b}" if i <= j else f"sigma_{b}{a}"
                s[:, i, j] = q[key]
        ev = np.linalg.eigvalsh(s)  # ascending
        return 0.5 * (ev[:, 2] - ev[:, 0])


def open_h5(path):
    try:
        return h5py.File(path, "r", locking=False)  # the run may still be writing it
    except TypeError:  # h5py < 3.5
        os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
        return h5py.File(path, "r")


def _merge(into, other):
    for k, v in other.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        elif isinstance(v, list) and isinstance(into.get(k), list) and all(isinstance(e, dict) for e in v + into[k]):
            into[k] = into[k] + v  # arrays of tables: the included entries first
        else:
            into[k] = v


def merge_includes(deck, base_dir):
    """deck with its `include = [...]` fragments (paths relative to base_dir, recursively) merged in."""
    deck = dict(deck)
    inc = deck.pop("include", [])
    merged = {}
    for rel in [inc] if isinstance(inc, str) else inc:
        path = os.path.normpath(os.path.join(base_dir, rel))
        with open(path, "rb") as f:
            _merge(merged, merge_includes(tomllib.load(f), os.path.dirname(path)))
    _merge(merged, deck)
    return merged


def sidecar_deck_path(h5_path):
    return os.path.splitext(h5_path)[0] + ".resolved.toml"


def read_run(path, moment_point_moves=False, resolved_deck=None, deck_path=None):
    """RunSeries of one HDF5 file (see the module docstring for which deck text is used)."""
    resolved_deck = resolved_deck or (sidecar_deck_path(path) if os.path.isfile(sidecar_deck_path(path)) else None)
    with open_h5(path) as f:
        if resolved_deck:
            with open(resolved_deck, encoding="utf-8") as d:
                deck_text = d.read()
        elif "/run/deck_resolved" in f:
            deck_text = _text(f["/run/deck_resolved"][()])
        else:
            deck_text = _text(f["/run/deck"][()]) if "/run/deck" in f else ""
        ts = f["/timeseries"]
        raw = {name: np.asarray(ts[name][:], dtype=float) for name in ts}
        units = {name: _text(ts[name].attrs.get("units", "")) for name in ts}
    if "time" not in raw:
        raise ValueError(f"{path}: no /timeseries/time")
    n = min(len(v) for v in raw.values())  # a half-written last row is cut off
    columns = {k: v[:n] for k, v in raw.items()}
    deck = tomllib.loads(deck_text) if deck_text else {}
    if "include" in deck:
        if not (deck_path and os.path.isfile(deck_path)):
            raise ValueError(f"{path}: its deck includes {deck['include']}: give its resolved deck "
                             f"({os.path.basename(sidecar_deck_path(path))}, from `dem check DECK`) or the deck file")
        deck = merge_includes(deck, os.path.dirname(os.path.abspath(deck_path)))
    tine_walls = sorted({k[len("wall."):-len(".fx")] for k in columns
                         if k.startswith("wall.") and k.endswith(".fx") and is_tine_wall(k[len("wall."):-len(".fx")])})
    if not tine_walls:
        raise ValueError(f"{path}: no tine walls (wall.tine*.fx columns)")
    spheres = {}
    for k, v in columns.items():
        if k.startswith("sphere."):
            name, _, quantity = k[len("sphere."):].rpartition(".")
            spheres.setdefault(name, {})[quantity] = v
    return RunSeries(path=path, deck_text=deck_text, deck=deck, params=params_from_deck(deck), columns=columns,
                     units=units, tine_walls=tine_walls, moment_point_moves=moment_point_moves, spheres=spheres)
