#!/usr/bin/python3
"""The direct shear tests of a finished calibration once more, at its final parameters, on fill seeds that no stage
of it has seen: an estimate of the calibrated material's phi and c free of the search's choices.

The held-out check (calibrate.py, stage 3b) starts unseen, but the held-out correction searches on its samples'
values and keeps the checked point nearest the targets, so at the end they are part of the search. New seeds, after
the search's and the held-out ones, are not.

    /usr/bin/python3 scripts/calibration/fresh_samples.py OUT [--samples 8] [--first-seed N] [--jobs 2] [--dem build/dem]

OUT is the calibration's output folder (its calibration.json gives the parameters and the tests). The tests run
in OUT/runs/fresh/<hash>/ (a finished case is not run again, so a stopped check resumes); the result is printed and
written to OUT/fresh-<first seed>-<samples>.json. Exit status 2 for a folder without a calibration or seeds that the
calibration used.
"""
import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import calibrate  # noqa: E402
import lab_backend  # noqa: E402
import spec as spec_mod  # noqa: E402


def used_seeds(result):
    """The fill seeds of the calibration's shear stage and of its held-out checks, the samples that joined them
    ([search] holdout_extra) included, sorted."""
    used = set(spec_mod.calibration_seeds(result["tests"]))
    checks = [result.get("holdout")] + [r.get("check") for r in (result.get("correction") or {}).get("rounds", [])]
    for k in checks:
        used |= {int(x) for x in (k or {}).get("seeds", [])}
    return sorted(used)


def fresh_tests(result, first_seed, samples):
    """The calibration's shear tests on `samples` seeds per normal stress from `first_seed`; ValueError if any of
    them was used by the calibration."""
    if samples < 2:
        raise ValueError(f"--samples: at least 2 (for the scatter), not {samples}")
    used = used_seeds(result)
    clash = sorted(set(range(first_seed, first_seed + samples)) & set(used))
    if clash:
        raise ValueError(f"--first-seed: seeds {', '.join(map(str, clash))} were used by the calibration "
                         f"(it used {', '.join(map(str, used))})")
    return dict(result["tests"], first_seed=first_seed, shear_samples=samples)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="the calibration's output folder")
    ap.add_argument("--samples", type=int, default=8, help="samples per normal stress (default 8)")
    ap.add_argument("--first-seed", type=int, default=None, help="first fill seed (default: the first unused)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--dem", default=None, help="dem executable (default $DEM_EXE or build*/dem)")
    a = ap.parse_args(argv)
    path = os.path.join(a.out, "calibration.json")
    try:
        with open(path) as fh:
            result = json.load(fh)
        tests, params, targets = result["tests"], result["parameters"], result["targets"]
        first = a.first_seed if a.first_seed is not None else used_seeds(result)[-1] + 1
        t = fresh_tests(result, first, a.samples)
    except (OSError, ValueError, KeyError) as exc:
        print(f"{path}: {exc}", file=sys.stderr)
        return 2
    backend = lab_backend.LabBackend(a.out, tests, a.jobs, a.dem)
    phi, c, extras = backend._shear(params, None, "fresh", t)
    rec = dict(parameters=params, first_seed=first, samples=a.samples, phi=phi, c=c,
               phi_error=phi - targets["friction_angle"], c_error=c - targets["cohesion"], extras=extras)
    out = os.path.join(a.out, f"fresh-{first}-{a.samples}.json")
    calibrate._write_whole(out, json.dumps(rec, indent=1, default=float))
    se = f" (+- {extras['phi_se']:.2f} deg, +- {extras['c_se'] / 1e3:.2f} kPa)" if "phi_se" in extras else ""
    print(f"fresh samples, fill seeds {first}-{first + a.samples - 1}: phi {phi:.2f} deg ({rec['phi_error']:+.2f}), "
          f"c {c / 1e3:.2f} kPa ({rec['c_error'] / 1e3:+.2f}){se}; {extras['seconds']:.0f} s; wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
