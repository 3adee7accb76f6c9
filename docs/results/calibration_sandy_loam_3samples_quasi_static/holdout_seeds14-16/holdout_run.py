# The held-out check of the quasi-static calibration: its final parameters, shear tests on fill seeds 14-16.
import sys, json
sys.path.insert(0, "/work/main/scripts/calibration")
import spec as spec_mod, lab_backend
s = spec_mod.load("/work/main/inputs/calibration/sandy_loam_3samples_quasi_static.toml")
tests = dict(s["tests"], holdout_samples=3)
res = json.load(open("/work/main/docs/results/calibration_sandy_loam_3samples_quasi_static/calibration.json"))
p = res["parameters"]
be = lab_backend.LabBackend(sys.argv[1], tests, jobs=2, dem="/work/main/build/dem")
phi, c, ex = be.shear_holdout(p)
print(json.dumps(dict(params=p, phi=phi, c=c, **{k: ex[k] for k in ("phi_se", "c_se", "phi_samples", "c_samples", "seeds", "peak_displacement", "seconds", "folder")})))
