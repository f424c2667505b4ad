#!/usr/bin/env bash
# Simulates a suite of the MuJoCo world into LOGDIR on both cores (two shards), unless LOGDIR
# already holds at least N logs. Used by suite.sh and offsets.sh.
#   tools/results/simulate.sh SUITE.toml LOGDIR N      (SUITE.toml relative to sim/)
set -euo pipefail
cd "$(dirname "$0")/../.."
suite=$1 logs=$2 n=$3
mkdir -p "$logs"
if [ "$(ls "$logs"/*.csv.gz 2>/dev/null | wc -l)" -lt "$n" ]; then
  PY=$(sim/setup.sh | tail -1)
  (cd sim && "$PY" -m bumper_sim suite "$suite" --out "$logs" --shard 1/2 > "$logs/shard1.log") &
  (cd sim && "$PY" -m bumper_sim suite "$suite" --out "$logs" --shard 2/2 > "$logs/shard2.log") &
  wait
fi
