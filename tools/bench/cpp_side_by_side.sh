#!/usr/bin/env bash
# bumper-dynamics vs Pinocchio's C++ (the `pin` 4.1 wheel's headers and libraries, plus the
# cmeel-eigen headers, both from PyPI) on the 24-DoF anymal-kinova, in one run on this machine.
# Both sides: median of 7 batches of N calls, the same state, alternating for ROUNDS rounds, the
# median over rounds. Both at the default x86-64 baseline (no -march=native on either side).
# Prints a Markdown table; ratio = bumper / Pinocchio (< 1: bumper is faster).
# Usage: tools/bench/cpp_side_by_side.sh [ROUNDS] [N]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
rounds="${1:-5}"
n="${2:-20000}"
py="$("$root/tools/golden/setup-venv.sh")"
venv="$(dirname "$(dirname "$py")")"
# Headers the pin wheel's libraries were built against but does not ship (pinned, PyPI).
"$venv/bin/pip" install -q --disable-pip-version-check "cmeel-eigen==3.4.1" "cmeel-urdfdom-headers==3.0.0" >&2
prefix="$(echo "$venv"/lib/python3*/site-packages/cmeel.prefix)"
out="$root/target/cpp_side_by_side"
mkdir -p "$out"
if [ ! -x "$out/pinocchio_timing" ] || [ tools/bench/cpp/pinocchio_timing.cpp -nt "$out/pinocchio_timing" ]; then
  # The compile definitions of Pinocchio's CMake targets (lib/cmake/pinocchio), templates compiled
  # in this translation unit at -O3 (no PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION).
  g++ -O3 -DNDEBUG -std=c++17 -DPINOCCHIO_WITH_URDFDOM -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
    -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
    -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3 -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0 \
    -I"$prefix/include" -I"$prefix/include/eigen3" -I"$prefix/include/urdfdom" -I"$prefix/include/urdfdom_headers" tools/bench/cpp/pinocchio_timing.cpp \
    -L"$prefix/lib" -Wl,-rpath,"$prefix/lib" -lpinocchio_default -lpinocchio_parsers -lurdfdom_model -lconsole_bridge -ltinyxml2 \
    -o "$out/pinocchio_timing"
fi
cargo build -q --release -p bumper-dynamics --example dyn_timing
urdf="$root/robots/anymal_kinova/anymal-kinova.urdf"
for r in $(seq "$rounds"); do
  "$root/target/release/examples/dyn_timing" "$n" > "$out/bumper_$r.json"
  "$out/pinocchio_timing" "$urdf" "$n" > "$out/pinocchio_$r.json"
done
"$py" "$root/tools/bench/summary.py" "$out" "$rounds" cpp
