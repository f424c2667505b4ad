#!/usr/bin/env bash
# bumper-dynamics vs Pinocchio 4.1 (Python bindings) on the 24-DoF anymal-kinova, in one run on
# this machine. Both sides are timed the same way (median of 7 batches of N calls); the two run
# alternately for ROUNDS rounds and the median over rounds is reported, so that a noisy neighbour
# hits both. Prints a Markdown table; ratio = bumper / Pinocchio (< 1: bumper is faster).
# Usage: tools/bench/side_by_side.sh [ROUNDS] [N]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
rounds="${1:-5}"
n="${2:-20000}"
py="$("$root/tools/golden/setup-venv.sh")"
cargo build -q --release -p bumper-dynamics --example dyn_timing
out="$root/target/side_by_side"
mkdir -p "$out"
for r in $(seq "$rounds"); do
  "$root/target/release/examples/dyn_timing" "$n" > "$out/bumper_$r.json"
  "$py" "$root/tools/bench/pinocchio_timing.py" "$n" > "$out/pinocchio_$r.json"
done
"$py" "$root/tools/bench/summary.py" "$out" "$rounds" python
