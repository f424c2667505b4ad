#!/usr/bin/env bash
# Writes docs/results/trot.md: the trot's identification error (and the raw observer's, success,
# false positives) over a grid of the two trotting options of docs/results/world.toml's change 5,
# the observer gain while trotting (estimator.trot_gain, 0 = the thesis's gains) and the
# disturbance look-back (identification.lookback_trot_s), each cell world.toml with the two values
# replaced, on the suite's trot logs. Also each trot log on its own for the chosen cell, and the
# look-back in stance and arm motion (identification.lookback_s) on the other logs. About 1 minute.
#   tools/results/trot.sh LOGDIR     (the suite's logs, from tools/results/suite.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
LOGS=${1:?usage: tools/results/trot.sh LOGDIR}
cargo build --release -q
B=target/release/bumper
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
OUT=docs/results/trot.md
metric() { # metrics.json -> "ident / raw | time span | false alarm | success | FP"
  python3 -c 'import json,sys
m=json.load(open(sys.argv[1]))["scenarios"]["trot"]
print("%.1f / %.1f %% | %.1f %% | %.1f %% | %.1f %% | %d" % (m["force_error_pct"]["median"], m["raw_force_error_pct"]["median"], m["time_span_error_pct"]["median"], 100*m["false_alarm_time"], 100*m["success_rate"], m["false_positives"]))' "$1"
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
  echo "median error, time-span error, false-alarm time, success, false positives. world.toml: 25 /s, 0.5 s."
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
  echo
  echo "## The look-back in stance and arm motion (\`identification.lookback_s\`, world.toml otherwise)"
  echo
  echo "Identification / raw observer median error on the suite's other logs:"
  echo
  echo "| lookback_s (s) | stance_noload | armmotion_noload | load_stance | gripper_stance | gripper_motion | load_motion |"
  echo "|---|---|---|---|---|---|---|"
  for lb in 0 0.1 0.2 0.3; do
    sed -e "s/^lookback_s = .*/lookback_s = $lb/" docs/results/world.toml > "$T/s_$lb.toml"
    $B eval --quiet --no-timeseries --plots 0 --config "$T/s_$lb.toml" --out "$T/s" $(ls "$LOGS"/*.csv.gz | grep -v /trot__) > /dev/null 2>&1
    python3 -c 'import json,sys
m=json.load(open(sys.argv[1]))["scenarios"]
print("| " + sys.argv[2] + " | " + " | ".join("%.1f / %.1f %%" % (m[k]["force_error_pct"]["median"], m[k]["raw_force_error_pct"]["median"]) for k in ["stance_noload", "armmotion_noload", "load_stance", "gripper_stance", "gripper_motion", "load_motion"]) + " |")' "$T/s/metrics.json" "$lb"
  done
} > "$OUT"
echo "wrote $OUT"
