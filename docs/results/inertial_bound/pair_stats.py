"""Paired differences of two held-out checks on the same packings (holdout_pair.py's JSON output): per-sample
phi and c, mean difference, its standard error and 95 % interval (t, 7 dof for 8 samples), the correlation of the
two sets, and the mean normal stress on the lid at each target. Usage: pair_stats.py REFERENCE.json OTHER.json"""
import json, sys
import numpy as np

T95 = {7: 2.365, 3: 3.182}  # Student t, two-sided 95 %


def extras(path):
    return json.load(open(path))["extras"]


def main(ref_path, other_path):
    a, b = extras(ref_path), extras(other_path)
    n = len(a["phi_samples"])
    for key, scale, unit in (("phi_samples", 1.0, "deg"), ("c_samples", 1e3, "kPa")):
        x, y = np.array(a[key]) / scale, np.array(b[key]) / scale
        d = y - x
        se = d.std(ddof=1) / np.sqrt(n)
        t = T95.get(n - 1, 2.0)
        print(f"{key[:-8]}: {' '.join(f'{v:+.2f}' for v in d)} {unit}; mean {d.mean():+.2f} +- {se:.2f} "
              f"(95 %: {d.mean() - t * se:+.2f} to {d.mean() + t * se:+.2f}); correlation {np.corrcoef(x, y)[0, 1]:.2f}")
    for name, e in (("reference", a), ("other", b)):
        s = np.array(e["normal_stress"]).reshape(3, n).mean(axis=1) / 1e3
        print(f"{name}: lid {' / '.join(f'{v:.2f}' for v in s)} kPa; phi {np.mean(e['phi_samples']):.2f}, "
              f"c {np.mean(e['c_samples']) / 1e3:.2f} (sample means)")


if __name__ == "__main__":
    main(*sys.argv[1:3])
