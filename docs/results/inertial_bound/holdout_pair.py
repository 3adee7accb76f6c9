"""Round 3's held-out check of ../holdout_correction/ (friction 0.8679, bond strength 202.4 kPa, fill seeds 14-21,
24 tests) once more under shear_speed = "quasi-static-each" with the inertial number's bound raised from 1e-3 to
BOUND (argument 1, default 3e-3): every test shears BOUND / 1e-3 times as fast as in
../quasi_static_each/holdout_point.json, on the same packings (a sample holds its walls' shear velocity, so all 24
are prepared again, in the scratch folder OUT, argument 2). Argument 3, if given: the lid's servo is PI with that
integral time (s, [tests] servo_integral_time); argument 4: the number of samples (seeds from 14; default 8).
Prints the point as JSON."""
import json, os, sys, time
sys.path.insert(0, '/work/main/scripts/calibration')
import lab_backend
bound = float(sys.argv[1]) if len(sys.argv) > 1 else 3e-3
out = sys.argv[2] if len(sys.argv) > 2 else f'/tmp/inertial_{bound:g}'
calib = '/work/main/runs/calibration/sandy_loam_3samples_scaled_stiffness_thesis_start'
p = json.load(open(os.path.join(calib, 'runs/holdout/9ead3bdbd58d/params.json')))
r = json.load(open('/work/main/docs/results/holdout_correction/calibration.json'))
integral = float(sys.argv[3]) if len(sys.argv) > 3 else None
samples = int(sys.argv[4]) if len(sys.argv) > 4 else 8
tests = dict(r['tests'], shear_speed='quasi-static-each', inertial_number_max=bound, servo_integral_time=integral,
             holdout_samples=samples)
os.makedirs(out, exist_ok=True)
b = lab_backend.LabBackend(out, tests, 2, os.environ.get('DEM', '/work/main/build/dem'))
t0 = time.monotonic()
phi, c, e = b.shear_holdout(p)
print(json.dumps(dict(bound=bound, servo_integral_time=integral, samples=samples, phi=phi, c=c, wall=time.monotonic() - t0, extras=e), default=float))
