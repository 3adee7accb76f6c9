import json, sys, time
sys.path.insert(0, '/work/main/scripts/calibration')
import lab_backend
r = json.load(open('/work/main/docs/results/holdout_correction/calibration.json'))
tests = dict(r['tests'], shear_speed='quasi-static-each')
b = lab_backend.LabBackend('/tmp/qse', tests, 2, '/work/main/build/dem')
t0 = time.monotonic()
phi, c, e = b.shear(r['parameters'])
print(json.dumps(dict(phi=phi, c=c, wall=time.monotonic() - t0, extras=e), default=float))
