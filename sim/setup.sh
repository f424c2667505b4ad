#!/usr/bin/env bash
# One-command setup of the MuJoCo world: creates sim/.venv with the pinned requirements (once)
# and prints the venv's python. Usage: PY=$(sim/setup.sh); $PY -m bumper_sim --help
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c "import mujoco, numpy, pytest" 2>/dev/null; then
  python3 -m venv "$venv" >&2
  "$venv/bin/pip" install -q --disable-pip-version-check -r "$here/requirements.txt" >&2
fi
echo "$venv/bin/python"
