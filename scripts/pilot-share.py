#!/usr/bin/env python3
"""The pilots' share of an `--strategy auto` / `--sampler auto` render, from its `--stats` JSON
(issue 17): by cost (deterministic: the same on every machine), by measured seconds, and the
pilots' rate against the final render's in the same run (cost units a second, both measured
under the same load, so their ratio hardly depends on it). A pilot rate well below the final
render's means the pilots spend wall-clock time the cost model does not see.

The final render's cost uses src/auto.rs's cost model: camera 1, continuation 2.7 (+1.6 under
env and mis), shadow 0.8, times the sampler's factor.

Usage: scripts/pilot-share.py STATS.json...
  e.g. embrace render SCENE --env MAP --width 160 --height 120 --time 2 \\
         --strategy auto --sampler auto --stats s.json -o s.exr && scripts/pilot-share.py s.json
"""
import json, sys

FACTOR = {"sobol": 1.0, "halton": 3.5, "random": 0.95, "stratified": 1.0, "nrooks": 1.2}

def main(paths):
    if not paths:
        sys.exit(__doc__)
    print("| stats | chosen | spp | pilots | share of cost | pilot s | share of seconds | pilot rate / final rate |")
    print("|---|---|---|---|---|---|---|---|")
    for path in paths:
        with open(path) as f:
            d = json.load(f)
        a = d.get("auto")
        if not a:
            print(f"| {path} | (no auto) | | | | | | |")
            continue
        light = 0.0 if d["strategy_used"] == "bsdf" else 1.6
        final = (d["rays_camera"] + d["rays_bounce"] * (2.7 + light) + d["rays_shadow"] * 0.8) * FACTOR[d["sampler"]]
        ps, fs = a["pilot_seconds"], d["seconds_render"]
        ratio = (a["pilot_cost"] / ps) / (final / fs) if ps > 0 and fs > 0 and final > 0 else float("nan")
        print(f"| {path} | {a['strategy']}/{a['sampler']} | {d['spp']} | {len(a['pilots'])} | "
              f"{a['pilot_share_of_cost']:.3f} | {ps:.3f} | {ps / (ps + fs):.3f} | {ratio:.2f} |")

if __name__ == "__main__":
    main(sys.argv[1:])
