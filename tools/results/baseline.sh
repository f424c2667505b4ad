#!/usr/bin/env bash
# Writes docs/results/baseline.md: identification error per scenario against the raw observer's
# twice, like for like (the raw peak through identification's force low-pass, as docs/results
# reports it) and as the thesis's baselines read it (Paper 2 Sec. IV-B-3: the conventional
# observer's force through Eq. (3), unfiltered but for the low-pass while trotting), for
# docs/results/world.toml and the tuned thresholds. Keeps each run's metrics.json beside it.
# About 15 seconds.
#   tools/results/baseline.sh LOGDIR     (the suite's logs, from tools/results/suite.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
LOGS=${1:?usage: tools/results/baseline.sh LOGDIR}
cargo build --release -q
B=target/release/bumper
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
OUT=docs/results/baseline
mkdir -p "$OUT"
for c in world tuned; do
  $B eval --quiet --no-timeseries --plots 0 --config "docs/results/$c.toml" --out "$T/$c" "$LOGS"/*.csv.gz > /dev/null
  cp "$T/$c/metrics.json" "$OUT/$c.metrics.json"
done
python3 - "$OUT" "$(ls "$LOGS"/*.csv.gz | wc -l)" "$(uname -m) $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)" > docs/results/baseline.md <<'EOF'
import json, sys
out, nlogs, cpu = sys.argv[1], sys.argv[2], sys.argv[3]
print("# Identification against the raw observer, like for like and as the thesis's baseline\n")
print(f"`tools/results/baseline.sh LOGS` ({nlogs} logs of the suite; this run: {cpu}). Median peak error per")
print("scenario: identification (F_c), the raw observer's peak through the same 10 Hz low-pass as F_c")
print("(like for like: the two differ by F_dis only), and the thesis's baseline, the conventional")
print("observer's force through Eq. (3) unfiltered but while trotting, where the thesis low-passes every")
print("method (Paper 2 Sec. IV-B-3; with the thesis's parameters the two raw columns are one). Issue 6's")
print("target: identification at least 2x below the raw observer's in every scenario.\n")
for c in ["world", "tuned"]:
    m = json.load(open(f"{out}/{c}.metrics.json"))
    sc = dict(m["scenarios"])
    sc["**all**"] = m["overall"]
    name = "`world.toml`" if c == "world" else "tuned thresholds (`tuned.toml`)"
    print(f"## {name}\n")
    print("| scenario | detected | identification | raw, like for like | ratio | thesis's baseline | ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for k, v in sc.items():
        i = v["force_error_pct"]["median"]
        r = v["raw_force_error_pct"]["median"]
        o = v["observer_force_error_pct"]["median"]
        mark = lambda x: f"**{x:.2f}x**" if x >= 2 else f"{x:.2f}x"
        print(f"| {k} | {v['detected']} of {v['collisions']} | {i:.1f} % | {r:.1f} % | {mark(r / i)} | {o:.1f} % | {mark(o / i)} |")
    print()
EOF
echo "wrote docs/results/baseline.md and $OUT/"
