#!/usr/bin/env bash
# Engine-core benchmark (issue 2), side by side with LIGGGHTS on the same settled packing:
#   bash scripts/bench_core.sh [OUTDIR]        (PARTICLES=100000 by default)
# 1. bench_core pours and settles PARTICLES balls (radii 10-15 mm) in a 2.5 x 1.0 m box and writes the packing;
# 2. three rounds, alternating: bench_core --load (unbonded, then with parallel bonds at every contact) and
#    LIGGGHTS (linear spring-dashpot, tangential history, same dt and skin) on the same packing;
# 3. prints the medians and the ratio. Figures only; nothing is asserted.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --bench
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build -j2 --target bench_core > /dev/null
out=${1:-/tmp/dem_bench_core}
mkdir -p "$out"
n=${PARTICLES:-100000}
if [ ! -f "$out/packing.txt" ]; then
  build/bench_core --particles "$n" --settle 1.0 --steps 10 --repeats 1 --packing "$out/packing.txt" | tee "$out/settle.txt"
fi
lz=$(grep -o 'box 2.5 x 1 x [0-9.]*' "$out/settle.txt" | awk '{print $6}')
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for round in 1 2 3; do
  build/bench_core --load "$out/packing.txt" --steps 200 --repeats 3 --packing "$out/reload.txt" > "$out/ours_$round.txt"
  dt=$(grep -o 'dt=[0-9.e+-]*' "$out/ours_$round.txt" | cut -d= -f2)
  /usr/bin/python3 scripts/bench_liggghts.py "$out/packing.txt" --steps 200 --dt "$dt" --skin 0.002 \
    --box 0 2.5 0 1 0 "$lz" > "$out/liggghts_$round.txt"
  grep -E '^(unbonded|bonded)' "$out/ours_$round.txt"
  cat "$out/liggghts_$round.txt"
done
/usr/bin/python3 - "$out" <<'PY'
import re, statistics, sys, glob
out = sys.argv[1]
def grab(pattern, files):
    return [float(re.search(pattern, open(f).read(), re.M).group(1)) for f in sorted(glob.glob(f"{out}/{files}"))]
u = statistics.median(grab(r"^unbonded: ([0-9.]+)", "ours_*.txt"))
b = statistics.median(grab(r"^bonded: +([0-9.]+)", "ours_*.txt"))
l = statistics.median(grab(r"ns_per_particle_step=([0-9.]+)", "liggghts_*.txt"))
print(open(f"{out}/ours_1.txt").read())
ratios = [bb / uu for uu, bb in zip(grab(r"^unbonded: ([0-9.]+)", "ours_*.txt"), grab(r"^bonded: +([0-9.]+)", "ours_*.txt"))]
print("bonded / unbonded per round:", ", ".join(f"{r:.2f}" for r in ratios))
print(f"median of 3 rounds: ours unbonded {u:.1f}, ours bonded {b:.1f}, LIGGGHTS {l:.1f} ns per particle-step")
print(f"throughput ours unbonded / LIGGGHTS = {l / u:.2f}x (goal >= 2); bonded / unbonded cost = {b / u:.2f} (goal <= 1.5)")
PY
