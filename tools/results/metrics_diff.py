#!/usr/bin/env python3
"""The largest relative difference between two metrics.json files, over every number both hold
(CPU time per tick aside), the keys that differ by more than a tolerance, and how many keys only
one of them has (a metric a later build added).

    python3 tools/results/metrics_diff.py A/metrics.json B/metrics.json [TOL]   (TOL default 1e-9)

Exit code 1 when a value both hold differs by more than TOL.
"""
import json
import sys


def flat(d, path=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from flat(v, f"{path}/{k}")
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from flat(v, f"{path}[{i}]")
    else:
        yield path, d


def main():
    a, b = (dict(flat(json.load(open(p)))) for p in sys.argv[1:3])
    tol = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-9
    worst, bad = 0.0, []
    only = len(set(a) ^ set(b))
    for k in sorted(set(a) & set(b)):
        if "cpu_us" in k:
            continue
        x, y = a.get(k), b.get(k)
        if isinstance(x, (int, float)) and isinstance(y, (int, float)) and not isinstance(x, bool):
            r = abs(x - y) / max(abs(x), 1e-12)
            worst = max(worst, r)
            if r > tol:
                bad.append((k, x, y))
        elif x != y:
            bad.append((k, x, y))
    print(f"{len(set(a) & set(b))} keys in both ({only} in one only); largest relative difference "
          f"{worst:.3g}; {len(bad)} beyond {tol:g}")
    for k, x, y in bad[:20]:
        print(f"  {k}: {x} vs {y}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
