#!/usr/bin/python3
"""Two groups of superl run folders of one task and algorithm, compared over seeds: did a change
move learning, and what did it do to the time?

Usage: scripts/compare_runs.py --a LABEL FOLDER... --b LABEL FOLDER... [--confidence 0.95]

For each group: the seeds, the final success rate (last 100 episodes), the mean success over
all episodes (the area under the learning curve), the episode and the wall and CPU seconds at
which the success window first reached the task's threshold, the whole run's wall and CPU
seconds and the genetic evaluation's share of the wall time. Then, for B against A:
  - the difference of the means of the final success and of the mean success, with its Welch
    confidence interval (scipy.stats.t);
  - the episodes to threshold by a Mann-Whitney U test, a run that never reached it ranking
    last (scipy.stats.mannwhitneyu), and the medians of both;
  - the ratio of the median wall and CPU seconds to threshold, over the seeds that reached it.
Every figure comes from the folders' summary.json and episodes.csv.
"""
import argparse
import csv
import json
import math
import os
import statistics
import sys

from scipy import stats


def load(folder):
    with open(os.path.join(folder, "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(folder, "episodes.csv")) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"compare_runs: {folder}: episodes.csv has no rows")
    t = s.get("time", {})
    wall = s["wall_seconds"]
    # a run that reports a champion (ERL, PDERL, CEM-TD3, the GA) is judged by it, as summary.json's
    # "champion" has it; its wall time at the threshold is the run's
    c = s.get("champion") or s
    reached = c["episode_at_threshold"] > 0
    return {
        "folder": folder,
        "task": s["task"],
        "algo": s["algo"],
        "seed": s["seed"],
        "episodes": s["episodes"],
        "final": c["final_success_rate"],
        "mean_success": sum(int(r["success"]) for r in rows) / len(rows),
        "episode_at": c["episode_at_threshold"] if reached else None,
        "wall_at": c["wall_seconds_at_threshold"] if reached else None,
        # CPU seconds at the threshold: the run's CPU share of its wall time at that point is
        # not recorded, so the whole run's CPU/wall ratio scales the wall clock there
        "cpu_at": (c["wall_seconds_at_threshold"] * t["cpu_seconds"] / t["wall_seconds"]
                   if reached and t.get("wall_seconds") else None),
        "wall": wall,
        "cpu": t.get("cpu_seconds"),
        "genetic_share": (t["genetic_evaluation"] / t["wall_seconds"]
                          if s.get("genetic_evaluations") and t.get("wall_seconds") else None),
    }


def median(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def fmt(x, digits=3):
    return "-" if x is None else f"{x:.{digits}f}"


def welch(a, b, confidence):
    """mean(b) - mean(a) and its Welch-Satterthwaite confidence interval"""
    na, nb = len(a), len(b)
    ma, mb = statistics.fmean(a), statistics.fmean(b)
    va = statistics.variance(a) if na > 1 else 0.0
    vb = statistics.variance(b) if nb > 1 else 0.0
    se2 = va / na + vb / nb
    diff = mb - ma
    if se2 == 0.0:
        return diff, diff, diff
    dof = se2 ** 2 / ((va / na) ** 2 / max(na - 1, 1) + (vb / nb) ** 2 / max(nb - 1, 1))
    half = stats.t.ppf(0.5 + confidence / 2, dof) * math.sqrt(se2)
    return diff, diff - half, diff + half


def describe(label, runs):
    print(f"{label}: {runs[0]['task']} {runs[0]['algo']}, {len(runs)} seeds "
          f"({' '.join(str(r['seed']) for r in sorted(runs, key=lambda r: r['seed']))})")
    final = [r["final"] for r in runs]
    mean_s = [r["mean_success"] for r in runs]
    sd = statistics.stdev(final) if len(final) > 1 else 0.0
    reached = [r for r in runs if r["episode_at"] is not None]
    print(f"  final success       {statistics.fmean(final):.3f} +- {sd:.3f} (std over seeds)")
    print(f"  mean success        {statistics.fmean(mean_s):.3f}")
    print(f"  reached threshold   {len(reached)} of {len(runs)}; episodes "
          f"{sorted(r['episode_at'] for r in reached)}")
    print(f"  median to threshold {fmt(median(r['episode_at'] for r in reached), 0)} episodes, "
          f"{fmt(median(r['wall_at'] for r in reached), 1)} s wall, "
          f"{fmt(median(r['cpu_at'] for r in reached), 1)} s CPU")
    print(f"  median run          {fmt(median(r['wall'] for r in runs), 1)} s wall, "
          f"{fmt(median(r['cpu'] for r in runs), 1)} s CPU; genetic evaluation "
          f"{fmt(median(r['genetic_share'] for r in runs) and 100 * median(r['genetic_share'] for r in runs), 0)}% of wall")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", nargs="+", required=True, metavar=("LABEL", "FOLDER"))
    ap.add_argument("--b", nargs="+", required=True, metavar=("LABEL", "FOLDER"))
    ap.add_argument("--confidence", type=float, default=0.95)
    args = ap.parse_args()
    if not 0.0 < args.confidence < 1.0:
        sys.exit("compare_runs: --confidence must be in (0, 1)")
    groups = []
    for spec in (args.a, args.b):
        if len(spec) < 2:
            sys.exit("compare_runs: --a and --b take a label and at least one run folder")
        runs = [load(f) for f in spec[1:]]
        kinds = {(r["task"], r["algo"]) for r in runs}
        if len(kinds) != 1:
            sys.exit(f"compare_runs: group {spec[0]} mixes {sorted(kinds)}")
        groups.append((spec[0], runs))
    (la, a), (lb, b) = groups
    if (a[0]["task"], a[0]["algo"]) != (b[0]["task"], b[0]["algo"]):
        sys.exit("compare_runs: the groups are different tasks or algorithms")
    describe(la, a)
    describe(lb, b)
    c = round(100 * args.confidence)
    print(f"{lb} - {la}:")
    for key, name in (("final", "final success"), ("mean_success", "mean success")):
        d, lo, hi = welch([r[key] for r in a], [r[key] for r in b], args.confidence)
        print(f"  {name:<19} {d:+.3f}, {c}% CI [{lo:+.3f}, {hi:+.3f}] (Welch)")
    # a run that never reached the threshold ranks after every one that did
    never = max(r["episodes"] for r in a + b) + 1
    ea = [r["episode_at"] or never for r in a]
    eb = [r["episode_at"] or never for r in b]
    u = stats.mannwhitneyu(ea, eb, alternative="two-sided")
    print(f"  episodes to threshold: medians {fmt(median(ea), 0)} -> {fmt(median(eb), 0)} "
          f"(never = {never}), Mann-Whitney U p = {u.pvalue:.2f}")
    for key, name in (("wall_at", "wall"), ("cpu_at", "CPU")):
        ma, mb = median(r[key] for r in a), median(r[key] for r in b)
        if ma and mb:
            print(f"  median {name} seconds to threshold {ma:.1f} -> {mb:.1f} (A/B {ma / mb:.2f})")
    for key, name in (("wall", "wall"), ("cpu", "CPU")):
        ma, mb = median(r[key] for r in a), median(r[key] for r in b)
        if ma and mb:
            print(f"  median run {name} seconds {ma:.1f} -> {mb:.1f} (A/B {ma / mb:.2f})")


if __name__ == "__main__":
    main()
