#!/usr/bin/env bash
# Every speed figure of the README's "Speed: where it stands" table, in one run on this machine,
# one command after the other (nothing else of bumper's running): the dynamics side by side with
# Pinocchio's C++, the pipeline's stages (criterion), `bumper bench --ticks 1000000`, and
# `bumper run` / `bumper eval` over the suite's logs on one core and on all of them. Writes the raw
# outputs to target/figures/ and prints them. About 15 minutes on 2 cores.
#   tools/bench/figures.sh LOGDIR [ROUNDS]   (LOGDIR: the suite's logs, tools/results/suite.sh)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
logs="${1:?usage: tools/bench/figures.sh LOGDIR [ROUNDS]}"
rounds="${2:-2}"
out="$root/target/figures"
rm -rf "$out"
mkdir -p "$out"
{
  echo "# $(date -u +%F) $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores, commit $(git rev-parse --short HEAD)"
} | tee "$out/machine.txt"
cargo build -q --release --bin bumper
b="$root/target/release/bumper"
echo "## dynamics vs Pinocchio C++ (tools/bench/cpp_side_by_side.sh 3)"
tools/bench/cpp_side_by_side.sh 3 | tee "$out/cpp.md"
echo "## pipeline stages (cargo bench -p bumper-pipeline --bench estimators)"
cargo bench -q -p bumper-pipeline --bench estimators 2>/dev/null | grep -E '^[a-z0-9_]+/|time:' | tee "$out/criterion.txt"
echo "## bumper bench --ticks 1000000"
"$b" bench --ticks 1000000 2>/dev/null | tee "$out/bench.txt"
ticks=$("$b" log info "$logs"/*.csv.gz 2>/dev/null | sed -n 's/.* \([0-9]*\) ticks, .*/\1/p' | paste -sd+ | bc)
echo "## the suite: $(ls "$logs"/*.csv.gz | wc -l) logs, $ticks ticks ($rounds rounds, alternated)" | tee "$out/suite.txt"
t="$(mktemp -d)"
trap 'rm -rf "$t"' EXIT
for r in $(seq "$rounds"); do
  for jobs in 1 2; do
    for cmd in "run" "eval --no-timeseries --plots 0"; do
      # /usr/bin/time's line is the last of the command's stderr.
      /usr/bin/time -f %e "$b" $cmd --quiet --jobs "$jobs" --out "$t/o" "$logs"/*.csv.gz > /dev/null 2> "$t/err"
      s=$(tail -1 "$t/err")
      printf 'round %s  %-40s --jobs %s  %6.2f s  %8.0f ticks/s\n' "$r" "$cmd" "$jobs" "$s" "$(echo "$ticks / $s" | bc -l)" | tee -a "$out/suite.txt"
      rm -rf "$t/o"
    done
  done
done
echo "wrote $out"
