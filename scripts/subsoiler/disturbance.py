#!/usr/bin/env python3
"""Soil disturbance from particle snapshots (dem::ParticleSnapshotFile, src/parallel/particle_snapshots.hpp).

    /usr/bin/python3 scripts/subsoiler/disturbance.py SNAPSHOTS.h5 [--out DIR] [--reference I] [--final J] ...

From the reference snapshot (the bed right before the tine stage) and the final one it computes

(a) the loosened cross-section as the pin profile meter measures it (thesis 4.3, 4.5 and D.2): 46 pins 20 mm apart
    across the tine path, centred on the tine's y; the loose soil is removed; each pin is lowered onto the intact
    bed; y_i = (original surface under pin i) - (intact-bed top under pin i); area by eq. D.2.1, the trapezium rule
    A = h/2 (y_0 + 2 y_1 + ... + 2 y_(n-1) + y_n), with y_0..y_45 the 46 pins.
      * intact bed = the largest connected cluster of the intact-bond graph (parallel and contact bonds), plus the
        balls that had no bond in the reference and have moved less than --move-tol. Every other ball is loose:
        its bonds to the bed all broke.
      * a pin is a vertical rod of radius --pin-radius at (x, y_i); it rests on the highest intact-bed ball whose
        top it meets: a ball of centre c and radius r at horizontal distance d from the rod's axis holds it at
        c_z + r if d <= p, else c_z + sqrt(r^2 - (d - p)^2) (d - p < r). A pin that meets no ball rests on the
        floor (the lowest ball bottom of the reference).
      * the original surface is measured the same way on the reference bed, so the ball-scale roughness of the
        surface cancels. Depths below 0 (intact soil lifted, not loosened) count as 0 in the area; the signed area
        is reported too.
      * the section: x = --x (default: mid-length of the reference bed). A single line of pins sees single balls,
        so the area is the mean over --sections pin lines spread evenly over a slab of --slab thickness (default
        0.10 m, 11 lines) centred on x; their spread is reported.
    The area is compared with table D.2.1 (../shared/data/table_D_2_1_loosened_area_12p7Hz.csv, in mm^2): the
    with-vibration column when the deck's [tine.vibration] frequency is above 0, otherwise the one without.
(b) the clods: connected components of the final intact-bond graph other than the bed, with 2 or more balls: size
    in balls, mass, equivalent diameter (6 V / pi)^(1/3) of the balls' total volume; free balls (no bond left)
    are counted apart. CSV and a histogram PNG.
(c) pictures like thesis figures 7.4.3-7.4.5: top view, side view (a slab of --side-slab around the tine's y) and
    cross-section (the x slab, with the reference and final pin profiles of the central line): the final intact
    bonds drawn at the final positions, and the bonds broken since the reference drawn in red at the reference
    positions.

Outputs in DIR (default <SNAPSHOTS stem>_disturbance/): disturbance.json, profile.csv, clods.csv, top_view.png,
side_view.png, cross_section.png, clod_sizes.png. Needs Debian's numpy, h5py and matplotlib (/usr/bin/python3).
"""
import argparse
import csv
import json
import math
import os
import sys
import tomllib

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    import h5py
    import numpy as np
except ImportError as err:  # the pyenv python3 lacks them; Debian's /usr/bin/python3 has them
    sys.exit(f"error: {err}; needs h5py, numpy and matplotlib (Debian python3-h5py python3-matplotlib, run with /usr/bin/python3)")

PINS = 46          # rods of the profile meter (thesis 4.3)
PIN_SPACING = 0.020  # m
HERE = os.path.dirname(os.path.abspath(__file__))
DATA_DIR = os.environ.get("DEM_DATA_DIR", os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(HERE))), "shared", "data"))
TABLE_D21 = os.path.join(DATA_DIR, "table_D_2_1_loosened_area_12p7Hz.csv")


# ---------------------------------------------------------------------------------------------- reading

def text(value):
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bytes, np.bytes_)):
        return value.decode("utf-8", errors="replace")
    return str(value)


class Snapshot:
    """One /snapshots/<index>/ group, arrays in global-id order."""

    def __init__(self, group, name):
        self.name = name
        self.index = int(name)
        self.time = float(group.attrs["time"])
        self.step = int(group.attrs["step"])
        self.label = text(group.attrs.get("label", b""))
        self.stage = text(group.attrs.get("stage", b""))
        self.gid = group["gid"][()].astype(np.uint64)
        self.position = group["position"][()].reshape(-1, 3)
        self.radius = group["radius"][()]
        self.mass = group["mass"][()] if "mass" in group else None
        pairs = [group["bonds"][()].reshape(-1, 2)]
        if "contact_bonds" in group:
            pairs.append(group["contact_bonds"][()].reshape(-1, 2))
        self.bonds = np.concatenate(pairs).astype(np.uint64)  # (lo, hi) gids of every intact bond

    def rows(self, gids):
        """Row of each gid in this snapshot, -1 where the ball is not in it."""
        gids = np.asarray(gids, dtype=np.uint64)
        at = np.searchsorted(self.gid, gids)
        at_c = np.minimum(at, max(len(self.gid) - 1, 0))
        ok = (at < len(self.gid)) & (self.gid[at_c] == gids) if len(self.gid) else np.zeros(gids.shape, bool)
        return np.where(ok, at_c, -1).astype(np.int64)

    def bond_rows(self):
        r = self.rows(self.bonds.reshape(-1)).reshape(-1, 2)
        return r[(r >= 0).all(axis=1)]


def list_snapshots(f):
    return sorted(f["snapshots"].keys()) if "snapshots" in f else []


def read_deck(f):
    """The resolved deck (every include expanded) if the file has it, else the deck text; {} if neither parses."""
    for key in ("run/resolved_deck", "run/deck"):
        if key in f:
            try:
                return tomllib.loads(text(f[key][()]))
            except tomllib.TOMLDecodeError:
                continue
    return {}


def choose_reference(f, names, deck):
    """The stage_start snapshot of [tine] start_stage if the deck names it, else the last stage_start one."""
    starts = [(n, text(f["snapshots"][n].attrs.get("stage", b""))) for n in names
              if text(f["snapshots"][n].attrs.get("label", b"")) == "stage_start"]
    tine_stage = deck.get("tine", {}).get("start_stage", "")
    for n, stage in starts:
        if tine_stage and stage == tine_stage:
            return n
    return starts[-1][0] if starts else names[0]


# ---------------------------------------------------------------------------------------------- graph

def components(n, edges):
    """Connected-component label of each of n vertices (the smallest vertex of its component); edges (M, 2) rows.
    Union-find by hooking roots onto smaller roots, then pointer jumping, until every edge joins equal roots."""
    parent = np.arange(n, dtype=np.int64)
    if len(edges) == 0:
        return parent
    a, b = edges[:, 0].astype(np.int64), edges[:, 1].astype(np.int64)
    while True:
        while True:  # compress: parent = root
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
        ra, rb = parent[a], parent[b]
        differ = ra != rb
        if not differ.any():
            return parent
        lo, hi = np.minimum(ra[differ], rb[differ]), np.maximum(ra[differ], rb[differ])
        np.minimum.at(parent, hi, lo)


def pair_keys(pairs, base):
    pairs = np.sort(pairs.astype(np.uint64), axis=1)
    return pairs[:, 0] * np.uint64(base) + pairs[:, 1]


def broken_bonds(ref, fin):
    """(lo, hi) gids of the bonds intact in the reference and not in the final snapshot."""
    base = int(max(ref.gid.max(initial=0), fin.gid.max(initial=0))) + 1
    kr, kf = pair_keys(ref.bonds, base), pair_keys(fin.bonds, base)
    return ref.bonds[~np.isin(kr, kf)]


def intact_bed(snap, unbonded_gids=None, ref=None, move_tol=0.0):
    """Mask of snap's balls in the intact bed: the largest bonded cluster, plus (when ref is given) the balls that
    were unbonded in the reference and have moved less than move_tol since. Returns (mask, labels, bed label)."""
    n = len(snap.gid)
    labels = components(n, snap.bond_rows())
    sizes = np.bincount(labels, minlength=n)
    bed_label = int(np.argmax(sizes)) if n else -1
    mask = labels == bed_label
    if sizes[bed_label] <= 1:
        mask[:] = False  # no bond at all: no bonded bed
    if unbonded_gids is not None and len(unbonded_gids):
        rows_here = snap.rows(unbonded_gids)
        keep = rows_here >= 0
        rows_here = rows_here[keep]
        if ref is not None:
            moved = np.linalg.norm(snap.position[rows_here] - ref.position[ref.rows(unbonded_gids[keep])], axis=1)
            rows_here = rows_here[moved < move_tol]
        mask[rows_here] = True
    return mask, labels, bed_label


def unbonded(snap):
    bonded = np.zeros(len(snap.gid), bool)
    r = snap.bond_rows()
    bonded[r.reshape(-1)] = True
    return snap.gid[~bonded]


# ---------------------------------------------------------------------------------------------- profile meter

def pin_heights(position, radius, x, pins_y, pin_radius, floor_z):
    """Height at which each rod at (x, pins_y[i]) of radius pin_radius comes to rest on the given balls."""
    heights = np.full(len(pins_y), floor_z, dtype=float)
    if len(radius) == 0:
        return heights
    near = np.abs(position[:, 0] - x) < radius + pin_radius
    p, r = position[near], radius[near]
    if len(r) == 0:
        return heights
    d = np.hypot(p[None, :, 0] - x, p[None, :, 1] - np.asarray(pins_y)[:, None])  # (pins, balls)
    gap = np.maximum(d - pin_radius, 0.0)
    touch = gap < r[None, :]
    top = p[None, :, 2] + np.sqrt(np.maximum(r[None, :] ** 2 - gap ** 2, 0.0))
    top = np.where(touch, top, -np.inf)
    return np.maximum(heights, top.max(axis=1))


def trapezium_area(h, y):
    """Eq. D.2.1: A = h/2 (y_0 + 2 y_1 + ... + 2 y_(n-1) + y_n)."""
    y = np.asarray(y, dtype=float)
    if len(y) < 2:
        return 0.0
    return 0.5 * h * (y[0] + 2.0 * y[1:-1].sum() + y[-1])


def pin_positions(tine_y, pins=PINS, spacing=PIN_SPACING):
    return tine_y + (np.arange(pins) - 0.5 * (pins - 1)) * spacing


def loosened_area(ref, ref_bed, fin, fin_bed, x0, tine_y, slab=0.10, sections=11, pin_radius=0.005,
                  pins=PINS, spacing=PIN_SPACING):
    """Loosened cross-section (m^2) by eq. D.2.1, averaged over `sections` pin lines in [x0 - slab/2, x0 + slab/2]."""
    pins_y = pin_positions(tine_y, pins, spacing)
    floor_z = float((ref.position[:, 2] - ref.radius).min()) if len(ref.radius) else 0.0
    xs = [x0] if sections <= 1 else list(np.linspace(x0 - 0.5 * slab, x0 + 0.5 * slab, sections))
    lines = []
    for x in xs:
        h_ref = pin_heights(ref.position[ref_bed], ref.radius[ref_bed], x, pins_y, pin_radius, floor_z)
        h_fin = pin_heights(fin.position[fin_bed], fin.radius[fin_bed], x, pins_y, pin_radius, floor_z)
        depth = h_ref - h_fin
        lines.append({"x": float(x), "reference": h_ref, "final": h_fin, "depth": depth,
                      "area": trapezium_area(spacing, np.maximum(depth, 0.0)),
                      "signed_area": trapezium_area(spacing, depth)})
    areas = np.array([l["area"] for l in lines])
    return {"pins_y": pins_y, "lines": lines, "area": float(areas.mean()), "area_std": float(areas.std()),
            "signed_area": float(np.mean([l["signed_area"] for l in lines])), "floor_z": floor_z}


def read_table_d21(path=TABLE_D21):
    """Mean loosened areas (mm^2) without and with vibration, and the per-sample rows, from table D.2.1."""
    if not os.path.exists(path):
        return None
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    samples = [r for r in rows if r.get("sample")]
    nv = [float(r["area_no_vib_mm2"]) for r in samples]
    wv = [float(r["area_vib_mm2"]) for r in samples]
    return {"file": path, "no_vibration_mm2": nv, "vibration_mm2": wv,
            "mean_no_vibration_mm2": float(np.mean(nv)), "mean_vibration_mm2": float(np.mean(wv))}


# ---------------------------------------------------------------------------------------------- clods

def clods(snap, labels, bed_label, bed_mask):
    """Components other than the bed with 2+ balls, largest first, and the number of free balls (no bond, not bed)."""
    volume = 4.0 / 3.0 * math.pi * snap.radius ** 3
    mass = snap.mass if snap.mass is not None else np.full(len(volume), np.nan)
    sizes = np.bincount(labels, minlength=len(labels))
    out = []
    for lab in np.nonzero(sizes >= 2)[0]:
        if lab == bed_label:
            continue
        members = labels == lab
        v = float(volume[members].sum())
        out.append({"label": int(lab), "balls": int(sizes[lab]), "mass_kg": float(mass[members].sum()),
                    "volume_m3": v, "equivalent_diameter_m": (6.0 * v / math.pi) ** (1.0 / 3.0),
                    "centre": [float(c) for c in snap.position[members].mean(axis=0)]})
    out.sort(key=lambda c: (-c["balls"], c["label"]))
    free = int(np.count_nonzero((sizes[labels] == 1) & ~bed_mask))
    return out, free


# ---------------------------------------------------------------------------------------------- pictures

def bond_segments(snap, pairs, axes):
    r = snap.rows(pairs.reshape(-1)).reshape(-1, 2)
    r = r[(r >= 0).all(axis=1)]
    p = snap.position
    return np.stack([p[r[:, 0]][:, axes], p[r[:, 1]][:, axes]], axis=1), 0.5 * (p[r[:, 0]] + p[r[:, 1]])


def subsample(n, limit, seed=1):
    if n <= limit:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, limit, replace=False))


def draw_bonds(ax, fin, ref, intact, broken, axes, keep_mid, limit):
    for snap, pairs, colour, width, name in ((fin, intact, "tab:blue", 0.3, "intact"), (ref, broken, "tab:red", 0.6, "broken")):
        seg, mid = bond_segments(snap, pairs, axes)
        sel = np.nonzero(keep_mid(mid))[0]
        sel = sel[subsample(len(sel), limit)]
        ax.add_collection(LineCollection(seg[sel], colors=colour, linewidths=width, label=f"{name} bonds ({len(sel)})"))
    ax.autoscale()
    ax.set_aspect("equal")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)


def pictures(out_dir, ref, fin, broken, x0, slab, tine_y, side_slab, profile, limit):
    intact = fin.bonds
    views = [
        ("top_view.png", (0, 1), lambda m: np.ones(len(m), bool), "x (m)", "y (m)", "top view (fig. 7.4.3)"),
        ("side_view.png", (0, 2), lambda m: np.abs(m[:, 1] - tine_y) <= 0.5 * side_slab, "x (m)", "z (m)",
         f"side view, |y - {tine_y:.3f}| <= {0.5 * side_slab:.3f} m (fig. 7.4.5)"),
        ("cross_section.png", (1, 2), lambda m: np.abs(m[:, 0] - x0) <= 0.5 * slab, "y (m)", "z (m)",
         f"cross-section, |x - {x0:.3f}| <= {0.5 * slab:.3f} m (fig. 7.4.4)"),
    ]
    for name, axes, keep, xl, yl, title in views:
        fig, ax = plt.subplots(figsize=(10, 5))
        draw_bonds(ax, fin, ref, intact, broken, axes, keep, limit)
        if name == "cross_section.png":
            mid = profile["lines"][len(profile["lines"]) // 2]
            ax.plot(profile["pins_y"], mid["reference"], "k.-", lw=0.8, ms=3, label="pins on the reference bed")
            ax.plot(profile["pins_y"], mid["final"], "g.-", lw=0.8, ms=3, label="pins on the intact bed")
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
        if name == "top_view.png":
            ax.axhline(tine_y, color="k", lw=0.5, ls="--")
            ax.axvspan(x0 - 0.5 * slab, x0 + 0.5 * slab, color="g", alpha=0.15)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(title)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, name), dpi=150)
        plt.close(fig)


def clod_histogram(path, found, free):
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    sizes = [c["balls"] for c in found]
    if sizes:
        bins = np.unique(np.round(np.logspace(np.log10(2), np.log10(max(sizes) + 1), 20)))
        a.hist(sizes, bins=bins, color="tab:brown")
        a.set_xscale("log")
        d = np.array([c["equivalent_diameter_m"] for c in found]) * 1000.0
        b.hist(d, bins=20, weights=[c["mass_kg"] for c in found], color="tab:brown")
    a.set_xlabel("balls per clod")
    a.set_ylabel("clods")
    a.set_title(f"{len(sizes)} clods, {free} free balls")
    b.set_xlabel("equivalent diameter (mm)")
    b.set_ylabel("mass (kg)")
    b.set_title("mass by clod size")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------- driver

def analyse(path, out_dir, reference=None, final=None, x=None, slab=0.10, sections=11, pin_radius=0.005,
            tine_y=None, move_tol=None, side_slab=0.10, table=TABLE_D21, max_segments=200000, plots=True):
    with h5py.File(path, "r") as f:
        names = list_snapshots(f)
        if len(names) < 1:
            raise SystemExit(f"{path}: no snapshot")
        deck = read_deck(f)
        ref_name = f"{reference:06d}" if reference is not None else choose_reference(f, names, deck)
        fin_name = f"{final:06d}" if final is not None else names[-1]
        for n in (ref_name, fin_name):
            if n not in names:
                raise SystemExit(f"{path}: no snapshot {n} (has {names[0]}..{names[-1]})")
        ref = Snapshot(f["snapshots"][ref_name], ref_name)
        fin = Snapshot(f["snapshots"][fin_name], fin_name)
    tine = deck.get("tine", {})
    if tine_y is None:
        tine_y = float(tine["y"]) if "y" in tine else float(0.5 * (ref.position[:, 1].min() + ref.position[:, 1].max()))
    if x is None:
        x = float(0.5 * ((ref.position[:, 0] - ref.radius).min() + (ref.position[:, 0] + ref.radius).max()))
    if move_tol is None:
        move_tol = 0.5 * float(ref.radius.mean())
    frequency = float(tine.get("vibration", {}).get("frequency", 0.0))

    free_in_ref = unbonded(ref)
    ref_bed, _, _ = intact_bed(ref, free_in_ref)
    fin_bed, labels, bed_label = intact_bed(fin, free_in_ref, ref, move_tol)
    profile = loosened_area(ref, ref_bed, fin, fin_bed, x, tine_y, slab, sections, pin_radius)
    found, free = clods(fin, labels, bed_label, fin_bed)
    broken = broken_bonds(ref, fin)

    d21 = read_table_d21(table)
    area_mm2 = profile["area"] * 1e6
    summary = {
        "file": os.path.abspath(path), "reference": {"snapshot": ref.name, "time_s": ref.time, "step": ref.step,
                                                     "label": ref.label, "stage": ref.stage},
        "final": {"snapshot": fin.name, "time_s": fin.time, "step": fin.step, "label": fin.label, "stage": fin.stage},
        "section_x_m": x, "slab_m": slab, "sections": sections, "pin_radius_m": pin_radius, "pins": PINS,
        "pin_spacing_m": PIN_SPACING, "tine_y_m": tine_y, "move_tol_m": move_tol,
        "loosened_area_mm2": area_mm2, "loosened_area_std_mm2": profile["area_std"] * 1e6,
        "signed_area_mm2": profile["signed_area"] * 1e6,
        "balls": len(fin.gid), "bed_balls_reference": int(ref_bed.sum()), "bed_balls_final": int(fin_bed.sum()),
        "bonds_reference": len(ref.bonds), "bonds_final": len(fin.bonds), "bonds_broken": len(broken),
        "clods": len(found), "free_balls": free, "largest_clod_balls": found[0]["balls"] if found else 0,
        "vibration_frequency_Hz": frequency,
    }
    if d21:
        measured = d21["mean_vibration_mm2"] if frequency > 0 else d21["mean_no_vibration_mm2"]
        summary["table_D_2_1"] = {"file": d21["file"], "column": "area_vib_mm2" if frequency > 0 else "area_no_vib_mm2",
                                  "mean_mm2": measured, "samples_mm2": d21["vibration_mm2"] if frequency > 0 else d21["no_vibration_mm2"],
                                  "simulated_over_measured": area_mm2 / measured,
                                  "note": "field runs at 12.7 Hz; the no-vibration column is the same runs' passes without vibration"}

    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "disturbance.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
    with open(os.path.join(out_dir, "profile.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["pin", "y_m", "mean_reference_z_m", "mean_final_z_m", "mean_depth_m"])
        ref_z = np.mean([l["reference"] for l in profile["lines"]], axis=0)
        fin_z = np.mean([l["final"] for l in profile["lines"]], axis=0)
        for i, yy in enumerate(profile["pins_y"]):
            w.writerow([i, f"{yy:.6f}", f"{ref_z[i]:.6f}", f"{fin_z[i]:.6f}", f"{ref_z[i] - fin_z[i]:.6f}"])
    with open(os.path.join(out_dir, "clods.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["balls", "mass_kg", "equivalent_diameter_m", "x_m", "y_m", "z_m"])
        for c in found:
            w.writerow([c["balls"], f"{c['mass_kg']:.6g}", f"{c['equivalent_diameter_m']:.6g}", *[f"{v:.4f}" for v in c["centre"]]])
    if plots:
        pictures(out_dir, ref, fin, broken, x, slab, tine_y, side_slab, profile, max_segments)
        clod_histogram(os.path.join(out_dir, "clod_sizes.png"), found, free)
    return summary, profile, found


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("file", help="particle snapshot file (dem run --snapshots FILE)")
    ap.add_argument("--out", help="output directory (default: <file stem>_disturbance)")
    ap.add_argument("--reference", type=int, help="reference snapshot index (default: stage_start of [tine] start_stage, else the last stage_start)")
    ap.add_argument("--final", type=int, help="final snapshot index (default: the last)")
    ap.add_argument("--x", type=float, help="x of the section, m (default: mid-length of the reference bed)")
    ap.add_argument("--slab", type=float, default=0.10, help="thickness of the section's slab, m (default 0.10)")
    ap.add_argument("--sections", type=int, default=11, help="pin lines averaged over the slab (default 11)")
    ap.add_argument("--pin-radius", type=float, default=0.005, help="rod radius, m (default 0.005; the thesis gives none)")
    ap.add_argument("--tine-y", type=float, help="y of the tine's centre line, m (default: [tine] y, else the bed's centre)")
    ap.add_argument("--move-tol", type=float, help="an unbonded ball that moved less than this stays bed, m (default: half the mean radius)")
    ap.add_argument("--side-slab", type=float, default=0.10, help="thickness around the tine's y of the side view, m")
    ap.add_argument("--table", default=TABLE_D21, help="table D.2.1 CSV")
    ap.add_argument("--max-segments", type=int, default=200000, help="most bonds drawn per kind and view (random subset)")
    a = ap.parse_args(argv)
    out = a.out or os.path.splitext(a.file)[0] + "_disturbance"
    summary, _, _ = analyse(a.file, out, a.reference, a.final, a.x, a.slab, a.sections, a.pin_radius, a.tine_y,
                            a.move_tol, a.side_slab, a.table, a.max_segments)
    print(f"reference {summary['reference']['snapshot']} (t = {summary['reference']['time_s']:.4f} s, {summary['reference']['label']} "
          f"{summary['reference']['stage']}), final {summary['final']['snapshot']} (t = {summary['final']['time_s']:.4f} s)")
    print(f"loosened area at x = {summary['section_x_m']:.3f} m: {summary['loosened_area_mm2']:.0f} mm^2 "
          f"(+- {summary['loosened_area_std_mm2']:.0f} over {summary['sections']} pin lines)")
    if "table_D_2_1" in summary:
        t = summary["table_D_2_1"]
        print(f"table D.2.1 {t['column']}: mean {t['mean_mm2']:.0f} mm^2; simulated / measured = {t['simulated_over_measured']:.3f}")
    print(f"bonds: {summary['bonds_reference']} -> {summary['bonds_final']} ({summary['bonds_broken']} broken); "
          f"{summary['clods']} clods (largest {summary['largest_clod_balls']} balls), {summary['free_balls']} free balls")
    print(f"wrote {out}/disturbance.json, profile.csv, clods.csv, top_view.png, side_view.png, cross_section.png, clod_sizes.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
