#!/usr/bin/python3
"""Learning curves of superl run folders, in the form of the Supe-RL paper's Figures 2 and 3.

Usage:
  scripts/plot_curves.py RUN_DIR [RUN_DIR ...] --out curves.png
                         [--x episode|wall|both] [--window 100] [--title T] [--threshold P]

Each RUN_DIR is a folder written by `./superl train` (config.toml, episodes.csv,
genetic.csv for genetic algorithms, summary.json). Runs are grouped by algorithm
(config.toml [run] algo, else the folder name task__algo__seed__time); each group is drawn
as the mean over its seeds with a +-1 std band, one fixed colour per algorithm.

Outputs:
  --out FILE            success rate and reward (running means over the last --window
                        episodes); one row versus episode, one row versus wall time
                        (--x both, the default), or only one of them (--x episode|wall);
                        the reward alone for tasks without a goal (locomotion).
                        Versus episode, seeds of different lengths are cut to the common range;
                        versus wall time, each seed is sampled on a common time grid (the value
                        of the last episode finished by then) up to the longest seed's duration,
                        a seed that finished earlier holding its final value.
                        A run that reports a champion (ERL, PDERL, CEM-TD3, the GA) is drawn, tabled
                        and judged by its champion's window over the last 100 test episodes
                        (genetic.csv's champion_* columns, summary.json's "champion").
  FILE_genetic.png      (next to --out, only if some run has a genetic.csv with rows)
                        Figure 3: cumulative successful genetic updates versus cumulative
                        genetic evaluations, mean +- std over seeds.
  stdout                a table per algorithm: seeds, final success rate (last 100 episodes,
                        mean+-std over seeds), episodes and wall seconds to reach the paper's
                        threshold (median over seeds; the rule of summary.json: the first
                        episode with a full 100-episode window at or above the threshold), the
                        median wall seconds, and the median share of wall time the genetic
                        evaluations took (from genetic.csv's eval_wall_s).

Exit status: 0 on success, 2 on bad input (a folder that is not a run, no usable runs).
Needs Debian's python3-matplotlib and python3-numpy (hence /usr/bin/python3).
"""

import argparse
import csv
import math
import os
import sys
import zlib

try:
    import tomllib
except ImportError:  # Python < 3.11: the folder name still gives task and algo
    tomllib = None

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

# one fixed colour per known algorithm, so a figure never swaps them between invocations
ALGO_COLOURS = {
    "ppo": "#1f77b4",  # blue
    "gppo": "#d62728",  # red
    "rainbow": "#2ca02c",  # green
    "grainbow": "#ff7f0e",  # orange
    "sgrainbow": "#9467bd",  # purple
    "ga": "#7f7f7f",  # grey
    # the evolutionary baselines, one colour per family whatever its learner
    "erl": "#8c564b", "erl-ppo": "#8c564b", "erl-rainbow": "#8c564b",  # brown
    "pderl": "#e377c2", "pderl-ppo": "#e377c2", "pderl-rainbow": "#e377c2",  # pink
    "cem-td3": "#bcbd22",  # olive
    # the off-policy learners and Supe-RL over them
    "td3": "#17becf", "gtd3": "#393b79", "sac": "#637939", "gsac": "#8c6d31",
    "ddpg": "#843c39", "gddpg": "#7b4173",
}
ALGO_ORDER = ["ga", "ppo", "gppo", "rainbow", "grainbow", "sgrainbow", "erl-ppo", "erl-rainbow",
              "pderl-ppo", "pderl-rainbow", "cem-td3", "erl", "pderl", "ddpg", "gddpg", "td3",
              "gtd3", "sac", "gsac"]
FALLBACK_COLOURS = ["#8c564b", "#e377c2", "#bcbd22", "#17becf", "#393b79", "#637939",
                    "#8c6d31", "#843c39", "#7b4173", "#3182bd"]
# the paper's success-rate levels (trainer.cc uses the same ones)
TASK_THRESHOLDS = {"aquatic": 0.95, "indoor": 0.90}
TASK_STYLES = ["-", "--", ":", "-."]
RATE_WINDOW = 100  # the success_rate column and the paper's thresholds use 100 episodes

EPISODE_COLUMNS = ["episode", "reward", "success", "wall_s"]
GENETIC_COLUMNS = ["episode", "generation", "cumulative_updates"]
# the run's window over a reported champion's test episodes (ERL, PDERL, CEM-TD3, the GA)
CHAMPION_COLUMNS = ["champion_tests", "champion_success_rate", "champion_return"]


class InputError(Exception):
    """Bad input: the message names the thing and the reason; exit 2."""


def algo_colour(algo):
    if algo in ALGO_COLOURS:
        return ALGO_COLOURS[algo]
    # stable across invocations (unlike hash()): a crc of the name picks the colour
    return FALLBACK_COLOURS[zlib.crc32(algo.encode()) % len(FALLBACK_COLOURS)]


def algo_rank(algo):
    return (ALGO_ORDER.index(algo) if algo in ALGO_ORDER else len(ALGO_ORDER), algo)


def read_csv(path, required, what):
    """Rows of a CSV as a dict of float columns. A truncated last line (a run still being
    written) is dropped with a warning; any other bad row is an error."""
    try:
        with open(path, newline="") as f:
            lines = list(csv.reader(f))
    except OSError as e:
        raise InputError(f"{path}: cannot read {what}: {e.strerror}")
    if not lines or not any(cell.strip() for cell in lines[0]):
        raise InputError(f"{path}: empty CSV (no header)")
    header = [h.strip() for h in lines[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path}: not a superl {what}: missing column(s) {', '.join(missing)}")
    rows = [r for r in lines[1:] if any(cell.strip() for cell in r)]
    if rows and len(rows[-1]) != len(header):
        print(f"warning: {path}: ignoring a truncated last line (run still in progress?)",
              file=sys.stderr)
        rows = rows[:-1]
    cols = {name: [] for name in header}
    for lineno, r in enumerate(rows, start=2):
        if len(r) != len(header):
            raise InputError(f"{path}: line {lineno}: {len(r)} fields, the header has "
                             f"{len(header)}")
        for name, cell in zip(header, r):
            cols[name].append(cell)
    out = {}
    for name in header:
        try:
            out[name] = np.array([float(v) for v in cols[name]], dtype=float)
        except ValueError:
            out[name] = np.array(cols[name], dtype=object)  # e.g. the `reason` column
    out["_rows"] = len(rows)
    return out


def parse_folder_name(folder):
    """task__algo__seed__time -> (task, algo, seed), or Nones."""
    parts = os.path.basename(os.path.normpath(folder)).split("__")
    if len(parts) >= 3:
        return parts[0], parts[1], parts[2]
    return None, None, None


def load_run(folder):
    if not os.path.isdir(folder):
        raise InputError(f"{folder}: not a run folder (no such directory)")
    episodes_path = os.path.join(folder, "episodes.csv")
    if not os.path.isfile(episodes_path):
        raise InputError(f"{folder}: not a run folder (no episodes.csv)")

    task, algo, seed = parse_folder_name(folder)
    config_path = os.path.join(folder, "config.toml")
    if tomllib is not None and os.path.isfile(config_path):
        try:
            with open(config_path, "rb") as f:
                run = tomllib.load(f).get("run", {})
            task = run.get("task") or task
            algo = run.get("algo") or algo
            seed = run.get("seed", seed)
        except (OSError, tomllib.TOMLDecodeError) as e:
            print(f"warning: {config_path}: unreadable ({e}); using the folder name",
                  file=sys.stderr)
    if not algo:
        raise InputError(f"{folder}: no algorithm: config.toml has no [run] algo and the "
                         f"folder name is not task__algo__seed__time")

    ep = read_csv(episodes_path, EPISODE_COLUMNS, "episodes.csv")
    if ep["_rows"] == 0:
        raise InputError(f"{episodes_path}: empty CSV (header only, no episodes)")

    genetic = champion = rows = None
    genetic_path = os.path.join(folder, "genetic.csv")
    if os.path.isfile(genetic_path):
        try:
            g = read_csv(genetic_path, ["episode"], "genetic.csv")
            rows = g if g["_rows"] > 0 else None
            if g["_rows"] == 0:
                print(f"warning: {genetic_path}: empty CSV (no genetic evaluations yet)",
                      file=sys.stderr)
            elif all(c in g for c in GENETIC_COLUMNS):
                genetic = g
            if g["_rows"] > 0 and all(c in g for c in CHAMPION_COLUMNS):
                champion = g
        except InputError as e:
            print(f"warning: {e}; no genetic curve for this run", file=sys.stderr)

    return {"folder": folder, "task": task or "?", "algo": str(algo), "seed": seed,
            "ep": ep, "genetic": genetic, "champion": champion,
            "genetic_rows": rows}


def run_curves(run, window):
    """(success, reward, full) per training episode: what the run reports. For most runs the
    running means of the training episodes over `window` and whether `window` episodes are in
    it; for a run that reports a champion (ERL, PDERL, CEM-TD3, the GA: genetic.csv's champion_*
    columns) the champion's window over its last 100 test episodes as of the last generation
    by each episode (0 before the first), full once 100 tests are in it."""
    ep = run["ep"]
    c = run["champion"]
    if c is None:
        full = np.arange(1, len(ep["episode"]) + 1) >= RATE_WINDOW
        return running_mean(ep["success"], window), running_mean(ep["reward"], window), full
    i = np.searchsorted(c["episode"], ep["episode"], side="right") - 1
    seen = i >= 0
    j = np.clip(i, 0, None)
    success = np.where(seen, c["champion_success_rate"][j], 0.0)
    reward = np.where(seen, c["champion_return"][j], np.nan)
    if seen.any():  # before the first generation: its first value
        reward = np.where(seen, reward, reward[np.argmax(seen)])
    full = seen & (c["champion_tests"][j] >= RATE_WINDOW)
    return success, reward, full


def running_mean(x, window):
    """Mean of the last `window` values at each index (fewer at the start)."""
    c = np.concatenate([[0.0], np.cumsum(x, dtype=float)])
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def at_times(grid, wall, curve):
    """A seed's curve on a common time grid: the value of the last episode finished by each
    time (a step function, so the time a genetic evaluation takes shows as a flat stretch,
    not as a slope; before the first episode ends, the first episode's value)."""
    idx = np.searchsorted(wall, grid, side="right") - 1
    return curve[np.clip(idx, 0, len(curve) - 1)]


def threshold_crossing(run, threshold):
    """(episode, wall_s) of the first full 100-episode window at or above threshold."""
    ep = run["ep"]
    rate, _, full = run_curves(run, RATE_WINDOW)
    hit = np.nonzero(full & (rate >= threshold - 1e-12))[0]
    if len(hit) == 0:
        return None, None
    i = hit[0]
    return int(ep["episode"][i]), float(ep["wall_s"][i])


def mean_std(stack):
    stack = np.asarray(stack, dtype=float)
    return stack.mean(axis=0), stack.std(axis=0)


def draw_band(ax, x, curves, colour, style, label, clip=None):
    m, s = mean_std(curves)
    ax.plot(x, m, color=colour, linestyle=style, linewidth=1.8, label=label)
    if len(curves) > 1:
        lo, hi = m - s, m + s
        if clip is not None:  # a rate's band stays in [0, 1]
            lo, hi = np.clip(lo, *clip), np.clip(hi, *clip)
        ax.fill_between(x, lo, hi, color=colour, alpha=0.2, linewidth=0)


def seeds_label(name, n):
    return f"{name} ({n} seed{'s' if n != 1 else ''})"


def group_runs(runs):
    tasks = sorted({r["task"] for r in runs})
    groups = {}
    for r in runs:
        groups.setdefault((r["task"], r["algo"]), []).append(r)
    order = sorted(groups, key=lambda k: (algo_rank(k[1]), k[0]))
    multi_task = len(tasks) > 1

    def name(key):
        return f"{key[0]}/{key[1]}" if multi_task else key[1]

    def style(key):
        return TASK_STYLES[tasks.index(key[0]) % len(TASK_STYLES)] if multi_task else "-"

    return tasks, [(k, name(k), style(k), groups[k]) for k in order]


def plot_curves(runs, args):
    tasks, groups = group_runs(runs)
    threshold = args.threshold
    if threshold is None and len(tasks) == 1:
        threshold = TASK_THRESHOLDS.get(tasks[0])

    rows = {"both": ["episode", "wall"], "episode": ["episode"], "wall": ["wall"]}[args.x]
    # a task without a goal (locomotion) has no success rate: its figure is the reward alone
    success = has_success(tasks)
    fig, axes = plt.subplots(len(rows), 2 if success else 1,
                             figsize=(13 if success else 8, 4.4 * len(rows)), squeeze=False)

    # the longest plotted time: each group is drawn up to its longest seed's duration, a seed
    # that finished earlier holding its last value
    max_wall = max(max(float(r["ep"]["wall_s"][-1]) for r in members)
                   for _, _, _, members in groups)
    wall_minutes = max_wall > 600
    wall_unit = "min" if wall_minutes else "s"
    wall_scale = 60.0 if wall_minutes else 1.0

    notes = []
    for row, xkind in enumerate(rows):
        ax_s, ax_r = axes[row] if success else (None, axes[row][0])
        for key, name, style, members in groups:
            colour = algo_colour(key[1])
            label = seeds_label(name, len(members))
            both = [run_curves(r, args.window) for r in members]
            sr = [b[0] for b in both]
            rw = [b[1] for b in both]
            if xkind == "episode":
                n = min(len(c) for c in sr)
                if n < max(len(c) for c in sr):
                    notes.append(f"{name}: seeds have {min(len(c) for c in sr)}.."
                                 f"{max(len(c) for c in sr)} episodes; curves cut to the "
                                 f"common {n}")
                x = np.arange(1, n + 1)
                if ax_s:
                    draw_band(ax_s, x, [c[:n] for c in sr], colour, style, label, clip=(0, 1))
                draw_band(ax_r, x, [c[:n] for c in rw], colour, style, label)
            else:
                walls = [r["ep"]["wall_s"] for r in members]
                t_end = max(float(w[-1]) for w in walls)
                grid = np.linspace(0.0, t_end, 1000)
                if ax_s:
                    draw_band(ax_s, grid / wall_scale,
                              [at_times(grid, w, c) for w, c in zip(walls, sr)], colour, style,
                              label, clip=(0, 1))
                draw_band(ax_r, grid / wall_scale,
                          [at_times(grid, w, c) for w, c in zip(walls, rw)], colour, style,
                          label)
        xlabel = "episode" if xkind == "episode" else f"wall time ({wall_unit})"
        against = "episode" if xkind == "episode" else "wall time"
        if ax_s:
            ax_s.set_title(f"Average success rate vs {against}")
            ax_s.set_ylabel(f"success rate (last {args.window} episodes)")
            ax_s.set_ylim(-0.02, 1.02)
        ax_r.set_title(f"Average total reward vs {against}")
        ax_r.set_ylabel(f"episode reward (mean of last {args.window})")
        for ax in (ax_s, ax_r) if ax_s else (ax_r,):
            ax.set_xlabel(xlabel)
            ax.set_xlim(left=0)
            ax.grid(True, alpha=0.3)
        if threshold is not None and ax_s:
            ax_s.axhline(threshold, color="black", linestyle="--", linewidth=1.0, alpha=0.7,
                         label=f"threshold {threshold:.2f}")

    # one legend for the whole figure, below the panels, so it never hides a curve
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), fontsize=10,
               frameon=False)
    title = args.title or default_title(tasks, args.window)
    fig.suptitle(title, fontsize=13)
    bottom = 0.09 if len(rows) == 1 else 0.05
    fig.tight_layout(rect=(0, bottom, 1, 0.97))
    save(fig, args.out)
    for n in dict.fromkeys(notes):
        print(f"note: {n}", file=sys.stderr)


def has_success(tasks):
    """Whether any of the tasks has a goal and a success rate (the navigation tasks)."""
    return any(t in TASK_THRESHOLDS for t in tasks)


def kind(tasks):
    return " navigation" if has_success(tasks) else ""


def default_title(tasks, window):
    return (f"{', '.join(tasks)}{kind(tasks)}: mean ± std over seeds, smoothed over {window} "
            "episodes")


def plot_genetic(runs, args, out):
    tasks, groups = group_runs(runs)
    fig, ax = plt.subplots(figsize=(7, 5))
    drawn = False
    top = 0.0
    for key, name, style, members in groups:
        with_g = [r for r in members if r["genetic"] is not None]
        if not with_g:
            continue
        ups = [r["genetic"]["cumulative_updates"] for r in with_g]
        n = min(len(u) for u in ups)
        x = np.arange(0, n + 1)  # start at (0 evaluations, 0 updates)
        curves = [np.concatenate([[0.0], u[:n]]) for u in ups]
        draw_band(ax, x, curves, algo_colour(key[1]), style, seeds_label(name, len(with_g)))
        m, sd = mean_std(curves)
        top = max(top, float(np.max(m + sd)))
        drawn = True
    if not drawn:
        plt.close(fig)
        return False
    lim = ax.get_xlim()[1]
    # slope reference; the y range follows the data, so a steep line leaves at the top
    ax.plot([0, lim], [0, lim], color="grey", linestyle=":", linewidth=1.0,
            label="every evaluation succeeds")
    ax.set_xlim(0, lim)
    ax.set_ylim(0, max(1.0, top * 1.1))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("cumulative genetic evaluations")
    ax.set_ylabel("cumulative successful genetic updates")
    ax.set_title(args.title + " — genetic updates" if args.title
                 else f"{', '.join(tasks)}{kind(tasks)}: cumulative genetic updates "
                      "(mean ± std over seeds)", fontsize=11)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=9, framealpha=0.85)
    fig.tight_layout()
    save(fig, out)
    return True


def save(fig, out):
    try:
        fig.savefig(out, dpi=110)
    except OSError as e:
        raise InputError(f"{out}: cannot write the figure: {e.strerror}")
    finally:
        plt.close(fig)
    print(f"wrote {out}", file=sys.stderr)


def fmt_median(values, fmt):
    """Median over seeds where not reaching counts as infinitely late."""
    reached = [v for v in values if v is not None]
    if not values:
        return "-"
    med = float(np.median([v if v is not None else math.inf for v in values]))
    if math.isinf(med):
        if not reached:
            return f"not reached (0/{len(values)})"
        return f"not reached ({len(reached)}/{len(values)}; fastest " + \
            fmt.format(min(reached)) + ")"
    tail = "" if len(reached) == len(values) else f" ({len(reached)}/{len(values)})"
    return fmt.format(med) + tail


def print_table(runs, args):
    tasks, groups = group_runs(runs)
    header = ["algorithm", "seeds", "episodes", "final success (last 100)", "threshold",
              "episodes to threshold", "wall s to threshold", "wall s", "genetic eval share"]
    table = []
    for key, name, style, members in groups:
        thr = args.threshold if args.threshold is not None else TASK_THRESHOLDS.get(key[0])
        finals = [float(run_curves(r, RATE_WINDOW)[0][-1]) for r in members]
        m, s = float(np.mean(finals)), float(np.std(finals))
        lengths = [r["ep"]["_rows"] for r in members]
        length = str(lengths[0]) if min(lengths) == max(lengths) else \
            f"{min(lengths)}-{max(lengths)}"
        if thr is None:
            ep_col = wall_col = "no threshold"
            thr_col = "-"
        else:
            crossings = [threshold_crossing(r, thr) for r in members]
            ep_col = fmt_median([c[0] for c in crossings], "{:.0f}")
            wall_col = fmt_median([c[1] for c in crossings], "{:.1f}")
            thr_col = f"{thr:.2f}"
        walls = [float(r["ep"]["wall_s"][-1]) for r in members]
        # the genetic evaluations' share of each run's wall time (genetic.csv's eval_wall_s)
        shares = [float(np.sum(r["genetic_rows"]["eval_wall_s"])) / w
                  for r, w in zip(members, walls)
                  if r["genetic_rows"] is not None and "eval_wall_s" in r["genetic_rows"]
                  and w > 0]
        share_col = f"{100 * float(np.median(shares)):.0f}% (median)" if shares else "-"
        table.append([name, str(len(members)), length, f"{m:.3f} ± {s:.3f}", thr_col, ep_col,
                      wall_col, f"{float(np.median(walls)):.0f} (median)", share_col])
    widths = [max(len(row[i]) for row in table + [header]) for i in range(len(header))]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip()
    print(line)
    print("-" * len(line))
    for row in table:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())


def main(argv):
    p = argparse.ArgumentParser(
        description="Learning curves (paper Figures 2 and 3) of superl run folders.")
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run folders of ./superl train")
    p.add_argument("--out", required=True, help="PNG of the success/reward curves; the "
                   "genetic-updates figure goes to <out stem>_genetic.png")
    p.add_argument("--x", choices=["episode", "wall", "both"], default="both",
                   help="x axis of the curves: one row per choice (default: both rows)")
    p.add_argument("--window", type=int, default=100,
                   help="running-mean window in episodes (default 100)")
    p.add_argument("--title", default=None, help="figure title")
    p.add_argument("--threshold", type=float, default=None,
                   help="success-rate threshold (default: the paper's 0.95 aquatic, "
                        "0.90 indoor)")
    args = p.parse_args(argv)
    if args.window < 1:
        p.error(f"--window must be >= 1, got {args.window}")
    if args.threshold is not None and not 0.0 <= args.threshold <= 1.0:
        p.error(f"--threshold must be in [0, 1], got {args.threshold}")

    try:
        runs = [load_run(folder) for folder in args.runs]
        print_table(runs, args)
        plot_curves(runs, args)
        stem, _ = os.path.splitext(args.out)
        genetic_out = stem + "_genetic.png"
        if plot_genetic(runs, args, genetic_out):
            pass
        elif os.path.exists(genetic_out):
            print(f"note: no genetic.csv in these runs; {genetic_out} left as it was",
                  file=sys.stderr)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
