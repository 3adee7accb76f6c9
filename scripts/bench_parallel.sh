#!/usr/bin/env bash
# Parallel benchmark (issue 3) on inputs/bench_tine.toml: ~100k bonded balls, a vibrating tine ploughing.
#   bash scripts/bench_parallel.sh [OUTDIR] [STEPS] [MAX_RANKS]
# Pours and settles the bed once on 2 ranks (stage "settle", checkpointed), then times STEPS steps of the plough
# stage from that checkpoint on 1..MAX_RANKS ranks with each partition method, and prints wall time, parallel
# efficiency, communication share, ghosts, imbalance and interactions cut. Figures only; nothing is asserted.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/dem_bench_parallel}
steps=${2:-300}
max_ranks=${3:-2}
mkdir -p "$out"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
deck=inputs/bench_tine.toml
if ! ls "$out"/ck/dem-*.ckpt > /dev/null 2>&1; then
  mpiexec -n 2 --oversubscribe build/dem run "$deck" --stop-after-stage settle --checkpoint-dir "$out/ck" | tee "$out/settle.txt"
fi
ck=$(ls "$out"/ck/dem-*.ckpt | tail -1)
start=$(basename "$ck" .ckpt | sed 's/dem-0*//')
end=$((start + steps))
for method in metis balanced equal_slabs; do
  for n in $(seq 1 "$max_ranks"); do
    mpiexec -n "$n" --oversubscribe build/dem run "$deck" --restart "$ck" --steps "$end" --partition "$method" \
      --checkpoint-dir "$out/scratch" > "$out/run_${method}_$n.txt"
  done
done
/usr/bin/python3 - "$out" "$max_ranks" "$steps" <<'PY'
import re, sys
out, max_ranks, steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
def field(text, pattern):
    m = re.search(pattern, text)
    return float(m.group(1)) if m else float("nan")
print(f"{steps} steps of the plough stage from the settled checkpoint")
print(f"{'partition':<12} {'ranks':>5} {'wall s':>8} {'ns/p-step/rank':>15} {'efficiency':>10} {'comm %':>7} {'ghosts %':>8} {'imbalance':>9} {'cut':>7}")
for method in ("metis", "balanced", "equal_slabs"):
    t1 = None
    for n in range(1, max_ranks + 1):
        text = open(f"{out}/run_{method}_{n}.txt").read()
        wall = field(text, r"timing: ([0-9.]+) s wall")
        t1 = wall if n == 1 else t1
        ns = field(text, r"wall, ([0-9.]+) ns per particle-step")
        comm = field(text, r"communication ([0-9.]+) %")
        ghosts = field(text, r"ghosts \(([0-9.]+) %")
        imb = field(text, r"imbalance ([0-9.]+)")
        cut = field(text, r"([0-9.]+) interactions cut")
        print(f"{method:<12} {n:>5} {wall:>8.2f} {ns:>15.1f} {t1 / (n * wall):>10.2f} {comm:>7.1f} {ghosts:>8.1f} {imb:>9.3f} {cut:>7.0f}")
PY
