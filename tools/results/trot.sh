#!/usr/bin/env bash
# Writes docs/results/trot.md: the trot's identification error (and the raw observer's, success,
# false positives) over a grid of the two trotting options of docs/results/world.toml's change 5,
# the observer gain while trotting (estimator.trot_gain, 0 = the thesis's gains) and the
# disturbance look-back (identification.lookback_trot_s), each cell world.toml with the two values
# replaced, on the suite's trot logs. Also each trot log on its own for the chosen cell. About 30 s.
#   tools/results/trot.sh LOGDIR     (the suite's logs, from tools/results/suite.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
LOGS=${1:?usage: tools/results/trot.sh LOGDIR}
cargo build --release -q
B=target/release/bumper
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
OUT=docs/results/trot.md
metric() { # metrics.json -> "ident / raw | success | FP"
  python3 -c 'import json,sys
m=json.load(open(sys.argv[1]))["scenarios"]["trot"]
print("%.1f / %.1f %% | %.1f %% | %d" % (m["force_error_pct"]["median"], m["raw_force_error_pct"]["median"], 100*m["success_rate"], m["false_positives"]))' "$1"
}
cfg() { # gain lookback -> config path
  sed -e "s/^trot_gain = .*/trot_gain = $1/" -e "s/^lookback_trot_s = .*/lookback_trot_s = $2/" docs/results/world.toml > "$T/c_$1_$2.toml"
  echo "$T/c_$1_$2.toml"
}
{
  echo "# The trot: observer gain while trotting x identification look-back"
  echo
  echo "\`tools/results/trot.sh LOGS\` (world.toml with \`estimator.trot_gain\` and \`identification.lookback_trot_s\` replaced;"
  echo "the suite's $(ls "$LOGS"/trot__*.csv.gz | wc -l) trot logs). Each cell: identification / raw observer"
  echo "median error | success | false positives. world.toml: 25 /s, 0.5 s."
  echo
  echo "| trot_gain (1/s) \\ lookback_trot_s (s) | 0 | 0.3 | 0.5 | 0.75 |"
  echo "|---|---|---|---|---|"
  for g in 0 15 25 40; do
    row="| $g"
    for lb in 0 0.3 0.5 0.75; do
      $B eval --quiet --no-timeseries --plots 0 --config "$(cfg $g $lb)" --out "$T/o" "$LOGS"/trot__*.csv.gz > /dev/null 2>&1
      row="$row | $(metric "$T/o/metrics.json" | sed 's/ | /, /g')"
    done
    echo "$row |"
  done
  echo
  echo "Each trot log alone (25 /s, 0.5 s, and the thesis's trotting: 0, 0):"
  echo
  echo "| log | 25 /s, 0.5 s | 0, 0 |"
  echo "|---|---|---|"
  for f in "$LOGS"/trot__*.csv.gz; do
    $B eval --quiet --no-timeseries --plots 0 --config "$(cfg 25 0.5)" --out "$T/a" "$f" > /dev/null 2>&1
    $B eval --quiet --no-timeseries --plots 0 --config "$(cfg 0 0)" --out "$T/b" "$f" > /dev/null 2>&1
    echo "| $(basename "$f") | $(metric "$T/a/metrics.json" | sed 's/ | /, /g') | $(metric "$T/b/metrics.json" | sed 's/ | /, /g') |"
  done
} > "$OUT"
echo "wrote $OUT"
