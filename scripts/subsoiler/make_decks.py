#!/usr/bin/env python3
"""Writes the subsoiler decks of inputs/subsoiler/ (issue 4): the thesis-scale bed, tine and the 11 cases of
table 6.2.1, and the reduced demo of the README's main job. The decks are checked in; this script documents
how their numbers follow from the thesis and regenerates them after a change.

    /usr/bin/python3 scripts/subsoiler/make_decks.py                      # rewrite inputs/subsoiler (and demo/)
    /usr/bin/python3 scripts/subsoiler/make_decks.py --seed 2027 --out runs/realisations/seed2027

With --seed, it writes another realisation of the thesis-scale decks into --out instead: the same bin, tine and
cases, a bed poured with that seed (its own bed file, runs/beds/thesis_seed<N>.bed, and outputs under
runs/subsoiler_seed<N>/), so that `sweep.py --decks OUT --out runs/subsoiler_seed<N>` runs the sweep again on
an independent bed. The checked-in decks are left as they are.

Dimensions (figure 6.1.1 gives none in the text): bin 2.5 m (x) x 1.0 m (y), bed 0.6 m deep. At the target bulk
density 1690 kg/m3 (table 4.2.1) and particle density 2960 kg/m3 (table 5.2.1, radii 10-15 mm, mean volume
4/3 pi E[r^3] = 8.51e-6 m3) that bed holds 1690 * 1.5 / (2960 * 8.51e-6) = 100,600 balls, close to the thesis's
102,121. The fill pours a few per cent more than that (solid fraction 0.58 assumed) and the preparation trims
the bed to its 0.6 m surface.
"""
import argparse
import os

# The balls are poured and pre-compressed with this friction coefficient (the soil's 1.3 returns at the
# release): the thesis does not say how its dense assembly was made, and a pour at mu = 1.3 stays too loose
# (solid fraction 0.46 measured, bulk density 1360 kg/m3) to reach 1690 kg/m3 with 2960 kg/m3 particles.
POUR_FRICTION = 0.1
BULK_DENSITY = 1690.0  # kg/m3, table 4.2.1: the trim stage scales the particle density to it (scale_density)

HERE = os.path.dirname(os.path.abspath(__file__))
INPUTS = os.path.join(HERE, "..", "..", "inputs", "subsoiler")


def vec(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def rect_x(x, y0, y1, z0, z1):
    return [[x, y0, z0], [x, y1, z0], [x, y1, z1], [x, y0, z1]]


def rect_y(y, x0, x1, z0, z1):
    return [[x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1]]


def rect_z(z, x0, x1, y0, y1):
    return [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]


def wall(name, verts, kn=1.0e8, friction=1.0, extra=""):
    v = ", ".join(vec(p) for p in verts)
    return f'[[wall]]\nname = "{name}"\nvertices = [{v}]\nkn = {kn!r}\nks = {kn!r}\nfriction = {friction!r}\n{extra}\n'


def bed_deck(title, L, W, H, surface, r_min, r_max, count, slot_y, slot_w, slot_z0, seed, fill_top, durations, note,
             skin_fraction=0.2, soil_include="soil_thesis.toml"):
    settle, compress, release, trim = durations
    wall_top = fill_top + 0.05
    lid_z = fill_top + 0.02
    out = [f"# {title}\n# {note}\n# Preparation as in sections 5.2 and 6.1: pour, settle under gravity with local damping, pre-compress to\n"
           "# 10 kPa with a servo lid, release, remove the balls above the surface, install the parallel bonds at every\n"
           "# contact and switch to viscous damping 0.5 (section 5.6). The bed is saved to [bed] file after stage \"trim\";\n"
           "# every case deck that includes this fragment starts from that file.\n",
           f'include = ["{soil_include}"]\n',
           f"[simulation]\ngravity = [0.0, 0.0, -9.81]\nskin = {skin_fraction * r_min!r}  # m: {skin_fraction} x the smallest radius\n\n"
           "[time]\nstep = \"auto\"\nsafety_factor = 0.8\n\n",
           "[damping]\nviscous_normal = 0.5\nviscous_shear = 0.5\n\n",
           f"[[fill]]\nmin = [0.0, 0.0, 0.0]\nmax = {vec([L, W, fill_top])}\ncount = {count}\nradius_min = {r_min!r}\nradius_max = {r_max!r}\n"
           f'material = "soil"\nseed = {seed}\n\n']
    # The bin (section 6.1: kn = ks = 1e8 N/m, friction 1). The rear wall (x = 0) has a slot on the centre line
    # that the tine enters through (figure 6.2.1: "a tine lowered into a hole"); a plug closes it while the bed
    # is prepared and is switched off when the tine stage starts.
    y0, y1 = slot_y - 0.5 * slot_w, slot_y + 0.5 * slot_w
    out.append(wall("bin.floor", rect_z(0.0, -0.5, L, 0.0, W)))  # reaches behind the bin: the tine's hole
    out.append(wall("bin.front", rect_y(0.0, 0.0, L, 0.0, wall_top)))
    out.append(wall("bin.back", rect_y(W, 0.0, L, 0.0, wall_top)))
    out.append(wall("bin.far", rect_x(L, 0.0, W, 0.0, wall_top)))
    out.append(wall("bin.rear.left", rect_x(0.0, 0.0, y0, 0.0, wall_top)))
    out.append(wall("bin.rear.right", rect_x(0.0, y1, W, 0.0, wall_top)))
    out.append(wall("bin.rear.below", rect_x(0.0, y0, y1, 0.0, slot_z0)))
    out.append(wall("bin.slot", rect_x(0.0, y0, y1, slot_z0, wall_top)))
    servo = (f"[wall.servo]\ndirection = [0.0, 0.0, -1.0]\ntarget_stress = 10.0e3\nrelaxation = 0.5\nmax_speed = 2.0\n"
             f"start = {settle!r}  # the start of stage \"compress\"\n")
    out.append(wall("lid", rect_z(lid_z, 0.002, L - 0.002, 0.002, W - 0.002), extra=servo))
    out.append(f'[[stage]]\nname = "settle"\nduration = {settle!r}\nball_friction = {POUR_FRICTION!r}\n[stage.damping]\nlocal = 0.7\nviscous_normal = 0.0\nviscous_shear = 0.0\n\n')
    out.append(f'[[stage]]\nname = "compress"\nduration = {compress!r}\nball_friction = {POUR_FRICTION!r}\n[stage.damping]\nlocal = 0.7\nviscous_normal = 0.0\nviscous_shear = 0.0\n\n')
    out.append(f'[[stage]]\nname = "release"\nduration = {release!r}\nwalls_off = ["lid"]\n[stage.damping]\nlocal = 0.7\nviscous_normal = 0.0\nviscous_shear = 0.0\n\n')
    # Section 5.2's density loop in place: the trimmed bed's particle density scaled to the target bulk density
    # (the thesis's 2960 kg/m3 gives 1656 kg/m3 in this bin, -2.0 %, and 1714 kg/m3 in the demo's, +1.4 %).
    out.append(f'[[stage]]\nname = "trim"\nduration = {trim!r}\nremove_above = {surface!r}\ninstall_bonds = true\n'
               f'[stage.scale_density]\nbulk_density = {BULK_DENSITY!r}  # kg/m3, table 4.2.1\n'
               f'min = {vec([0.0, 0.0, 0.0])}\nmax = {vec([L, W, surface])}  # the bin up to the trimmed surface\n\n')
    return "".join(out)


def bed_tail(bed_file):
    return f'[bed]\nfile = "{bed_file}"\nafter_stage = "trim"\n'


def tine_deck(note, y, surface, depth, L, W, top):
    return (f"# {note}\n# The tine of sections 6.1-6.2 (figure 6.1.2's dimensions are not in the text; the defaults of [tine] are\n"
            "# those of a real single-tine subsoiler, docs/deck_reference.md). It starts behind the bin on its centre line\n"
            "# and moves at 0.889 m/s once stage \"plough\" starts.\n"
            f"[tine]\ny = {y!r}\nsurface_z = {surface!r}\ndepth = {depth!r}\nspeed = 0.889\nstart_x = -0.2\n"
            'start_stage = "plough"\nfriction = 1.5\n\n'
            "# With the slot open the tine pushes balls out of the bin's rear onto the floor's extension, and some fall\n"
            "# off its end: without a domain they fell for ever (at 3.7 s, 63 balls 7-15 m down held 80 % of the kinetic\n"
            "# energy, and their speed forced a neighbour-list rebuild every few steps). A ball whose centre leaves this\n"
            "# box, 50 mm below the floor or past the bin's walls, is deleted (PFC's domain, LIGGGHTS's lost atoms).\n"
            f"[domain]\nmin = {vec([-0.6, -0.1, -0.05])}\nmax = {vec([L + 0.1, W + 0.1, top])}\n\n")


def spheres(L, W, surface, depths=(0.1, 0.3), radius=0.1):
    # Section 6.2.2: 200 mm spheres at mid-length; 1, 2 at 100 mm depth, 3, 4 at 300 mm; 2 and 4 on the tine's
    # path, 1 and 3 175 mm to the side.
    rows = []
    shallow, deep = depths
    for name, dy, depth in (("1", 0.175, shallow), ("2", 0.0, shallow), ("3", 0.175, deep), ("4", 0.0, deep)):
        rows.append(f'[[measurement_sphere]]\nname = "{name}"\ncenter = {vec([0.5 * L, 0.5 * W + dy, surface - depth])}\nradius = {radius!r}\n\n')
    return "".join(rows)


def case_deck(includes, title, amplitude, frequency, crank, duration, out_file, print_every,
              checkpoint_root="runs/checkpoints"):
    s = f'# {title}\ntitle = "{title}"\ninclude = [{", ".join(chr(34) + i + chr(34) for i in includes)}]\n\n'
    if frequency > 0:
        s += (f"[tine.vibration]\namplitude = {amplitude!r}\nfrequency = {frequency!r}\nvibrating_angle = 16.7\n"
              f"crank_amplitude = {crank!r}\n\n")
    s += (f'[[stage]]\nname = "plough"\nduration = {duration!r}\nwalls_off = ["lid", "bin.slot"]\nreset_wall_work = true\n\n'
          f'[output]\nfile = "{out_file}"\nevery = 50\nprint_every = {print_every}\ncheckpoint_minutes = 5.0\n'
          f'snapshot_file = "{os.path.splitext(out_file)[0]}_particles.h5"  # stage starts and ends: scripts/subsoiler/disturbance.py\n'
          f'checkpoint_dir = "{checkpoint_root}/{os.path.splitext(os.path.basename(out_file))[0]}"\n')
    return s


CASES = [("no_vibration", 0.0, 0.0, 0.0)] + \
        [(f"run1_{f}Hz".replace(".", "p"), 0.030, f, 0.0075) for f in (8.71, 12.7, 16.1, 20.0, 24.0)] + \
        [(f"run2_{f}Hz".replace(".", "p"), 0.040, f, 0.010) for f in (6.53, 9.53, 12.08, 15.0, 18.0)]


def write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


THESIS_SIZE = (2.5, 1.0, 0.6)  # bin length (x), width (y), bed surface (z), m
THESIS_SEED = 2026


def thesis_bed(seed, soil_include):
    L, W, surface = THESIS_SIZE
    return bed_deck("Thesis-scale soil bed (section 6.1)", L, W, 0.6, surface, 0.010, 0.015, 104000, 0.5, 0.10,
                    surface - 0.30 - 0.04, seed, 1.2, (0.9, 0.5, 0.2, 0.1),
                    "2.5 x 1.0 m bin, bed 0.6 m deep, ~100k balls of radius 10-15 mm (table 5.2.1).", skin_fraction=0.3,
                    soil_include=soil_include)


def write_thesis(out_dir, seed, bed_file, runs_dir, soil_include, checkpoint_root="runs/checkpoints"):
    L, W, surface = THESIS_SIZE
    write(os.path.join(out_dir, "bed_thesis.toml"), thesis_bed(seed, soil_include) + bed_tail(bed_file))
    write(os.path.join(out_dir, "tine_thesis.toml"), tine_deck("Thesis tine, 300 mm deep.", 0.5, surface, 0.30, L, W, 1.5) + spheres(L, W, surface))
    for name, amp, f, crank in CASES:
        title = "subsoiler, no vibration" if f == 0 else f"subsoiler, {'run 1' if amp == 0.030 else 'run 2'} ({amp * 1000:.0f} mm) at {f} Hz"
        write(os.path.join(out_dir, f"{name}.toml"),
              case_deck(["bed_thesis.toml", "tine_thesis.toml"], title, amp, f, crank, 2.0, f"{runs_dir}/{name}.h5", 2000,
                        checkpoint_root))


def write_demo():
    # The README's demo: a reduced bed, 1.2 x 0.6 m, 0.35 m deep, balls 1.5 x larger (radii 15-22.5 mm), about
    # 5,000 of them; the tine 200 mm deep. Everything else as the thesis.
    L, W, surface = 1.2, 0.6, 0.35
    demo = os.path.join(INPUTS, "demo")
    write(os.path.join(demo, "bed_demo.toml"),
          bed_deck("Reduced soil bed for the README demo", L, W, 0.35, surface, 0.015, 0.0225, 5150, 0.3, 0.10,
                   surface - 0.20 - 0.04, 7, 0.8, (0.8, 0.6, 0.2, 0.1),
                   "1.2 x 0.6 m bin, bed 0.35 m deep, ~5,000 balls of radius 15-22.5 mm (1.5 x the thesis's).",
                   skin_fraction=0.4,  # a small bed ploughed hard rebuilds its lists every few steps with a thinner skin
                   soil_include="../soil_thesis.toml")
          + bed_tail("runs/beds/demo.bed"))
    write(os.path.join(demo, "tine_demo.toml"), tine_deck("Demo tine, 200 mm deep.", 0.3, surface, 0.20, L, W, 1.1) + spheres(L, W, surface, depths=(0.08, 0.2), radius=0.08))
    # All 11 cases at demo size (the README's main job runs two of them; sweep.py --decks inputs/subsoiler/demo all).
    for name, amp, f, crank in CASES:
        title = "demo subsoiler, no vibration" if f == 0 else f"demo subsoiler, {amp * 1000:.0f} mm at {f} Hz"
        write(os.path.join(demo, f"{name}.toml"),
              case_deck(["bed_demo.toml", "tine_demo.toml"], title, amp, f, crank, 0.9, f"runs/demo/{name}.h5", 1000))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, help="write a realisation of the thesis decks with this fill seed into --out")
    ap.add_argument("--out", help="directory of the realisation's decks (with --seed)")
    a = ap.parse_args(argv)
    if (a.seed is None) != (a.out is None):
        ap.error("--seed and --out go together")
    if a.seed is None:
        write_thesis(INPUTS, THESIS_SEED, "runs/beds/thesis.bed", "runs/subsoiler", "soil_thesis.toml")
        write_demo()
        return 0
    if a.seed == THESIS_SEED:
        ap.error(f"seed {THESIS_SEED} is the checked-in decks' bed (inputs/subsoiler)")
    # The soil is the calibrated material of inputs/subsoiler, included from there (never copied).
    soil = os.path.relpath(os.path.join(INPUTS, "soil_thesis.toml"), os.path.abspath(a.out))
    write_thesis(a.out, a.seed, f"runs/beds/thesis_seed{a.seed}.bed", f"runs/subsoiler_seed{a.seed}", soil,
                 f"runs/checkpoints_seed{a.seed}")
    print(f"decks of seed {a.seed} written to {a.out}; run them with: /usr/bin/python3 scripts/subsoiler/sweep.py "
          f"--decks {a.out} --out runs/subsoiler_seed{a.seed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
