#!/usr/bin/python3
"""Training runs from a plan file, a few at a time, resumable: a benchmark tool, not a test.

Usage: scripts/sweep.py PLAN.toml [--jobs 2] [--out DIR]
       SUPERL_BIN=path runs that binary instead of the repository's ./superl (built first)

The plan is TOML, the one format of superl's sweeps (scripts/reproduce.py writes one):

    out = "runs/sweep"                 # parent of every run's folder (--out overrides it)
    [[run]]
    id = "fig2/indoor/rainbow/seed1"   # unique; the run lives in OUT/ID/<its run folder>
    task = "indoor"
    algo = "rainbow"
    seed = 1
    episodes = 2000                    # optional: --episodes (the task's default without)
    steps = 300000                     # optional: --steps
    scene = "model/indoor.xml"         # optional: --scene, relative to the repository
    set = ["rainbow.lr=1e-3"]          # optional: --set each
    threads = 1                        # optional: --threads (1 by default)

A run whose folder holds summary.json is finished and kept. One whose folder lacks it was
stopped (killed, interrupted, a crash) and goes on from its newest checkpoint with
`superl train --resume`, so a sweep killed and started again goes on where it stopped and
gives the runs a straight sweep would. A progress line for the whole sweep goes to stderr as
runs finish. A failed run is reported with its error and the others go on; the exit status is
then 1.
"""
import argparse
import os
import subprocess
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor, as_completed

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
KEYS = {"id": str, "task": str, "algo": str, "seed": int, "episodes": int, "steps": int,
        "scene": str, "set": list, "threads": int}
REQUIRED = ("id", "task", "algo", "seed")


class PlanError(Exception):
    pass


def binary():
    """$SUPERL_BIN, else the repository's ./superl, built first."""
    env = os.environ.get("SUPERL_BIN")
    if env:
        return env
    subprocess.run(["make", "--no-print-directory", "-C", ROOT, "superl"], check=True,
                   stdout=subprocess.DEVNULL)
    return os.path.join(ROOT, "superl")


def check_runs(runs, where):
    """Each run a table of known keys of the right types, the required ones present, ids
    unique; PlanError naming the run and key otherwise."""
    seen = set()
    for i, r in enumerate(runs):
        name = f"{where}: run {i + 1}"
        if not isinstance(r, dict):
            raise PlanError(f"{name} is not a table")
        for k, v in r.items():
            if k not in KEYS:
                raise PlanError(f"{name}: unknown key '{k}' (known: {', '.join(KEYS)})")
            if not isinstance(v, KEYS[k]) or (KEYS[k] is int and isinstance(v, bool)):
                raise PlanError(f"{name}: '{k}' must be a {KEYS[k].__name__}")
        for k in REQUIRED:
            if k not in r:
                raise PlanError(f"{name} lacks '{k}'")
        if r["id"] in seen:
            raise PlanError(f"{name}: id '{r['id']}' is used twice")
        if ".." in r["id"].split("/") or r["id"].startswith("/"):
            raise PlanError(f"{name}: id '{r['id']}' must stay inside the sweep's folder")
        seen.add(r["id"])


def load_plan(path):
    """(out, runs) of a plan file; PlanError with the reason when it does not parse or fit."""
    try:
        with open(path, "rb") as f:
            plan = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise PlanError(f"{path}: {e}")
    unknown = set(plan) - {"out", "run"}
    if unknown:
        raise PlanError(f"{path}: unknown key '{sorted(unknown)[0]}' (known: out, run)")
    runs = plan.get("run", [])
    check_runs(runs, path)
    return plan.get("out", "runs/sweep"), runs


def toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return str(v)


def write_plan(path, out, runs):
    """The plan file of `runs`, written whole under a temporary name and then renamed."""
    check_runs(runs, path)
    lines = ["# superl sweep plan: scripts/sweep.py PLAN.toml runs it", f"out = {toml_value(out)}"]
    for r in runs:
        lines.append("\n[[run]]")
        lines += [f"{k} = {toml_value(r[k])}" for k in KEYS if k in r]
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, path)


def run_folder(parent):
    """The run folder inside `parent` (one run per parent), or None."""
    if not os.path.isdir(parent):
        return None
    runs = [d for d in sorted(os.listdir(parent)) if os.path.isdir(os.path.join(parent, d))]
    return os.path.join(parent, runs[-1]) if runs else None


def finished_in(parent):
    """The run folder inside `parent` when that run finished (it holds summary.json), else
    None."""
    folder = run_folder(parent)
    return folder if folder and os.path.exists(os.path.join(folder, "summary.json")) else None


def finished(out, run):
    return finished_in(os.path.join(out, run["id"]))


def command(bin_path, out, run):
    """The superl command line of a run: train it, or resume it when it was stopped."""
    parent = os.path.join(out, run["id"])
    threads = ["--threads", str(run.get("threads", 1))]
    folder = run_folder(parent)
    # the plan's budget, also the total a resumed run goes on to
    budget = []
    if "episodes" in run:
        budget += ["--episodes", str(run["episodes"])]
    if "steps" in run:
        budget += ["--steps", str(run["steps"])]
    if folder:
        return [bin_path, "train", "--resume", folder, *budget, *threads, "--no-lcm", "--quiet"]
    cmd = [bin_path, "train", "--task", run["task"], "--algo", run["algo"], "--seed",
           str(run["seed"]), *budget, *threads, "--no-lcm", "--quiet", "--out", parent]
    if "scene" in run:
        cmd += ["--scene", os.path.join(ROOT, run["scene"])]
    for s in run.get("set", []):
        cmd += ["--set", s]
    return cmd


def sweep(runs, out, jobs=2, bin_path=None, progress=True):
    """Runs every run not finished, `jobs` at a time. Returns ({id: folder} of the finished
    runs, {id: error} of the failed ones)."""
    bin_path = bin_path or binary()
    todo = [r for r in runs if not finished(out, r)]
    done = {r["id"]: finished(out, r) for r in runs if finished(out, r)}
    failed = {}
    start = time.time()

    def line(running):
        if not progress:
            return
        elapsed = int(time.time() - start)
        print(f"sweep: {len(done)}/{len(runs)} done, {running} running, {len(failed)} failed, "
              f"{elapsed // 60}m{elapsed % 60:02d}s", file=sys.stderr, flush=True)

    def one(run):
        cmd = command(bin_path, out, run)
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            return run, None, (res.stderr.strip().splitlines() or ["exit " +
                                                                  str(res.returncode)])[-2:]
        return run, finished(out, run), None

    line(min(jobs, len(todo)))
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(one, r) for r in todo]
        for k, fut in enumerate(as_completed(futures)):
            run, folder, err = fut.result()
            if folder:
                done[run["id"]] = folder
            else:
                failed[run["id"]] = " / ".join(err or ["no summary.json"])
                print(f"sweep: {run['id']} failed: {failed[run['id']]}", file=sys.stderr)
            line(min(jobs, len(todo) - k - 1))
    return done, failed


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("plan")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", help="parent of the runs' folders (default: the plan's out)")
    args = p.parse_args()
    if args.jobs < 1:
        p.error("--jobs must be at least 1")
    try:
        out, runs = load_plan(args.plan)
    except PlanError as e:
        sys.exit(f"sweep: {e}")
    out = args.out or out
    if not os.path.isabs(out):
        out = os.path.join(os.getcwd(), out)
    _, failed = sweep(runs, out, args.jobs)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
