#!/usr/bin/env bash
# Regenerates docs/results/: the 416-collision suite of the MuJoCo world (sim/scenarios/suite.toml),
# thresholds tuned on it, the evaluation with the thesis's defaults and with the tuned thresholds,
# and the method comparison. About 12 minutes on 2 cores (8 of them simulating).
#   tools/results/suite.sh [LOGDIR]      (LOGDIR default /tmp/bumper-suite; reused when it holds the logs)
set -euo pipefail
cd "$(dirname "$0")/../.."
LOGS=${1:-/tmp/bumper-suite}
OUT=docs/results
mkdir -p "$LOGS" "$OUT"
tools/results/simulate.sh scenarios/suite.toml "$LOGS" 55
cargo build --release -q
B=target/release/bumper
# 1. The thesis's parameters as they are.
$B eval --quiet --no-timeseries --plots 2 --out "$OUT/thesis_defaults" "$LOGS"/*.csv.gz
# 2. The changes for the simulated robot (docs/results/world.toml, its header lists them).
$B eval --quiet --no-timeseries --plots 2 --config "$OUT/world.toml" --out "$OUT/world" "$LOGS"/*.csv.gz
# 3. Thresholds tuned from it on two thirds of the logs, validated on the rest.
$B tune --auto-margin --config "$OUT/world.toml" --out "$OUT/tuned.toml" "$LOGS"/*.csv.gz > "$OUT/tune.txt"
$B eval --quiet --no-timeseries --plots 2 --config "$OUT/tuned.toml" --out "$OUT/tuned" "$LOGS"/*.csv.gz
# 4. The method comparison (each variant tuned the same way, metrics on the validation logs).
$B compare --out "$OUT/compare" "$LOGS"/*.csv.gz > "$OUT/compare.txt"
echo "wrote $OUT"
