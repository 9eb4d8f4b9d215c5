#!/usr/bin/env bash
# The GPU checks in one prepared command, for a session that is lent a machine with a GPU (the
# device tool gives 15 minutes in all, start-up included, and at most 10 minutes a command):
#
#     bash benchmarks/device_check.sh            # results in $OUT (the device tool's), else benchmarks/device_out
#
# It needs no network and no install: the package runs from src/ with the machine's own Python and
# JAX (CUDA). Each step has its own time limit, so a slow step loses only itself; every step's
# output is written as it finishes. At most 9 min, 10 with the kill grace (use timeout_s 600):
#   env.txt        GPU, JAX version and devices, missing Python packages
#   bench.json     slidewave bench: the dam break at 64x32, 128x64, 256x128 (the issue-2 figures)
#   bench_c4.json  slidewave bench --case C4 at the thesis resolution 288x112, by phase
#   c4_summary.json  C4 288x112 run to 0.8 s (the issue-4 wall-time target; CPU: 220 s)
#   tests.txt      a test subset: rest state, Poiseuille, Taylor-Green, C4 2D and 3D, restart
# A run that works on the CPU but fails here is a bug: tests.txt and the *.txt logs say where.
set -u
OUT=${OUT:-benchmarks/device_out}
mkdir -p "$OUT"
PY=${PYTHON:-python3}
export PYTHONPATH="$PWD/src${PYTHONPATH:+:$PYTHONPATH}"
export SLIDEWAVE_JAX_CACHE=/tmp/slidewave_jax  # shared by the steps: the C4 run reuses bench_c4's compile
export XLA_PYTHON_CLIENT_PREALLOCATE=false

{
  date -u
  nvidia-smi -L 2>&1 || echo "no nvidia-smi"
  $PY -c "import jax; print('jax', jax.__version__, jax.devices())" 2>&1
  $PY - <<'EOF'
import importlib.util
need = ["numpy", "scipy", "pydantic", "typer", "rich", "matplotlib", "pytest"]
missing = [m for m in need if importlib.util.find_spec(m) is None]
print("missing Python packages:", ", ".join(missing) if missing else "none")
EOF
} > "$OUT/env.txt" 2>&1
cat "$OUT/env.txt"

step() {  # step NAME SECONDS COMMAND...: run with a limit, log to $OUT/NAME.txt, report rc
  local name=$1 limit=$2
  shift 2
  local t0=$SECONDS
  # SIGINT first: a run cut short writes its checkpoint and summary.json (status "interrupted")
  timeout -s INT -k 15 "$limit" "$@" > "$OUT/$name.txt" 2>&1
  local rc=$?
  echo "$name: rc=$rc in $((SECONDS - t0)) s (limit $limit s)"
  tail -n 15 "$OUT/$name.txt"
}

step bench 180 $PY -m slidewave.cli bench --json "$OUT/bench.json"
step bench_c4 120 $PY -m slidewave.cli bench --case examples/balmforth_kerswell.toml --cells 288x112 \
  --json "$OUT/bench_c4.json"
rm -rf /tmp/slidewave_c4
step c4_run 130 $PY -m slidewave.cli run examples/balmforth_kerswell.toml --out /tmp/slidewave_c4 --quiet \
  --set 'domain.cells=[288,112]'
cp /tmp/slidewave_c4/summary.json "$OUT/c4_summary.json" 2>/dev/null || echo "c4_run: no summary.json"
# (on this 2-core CPU the steps after the bench run past their limits: C4 alone takes 220 s here)
step tests 110 $PY -m pytest -q -x -p no:cacheprovider tests/test_core_physics.py \
  tests/test_granular_run.py::test_granular_collapse_mu_I_coarse \
  tests/test_granular_run.py::test_c4_in_3d_is_the_2d_collapse \
  tests/test_runs.py::test_restart_is_bitwise_identical
