#!/usr/bin/env python3
"""Noise of the hypothesis forces between collisions, and where its power lies (plain Python).

  bumper run --config docs/results/world.toml --out DIR LOGS/stance_noload__r00.csv.gz
  python3 tools/results/noise_spectrum.py DIR/timeseries.csv [T0 T1] [COLUMN ...]

For each column (default: the hypotheses' F_ext components) over T0..T1 s (default 0.5..4.0, the
collision-free start of that log): the standard deviation (N) and the share of its power (DFT,
mean removed) in 0-2, 2-10, 10-30, 30-60, 60-120 and 120-200 Hz.
"""
import cmath
import csv
import math
import sys


def main():
    args = sys.argv[1:]
    if not args:
        sys.exit(__doc__)
    path, rest = args[0], args[1:]
    t0, t1 = 0.5, 4.0
    if len(rest) >= 2:
        t0, t1, rest = float(rest[0]), float(rest[1]), rest[2:]
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols = rest or [c for c in rows[0] if c.split(".")[-1] in ("fx", "fy", "fz")]
    sel = [r for r in rows if t0 < float(r["t"]) < t1]
    if len(sel) < 16:
        sys.exit(f"{path}: only {len(sel)} ticks in {t0}..{t1} s")
    ts = (float(sel[-1]["t"]) - float(sel[0]["t"])) / (len(sel) - 1)
    bands = [(0, 2), (2, 10), (10, 30), (30, 60), (60, 120), (120, 200)]
    n = len(sel)
    for c in cols:
        x = [float(r[c]) for r in sel]
        m = sum(x) / n
        x = [v - m for v in x]
        std = math.sqrt(sum(v * v for v in x) / n)
        power = [0.0] * len(bands)
        for k in range(1, n // 2 + 1):
            fk = k / (n * ts)
            w = cmath.exp(-2j * math.pi * k / n)
            z, acc = 1.0 + 0j, 0j
            for v in x:
                acc += v * z
                z *= w
            for b, (lo, hi) in enumerate(bands):
                if lo <= fk < hi:
                    power[b] += abs(acc) ** 2
        total = sum(power) or 1.0
        shares = " ".join(f"{lo}-{hi} Hz: {p / total:.2f}" for (lo, hi), p in zip(bands, power))
        print(f"{c:16s} std {std:5.2f} N  {shares}")


if __name__ == "__main__":
    main()
