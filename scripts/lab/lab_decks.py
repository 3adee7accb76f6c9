#!/usr/bin/python3
"""Decks of the lab tests of thesis chapter 5, written from a few parameters.

The checked-in decks in inputs/lab/ are this module's output with its defaults
(`python3 scripts/lab/lab_decks.py --write inputs/lab` regenerates them; the unit test
scripts/tests/test_lab_decks.py fails when they drift apart).  The lab scripts
(shear.py, compression.py, density.py, soil_metal.py) write per-case variants of the
same decks (another normal stress, shear speed, friction, ...) into their run folders.

Geometry of the split shear box (section 5.4, fig. 5.4.1: 600 x 600 mm, two halves of
100 mm each, the plan 10x the 59.7 mm box of table C.1.1):

    bottom half (moves along +x at the shear speed from the start of stage "shear"):
      bottom.floor  z = 0,        x in [-F, L + F]  (wide, so it is under the whole sample)
      bottom.xmin/xmax/ymin/ymax  0 <= z <= h
      bottom.rim    z = h,        x in [-F, 0]      the bottom box's rim on the -x side
    top half (fixed):
      top.xmin/xmax/ymin/ymax     h <= z <= z_top
      top.rim       z = h,        x in [L, L + F]   the top box's rim on the +x side
    lid (servo, holds the normal stress; starts above the loose fill)

When the bottom box has moved by d, the balls of the top half over x in [0, d] rest on
bottom.rim and the balls of the bottom half at x in [L, L + d] are held down by top.rim,
as the rims of a real shear box do: no opening appears between the halves, and no ball
escapes whatever its radius (F = 0.15 m exceeds any shear displacement run here).
The box walls are frictionless (the thesis gives no box friction), so the x force on a
half box is the normal force of its x walls alone: shear stress = that force / L W.
"""
import argparse
import math
import os
import sys

# Thesis particle parameters: radii 10-15 mm (5.1), density 2960 kg/m3 (table 5.2.1),
# kn = ks = 3.2e5 N/m (table 5.3.2), friction 1.3 and parallel bonds 130 kPa, 5e7 Pa/m,
# radius factor 0.5 (table 5.4.2); viscous damping 0.5 after generation (5.6).
THESIS = dict(radius_min=0.010, radius_max=0.015, density=2960.0, kn=3.2e5, ks=3.2e5, friction=1.3,
              bond_strength=130e3, bond_stiffness=5e7, bond_radius_factor=0.5, viscous=0.5, bonded=True,
              prep_friction=0.1, skin_fraction=0.4, rolling_friction=0.0)
# prep_friction: the balls' friction while the sample is settled and consolidated, as the soil bed is poured and
# pre-compressed (scripts/subsoiler/make_decks.py POUR_FRICTION): the material's friction returns when the bonds
# are installed, so the lab samples have the bed's packing (the thesis does not say how its assemblies were made).
# rolling_friction: rolling resistance coefficient (PFC rrlinear; not in the thesis, whose spheres had none): written
# to the material only when > 0.
# skin_fraction: the neighbour-list skin as a fraction of radius_min (0.1 rebuilt the lists every ~28 steps).
WALL_K = 1.0e8  # box walls (the soil-bin value of section 6.1); in series with the balls' 3.2e5 it barely matters

# Normal stresses of the direct shear simulations (Pa): 27.5 and 82.6 kPa of section 5.4; 55.05 kPa, the
# physical test's stress (C.1), for the 55.3 printed in 5.4, which the data README (item 21) shows is a typo.
NORMAL_STRESSES = (27.5e3, 55.05e3, 82.6e3)


def _vec(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def _rect(name, corners, kn=WALL_K, friction=0.0, velocity=None, start=None, servo=None, friction_rule=None):
    lines = ["[[wall]]", f'name = "{name}"',
             "vertices = [" + ", ".join(_vec(c) for c in corners) + "]",
             f"kn = {kn!r}", f"ks = {kn!r}", f"friction = {float(friction)!r}"]
    if friction_rule is not None:  # "smaller" (PFC, the engine's default) or "wall" (the pair's own coefficient)
        lines.append(f'friction_rule = "{friction_rule}"')
    if velocity is not None:
        lines += ["[wall.motion]", f"velocity = {_vec(velocity)}", f"start = {float(start)!r}"]
    if servo is not None:
        lines += ["[wall.servo]"] + [f"{k} = {v}" for k, v in servo.items()]
    return "\n".join(lines) + "\n"


def _xwall(x, y0, y1, z0, z1):
    return [(x, y0, z0), (x, y1, z0), (x, y1, z1), (x, y0, z1)]


def _ywall(y, x0, x1, z0, z1):
    return [(x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1)]


def _zwall(z, x0, x1, y0, y1):
    return [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]


def _material(p):
    rolling = f"rolling_friction = {p['rolling_friction']!r}\n" if p.get("rolling_friction", 0.0) > 0.0 else ""
    return ("[[material]]\nname = \"soil\"\n"
            f"density = {p['density']!r}\nkn = {p['kn']!r}\nks = {p['ks']!r}\nfriction = {p['friction']!r}\n" + rolling)


def _bonds(p):
    if not p["bonded"]:
        return ""
    return ("[bonds]\ninstall_gap = 0.0\n\n[bonds.parallel]\n"
            f"kn = {p['bond_stiffness']!r}\nks = {p['bond_stiffness']!r}\n"
            f"normal_strength = {p['bond_strength']!r}\nshear_strength = {p['bond_strength']!r}\n"
            f"radius_multiplier = {p['bond_radius_factor']!r}\n")


def _stage(name, duration, local=None, viscous=None, install_bonds=False, extra="", friction=None, wall_friction=None):
    s = f"[[stage]]\nname = \"{name}\"\nduration = {float(duration)!r}\n"
    if friction is not None:
        s += f"ball_friction = {float(friction)!r}\n"
    if install_bonds:
        s += "install_bonds = true\n"
    s += extra
    if local is not None or viscous is not None:
        s += "[stage.damping]\n"
        s += f"local = {float(local or 0.0)!r}\n"
        s += f"viscous_normal = {float(viscous or 0.0)!r}\nviscous_shear = {float(viscous or 0.0)!r}\n"
    for wall, mu in (wall_friction or {}).items():  # [[stage.wall_friction]]: the wall's coefficient in this stage
        s += f"[[stage.wall_friction]]\nwall = \"{wall}\"\nfriction = {float(mu)!r}\n"
    return s


REST_SERVO_TOLERANCE = 0.005  # [stage.end_at_rest]: the lid within 0.5 % of its normal stress ...
REST_HOLD = 0.02              # s: ... and the kinetic energy below the ratio, on every output row for this long


def _end_at_rest(ratio):
    """[stage.end_at_rest] for the bond stage, which may end once the sample is at rest (None: none). Its 0.15 s are
    mostly rest: kinetic / strain energy below 1e-4 and the lid within 0.5 % after 0.02 s at 82.6 kPa and 0.07 s at
    27.5 kPa on the thesis box. The consolidation does not take it: at the preparation friction the sample still
    creeps when its kinetic energy is that low (the lid sinks on), and samples consolidated until rest sheared 5 %
    weaker against the steel at 55 and 82.6 kPa (docs/results/calibration_sandy_loam_3samples_pi3/, "Rests skipped")."""
    if ratio is None:
        return ""
    return (f"[stage.end_at_rest]  # the rest of the stage is skipped once the sample is at rest\n"
            f"kinetic_ratio = {float(ratio)!r}\nservo_tolerance = {REST_SERVO_TOLERANCE!r}\nhold = {REST_HOLD!r}\n")


def fill_count(volume, solid_fraction, rmin, rmax):
    """Balls of radii uniform in [rmin, rmax] that fill `volume` at `solid_fraction`: <r^3> = (b^4-a^4)/(4(b-a))."""
    r3 = (rmax ** 4 - rmin ** 4) / (4.0 * (rmax - rmin)) if rmax > rmin else rmin ** 3
    return int(round(solid_fraction * volume / (4.0 / 3.0 * math.pi * r3)))


def _fill(L, W, p, count, seed, z0=0.0):
    pitch = 2.0 * p["radius_max"] * 1.0001  # the fill's lattice pitch (src/scenarios/populate.cpp)
    per_layer = int(L / pitch) * int(W / pitch)
    layers = -(-count // per_layer)
    top = z0 + layers * pitch + 1e-6
    return top, (f"[[fill]]\nmin = {_vec((0.0, 0.0, z0))}\nmax = {_vec((L, W, top))}\ncount = {count}\n"
                 f"radius_min = {p['radius_min']!r}\nradius_max = {p['radius_max']!r}\nmaterial = \"soil\"\nseed = {seed}\n")


def _header(title, comment, p, every):
    return (f"# {comment}\n# Written by scripts/lab/lab_decks.py; edit that, not this file.\n"
            f"title = \"{title}\"\n\n[simulation]\ngravity = [0.0, 0.0, -9.81]\ncontact_law = \"linear\"\n"
            f"skin = {p['skin_fraction'] * p['radius_min']:.6g}\n\n[time]\nstep = \"auto\"\nsafety_factor = 0.8\n\n"
            "[damping]\nlocal = 0.7\n\n"
            f"[output]\nevery = {every}\nprint_every = 0\n\n")


SHEAR_HALF_HEIGHT = 0.1  # m: each half of the thesis's box (section 5.4, table C.1.1)


def _shear_parts(*, L=0.6, W=0.6, h=SHEAR_HALF_HEIGHT, normal_stress=27.5e3, speed=0.020, displacement=0.045, params=None,
                 solid_fraction=0.58, seed=11, settle=0.8, consolidate=0.8, bond_time=0.15, every=200,
                 steel_bottom=None, steel_friction_rule=None, title=None, end_drop=None, end_after=0.01, split=False,
                 servo_integral=None, steel_prep_friction=False, rest_ratio=None):
    """The pieces of a direct shear deck (the arguments are explained at shear_box), in its order: header (comment, title,
    [simulation], [time], [damping], [output]), material, bonds, fill, walls, and the stages settle + consolidate
    (the sample's preparation) and bond + shear (the test). split: the material carries the preparation friction
    and the bond and shear stages set the balls' own (ball_friction), so the preparation does not depend on it.
    steel_prep_friction (with a steel bottom): the plate too has the preparation friction while the sample is settled
    and consolidated, and the bond and shear stages set the steel's ([[stage.wall_friction]]), so that the
    preparation does not depend on the steel's friction either."""
    p = dict(THESIS, **(params or {}))
    F = 0.25 * L  # rim and floor overhang: more than any shear displacement
    metal = steel_bottom is not None
    z0 = h if metal else 0.0  # bottom of the soil
    height = h if metal else 2.0 * h
    count = fill_count(L * W * height, solid_fraction, p["radius_min"], p["radius_max"])
    fill_top, fill = _fill(L, W, p, count, seed, z0)
    z_top = fill_top + 3.0 * p["radius_max"]
    t_shear = settle + consolidate + bond_time
    duration = displacement / speed
    v = (speed, 0.0, 0.0)
    stress_name = f"{normal_stress / 1e3:g} kPa"
    title = title or (f"soil/metal friction, wall friction {steel_bottom:g}, {stress_name}" if metal
                      else f"direct shear {stress_name}, {L * 1e3:g} mm box")
    walls = ""
    bottom = ["bottom.floor"]  # the moving bottom half's walls: their x force is the shear force
    plate_prep = metal and steel_prep_friction
    if metal:
        walls += _rect("bottom.floor", _zwall(h, -F, L + F, 0.0, W), friction=p["prep_friction"] if plate_prep else steel_bottom,
                       velocity=v, start=t_shear, friction_rule=steel_friction_rule) + "\n"
    else:
        walls += _rect("bottom.floor", _zwall(0.0, -F, L + F, 0.0, W), velocity=v, start=t_shear) + "\n"
        for name, c in (("xmin", _xwall(0.0, 0.0, W, 0.0, h)), ("xmax", _xwall(L, 0.0, W, 0.0, h)),
                        ("ymin", _ywall(0.0, 0.0, L, 0.0, h)), ("ymax", _ywall(W, 0.0, L, 0.0, h)),
                        ("rim", _zwall(h, -F, 0.0, 0.0, W))):
            walls += _rect("bottom." + name, c, velocity=v, start=t_shear) + "\n"
            bottom.append("bottom." + name)
    for name, c in (("xmin", _xwall(0.0, 0.0, W, h, z_top)), ("xmax", _xwall(L, 0.0, W, h, z_top)),
                    ("ymin", _ywall(0.0, 0.0, L, h, z_top)), ("ymax", _ywall(W, 0.0, L, h, z_top))):
        walls += _rect("top." + name, c) + "\n"
    if not metal:
        walls += _rect("top.rim", _zwall(h, L, L + F, 0.0, W)) + "\n"
    # The servo's gain counts the lid's dashpots (wall_contacts.cpp); before it did, the lid chattered under
    # viscous damping at relaxation 0.5 (1.5x its target) and even at 0.1 with soft balls (0.65x).
    servo = dict(direction="[0.0, 0.0, -1.0]", target_stress=repr(float(normal_stress)), relaxation="0.5",
                 max_speed="0.5", start=repr(float(0.4 * settle)))
    if servo_integral is not None:  # PI lid ([wall.servo] integral_time): holds the stress while the sample dilates
        servo["integral_time"] = repr(float(servo_integral))
    walls += _rect("lid", _zwall(z_top - 1e-3, 0.0, L, 0.0, W), servo=servo) + "\n"
    rest = _end_at_rest(rest_ratio)
    prep = (_stage("settle", settle, friction=p["prep_friction"]) + "\n"
            + _stage("consolidate", consolidate, friction=p["prep_friction"]) + "\n")
    extra = ""
    if end_drop is not None:
        extra = ("[stage.end_after_peak]  # the moving bottom half's x force is the shear force (shear_analysis.py)\n"
                 "walls = [" + ", ".join(f'"{n}"' for n in bottom) + "]\n"
                 f"component = \"x\"\ndrop = {float(end_drop)!r}\nafter = {float(end_after / speed)!r}\n")
    test_friction = p["friction"] if split else None
    plate = {"bottom.floor": steel_bottom} if plate_prep else None
    test = (_stage("bond", bond_time, local=0.0, viscous=p["viscous"], install_bonds=p["bonded"], friction=test_friction,
                   wall_friction=plate, extra=rest)
            + "\n" + _stage("shear", duration, local=0.0, viscous=p["viscous"], extra=extra, friction=test_friction,
                             wall_friction=plate))
    return dict(header=_header(title, "Direct shear test (thesis 5.4; 5.5 with a steel bottom), see lab_decks.py", p,
                               every),
                material=_material(dict(p, friction=p["prep_friction"]) if split else p), bonds=_bonds(p),
                fill=fill, walls=walls, prep=prep, test=test)


def shear_box(**kw):
    """The direct shear test of section 5.4 (steel_bottom=None) or the soil/metal test of 5.5, as one deck. The
    keyword arguments and their defaults are _shear_parts's (the box L x W, halves of height h, normal_stress,
    speed, displacement, params, solid_fraction, the fill seed, the stage durations, output every, ...).

    steel_bottom = wall friction coefficient: the bottom half is one steel plate (bottom.floor at z = h, wide
    along x) under the top half only, as in fig. 5.5.1. steel_friction_rule = "wall": the plate's coefficient is
    the soil-steel contact's own (not capped by the balls' friction); None: the engine's default ("smaller").  Stages: settle (gravity, local damping 0.7),
    consolidate (servo lid to the normal stress), bond (install_bonds, viscous damping from now on),
    shear (the bottom half moves at `speed` along +x until it has moved `displacement`).
    end_drop = D (0 < D < 1): the shear stage ends early, once the bottom half's shear force has fallen to (1 - D)
    times its peak ([stage.end_after_peak]): the peak is the test's result, and the travel after it only costs
    time. None: shear the whole `displacement`. The peak is tracked from a shear displacement of `end_after` (m)
    on: at the start of the travel the force is small and noisy, and a dip there is no peak.
    rest_ratio = r: the bond stage ends once the sample is at rest ([stage.end_at_rest] with kinetic_ratio r, the lid
    within REST_SERVO_TOLERANCE of its target for REST_HOLD): the clock moves on to the stage's end, so the shear
    starts when the durations say, without computing the time the sample only sits. The sample's preparation is not
    affected. None: the stage runs its whole duration, as the stored calibrations did.
    servo_integral = T_i (s): the lid's servo is PI with that integral time ([wall.servo] integral_time). A
    proportional lid lags a dilating sample by its speed over the gain: 2.4 kPa above 27.5 kPa on average at the
    quasi-static speed (docs/results/inertial_bound/). None: proportional, as PFC's servo.
    steel_prep_friction = True (with steel_bottom): the steel plate has the preparation friction while the sample
    is settled and consolidated, as the balls do, and the steel's own from the bond stage on; shear_split's
    soil/metal sample is always prepared so (it must not depend on the steel's friction). False: the steel's own
    throughout, as the soil/metal decks of earlier calibrations.
    """
    s = _shear_parts(**kw)
    return s["header"] + s["material"] + "\n" + s["bonds"] + "\n" + s["fill"] + "\n" + s["walls"] + s["prep"] + s["test"]


def shear_split(**kw):
    """shear_box's test (the same arguments) as a sample fragment and a test deck, so that one prepared sample
    serves every test that differs only in what the preparation does not use (the balls' friction, the bonds).
    Returns (sample, test):

    sample  the settle and consolidate stages and everything they depend on: [simulation], [time], [damping],
            the material (its friction is the preparation friction, which those stages use anyway), the fill, the
            box walls and the servo lid at the normal stress. The caller appends a [bed] section (after_stage =
            "consolidate") and writes it as a file;
    test    a function of the sample's path (relative to the test deck) giving the deck that includes it and adds
            [output], the bonds and the stages bond and shear, both at the balls' own friction (ball_friction).

    The run that finds no bed file prepares the sample and saves it; the others start from it (docs/deck_reference.md,
    [bed]). The bond and shear stages are those of shear_box; only where the friction is set differs, so a split
    test and shear_box's single deck are the same test (tests: test_lab_decks.py).
    """
    if kw.get("steel_bottom") is not None:
        kw = dict(kw, steel_prep_friction=True)
    s = _shear_parts(split=True, **kw)
    header = s["header"]
    cut = header.index("[simulation]")
    out_at = header.index("[output]")
    sample = ("# Direct shear sample (thesis 5.4): its preparation only; see lab_decks.shear_split\n"
              + header[cut:out_at] + s["material"] + "\n" + s["fill"] + "\n" + s["walls"] + s["prep"])

    def test(sample_path):
        return (header[:cut].rstrip("\n") + f"\ninclude = [\"{sample_path}\"]\n\n" + header[out_at:] + s["bonds"] + "\n"
                + s["test"])
    return sample, test


def _plain_box(L, W, z_top):
    return (f"[[box]]\nname = \"box\"\nmin = [0.0, 0.0, 0.0]\nmax = {_vec((L, W, z_top))}\n"
            f"kn = {WALL_K!r}\nks = {WALL_K!r}\nfriction = 0.0\n")


def _solid_box(L, W, height, p, solid_fraction, seed):
    """The fill of an L x W box to `height` at `solid_fraction`, and the height the lid starts at."""
    count = fill_count(L * W * height, solid_fraction, p["radius_min"], p["radius_max"])
    fill_top, fill = _fill(L, W, p, count, seed)
    return fill, fill_top + 3.0 * p["radius_max"]


def compression(L=0.6, W=0.6, height=0.2, force=50e3, period=2.0, cycles=4, params=None, solid_fraction=0.58,
                seed=11, settle=1.5, every=100, lid_speed=1.0):
    """The confined compression test of section 5.3: the 600 x 600 x 200 mm box, the lid cycled between 0 and
    50 kN `cycles` times (a servo whose target is a triangle wave of `period`, [wall.servo] cycle_period).

    Unbonded (the stiffness calibration comes before the bonds, section 5, and "does not depend on the
    friction coefficient"); local damping 0.7 throughout (a quasi-static test: the damping does not enter the
    loading slope, and local damping allows a 2.3x longer step than viscous damping 0.5), except for the second
    half of the settling. The lid waits above
    the settled bed until the first cycle starts and comes down at `lid_speed` while its target is still
    small (it meets the bed at about 10 kN, below the 15 kN where the slope is measured). The settling takes
    1.5 s, the second half with viscous damping: local damping slows the fall (it removes alpha |F| from an
    accelerating ball), and at 0.8 s the floor carried only 40 % of the weight.
    """
    p = dict(THESIS, bonded=False, **(params or {}))
    fill, z_lid = _solid_box(L, W, height, p, solid_fraction, seed)
    z_top = z_lid + 0.02
    out = _header(f"confined compression, kn {p['kn']:g} N/m, {cycles} cycles 0-{force / 1e3:g} kN",
                  "Confined compression test (thesis 5.3), see lab_decks.py", p, every)
    out += _material(p) + "\n" + fill + "\n" + _plain_box(L, W, z_top) + "\n"
    servo = dict(direction="[0.0, 0.0, -1.0]", target_force=repr(float(force)), relaxation="0.1",
                 max_speed=repr(float(lid_speed)), start=repr(float(settle)), cycle_period=repr(float(period)),
                 cycles=str(int(cycles)))
    out += _rect("lid", _zwall(z_lid, 0.0, L, 0.0, W), servo=servo) + "\n"
    # Half the settling under local damping (generation, 5.6), half under viscous damping: under local damping
    # alone the bed was still creeping down at the end (see density()), and the first loading compacted 100 mm.
    out += _stage("settle", 0.5 * settle, friction=p["prep_friction"]) + "\n"
    out += _stage("rest", 0.5 * settle, local=0.0, viscous=p["viscous"], friction=p["prep_friction"]) + "\n"
    out += _stage("cycles", period * cycles)
    return out


def density(L=0.6, W=0.6, height=0.2, precompression=10e3, period=1.0, trim=0.15, params=None,
            solid_fraction=0.58, seed=11, settle=1.5, rest=0.5, every=100, lid_speed=1.0):
    """The density calibration of section 5.2: settle, pre-compress to 10 kPa and release slowly (one servo cycle
    of `period`: the target rises to 10 kPa and falls back to 0, after which the lid leaves), let the bed rest,
    delete the balls whose centre lies above `trim` (stage key remove_above), rest again, and weigh: the bulk
    density is box.zmin's force / (g L W trim) (the box walls are frictionless, so the floor carries it all).
    """
    p = dict(THESIS, bonded=False, **(params or {}))
    fill, z_lid = _solid_box(L, W, height, p, solid_fraction, seed)
    z_top = z_lid + 0.02
    out = _header(f"density, particle density {p['density']:g} kg/m3, pre-compressed to {precompression / 1e3:g} kPa",
                  "Bulk density (thesis 5.2), see lab_decks.py", p, every)
    out += _material(p) + "\n" + fill + "\n" + _plain_box(L, W, z_top) + "\n"
    servo = dict(direction="[0.0, 0.0, -1.0]", target_stress=repr(float(precompression)), relaxation="0.1",
                 max_speed=repr(float(lid_speed)), start=repr(float(settle)), cycle_period=repr(float(period)),
                 cycles="1")
    out += _rect("lid", _zwall(z_lid, 0.0, L, 0.0, W), servo=servo) + "\n"
    out += _stage("settle", settle, friction=p["prep_friction"]) + "\n"
    out += _stage("precompress", period, friction=p["prep_friction"]) + "\n"
    # Rest and weigh with viscous damping (5.6): under local damping 0.7 a settled bed creeps, and its floor
    # carried 6-14 % less than its weight for seconds (a 300-ball box: 69.8 of 75.6 N after 3 s; viscous
    # damping 0.5 carries all of it within 0.5 s).
    out += _stage("rest", rest, local=0.0, viscous=p["viscous"]) + "\n"
    out += _stage("trim", rest, local=0.0, viscous=p["viscous"], extra=f"remove_above = {float(trim)!r}\n")
    return out


def small_shear(friction=0.5, speed=0.02, displacement=0.025, seed=3):
    """The CI shear test: 150 x 150 mm box, halves of 40 mm, about 500 unbonded balls of radii 6-9 mm, 10 kPa."""
    params = dict(radius_min=0.006, radius_max=0.009, density=2650.0, kn=1.0e5, ks=1.0e5, friction=friction,
                  bonded=False, viscous=0.3, prep_friction=friction, skin_fraction=0.1)
    return shear_box(L=0.15, W=0.15, h=0.04, normal_stress=10e3, speed=speed, displacement=displacement, params=params,
                     solid_fraction=0.58, seed=seed, settle=0.35, consolidate=0.25, bond_time=0.05, every=50,
                     title=f"small direct shear for CI, particle friction {friction:g}")


def kpa_tag(stress):
    """27.5e3 Pa -> "27p5kPa": a file-name tag of a stress."""
    return f"{stress / 1e3:g}".replace(".", "p") + "kPa"


def write_all(folder):
    os.makedirs(folder, exist_ok=True)
    decks = {f"direct_shear_{kpa_tag(s)}.toml": shear_box(normal_stress=s) for s in NORMAL_STRESSES}
    decks[f"soil_metal_{kpa_tag(27.5e3)}.toml"] = shear_box(normal_stress=27.5e3, steel_bottom=1.5)
    decks["compression_kn3p2e5.toml"] = compression()
    decks["compression_kn3p2e4.toml"] = compression(params=dict(kn=3.2e4, ks=3.2e4))
    decks["density.toml"] = density()
    decks["ci_shear_mu0p5.toml"] = small_shear(0.5)
    decks["ci_shear_mu0.toml"] = small_shear(0.0)
    for name, text in decks.items():
        with open(os.path.join(folder, name), "w") as fh:
            fh.write(text)
    return sorted(decks)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", metavar="FOLDER", help="write the default decks into FOLDER (inputs/lab)")
    a = ap.parse_args(argv)
    if a.write:
        for n in write_all(a.write):
            print(os.path.join(a.write, n))
    else:
        sys.stdout.write(shear_box())
    return 0


if __name__ == "__main__":
    sys.exit(main())
