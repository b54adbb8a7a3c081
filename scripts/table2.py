#!/usr/bin/python3
"""The paper's Table 2 over seeds: verify every run folder, then per algorithm and property the
mean (and spread) over seeds of the violated %, the undecided % left at the depth limit, the
wall time and the verifier's peak memory.

  scripts/table2.py runs/compare-indoor/* runs/compare-aquatic/* [--depth 20] [--threads N]
                    [--bounds symbolic|interval] [--reuse] [--json table2.json]

Each folder is verified with `./superl verify --run F --all`, which writes F/verify.json;
--reuse reads an existing verify.json with the same bounds and depth instead. A benchmark, not a
test: it runs the verifier for real.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def verify(folder, args):
    path = os.path.join(folder, "verify.json")
    if args.reuse and os.path.exists(path):
        with open(path) as f:
            j = json.load(f)
        if (j.get("bounds") == args.bounds and j.get("depth") == args.depth and
                j.get("max_boxes", 0) == args.max_boxes):
            return j
    cmd = [os.path.join(ROOT, "superl"), "verify", "--run", folder, "--all",
           "--depth", str(args.depth), "--bounds", args.bounds, "--samples", str(args.samples)]
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    if args.max_boxes:
        cmd += ["--max-boxes", str(args.max_boxes)]
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit("table2: verify of %s failed: %s" % (folder, r.stderr.strip()))
    with open(path) as f:
        return json.load(f)


def mean_sd(xs):
    m = statistics.fmean(xs)
    return m, (statistics.stdev(xs) if len(xs) > 1 else 0.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folders", nargs="+", help="run folders with checkpoints/final.ckpt")
    ap.add_argument("--depth", type=int, default=20)
    ap.add_argument("--bounds", default="symbolic", choices=["symbolic", "interval"])
    ap.add_argument("--threads", type=int, default=0, help="verifier threads (default: all)")
    ap.add_argument("--max-boxes", type=int, default=0,
                    help="stop each property after this many boxes (default 0: no limit); "
                         "what is left is undecided")
    ap.add_argument("--samples", type=int, default=0,
                    help="random inputs per property for the sampled rate (default 0: none)")
    ap.add_argument("--reuse", action="store_true", help="reuse matching verify.json files")
    ap.add_argument("--json", help="also write the table as JSON here")
    args = ap.parse_args()

    # (task, algo) -> property -> list of per-seed results
    table = {}
    order = []
    for folder in args.folders:
        if not os.path.exists(os.path.join(folder, "checkpoints", "final.ckpt")):
            sys.exit("table2: %s is not a finished run (no checkpoints/final.ckpt)" % folder)
        j = verify(folder, args)
        key = (j["task"], j["algo"])
        if key not in table:
            table[key] = {}
            order.append(key)
        for p in j["properties"]:
            table[key].setdefault(p["name"], []).append(p)

    rows = []
    print("%-8s %-10s %-9s %5s  %-15s %-13s %-15s %-12s %-9s %-10s" %
          ("task", "algo", "property", "seeds", "violated %", "undecided %", "time (s)",
           "memory (MB)", "boxes", "sampled %"))
    print("-" * 119)
    for key in order:
        task, algo = key
        for name in sorted(table[key]):
            ps = table[key][name]
            v = mean_sd([p["violated_pct"] for p in ps])
            u = mean_sd([p["undecided_pct"] for p in ps])
            t = mean_sd([p["seconds"] for p in ps])
            mem = mean_sd([p["memory_mb"] for p in ps])
            boxes = statistics.fmean([p["boxes"] for p in ps])
            sampled = [p["sampled_violation_pct"] for p in ps
                       if p.get("samples", 0) > 0 and p.get("sampled_violation_pct") is not None]
            sampled_col = "%.2f" % statistics.fmean(sampled) if sampled else "-"
            print("%-8s %-10s %-9s %5d  %6.2f ± %-6.2f %5.2f ± %-5.2f %7.3f ± %-6.3f %5.2f ± %-5.2f %9.0f %-10s" %
                  (task, algo, name, len(ps), v[0], v[1], u[0], u[1], t[0], t[1], mem[0], mem[1],
                   boxes, sampled_col))
            rows.append({"task": task, "algo": algo, "property": name, "seeds": len(ps),
                         "violated_pct_mean": v[0], "violated_pct_sd": v[1],
                         "undecided_pct_mean": u[0], "seconds_mean": t[0],
                         "memory_mb_mean": mem[0], "boxes_mean": boxes,
                         "sampled_violation_pct_mean":
                             statistics.fmean(sampled) if sampled else None,
                         "violated_pct": [p["violated_pct"] for p in ps]})
    print("(mean ± std over seeds; bounds %s, depth %d, box budget %s; violated %% is proven, "
          "undecided %% is what the depth limit or the budget left open; sampled %% is the "
          "violating share of uniform random inputs, an estimate, not a proof)" %
          (args.bounds, args.depth, args.max_boxes or "none"))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main()
