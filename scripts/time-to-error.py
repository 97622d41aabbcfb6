#!/usr/bin/env python3
"""Seconds to reach relative-MSE targets from `embrace compare` results.csv files (the same
rule as compare's summary: per method the mean over seeds at each budget, log-log interpolation
between the budgets that bracket the target; '<=' already at the first budget, '~' extrapolated
with slope -1). Prints a Markdown table per target: methods x scenes, the best fixed method of
each scene, and auto/auto's ratio to it.

Usage: scripts/time-to-error.py TARGET[,TARGET...] DIR...   (DIR holds a results.csv)
"""
import csv, math, os, sys
from collections import defaultdict

def reach(points, target):
    pts = sorted((c, e) for c, e in points if c > 0 and e > 0)
    if not pts:
        return None
    if pts[0][1] <= target:
        return ("<=", pts[0][0])
    for (ca, ea), (cb, eb) in zip(pts, pts[1:]):
        if eb <= target < ea:
            f = (math.log(target) - math.log(ea)) / (math.log(eb) - math.log(ea))
            return ("", math.exp(math.log(ca) + f * (math.log(cb) - math.log(ca))))
    cl, el = pts[-1]
    return ("~", cl * el / target)

def load(d):
    rows = defaultdict(lambda: defaultdict(list))
    with open(os.path.join(d, "results.csv")) as f:
        for r in csv.DictReader(f):
            rows[r["method"]][float(r["budget"])].append((float(r["seconds"]), float(r["rel_mse"])))
    means = {}
    for m, by in rows.items():
        means[m] = [(sum(s for s, _ in v) / len(v), sum(e for _, e in v) / len(v)) for _, v in sorted(by.items())]
    return means

targets = [float(t) for t in sys.argv[1].split(",")]
dirs = sys.argv[2:]
data = {os.path.basename(d.rstrip("/")): load(d) for d in dirs}
methods = list(next(iter(data.values())).keys())
for t in targets:
    print(f"\nSeconds to relative MSE {t}:\n")
    print("| method | " + " | ".join(data) + " |")
    print("|---|" + "---|" * len(data))
    best = {}
    for s, means in data.items():
        fixed = [(reach(means[m], t)[1], m) for m in means if not m.startswith("auto") and "+adaptive" not in m]
        best[s] = min(fixed)
    for m in methods:
        cells = []
        for s, means in data.items():
            r = reach(means.get(m, []), t)
            cells.append("-" if r is None else f"{r[0]}{r[1]:.3g}")
        print(f"| `{m}` | " + " | ".join(cells) + " |")
    print("| best fixed | " + " | ".join(f"`{best[s][1]}`" for s in data) + " |")
    for m in [m for m in methods if m.startswith("auto") or "+adaptive" in m]:
        print(f"| `{m}` / best fixed | " + " | ".join(
            f"{reach(data[s][m], t)[1] / best[s][0]:.2f}×" for s in data) + " |")
