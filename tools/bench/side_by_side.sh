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
"$py" - "$out" "$rounds" <<'PY'
import json, pathlib, statistics, sys
out, rounds = pathlib.Path(sys.argv[1]), int(sys.argv[2])
b = [json.loads((out / f"bumper_{r}.json").read_text())["median_ns"] for r in range(1, rounds + 1)]
p = [json.loads((out / f"pinocchio_{r}.json").read_text()) for r in range(1, rounds + 1)]
ver = p[0]["pinocchio"]
p = [x["median_ns"] for x in p]
med = lambda xs, k: statistics.median(x[k] for x in xs)
rows = [("crba", "crba", "CRBA, M(q)"), ("rnea", "rnea", "RNEA"), ("nonlinear_effects", "nonlinear_effects", "nonlinear effects h = C v + g"),
        ("gravity", "gravity", "gravity g(q)"), ("coriolis_matrix", "coriolis_matrix", "Coriolis matrix C(q, v)"),
        ("jacobians", "jacobians", "joint Jacobians + 4 feet + 1 arm link frame Jacobians"),
        ("jacobians", "joint_jacobians_only", "same bumper work vs Pinocchio's computeJointJacobians alone")]
print(f"Pinocchio {ver} through its Python bindings (a Python call costs ~{med(p, 'python_call_overhead'):.0f} ns, included in its figures); "
      f"{rounds} alternating rounds, median of medians.\n")
print("| algorithm (24-DoF anymal-kinova) | bumper (us) | Pinocchio (us) | bumper / Pinocchio |")
print("|---|---:|---:|---:|")
for ours, theirs, label in rows:
    bb, pp = med(b, ours), med(p, theirs)
    print(f"| {label} | {bb/1000:.2f} | {pp/1000:.2f} | {bb/pp:.2f} |")
PY
