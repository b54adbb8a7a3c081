#!/usr/bin/env python3
"""Interval against symbolic bounds at the same precision.

For one trained policy and one property, runs `superl verify` at depth 0, 1, 2, ... with each
bound, and prints how the undecided share of the input box falls with the boxes explored and the
wall time. Then, for each precision level (undecided % at most L), the first depth at which each
bound gets there, its boxes and seconds, and the symbolic bound's saving as a ratio.

  scripts/verify_precision.py --run RUN --property Theta_A1 [--threads 1] [--max-depth 26]
                              [--budget 120] [--levels 20,10,5,2,1]

A bound stops going deeper once one run takes longer than --budget seconds. Every figure comes
from the verify.json that superl writes; nothing is timed here.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile


def run_once(args, bounds, depth, json_path):
    cmd = [args.superl, "verify", "--property", args.property, "--bounds", bounds,
           "--depth", str(depth), "--threads", str(args.threads), "--samples", "0",
           "--split", args.split, "--json", json_path]
    cmd += ["--run", args.run] if args.run else ["--checkpoint", args.checkpoint]
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        sys.exit("verify_precision: superl verify failed: " + proc.stderr.strip())
    with open(json_path) as f:
        return json.load(f)["properties"][0]


def sweep(args, bounds, json_path):
    rows = []
    for depth in range(args.max_depth + 1):
        p = run_once(args, bounds, depth, json_path)
        rows.append({"depth": depth, "undecided": p["undecided_pct"], "violated": p["violated_pct"],
                     "safe": p["safe_pct"], "boxes": p["boxes"], "seconds": p["seconds"],
                     "memory_mb": p["memory_mb"]})
        if p["undecided_pct"] <= 0.0 or p["seconds"] > args.budget:
            break
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", help="run folder")
    src.add_argument("--checkpoint", help="checkpoint file")
    ap.add_argument("--property", required=True, help="property name")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--split", default="smart", choices=["widest", "smart"])
    ap.add_argument("--max-depth", type=int, default=26)
    ap.add_argument("--budget", type=float, default=120.0,
                    help="stop deepening a bound after a run longer than this (s)")
    ap.add_argument("--levels", default="20,10,5,2,1",
                    help="undecided %% levels to compare at, comma separated")
    ap.add_argument("--superl", default="./superl")
    ap.add_argument("--json", help="also write the sweeps and the comparison here")
    args = ap.parse_args()
    try:
        levels = [float(x) for x in args.levels.split(",") if x.strip()]
    except ValueError:
        sys.exit("verify_precision: --levels: not a comma-separated list of numbers: " + args.levels)
    if args.max_depth < 0 or args.threads < 1 or args.budget <= 0:
        sys.exit("verify_precision: --max-depth >= 0, --threads >= 1 and --budget > 0")

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "verify.json")
        sweeps = {b: sweep(args, b, path) for b in ("interval", "symbolic")}

    print(f"{args.property}, split {args.split}, {args.threads} thread(s)")
    print(f"{'bounds':9} {'depth':>5} {'undecided %':>12} {'violated %':>11} {'safe %':>8} "
          f"{'boxes':>10} {'time (s)':>9}")
    for b, rows in sweeps.items():
        for r in rows:
            print(f"{b:9} {r['depth']:5d} {r['undecided']:12.3f} {r['violated']:11.3f} "
                  f"{r['safe']:8.3f} {r['boxes']:10d} {r['seconds']:9.3f}")

    def first_at(rows, level):
        return next((r for r in rows if r["undecided"] <= level), None)

    print()
    print(f"{'undecided <=':>12} {'interval boxes':>15} {'s':>8} {'symbolic boxes':>15} {'s':>8} "
          f"{'boxes ratio':>12} {'time ratio':>11}")
    comparison = []
    for level in levels:
        a, s = first_at(sweeps["interval"], level), first_at(sweeps["symbolic"], level)
        fmt = lambda r: (f"{r['boxes']:15d} {r['seconds']:8.3f}" if r else f"{'not reached':>15} {'-':>8}")
        ratio_b = f"{a['boxes'] / s['boxes']:11.1f}x" if a and s else f"{'-':>12}"
        ratio_t = (f"{a['seconds'] / s['seconds']:10.1f}x" if a and s and s["seconds"] > 0
                   else f"{'-':>11}")
        print(f"{level:11.1f}% {fmt(a)} {fmt(s)} {ratio_b} {ratio_t}")
        comparison.append({"undecided_at_most": level, "interval": a, "symbolic": s})
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            json.dump({"property": args.property, "split": args.split, "threads": args.threads,
                       "sweeps": sweeps, "comparison": comparison}, f, indent=1)
        os.replace(args.json + ".tmp", args.json)


if __name__ == "__main__":
    main()
