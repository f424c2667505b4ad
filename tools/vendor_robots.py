#!/usr/bin/env python3
"""Re-create the vendored robot descriptions under robots/ from the PyPI package
example-robot-data (run inside a venv that has it, e.g. the one tools/golden/run.sh makes).

What it changes: every <visual> element and every <collision> element that references a mesh
is removed (the dynamics need none; bumper ships no meshes). Everything else, including
comments, inertias, limits and primitive collision shapes (the feet spheres), is kept
byte-for-byte, so a diff against the upstream file shows only deletions.
"""
import pathlib
import re
import sys


SRC = {
    "anymal_kinova/anymal-kinova.urdf": "anymal_b_simple_description/robots/anymal-kinova.urdf",
    "panda/panda.urdf": "panda_description/urdf/panda.urdf",
}


def share_dir() -> pathlib.Path:
    for p in map(pathlib.Path, sys.path):
        cand = p / "cmeel.prefix/share/example-robot-data/robots"
        if cand.is_dir():
            return cand
    raise SystemExit("example-robot-data not found on sys.path")


def strip(text: str) -> str:
    text = re.sub(r"[ \t]*<visual\b.*?</visual>[ \t]*\n?", "", text, flags=re.S)

    def drop_mesh(m: re.Match) -> str:
        return "" if "<mesh" in m.group(0) else m.group(0)

    return re.sub(r"[ \t]*<collision\b.*?</collision>[ \t]*\n?", drop_mesh, text, flags=re.S)


def main() -> None:
    root = pathlib.Path(__file__).resolve().parent.parent / "robots"
    src = share_dir()
    for dst, rel in SRC.items():
        out = strip((src / rel).read_text())
        assert "<mesh" not in out, dst
        (root / dst).write_text(out)
        print(f"wrote robots/{dst} from example-robot-data/robots/{rel}")


if __name__ == "__main__":
    main()
