#!/usr/bin/env bash
# Regenerates docs/results/offsets/: identification vs the raw observer when the logged joint
# torques carry constant offsets (sim/scenarios/offsets: the stance, arm-motion and trot families
# of the suite, same seeds, plus a 1 N m std offset per joint), evaluated with the thesis's
# parameters and with docs/results/world.toml. About 2 minutes of simulation on 2 cores.
#   tools/results/offsets.sh [LOGDIR]     (LOGDIR default /tmp/bumper-offsets; reused when it holds the logs)
set -euo pipefail
cd "$(dirname "$0")/../.."
LOGS=${1:-/tmp/bumper-offsets}
OUT=docs/results/offsets
mkdir -p "$LOGS" "$OUT"
tools/results/simulate.sh scenarios/offsets/suite.toml "$LOGS" 21
cargo build --release -q
B=target/release/bumper
$B eval --quiet --no-timeseries --plots 0 --out "$OUT/thesis_defaults" "$LOGS"/*.csv.gz
$B eval --quiet --no-timeseries --plots 0 --config docs/results/world.toml --out "$OUT/world" "$LOGS"/*.csv.gz
echo "wrote $OUT"
