"""The held-out check of ../holdout_correction/ (round 3's point, seeds 14-21) again under
shear_speed = "quasi-static-each", in a scratch folder holding a copy of that calibration's prepared samples.
The 27.5 kPa tests are the same decks under either rule, so their finished runs are copied in and not run again;
the 55.05 and 82.6 kPa samples are prepared again (a sample holds its walls' shear velocity). Prints the point."""
import json, os, shutil, sys, time
sys.path.insert(0, '/work/main/scripts/calibration')
import lab_backend
calib = '/work/main/runs/calibration/sandy_loam_3samples_scaled_stiffness_thesis_start'
src = os.path.join(calib, 'runs/holdout/9ead3bdbd58d')
out = '/tmp/qse_holdout'
if not os.path.isdir(os.path.join(out, 'samples')):
    shutil.copytree(os.path.join(calib, 'samples'), os.path.join(out, 'samples'))
p = json.load(open(os.path.join(src, 'params.json')))
r = json.load(open('/work/main/docs/results/holdout_correction/calibration.json'))
tests = dict(r['tests'], shear_speed='quasi-static-each')
decks, _ = lab_backend.shared_sample_decks(p, lab_backend.holdout_tests(tests))
tag = lab_backend._tag(decks)
reused = 0
for name, text in decks.items():
    old = os.path.join(src, name, 'deck.toml')
    if os.path.exists(old) and open(old).read() == text:
        shutil.copytree(os.path.dirname(old), os.path.join(out, 'runs', 'holdout', tag, name), dirs_exist_ok=True)
        reused += 1
print('reused', reused, 'of', len(decks), flush=True)
b = lab_backend.LabBackend(out, tests, 2, '/work/main/build/dem')
t0 = time.monotonic()
phi, c, e = b.shear_holdout(p)
print(json.dumps(dict(phi=phi, c=c, wall=time.monotonic() - t0, reused=reused, extras=e), default=float))
