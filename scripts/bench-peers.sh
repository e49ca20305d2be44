#!/usr/bin/env bash
# Times spinbal beside the two peers of ../shared/peers/ on the same machine, in one run:
#   * the vectorised NumPy implementation of the thesis model (1000-run baseline study);
#   * the thesis' own MATLAB program under GNU Octave (a few runs, scaled per run).
# Run by hand, not by CI:  scripts/bench-peers.sh [OCTAVE_RUNS]
# Installs numpy (pip) and octave (apt-get) if missing.
set -euo pipefail
cd "$(dirname "$0")/.."
peers="${PEERS:-../shared/peers}"
octave_runs="${1:-3}"
[ -d "$peers" ] || { echo "peers not found at $peers (set PEERS=...)" >&2; exit 2; }
python3 -c 'import numpy' 2>/dev/null || python3 -m pip install -q numpy
command -v octave >/dev/null || { apt-get update -qq && apt-get install -y -qq --no-install-recommends octave >/dev/null; }
cargo build --release -q
bin=target/release/spinbal
echo "machine: $(lscpu | sed -n 's/^Model name: *//p') ($(nproc) cores), $(date -u +%Y-%m-%d)"

# spinbal: best of 7, thesis baseline, 1000 runs, all threads.
sp=$($bin bench --runs 1000 --repeat 7 --json | python3 -c 'import json,sys; d=json.load(sys.stdin); print(d["wall_s_n_threads"]["best"])')
echo "spinbal   1000-run study: ${sp} s"

# NumPy peer: its own bench script (1000 runs).
np_out=$(cd "$peers/numpy" && python3 bench.py 1000 2>&1 | tail -n 5)
np=$(printf '%s\n' "$np_out" | sed -n 's/.*wall_s=\([0-9.]*\).*/\1/p' | tail -n1)
echo "numpy     1000-run study: ${np} s"

# Octave: the thesis program, $octave_runs runs, scaled per run.
d=$(mktemp -d); cp -r "$peers/octave" "$d"
oc_total=$( (cd "$d/octave" && MC_MAX=$octave_runs octave --no-gui --quiet --eval main_driver 2>&1) | sed -n 's/^total_time = *//p' | tail -n1)
rm -rf "$d"
oc_run=$(python3 -c "print($oc_total/$octave_runs)")
echo "octave    per run: ${oc_run} s ($octave_runs runs in ${oc_total} s); 1000-run study ≈ $(python3 -c "print(round($oc_run*1000))") s"

python3 - "$sp" "$np" "$oc_run" <<'PY'
import sys
sp, np_, oc = map(float, sys.argv[1:])
print(f"ratio numpy/spinbal : {np_/sp:8.0f}x  (target >= 40x)")
print(f"ratio octave/spinbal: {oc*1000/sp:8.0f}x  (target >= 30000x)")
PY
