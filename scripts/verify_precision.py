#!/usr/bin/env python3
"""The verifier's three methods at the same precision: interval, symbolic and bab.

For one trained policy and one property, runs `superl verify` at depth 0, 1, 2, ... with each
method, and prints how the undecided share of the input box falls with the boxes explored and the
wall time. Then, for each precision level (open % at most L: the width of the violated-volume
bracket), the first depth at which each method gets there, its boxes and seconds, and the saving
of symbolic and of bab over interval as ratios. bab (branch-and-bound on ReLU phases from input
depth min(depth, --bab-from)) runs only on ReLU networks with a linear output. Its open share is
undecided + mixed: a mixed box is decided (it holds a checked violation and a point where the
property holds) but its volume is still unknown; its undecided column is what it could not
decide.

  scripts/verify_precision.py --run RUN --property Theta_A1 [--threads 1] [--max-depth 26]
                              [--budget 120] [--levels 20,10,5,2,1]
                              [--methods interval,symbolic,bab]

A method stops going deeper once one run takes longer than --budget seconds. Every figure comes
from the verify.json that superl writes; nothing is timed here.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile


def run_once(args, method, depth, json_path):
    cmd = [args.superl, "verify", "--property", args.property, "--method", method,
           "--depth", str(depth), "--threads", str(args.threads), "--samples", "0",
           "--split", args.split, "--json", json_path]
    if method == "bab":
        cmd += ["--bab-from", str(min(depth, args.bab_from))]
    cmd += ["--run", args.run] if args.run else ["--checkpoint", args.checkpoint]
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        if method == "bab" and "needs a ReLU network" in proc.stderr:
            return None
        sys.exit("verify_precision: superl verify failed: " + proc.stderr.strip())
    with open(json_path) as f:
        return json.load(f)["properties"][0]


def sweep(args, method, json_path):
    rows = []
    for depth in range(args.max_depth + 1):
        p = run_once(args, method, depth, json_path)
        if p is None:
            print(f"(bab skipped: the network is not a ReLU network with a linear output)")
            return None
        rows.append({"depth": depth, "undecided": p["undecided_pct"], "violated": p["violated_pct"],
                     "mixed": p.get("mixed_pct", 0.0), "safe": p["safe_pct"],
                     "boxes": p["boxes"], "domains": p.get("domains", 0),
                     "seconds": p["seconds"], "memory_mb": p["memory_mb"]})
        if p["undecided_pct"] + p.get("mixed_pct", 0.0) <= 0.0 or p["seconds"] > args.budget:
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
    ap.add_argument("--methods", default="interval,symbolic,bab",
                    help="comma separated, from interval, symbolic and bab")
    ap.add_argument("--bab-from", type=int, default=6,
                    help="bab: input depth where the branch-and-bound starts (at most the depth)")
    ap.add_argument("--superl", default="./superl")
    ap.add_argument("--json", help="also write the sweeps and the comparison here")
    args = ap.parse_args()
    try:
        levels = [float(x) for x in args.levels.split(",") if x.strip()]
    except ValueError:
        sys.exit("verify_precision: --levels: not a comma-separated list of numbers: " +
                 args.levels)
    if args.max_depth < 0 or args.threads < 1 or args.budget <= 0:
        sys.exit("verify_precision: --max-depth >= 0, --threads >= 1 and --budget > 0")

    methods = [m for m in args.methods.split(",") if m]
    if not methods or any(m not in ("interval", "symbolic", "bab") for m in methods):
        sys.exit("verify_precision: --methods: a comma-separated list of interval, symbolic, bab")
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "verify.json")
        sweeps = {m: sweep(args, m, path) for m in methods}
    sweeps = {m: rows for m, rows in sweeps.items() if rows is not None}

    print(f"{args.property}, split {args.split}, {args.threads} thread(s)")
    print(f"{'method':9} {'depth':>5} {'undecided %':>12} {'open %':>8} {'violated %':>11} "
          f"{'safe %':>8} {'boxes':>10} {'domains':>10} {'time (s)':>9}")
    for m, rows in sweeps.items():
        for r in rows:
            open_pct = r["undecided"] + r["mixed"]
            print(f"{m:9} {r['depth']:5d} {r['undecided']:12.3f} {open_pct:8.3f} "
                  f"{r['violated']:11.3f} {r['safe']:8.3f} {r['boxes']:10d} {r['domains']:10d} "
                  f"{r['seconds']:9.3f}")

    def first_at(rows, level):
        return (next((r for r in rows if r["undecided"] + r["mixed"] <= level), None)
                if rows else None)

    print()
    head = f"{'open <=':>12}"
    for m in sweeps:
        head += f" {m + ' boxes':>15} {'s':>8}"
    for m in sweeps:
        if m != "interval" and "interval" in sweeps:
            head += f" {m + '/interval time':>22}"
    print(head)
    comparison = []
    for level in levels:
        firsts = {m: first_at(rows, level) for m, rows in sweeps.items()}
        line = f"{level:11.1f}%"
        for m, r in firsts.items():
            line += (f" {r['boxes']:15d} {r['seconds']:8.3f}" if r
                     else f" {'not reached':>15} {'-':>8}")
        a = firsts.get("interval")
        for m, r in firsts.items():
            if m == "interval" or "interval" not in sweeps:
                continue
            ok = a and r and r["seconds"] > 0
            line += f" {a['seconds'] / r['seconds']:21.1f}x" if ok else f" {'-':>22}"
        print(line)
        comparison.append({"open_at_most": level, **firsts})
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            json.dump({"property": args.property, "split": args.split, "threads": args.threads,
                       "sweeps": sweeps, "comparison": comparison}, f, indent=1)
        os.replace(args.json + ".tmp", args.json)


if __name__ == "__main__":
    main()
