#!/usr/bin/env python3
"""Resumable driver of the subsoiler sweep (thesis table 6.2.1: the no-vibration run and 10 vibration cases).

    /usr/bin/python3 scripts/subsoiler/sweep.py [--decks inputs/subsoiler] [--out runs/subsoiler] [--ranks 2]
        [--cases no_vibration,run1_12p7Hz] [--checkpoint-every N] [--dem ./build/dem] [--mpiexec mpiexec]
        [--dry-run] [--no-report]

Decks: <decks>/<case>.toml with the case names of cases.py (no_vibration.toml, run1_8p71Hz.toml, ...,
run2_18Hz.toml; run2_18p0Hz.toml is the same case); a case whose deck is missing is reported and skipped; other
.toml files (included fragments) are ignored. Outputs are named by the deck's stem. Each case runs, in --workdir
(default: the repository root, where the decks' relative paths such as [bed] file resolve), as
    mpiexec -n N --oversubscribe DEM run DECK --output OUT/<case>.h5 --checkpoint-dir OUT/<case>.ckpt [--restart CK]
with its output appended to OUT/<case>.log. Cases run one after another. Before a case runs, `DEM check DECK`
writes its resolved deck (includes merged, every default filled in) to OUT/<case>.resolved.toml, which
series.read_run reads instead of the deck text stored in the HDF5 file; a deck that fails the check fails its case.

Resuming:
- OUT/<case>.done is written (JSON with the deck's SHA-256) only after the run exits 0. A case whose .done holds
  the current deck's hash is skipped; if the deck changed, the case is run again from the start.
- OUT/<case>.started holds the hash of the deck the checkpoints belong to. An unfinished case whose checkpoint
  directory has checkpoints of the same deck restarts from the newest (highest step in dem-<step>.ckpt, then
  newest mtime); if dem refuses it (exit 2: truncated or corrupt), the next older is tried, then a fresh start.
  Checkpoints of another deck are moved aside to <case>.ckpt.stale.
When all cases are done (or failed), report.py is run on OUT unless --no-report. Exit status: 0 if every
selected case is done, 1 otherwise. As root, OMPI_ALLOW_RUN_AS_ROOT(_CONFIRM)=1 are set for mpiexec.
"""
import argparse
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
REPO = os.path.dirname(os.path.dirname(HERE))

import cases  # noqa: E402

CKPT_RE = re.compile(r"^dem-(\d+)\.ckpt$")
RESTART_REFUSED = 2  # dem's exit status for a refused checkpoint (README: checkpoint and restart)


def deck_hash(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def list_decks(decks_dir, selected=None):
    """[(output stem, deck path or None)] in table 6.2.1 order. Decks are <decks_dir>/<stem>.toml whose stem names a
    case (cases.case_of: run1_20Hz and run1_20p0Hz both name run 1 at 20 Hz); other .toml files (fragments such
    as bed_thesis.toml) are ignored. selected: case names to keep, matched the same way (None = all 11)."""
    found = {}
    for entry in sorted(os.listdir(decks_dir)) if os.path.isdir(decks_dir) else []:
        c = cases.case_of(entry[:-5]) if entry.endswith(".toml") else None
        if c is not None and c.name not in found:
            found[c.name] = (entry[:-5], os.path.join(decks_dir, entry))
    wanted = [c.name for c in cases.CASES]
    if selected:
        chosen = [cases.case_of(n) for n in selected]
        unknown = [n for n, c in zip(selected, chosen) if c is None]
        if unknown:
            raise SystemExit(f"unknown case(s): {', '.join(unknown)}; known: {', '.join(wanted)}")
        keep = {c.name for c in chosen}
        wanted = [n for n in wanted if n in keep]
    return [found[n] if n in found else (n, None) for n in wanted]


def checkpoints_newest_first(ckpt_dir):
    """Checkpoint files of a case, newest first: by the step in dem-<step>.ckpt, then by mtime."""
    if not os.path.isdir(ckpt_dir):
        return []
    found = []
    for entry in os.listdir(ckpt_dir):
        m = CKPT_RE.match(entry)
        if m:
            p = os.path.join(ckpt_dir, entry)
            found.append((int(m.group(1)), os.path.getmtime(p), p))
    return [p for _, _, p in sorted(found, reverse=True)]


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def write_json(path, data):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def child_env():
    env = dict(os.environ)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        env["OMPI_ALLOW_RUN_AS_ROOT"] = "1"
        env["OMPI_ALLOW_RUN_AS_ROOT_CONFIRM"] = "1"
    return env


def subprocess_runner(cmd, env, log_path, cwd):
    """Run cmd in cwd, appending its stdout and stderr to log_path; returns the exit status."""
    with open(log_path, "a") as log:
        log.write(f"\n# {time.strftime('%Y-%m-%dT%H:%M:%S')} (in {cwd}) {' '.join(cmd)}\n")
        log.flush()
        return subprocess.run(cmd, env=env, cwd=cwd, stdout=log, stderr=subprocess.STDOUT).returncode


def check_resolver(dem, deck, env, cwd):
    """(exit status, stdout or stderr) of `dem check DECK`: the resolved deck."""
    p = subprocess.run([dem, "check", deck], env=env, cwd=cwd, capture_output=True, text=True)
    return p.returncode, p.stdout if p.returncode == 0 else p.stderr


def run_command(opts, deck, out_h5, ckpt_dir, restart=None):
    cmd = [opts["mpiexec"], "-n", str(opts["ranks"]), "--oversubscribe", opts["dem"], "run", deck,
           "--output", out_h5, "--checkpoint-dir", ckpt_dir]
    if opts.get("checkpoint_every") is not None:
        cmd += ["--checkpoint-every", str(opts["checkpoint_every"])]
    if restart:
        cmd += ["--restart", restart]
    return cmd


def run_case(name, deck, out_dir, opts, runner=subprocess_runner, log=print, resolver=check_resolver):
    """Run (or skip, or resume) one case. Returns 'skipped', 'done', 'failed' or 'dry-run'."""
    h = deck_hash(deck)
    done_path = os.path.join(out_dir, name + ".done")
    started_path = os.path.join(out_dir, name + ".started")
    ckpt_dir = os.path.join(out_dir, name + ".ckpt")
    out_h5 = os.path.join(out_dir, name + ".h5")
    log_path = os.path.join(out_dir, name + ".log")
    done = read_json(done_path)
    if done and done.get("deck_sha256") == h:
        log(f"{name}: done already (deck {h[:12]}), skipped")
        return "skipped"
    if done:
        log(f"{name}: deck changed since it was done; running it again")
        if not opts.get("dry_run"):
            os.remove(done_path)
    started = read_json(started_path)
    stale_checkpoints = bool(started) and started.get("deck_sha256") != h
    if opts.get("dry_run"):
        newest = [] if stale_checkpoints else checkpoints_newest_first(ckpt_dir)
        log(f"{name}: would run: {' '.join(run_command(opts, deck, out_h5, ckpt_dir, newest[0] if newest else None))}")
        return "dry-run"
    if stale_checkpoints and os.path.isdir(ckpt_dir):
        stale = ckpt_dir + ".stale"
        shutil.rmtree(stale, ignore_errors=True)
        os.replace(ckpt_dir, stale)
        log(f"{name}: checkpoints belong to another deck; moved to {stale}")
    env = child_env()
    rc, text = resolver(opts["dem"], deck, env, opts["workdir"])
    if rc != 0:
        log(f"{name}: FAILED: `dem check {deck}` exit {rc}:\n{text}")
        return "failed"
    resolved = os.path.join(out_dir, name + ".resolved.toml")
    with open(resolved + ".tmp", "w") as f:
        f.write(text)
    os.replace(resolved + ".tmp", resolved)
    write_json(started_path, {"deck": deck, "deck_sha256": h})
    os.makedirs(ckpt_dir, exist_ok=True)
    attempts = [(ck, f"restart from {os.path.basename(ck)}") for ck in checkpoints_newest_first(ckpt_dir)]
    attempts.append((None, "fresh start"))
    rc = None
    for restart, what in attempts:
        cmd = run_command(opts, deck, out_h5, ckpt_dir, restart)
        log(f"{name}: {what}: {' '.join(cmd)}")
        rc = runner(cmd, env, log_path, opts["workdir"])
        if rc == 0:
            write_json(done_path, {"deck": deck, "deck_sha256": h, "output": out_h5,
                                   "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
            log(f"{name}: done")
            return "done"
        if not (restart and rc == RESTART_REFUSED):
            break
        log(f"{name}: checkpoint {os.path.basename(restart)} refused (exit {rc}); trying the next")
    log(f"{name}: FAILED (exit {rc}); see {log_path}")
    return "failed"


def bed_and_disturbance(out, workdir, cases):
    """The bulk density of the bed (from the case that prepared it, section 5.2) and the soil disturbance of
    each case that wrote particle snapshots (pin profile D.2.1, clods, pictures; disturbance.py)."""
    import tomllib
    import bed_density
    here = os.path.dirname(os.path.abspath(__file__))
    density_done = False
    for name in cases:
        h5, resolved = os.path.join(out, name + ".h5"), os.path.join(out, name + ".resolved.toml")
        if not (os.path.exists(h5) and os.path.exists(resolved)):
            continue
        if not density_done:
            try:
                r = bed_density.bed_density(h5, resolved)
                print(f"bed (prepared in case {name}): bulk density {r['bulk_density_with_walls']:.1f} kg/m3 from the floor "
                      f"and side-wall forces ({r['bulk_density']:.1f} from the floor alone; target 1690, table 4.2.1)")
                density_done = True
            except SystemExit:
                pass  # this case started from the bed file
        with open(resolved, "rb") as f:
            snap = tomllib.load(f).get("output", {}).get("snapshot_file", "")
        snap = os.path.join(workdir, snap) if snap else ""
        if snap and os.path.exists(snap):
            dest = os.path.join(out, "report", name + "_disturbance")
            p = subprocess.run([sys.executable, os.path.join(here, "disturbance.py"), snap, "--out", dest],
                               capture_output=True, text=True)
            last = [l for l in p.stdout.splitlines() if l.strip()][-3:]
            print(f"{name}: soil disturbance -> {dest}" + ("".join("\n    " + l for l in last) if p.returncode == 0
                                                          else f" FAILED: {p.stderr.strip()[-300:]}"))


def main(argv=None, runner=subprocess_runner, report_main=None, resolver=check_resolver):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--decks", default=os.path.join(REPO, "inputs", "subsoiler"))
    ap.add_argument("--out", default=os.path.join(REPO, "runs", "subsoiler"))
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--cases", help="comma-separated subset of the case names")
    ap.add_argument("--checkpoint-every", type=int, help="steps between checkpoints (default: the deck's)")
    ap.add_argument("--dem", default=os.path.join(REPO, "build", "dem"))
    ap.add_argument("--mpiexec", default="mpiexec")
    ap.add_argument("--workdir", default=REPO, help="directory the runs start in (default: the repository root)")
    ap.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    ap.add_argument("--no-report", action="store_true")
    a = ap.parse_args(argv)
    if a.ranks < 1:
        ap.error("--ranks must be >= 1")
    a.out, a.decks, a.dem = os.path.abspath(a.out), os.path.abspath(a.decks), os.path.abspath(a.dem)
    os.makedirs(a.out, exist_ok=True)
    opts = {"ranks": a.ranks, "dem": a.dem, "mpiexec": a.mpiexec, "checkpoint_every": a.checkpoint_every,
            "dry_run": a.dry_run, "workdir": os.path.abspath(a.workdir)}
    selected = [s.strip() for s in a.cases.split(",") if s.strip()] if a.cases else None
    status = {}
    for name, deck in list_decks(a.decks, selected):
        if deck is None:
            print(f"{name}: no deck {os.path.join(a.decks, name + '.toml')}; skipped")
            status[name] = "missing"
            continue
        status[name] = run_case(name, deck, a.out, opts, runner, resolver=resolver)
    print("sweep: " + ", ".join(f"{n} {s}" for n, s in status.items()))
    if not a.no_report and not a.dry_run:
        real_report = report_main is None
        if report_main is None:
            import report
            report_main = report.main
        report_main([a.out, "--decks", a.decks])
        if real_report:
            bed_and_disturbance(a.out, opts["workdir"], [n for n, s in status.items() if s in ("done", "skipped")])
    return 0 if all(s in ("done", "skipped") for s in status.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
