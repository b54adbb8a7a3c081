#!/usr/bin/python3
"""The paper's Table 2 over seeds: verify every run folder, then per algorithm and property the
verdicts (how many seeds were proved safe, shown violated by a checked counterexample, or left
undecided), and the mean (and spread) over seeds of the proved violated %, the mixed % (boxes
shown to hold both), the undecided %, the counting bound on the violation rate, the sampled
rate, the wall time and the verifier's peak memory.

  scripts/table2.py runs/compare-indoor/* runs/compare-aquatic/* [--method bab|symbolic|interval]
                    [--depth N] [--threads N] [--samples 100000] [--reuse] [--json table2.json]

Each folder is verified with `./superl verify --run F --all`, which writes F/verify.json (the
method is superl's default unless given: bab for ReLU networks, symbolic for tanh ones);
--reuse reads an existing verify.json made with the same options instead. A benchmark, not a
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
        same = (j.get("max_boxes", 0) == args.max_boxes and
                (args.method is None or j.get("method") == args.method) and
                (args.depth is None or j.get("depth") == args.depth) and
                all(p.get("samples", 0) == args.samples for p in j["properties"]))
        if same:
            return j
    cmd = [os.environ.get("SUPERL_BIN") or os.path.join(ROOT, "superl"), "verify", "--run",
           folder, "--all", "--samples", str(args.samples)]
    if args.method:
        cmd += ["--method", args.method]
    if args.depth is not None:
        cmd += ["--depth", str(args.depth)]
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
    ap.add_argument("--depth", type=int, help="input bisection depth (default: superl's)")
    ap.add_argument("--method", choices=["bab", "symbolic", "interval"],
                    help="default: superl's (bab for ReLU networks, else symbolic)")
    ap.add_argument("--threads", type=int, default=0, help="verifier threads (default: all)")
    ap.add_argument("--max-boxes", type=int, default=0,
                    help="stop each property after this many boxes (default 0: no limit); "
                         "what is left is undecided")
    ap.add_argument("--samples", type=int, default=100000,
                    help="random inputs per property for the counting bound and the sampled "
                         "rate (default 100000; 0: none)")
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
            p["method"] = j.get("method", j.get("bounds", ""))
            table[key].setdefault(p["name"], []).append(p)

    rows = []
    head = ("%-8s %-10s %-9s %5s %-8s %-15s %-15s %-13s %-17s %-9s %-15s %-11s %-9s" %
            ("task", "algo", "property", "seeds", "s/v/u", "violated %", "mixed %", "undecided %",
             "bound %", "sampled %", "time (s)", "memory (MB)", "domains"))
    print(head)
    print("-" * len(head))
    methods = set()
    for key in order:
        task, algo = key
        for name in sorted(table[key]):
            ps = table[key][name]
            methods.update(p.get("method", "") for p in ps)
            v = mean_sd([p["violated_pct"] for p in ps])
            mx = mean_sd([p.get("mixed_pct", 0.0) for p in ps])
            u = mean_sd([p["undecided_pct"] for p in ps])
            t = mean_sd([p["seconds"] for p in ps])
            mem = mean_sd([p["memory_mb"] for p in ps])
            domains = statistics.fmean([p.get("domains", 0) for p in ps])
            verdicts = [p.get("verdict", "undecided") for p in ps]
            svu = "%d/%d/%d" % (verdicts.count("safe"), verdicts.count("violated"),
                                verdicts.count("undecided"))
            sampled = [p["sampled_violation_pct"] for p in ps
                       if p.get("samples", 0) > 0 and p.get("sampled_violation_pct") is not None]
            bounds = [p["counting_bound_pct"] for p in ps if p.get("counting_bound_pct")]
            sampled_col = "%.2f" % statistics.fmean(sampled) if sampled else "-"
            bound_col = ("%.2f - %.2f" % (statistics.fmean(b[0] for b in bounds),
                                          statistics.fmean(b[1] for b in bounds))
                         if bounds else "-")
            print("%-8s %-10s %-9s %5d %-8s %6.2f ± %-6.2f %6.2f ± %-6.2f %5.2f ± %-5.2f "
                  "%-17s %-9s %6.2f ± %-6.2f %5.2f ± %-3.2f %9.0f" %
                  (task, algo, name, len(ps), svu, v[0], v[1], mx[0], mx[1], u[0], u[1],
                   bound_col, sampled_col, t[0], t[1], mem[0], mem[1], domains))
            rows.append({"task": task, "algo": algo, "property": name, "seeds": len(ps),
                         "verdicts": verdicts,
                         "violated_pct_mean": v[0], "violated_pct_sd": v[1],
                         "mixed_pct_mean": mx[0], "undecided_pct_mean": u[0],
                         "counting_bound_pct_mean":
                             [statistics.fmean(b[0] for b in bounds),
                              statistics.fmean(b[1] for b in bounds)] if bounds else None,
                         "counting_bound_pct": bounds,
                         "seconds_mean": t[0], "memory_mb_mean": mem[0], "domains_mean": domains,
                         "sampled_violation_pct_mean":
                             statistics.fmean(sampled) if sampled else None,
                         "sampled_violation_pct": sampled,
                         "violated_pct": [p["violated_pct"] for p in ps]})
    print("(mean ± std over seeds; method %s; s/v/u: seeds proved safe / shown violated by a "
          "checked counterexample / undecided. violated %% is proved; mixed %%: boxes shown to "
          "hold both a violation and a safe point; undecided %%: neither, where the depth or a "
          "budget stopped; the violated volume lies in [violated, violated + mixed + "
          "undecided]. bound %%: the violation rate at the verifier's stated confidence (its "
          "counting bound); sampled %%: the violating share of uniform random inputs, an "
          "estimate)" % ", ".join(sorted(m for m in methods if m) or ["symbolic"]))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main()
