#!/usr/bin/env bash
# GPU figures (docs/gpu.md), on a machine with an NVIDIA GPU and CUDA 12 drivers:
#   bash bench/gpu.sh            (from the project root; about 10 minutes)
# 1. installs the CUDA build of JAX into .venv (the pinned environment plus jax[cuda12]);
# 2. runs the engine benchmark on the evolution's batch (100 x 40) and on the batch of
#    20 runs x 100 genotypes x 40 trials (2,000 x 40 = 80,000 trials), early exit and full batch;
# 3. evolves 100 generations of one run, and of 20 runs as one batched program (every
#    generation 20 x 100 genotypes x 40 trials in one engine batch, as `evolution.batch_runs: true`
#    runs them), and prints generations per second;
# 4. prints the projected paper-scale wall time (sbotlab estimate, on this machine).
# Everything is written to bench/gpu-results/ as well.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-bench/gpu-results}
mkdir -p "$OUT"
PY=.venv/bin/python
[ -x "$PY" ] || make venv
"$PY" -m pip install --quiet "jax[cuda12]==$("$PY" -c 'import jax; print(jax.__version__)')"
"$PY" -c 'import jax; d = jax.devices()[0]; print("device:", d.platform, d.device_kind); assert d.platform == "gpu", "no GPU visible to JAX"' | tee "$OUT/device.txt"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee -a "$OUT/device.txt" || true

echo "== engine, evolution batch (100 genotypes x 40 trials)"
"$PY" -m sbotlab.tools.bench --compare --repeats 5 | tee "$OUT/bench_100x40.txt"
echo "== engine, 20 runs x 100 genotypes x 40 trials"
"$PY" -m sbotlab.tools.bench --compare --repeats 3 --genotypes 2000 --trials 40 | tee "$OUT/bench_2000x40.txt"

echo "== evolution: 100 generations"
tmp=$(mktemp -d)
t0=$(date +%s.%N)
"$PY" -m sbotlab evolve --seed 1 --generations 100 --out "$tmp/run1.nc" --checkpoint "$tmp/ck1.nc" --no-progress >"$OUT/evolve_1run.log" 2>&1
t1=$(date +%s.%N)
seeds=$(seq 1 20)
"$PY" -m sbotlab evolve --seed $seeds --generations 100 --out $(for s in $seeds; do echo "$tmp/r$s.nc"; done) \
  --checkpoint $(for s in $seeds; do echo "$tmp/c$s.nc"; done) --no-progress >"$OUT/evolve_20runs.log" 2>&1
t2=$(date +%s.%N)
"$PY" - "$t0" "$t1" "$t2" <<'PYEOF' | tee "$OUT/evolution.txt"
import sys
t0, t1, t2 = map(float, sys.argv[1:])
print(f"one run, 100 generations: {t1 - t0:.1f} s wall (process start and compilation included): {100 / (t1 - t0):.2f} generations/s")
print(f"20 runs batched in one program, 100 generations: {t2 - t1:.1f} s: {100 / (t2 - t1):.2f} generations/s, "
      f"{20 * 100 / (t2 - t1):.2f} run-generations/s")
PYEOF
rm -rf "$tmp"

echo "== projected paper-scale wall time on this machine (one device: --cores 1)"
"$PY" -m sbotlab estimate --scale paper --cores 1 | tee "$OUT/estimate_paper.txt"
