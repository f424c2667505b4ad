#!/usr/bin/env bash
# Before/after on this machine, in one run: builds commit REV in a worktree (its own target dir)
# beside this checkout's build, then alternates the two for ROUNDS rounds:
#   - the pipeline's criterion benchmarks `mbko|wrench|pipeline_tick` (3 s each),
#   - with LOGs given, `bumper run --quiet --jobs 1` over them (wall time, ticks/s);
#   - with AB_BENCH_TICKS=N set, `bumper bench --ticks N`'s medians of the whole pipeline tick and
#     of the momentum observers' dynamics terms (ns).
# Prints one line per side and round; on this shared VM compare the two sides of one round, and
# the spread over rounds, never figures of separate runs.
# Usage: tools/bench/ab.sh REV [ROUNDS] [LOG...]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
rev="$1"
rounds="${2:-3}"
shift $(( $# >= 2 ? 2 : 1 ))
wt="$root/target/ab-$rev"
[ -d "$wt" ] || git worktree add --detach "$wt" "$rev" >/dev/null
build() { # dir target-dir
  (cd "$1" && CARGO_TARGET_DIR="$2" cargo build -q --release --bin bumper &&
    CARGO_TARGET_DIR="$2" cargo bench -p bumper-pipeline --bench estimators --no-run 2>&1 |
      sed -n 's/.*(\(.*estimators-[0-9a-f]*\)).*/\1/p' | tail -1)
}
# A target directory per revision: one shared by several worktrees can be taken as fresh by
# cargo (the fingerprints do not tell the worktrees apart) and time a stale build.
old_target="$root/target/ab-target-$rev"
old_bench="$(build "$wt" "$old_target")"
new_bench="$(build "$root" "$root/target")"
ticks=0
if [ $# -gt 0 ]; then
  ticks=$("$root/target/release/bumper" log info "$@" 2>/dev/null | sed -n 's/.* \([0-9]*\) ticks, .*/\1/p' | paste -sd+ | bc)
fi
for r in $(seq "$rounds"); do
  for side in "$rev:$old_bench:$old_target/release/bumper" "HEAD:$new_bench:$root/target/release/bumper"; do
    IFS=: read -r name bench bin <<<"$side"
    line=$("$bench" --bench 'mbko|wrench|pipeline_tick' --warm-up-time 1 --measurement-time 3 2>/dev/null |
      awk '/^step1/ {n=$1} /time:/ {sub("step1_anymal_kinova/","",n); printf "%s %s%s  ", n, $4, $5}')
    if [ $# -gt 0 ]; then
      s=$(date +%s.%N)
      "$bin" run --quiet --jobs 1 --out "$root/target/ab-run" "$@" >/dev/null 2>&1
      e=$(date +%s.%N)
      line="$line run $(echo "$e - $s" | bc | xargs printf '%.2f') s = $(echo "$ticks / ($e - $s)" | bc) ticks/s"
    fi
    if [ -n "${AB_BENCH_TICKS:-}" ]; then
      b=$("$bin" bench --ticks "$AB_BENCH_TICKS" 2>/dev/null |
        awk '/^pipeline  / {p=$2} /^terms_update \(p, n, g/ {t=$(NF-2)} END {printf "bench pipeline %s ns, terms %s ns", p, t}')
      line="$line $b"
    fi
    echo "round $r $name: $line"
  done
done
