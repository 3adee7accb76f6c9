#!/usr/bin/env python3
"""Peer benchmark: time LIGGGHTS 3.8 (Debian 12 package `liggghts`, executable /usr/bin/liggghts) on the
same packing, contact law, time step and neighbour skin as our engine, on one process.

usage:
  python3 scripts/bench_liggghts.py PACKING.txt --steps N --dt DT --skin SKIN
      [--kn 3.2e5 --ks 3.2e5 --friction 1.3 --damping 0.5 --shear-damping 0.5 --density 2960]
      [--wall-kn 1e8 --wall-ks 1e8 --wall-friction 1.0]
      [--box xmin xmax ymin ymax zmin zmax] [--warmup 10] [--keep DIR] [--exe liggghts]

PACKING.txt (written by our engine, e.g. bench_core --packing): a '# id radius x y z' comment line, then one
particle per line `id radius x y z` in metres, optionally followed by `vx vy vz wx wy wz` (m/s, rad/s) on
every line, in which case the run starts from those velocities instead of from rest. Walls are the six
faces of --box (default: the particles' bounding box, radii included).

Prints one line and exits 0:
  liggghts: ns_per_particle_step=<v> atoms=<M> steps=<N> loop_s=<X> neighbor_builds=<K> dangerous_builds=<D>
            contacts_per_particle=<c> procs=1 ke_J=<kinetic energy at the end>
or prints the reason and the tail of the LIGGGHTS log and exits 1. neighbor_builds counts the list builds
of the timed run; contacts_per_particle is 2 x touching ball-ball contacts / N after it (walls not
counted). Warnings (e.g. dangerous neighbour builds) go to stderr.

How our linear contact law maps onto LIGGGHTS (`pair_style gran model hooke/stiffness tangential history`):
  * Stiffness. Our per-particle kn, ks combine in series (src/core/materials.cpp), so two balls of one
    material touch with kn/2, ks/2 and a ball touches a wall with kn*kw/(kn+kw). hooke/stiffness takes the
    CONTACT stiffness per atom-type pair directly (fix property/global kn / kt peratomtypepair), with
    Fn = kn*overlap, Ft = -kt*(tangential displacement). Atom type 1 is the particles, type 2 is the
    (primitive) walls, so kn_11 = kn/2 and kn_12 = in_series(kn, wall_kn); likewise kt.
  * Friction. Ours is min(mu_a, mu_b): coefficientFriction_11 = friction, _12 = min(friction, wall_friction).
    tangential history caps |Ft_spring| at mu*|Fn| and then holds it there, as ours does.
  * Damping. Ours: Fd = -beta*2*sqrt(m_c*k)*v (normal and, while not sliding, shear), with m_c the reduced
    mass m1 m2/(m1+m2) for ball-ball and the ball's mass for ball-wall. hooke/stiffness (absolute_damping off)
    applies Fd = -gamma*meff*v with the same meff (reduced mass; the ball's mass at a wall) and a constant
    gamma per type pair, so it can match a critical damping ratio only at one mass. gamma is set for the mean
    particle mass m_ref: gamma_11 = 2*beta*sqrt(k_11/(m_ref/2)), gamma_12 = 2*beta*sqrt(k_12/m_ref). A
    contact of effective mass meff then has the damping ratio beta*sqrt(meff/meff_ref) (0.70..1.29 x beta
    for radii uniform in 10-15 mm). Its shear dashpot, like ours, acts only while the contact does not slip
    (tangential_damping on; gammat from --shear-damping).
  * Not identical, and not expected to matter for timing: LIGGGHTS's Coulomb limit uses the total normal
    force (spring + dashpot) where ours uses the spring force; LIGGGHTS projects the stored shear
    displacement onto the new tangent plane each step where ours rotates the shear force (A.3.7-A.3.9);
    mass and inertia are the same (rho 4/3 pi r^3, 2/5 m r^2); the integrator is velocity Verlet
    (nve/sphere, two half-kicks per step) rather than our centred-difference scheme; LIGGGHTS's walls are
    six infinite planes (fix wall/gran primitive), ours six polygons.
  * Neighbours: `neighbor SKIN bin` lists pairs with gap < skin (cut-off r_i + r_j + skin) and
    `neigh_modify delay 0 every 1 check yes` rebuilds as soon as some particle has moved more than skin/2
    since the last build -- the same trigger as ours (src/core/neighbor_lists.cpp). LIGGGHTS's bins are
    half the largest cut-off (2 r_max + skin; ours are cells of one cut-off: a different search, the same
    list). LIGGGHTS sorts the atoms spatially at the set-up of
    each run (atom_modify default: every 1000 steps), so the packing's order does not matter.
  * Stability: like ours, the dashpots act on mid-step velocities, and the shear dashpot on the contact
    point's velocity (rotation included), so dt must respect the damped limit dt0*(sqrt(1+beta^2)-beta):
    with kn = ks = 3.2e5, beta = 0.5 and radii 10-15 mm, dt = 1e-4 s is too large (particles are
    kicked; LIGGGHTS reports "dangerous" neighbour builds, which this script flags on stderr).
"""
import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile


def in_series(a, b):
    return a * b / (a + b) if a > 0 and b > 0 else 0.0


def read_packing(path):
    parts, vels = [], []
    with open(path) as f:
        for ln, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            tok = s.split()
            if len(tok) < 5:
                raise ValueError(f"{path}:{ln}: expected 'id radius x y z', got {s!r}")
            pid = int(float(tok[0]))
            vals = [float(t) for t in tok[1:11]] if len(tok) >= 11 else [float(t) for t in tok[1:5]]
            if not (vals[0] > 0 and all(math.isfinite(v) for v in vals)):
                raise ValueError(f"{path}:{ln}: bad particle {s!r}")
            parts.append((pid, *vals[:4]))
            vels.append(tuple(vals[4:10]) if len(vals) == 10 else None)
    if not parts:
        raise ValueError(f"{path}: no particles")
    if all(v is not None for v in vels):
        return parts, vels
    return parts, None


def tail(path, n=40):
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-n:])
    except OSError as e:
        return f"(no log: {e})\n"


def fail(msg, log=None, extra=""):
    print(f"bench_liggghts: {msg}")
    if extra:
        print(extra.rstrip())
    if log is not None:
        print(f"--- tail of {log} ---")
        print(tail(log).rstrip())
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("packing")
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--skin", type=float, required=True)
    ap.add_argument("--kn", type=float, default=3.2e5, help="per-particle normal stiffness, N/m (ours)")
    ap.add_argument("--ks", type=float, default=3.2e5, help="per-particle shear stiffness, N/m (ours)")
    ap.add_argument("--friction", type=float, default=1.3)
    ap.add_argument("--damping", type=float, default=0.5, help="normal critical damping ratio beta_n")
    ap.add_argument("--shear-damping", type=float, default=None,
                    help="shear critical damping ratio beta_s (default: = --damping, as bench_core)")
    ap.add_argument("--density", type=float, default=2960.0)
    ap.add_argument("--wall-kn", type=float, default=1e8)
    ap.add_argument("--wall-ks", type=float, default=None, help="default: = --wall-kn")
    ap.add_argument("--wall-friction", type=float, default=1.0, help="default 1.0, as bench_core's walls")
    ap.add_argument("--box", type=float, nargs=6, metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"))
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--keep", metavar="DIR", help="write the input, data file and log here and keep them")
    ap.add_argument("--exe", default="liggghts", help="LIGGGHTS executable (Debian: /usr/bin/liggghts)")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds before the LIGGGHTS run is killed")
    a = ap.parse_args()
    if a.shear_damping is None:
        a.shear_damping = a.damping
    if a.wall_ks is None:
        a.wall_ks = a.wall_kn
    if a.steps <= 0 or a.warmup < 0 or not a.dt > 0 or not a.skin >= 0:
        fail("--steps must be > 0, --warmup >= 0, --dt > 0, --skin >= 0")

    exe = shutil.which(a.exe)
    if exe is None:
        fail(f"executable '{a.exe}' not found (Debian 12: apt-get install liggghts)")
    try:
        parts, vels = read_packing(a.packing)
    except (OSError, ValueError) as e:
        fail(str(e))
    n = len(parts)
    rmax = max(p[1] for p in parts)
    if a.box:
        box = a.box
    else:
        box = [min(p[2] - p[1] for p in parts), max(p[2] + p[1] for p in parts),
               min(p[3] - p[1] for p in parts), max(p[3] + p[1] for p in parts),
               min(p[4] - p[1] for p in parts), max(p[4] + p[1] for p in parts)]
    if not (box[0] < box[1] and box[2] < box[3] and box[4] < box[5]):
        fail(f"bad box {box}")
    outside = sum(1 for p in parts if not (box[0] < p[2] < box[1] and box[2] < p[3] < box[3] and box[4] < p[4] < box[5]))
    if outside:
        fail(f"{outside} particle centres lie outside the box {box}")

    # Material parameters (see the module docstring).
    kn11, kt11 = 0.5 * a.kn, 0.5 * a.ks                     # in_series(k, k) = k/2
    kn12, kt12 = in_series(a.kn, a.wall_kn), in_series(a.ks, a.wall_ks)
    mu11, mu12 = a.friction, min(a.friction, a.wall_friction)
    masses = [a.density * 4.0 / 3.0 * math.pi * p[1] ** 3 for p in parts]
    m_ref = sum(masses) / n
    meff11, meff12 = 0.5 * m_ref, m_ref
    gn11 = 2.0 * a.damping * math.sqrt(kn11 / meff11)
    gt11 = 2.0 * a.shear_damping * math.sqrt(kt11 / meff11) if kt11 > 0 else 0.0
    gn12 = 2.0 * a.damping * math.sqrt(kn12 / meff12)
    gt12 = 2.0 * a.shear_damping * math.sqrt(kt12 / meff12) if kt12 > 0 else 0.0

    def pairtab(v11, v12, v22=None):
        return f"{v11:.10g} {v12:.10g} {v12:.10g} {v11 if v22 is None else v22:.10g}"

    work = a.keep or tempfile.mkdtemp(prefix="bench_liggghts_")
    os.makedirs(work, exist_ok=True)
    data_path = os.path.join(work, "particles.data")
    in_path = os.path.join(work, "in.bench")
    log_path = os.path.join(work, "log.liggghts")

    # The simulation domain (fixed boundaries: an atom leaving it is lost and stops the run) is the wall box
    # grown by one maximum radius, so a particle pressed against a wall is never near the domain's edge.
    m = rmax
    dom = [box[0] - m, box[1] + m, box[2] - m, box[3] + m, box[4] - m, box[5] + m]
    with open(data_path, "w") as f:
        f.write(f"LIGGGHTS data file from {os.path.abspath(a.packing)}\n\n")
        f.write(f"{n} atoms\n2 atom types\n\n")
        f.write(f"{dom[0]:.10g} {dom[1]:.10g} xlo xhi\n{dom[2]:.10g} {dom[3]:.10g} ylo yhi\n"
                f"{dom[4]:.10g} {dom[5]:.10g} zlo zhi\n\n")
        f.write("Atoms\n\n")  # atom_style granular: atom-ID atom-type diameter density x y z
        for pid, r, x, y, z in parts:
            f.write(f"{pid} 1 {2.0 * r:.10g} {a.density:.10g} {x:.10g} {y:.10g} {z:.10g}\n")
        if vels:  # optional columns vx vy vz wx wy wz: start from the engine's state, not from rest
            f.write("\nVelocities\n\n")
            for (pid, *_), v in zip(parts, vels):
                f.write(f"{pid} " + " ".join(f"{c:.10g}" for c in v) + "\n")

    model = "model hooke/stiffness tangential history"
    settings = "tangential_damping on absolute_damping off limitForce off"
    walls = [("wxlo", "xplane", box[0]), ("wxhi", "xplane", box[1]), ("wylo", "yplane", box[2]),
             ("wyhi", "yplane", box[3]), ("wzlo", "zplane", box[4]), ("wzhi", "zplane", box[5])]
    lines = [
        "# Generated by scripts/bench_liggghts.py: our linear law as hooke/stiffness (contact stiffnesses).",
        f"# per-particle kn {a.kn:g} ks {a.ks:g} -> contact kn {kn11:g} kt {kt11:g}; "
        f"ball-wall kn {kn12:g} kt {kt12:g}",
        f"# damping beta_n {a.damping:g} beta_s {a.shear_damping:g} at m_ref {m_ref:.6g} kg (mean particle mass)",
        "atom_style granular",
        "atom_modify map array",
        "boundary f f f",
        "newton off",
        "communicate single vel yes",
        "units si",
        f"read_data {data_path}",
        f"neighbor {a.skin:.10g} bin",
        "neigh_modify delay 0 every 1 check yes",
        f"fix kn all property/global kn peratomtypepair 2 {pairtab(kn11, kn12)}",
        f"fix kt all property/global kt peratomtypepair 2 {pairtab(kt11, kt12)}",
        f"fix gn all property/global gamman peratomtypepair 2 {pairtab(gn11, gn12)}",
        f"fix gt all property/global gammat peratomtypepair 2 {pairtab(gt11, gt12)}",
        f"fix mu all property/global coefficientFriction peratomtypepair 2 {pairtab(mu11, mu12)}",
        f"pair_style gran {model} {settings}",
        "pair_coeff * *",
        f"timestep {a.dt:.10g}",
        "fix grav all gravity 9.81 vector 0.0 0.0 -1.0",
    ]
    for wid, style, pos in walls:
        lines.append(f"fix {wid} all wall/gran {model} primitive type 2 {style} {pos:.10g} {settings}")
    lines += [
        "fix integr all nve/sphere",
        "compute rke all erotate/sphere",
        "thermo_style custom step atoms ke c_rke",
        "thermo_modify norm no lost error",  # LIGGGHTS's default is to ignore lost atoms
        "thermo 0",  # first and last step of each run only
        f"run {a.warmup}" if a.warmup > 0 else "# no warm-up",
        "print BENCH_TIMED_RUN_BEGIN",
        f"run {a.steps}",
        "print BENCH_TIMED_RUN_END",
        # Contacts per particle after the timed run, counted in a separate zero-step run so it costs the loop nothing.
        "compute cn all contact/atom",
        "compute cnsum all reduce sum c_cn",
        "thermo_style custom step atoms ke c_rke c_cnsum",
        "thermo_modify norm no lost error",
        "run 0",
    ]
    with open(in_path, "w") as f:
        f.write("\n".join(lines) + "\n")

    env = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    try:
        proc = subprocess.run([exe, "-in", in_path, "-log", log_path, "-echo", "none", "-screen", "none"],
                              cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=a.timeout)
    except subprocess.TimeoutExpired:
        fail(f"LIGGGHTS ran past {a.timeout:g} s (files in {work})", log_path)
    except OSError as e:
        fail(f"cannot run {exe}: {e}")
    out = proc.stdout or ""
    log = ""
    try:
        with open(log_path, errors="replace") as f:
            log = f.read()
    except OSError:
        pass
    if proc.returncode != 0 or "ERROR" in log or "ERROR" in out:
        fail(f"LIGGGHTS exited with status {proc.returncode} (files in {work})", log_path, out[-3000:])
    if re.search(r"lost atoms", log, re.I):
        fail(f"LIGGGHTS lost atoms (files in {work})", log_path)

    b = log.find("BENCH_TIMED_RUN_BEGIN")
    e = log.find("BENCH_TIMED_RUN_END", b + 1)
    seg = log[b:e] if b >= 0 and e > b else ""
    mt = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", seg)
    if not mt:
        fail(f"no 'Loop time' line for the {a.steps}-step run in the log (files in {work})", log_path)
    loop_s, procs, steps, atoms = float(mt.group(1)), int(mt.group(2)), int(mt.group(3)), int(mt.group(4))
    if steps != a.steps or atoms != n:
        fail(f"timed run reports {steps} steps with {atoms} atoms, expected {a.steps} with {n}", log_path)
    mb = re.search(r"Neighbor list builds = (\d+)", seg)
    md = re.search(r"Dangerous builds = (\d+)", seg)
    # Thermo of the timed run's last step: step atoms ke rke; reject a blown-up run.
    th = re.findall(r"^\s*(\d+)\s+(\d+)\s+([-0-9.eE+]+)\s+([-0-9.eE+]+)\s*$", seg, re.M)
    ke = float(th[-1][2]) if th else float("nan")
    if not math.isfinite(ke):
        fail(f"kinetic energy at the end of the timed run is {ke}", log_path)
    contacts = "n/a"
    after = log[e:]
    th2 = re.findall(r"^\s*(\d+)\s+(\d+)\s+([-0-9.eE+]+)\s+([-0-9.eE+]+)\s+([-0-9.eE+]+)\s*$", after, re.M)
    if th2:
        contacts = f"{float(th2[-1][4]) / n:.2f}"
    ns = 1e9 * loop_s / (steps * atoms)
    if md and int(md.group(1)) > 0:
        # With delay 0 every 1, a "dangerous" build means some particle moved more than skin/2 in one step:
        # far beyond any settling speed, i.e. the step is too large for these springs and dashpots.
        print(f"bench_liggghts: WARNING: {md.group(1)} dangerous neighbour builds (a particle moved more than "
              f"skin/2 = {a.skin / 2:g} m in one step); dt {a.dt:g} s is probably unstable here", file=sys.stderr)
    print(f"liggghts: ns_per_particle_step={ns:.1f} atoms={atoms} steps={steps} loop_s={loop_s:.6g} "
          f"neighbor_builds={mb.group(1) if mb else 'n/a'} dangerous_builds={md.group(1) if md else 'n/a'} "
          f"contacts_per_particle={contacts} procs={procs} ke_J={ke:.6g}")
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
