#!/usr/bin/env bash
# Every test of bumper (what .ci/run calls):
#   1. Rust: rustfmt, clippy (warnings are errors), cargo test --workspace (no Python needed);
#   2. the MuJoCo world: its venv (sim/setup.sh, pinned PyPI packages), its physics tests (pytest),
#      the smoke suite (a few collisions per scenario family), and bumper reading every log it wrote.
# SKIP_SIM=1 runs part 1 only.
set -euo pipefail
cd "$(dirname "$0")"
export CARGO_TERM_COLOR=never
echo "== rustfmt"; cargo fmt --all --check
echo "== clippy"; cargo clippy --workspace --all-targets --quiet -- -D warnings
echo "== cargo test --workspace"; cargo test --workspace
if [ "${SKIP_SIM:-0}" = "1" ]; then exit 0; fi
echo "== sim: setup"; py="$(sim/setup.sh)"
echo "== sim: physics tests"; (cd sim && "$py" -m pytest -q tests)
echo "== sim: smoke suite (2 shards in parallel)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
out="$tmp/smoke"
(cd sim && "$py" -m bumper_sim suite scenarios/suite.toml --smoke --out "$out" --shard 1/2 > "$out.1.log" 2>&1) &
p1=$!
(cd sim && "$py" -m bumper_sim suite scenarios/suite.toml --smoke --out "$out" --shard 2/2 > "$out.2.log" 2>&1) &
p2=$!
wait $p1 || { cat "$out.1.log"; exit 1; }
wait $p2 || { cat "$out.2.log"; exit 1; }
tail -n1 "$out.1.log" "$out.2.log"
echo "== bumper log info on every smoke log"
cargo run --release --quiet -- log info "$out"/*.csv.gz
n=$(ls "$out"/*.csv.gz | wc -l)
echo "$n smoke logs read"
