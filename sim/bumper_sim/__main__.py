"""Command line of the world.

  python -m bumper_sim run SCENARIO.toml --out run.csv.gz [--seed N] [--collisions N]
  python -m bumper_sim suite SUITE.toml --out DIR [--shard i/n] [--smoke]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time
import tomllib

from .scenario import RobotFell, load_scenario, run


def suite_runs(suite_path: pathlib.Path, smoke: bool):
    """Expands a suite file into (family, scenario path, seed, n collisions, label) runs."""
    raw = tomllib.loads(suite_path.read_text())
    per_run = int(raw.get("collisions_per_run", 8))
    runs = []
    for fam in raw["family"]:
        total = int(fam["smoke"] if smoke else fam["collisions"])
        sc = (suite_path.parent / fam["scenario"]).resolve()
        k = 0
        while total > 0:
            n = min(per_run, total)
            seed = int(fam.get("seed", 0)) * 1000 + k
            runs.append((fam["name"], sc, seed, n, f"{fam['name']}/r{k:02d}"))
            total -= n
            k += 1
    return runs


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bumper_sim", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="one scenario run -> one log")
    r.add_argument("scenario")
    r.add_argument("--out", required=True)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--collisions", type=int, default=6)
    r.add_argument("--label", default=None)
    r.add_argument("--debug-columns", action="store_true", help="add test-only dbg.* columns")
    r.add_argument("--noise-free", action="store_true")
    r.add_argument("--max-time", type=float, default=None, help="stop logging at this time (s)")
    s = sub.add_parser("suite", help="a suite of runs (e.g. the 416 collisions of Paper 2 Table I)")
    s.add_argument("suite")
    s.add_argument("--out", required=True)
    s.add_argument("--shard", default="1/1", help="i/n: run every n-th run starting at i (1-based)")
    s.add_argument("--smoke", action="store_true", help="the small CI suite (a few collisions per family)")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        sc = load_scenario(a.scenario)
        res = run(sc, a.out, a.seed, a.collisions, a.label or f"{sc.name}/s{a.seed}", a.debug_columns, a.noise_free,
                  max_time=a.max_time)
        print(json.dumps(res))
        return 0
    i, n = (int(x) for x in a.shard.split("/"))
    if not (1 <= i <= n):
        ap.error(f"--shard {a.shard}: need 1 <= i <= n")
    runs = suite_runs(pathlib.Path(a.suite), a.smoke)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    done, fell = [], []
    for idx, (fam, scp, seed, ncol, label) in enumerate(runs):
        if idx % n != i - 1:
            continue
        sc = load_scenario(scp)
        try:
            res = run(sc, out / f"{label.replace('/', '__')}.csv.gz", seed, ncol, label)
        except RobotFell as e:
            print(f"error: {e}", file=sys.stderr, flush=True)
            fell.append(str(e))
            continue
        res["family"] = fam
        done.append(res)
        print(json.dumps(res), flush=True)
    summary = {"runs": len(done), "collisions": sum(r["collisions"] for r in done),
               "simulated_s": sum(r["duration_s"] for r in done), "wall_s": time.time() - t0}
    print(json.dumps(summary))
    (out / f"summary_{i}_of_{n}.json").write_text(json.dumps({"summary": summary, "runs": done, "fell": fell}, indent=1))
    if fell:
        print(f"error: the robot fell over in {len(fell)} run(s); their logs are incomplete", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except RobotFell as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(1)
