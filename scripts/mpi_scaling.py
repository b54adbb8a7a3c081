#!/usr/bin/python3
"""The genetic evaluation across MPI ranks on this machine: a benchmark, not a test.

Usage: scripts/mpi_scaling.py [--task aquatic] [--algo gppo] [--episodes 300]
                              [--ranks 1,2,4] [--threads 1] [--repeat 3] [--set KEY=VALUE ...]
       SUPERL_BIN=path runs that binary instead of the repository's ./superl

Trains the same run once on one process and once per rank count under `mpirun --oversubscribe`
(every rank with --threads threads), checks that each run's final checkpoint is byte-identical
to the one-process run's, and prints per run: the genetic evaluation's wall seconds
(summary.json's time.genetic_evaluation; the median of --repeat runs, made in turn, since the
machine is shared), its speed-up over one process, and what rank 0 sent
and received per generation (summary.json's cluster: the request broadcast to every rank, the
work batches, the results). On a machine with fewer cores than ranks x threads the speed-up
measures the overhead, not the scaling.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def train(cmd, out):
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        sys.exit(f"mpi_scaling: {' '.join(cmd)} failed: {res.stderr.strip()[-400:]}")
    folder = os.path.join(out, sorted(os.listdir(out))[-1])
    with open(os.path.join(folder, "summary.json")) as f:
        return folder, json.load(f)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="aquatic")
    p.add_argument("--algo", default="gppo")
    p.add_argument("--episodes", type=int, default=300)
    p.add_argument("--ranks", default="1,2,4")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--set", action="append", default=[])
    args = p.parse_args()
    binary = os.environ.get("SUPERL_BIN") or os.path.join(ROOT, "superl")
    base = [binary, "train", "--task", args.task, "--algo", args.algo, "--seed", "1",
            "--episodes", str(args.episodes), "--threads", str(args.threads), "--quiet",
            "--no-lcm", "--checkpoint-every", "0"]
    for s in args.set:
        base += ["--set", s]
    configs = [0] + [int(x) for x in args.ranks.split(",")]  # 0: one process, no mpirun
    seconds = {k: [] for k in configs}
    summaries, same = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        ref_ckpt = None
        for rep in range(args.repeat):
            for k in configs:  # in turn, so that the machine's drift touches every config
                out = os.path.join(tmp, f"np{k}_{rep}")
                cmd = base if k == 0 else \
                    ["mpirun", "--oversubscribe", "--allow-run-as-root", "-np", str(k)] + base
                folder, s = train(cmd + ["--out", out], out)
                ckpt = open(os.path.join(folder, "checkpoints", "final.ckpt"), "rb").read()
                if ref_ckpt is None:
                    ref_ckpt = ckpt
                same[k] = same.get(k, True) and ckpt == ref_ckpt
                seconds[k].append(s["time"]["genetic_evaluation"])
                summaries[k] = s
    t0 = statistics.median(seconds[0])
    gens = max(1, summaries[0]["genetic_evaluations"])
    print(f"{args.task} {args.algo}, {args.episodes} episodes, {gens} generations, "
          f"{args.threads} thread(s) per rank, median of {args.repeat}")
    print(f"{'ranks':>5} {'eval s':>8} {'speed-up':>8} {'request B/gen':>14} "
          f"{'work B/gen':>11} {'result B/gen':>13}  identical")
    for k in configs:
        t = statistics.median(seconds[k])
        c = summaries[k].get("cluster", {})
        per = lambda key: f"{c[key] / gens:.0f}" if key in c else "-"
        name = "-" if k == 0 else str(k)
        print(f"{name:>5} {t:8.2f} {t0 / t if t > 0 else 0:8.2f} {per('request_bytes'):>14} "
              f"{per('work_bytes'):>11} {per('result_bytes'):>13}  "
              f"{'(one process)' if k == 0 else 'yes' if same[k] else 'NO'}")
        if k and not same[k]:
            sys.exit("mpi_scaling: a checkpoint differs from the one-process run's")


if __name__ == "__main__":
    main()
