#!/usr/bin/env bash
# Creates (once) the venv with Pinocchio used by tools/golden and tools/bench: .venv-golden/ at
# the repo root. Prints the venv's python path.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
venv="$root/.venv-golden"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import pinocchio" 2>/dev/null; then
  python3 -m venv "$venv" >&2
  "$venv/bin/pip" install -q --disable-pip-version-check -r "$root/tools/golden/requirements.txt" >&2
fi
echo "$venv/bin/python"
