#!/usr/bin/python3
"""Runs lab-test decks as separate `dem run` processes, several at once, resumably.

A case is a folder holding deck.toml; it is done when run.ok exists next to a deck.toml whose text equals the
deck asked for (run.ok is written only after `dem` exits 0, so a killed or failed run is simply run again).
"""
import concurrent.futures
import os
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts", "subsoiler"))
import sweep  # noqa: E402  (its child_env: the environment mpiexec needs, as root too)


def find_dem(explicit=None):
    """The dem executable: --dem, $DEM_EXE, or the first build*/dem of the checkout that exists. A path is made
    absolute, since each case runs in its own folder (a bare name is looked up on PATH as given)."""
    for c in [explicit, os.environ.get("DEM_EXE")]:
        if c:
            return os.path.abspath(c) if os.sep in c else c
    builds = sorted((d for d in os.listdir(ROOT) if d.startswith("build")), key=lambda d: (d != "build", d))
    for d in builds:
        p = os.path.join(ROOT, d, "dem")
        if os.access(p, os.X_OK):
            return p
    raise FileNotFoundError("no dem executable: build it, or give --dem or DEM_EXE")


def is_done(folder, deck_text):
    deck = os.path.join(folder, "deck.toml")
    if not (os.path.exists(os.path.join(folder, "run.ok")) and os.path.exists(deck)):
        return False
    with open(deck) as fh:
        return fh.read() == deck_text


def command(dem, ranks=1):
    """(argv, env) of one case's `dem run` in its folder: on `ranks` MPI ranks under mpiexec when ranks > 1 ($MPIEXEC,
    default mpiexec). A deck gives the same bits on any number of ranks, so a case's result does not depend on it
    and a case done on one rank stays done. The ranks yield their core while they wait
    (mpi_yield_when_idle), since other cases may share the cores; the rest of the environment is sweep.child_env's."""
    argv = [dem, "run", "deck.toml", "--output", "run.h5"]
    if ranks <= 1:
        return argv, None
    env = dict(sweep.child_env(), OMPI_MCA_mpi_yield_when_idle="1")
    return [os.environ.get("MPIEXEC", "mpiexec"), "-n", str(int(ranks)), "--oversubscribe"] + argv, env


def run_case(dem, folder, deck_text, ranks=1):
    """Runs one case unless it is done, on `ranks` MPI ranks (command); returns (folder, seconds of wall time or None
    if skipped)."""
    os.makedirs(folder, exist_ok=True)
    if is_done(folder, deck_text):
        return folder, None
    for stale in ("run.ok", "run.h5"):
        if os.path.exists(os.path.join(folder, stale)):
            os.remove(os.path.join(folder, stale))
    with open(os.path.join(folder, "deck.toml"), "w") as fh:
        fh.write(deck_text)
    t0 = time.monotonic()
    argv, env = command(dem, ranks)
    with open(os.path.join(folder, "run.log"), "w") as log:
        rc = subprocess.call(argv, cwd=folder, env=env, stdout=log, stderr=subprocess.STDOUT)
    if rc != 0:
        raise RuntimeError(f"{folder}: dem exited with status {rc}; see {folder}/run.log")
    with open(os.path.join(folder, "run.ok"), "w") as fh:
        fh.write(f"{time.monotonic() - t0:.1f} s\n")
    return folder, time.monotonic() - t0


def run_all(dem, cases, jobs):
    """cases: {folder: deck_text}; runs those not done, `jobs` at a time. Returns {folder: seconds or None}."""
    out = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(run_case, dem, f, t) for f, t in cases.items()]
        for fut in concurrent.futures.as_completed(futures):
            folder, secs = fut.result()
            print(f"  {folder}: " + ("done before, skipped" if secs is None else f"ran in {secs:.0f} s"), flush=True)
            out[folder] = secs
    return out


def engine_seconds(folder):
    """The wall time `dem` reported for the run (its 'timing:' line), or None."""
    try:
        with open(os.path.join(folder, "run.log")) as fh:
            m = re.search(r"timing: ([0-9.]+) s wall", fh.read())
        return float(m.group(1)) if m else None
    except OSError:
        return None
