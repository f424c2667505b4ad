#!/usr/bin/env bash
# Regenerates docs/results/offsets/ and docs/results/offsets_thesis/: identification vs the raw
# observer when the logged joint torques carry constant offsets. Two worlds, each the stance,
# arm-motion and trot families of the suite (same seeds) plus an offset per joint: std 1 N m
# (sim/scenarios/offsets) and 1.75 N m (sim/scenarios/offsets_thesis: a static offset of ~7 N on
# the arm hypothesis in stance, the size the thesis reports for its robot). Each evaluated with
# the thesis's parameters, with docs/results/world.toml, and with world.toml without its change 5
# (the trotting gain and look-back set to 0: world_no_trot/). About 12 minutes of simulation on 2 cores.
#   tools/results/offsets.sh [LOGDIR]     (LOGDIR default /tmp/bumper-offsets; reused when it holds the logs)
set -euo pipefail
cd "$(dirname "$0")/../.."
LOGS=${1:-/tmp/bumper-offsets}
cargo build --release -q
B=target/release/bumper
for world in offsets offsets_thesis; do
  L="$LOGS/$world" OUT="docs/results/$world"
  mkdir -p "$L" "$OUT"
  tools/results/simulate.sh "scenarios/$world/suite.toml" "$L" 21
  $B eval --quiet --no-timeseries --plots 0 --out "$OUT/thesis_defaults" "$L"/*.csv.gz
  $B eval --quiet --no-timeseries --plots 0 --config docs/results/world.toml --out "$OUT/world" "$L"/*.csv.gz
  sed -e 's/^trot_gain = .*/trot_gain = 0.0/' -e 's/^lookback_trot_s = .*/lookback_trot_s = 0.0/' docs/results/world.toml > "$L/world_no_trot.toml"
  $B eval --quiet --no-timeseries --plots 0 --config "$L/world_no_trot.toml" --out "$OUT/world_no_trot" "$L"/*.csv.gz
done
echo "wrote docs/results/offsets docs/results/offsets_thesis"
