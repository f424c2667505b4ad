#!/usr/bin/env bash
# Regenerates the Pinocchio golden fixtures under crates/bumper-dynamics/tests/fixtures/.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
py="$("$root/tools/golden/setup-venv.sh")"
"$py" "$root/tools/golden/generate.py" "$@"
