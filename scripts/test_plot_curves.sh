#!/bin/sh
# Self-check of scripts/plot_curves.py on synthetic run folders (no ./superl needed):
# the figures exist and are non-trivial PNGs, the table is printed, bad input gives exit 2.
# Usage: scripts/test_plot_curves.sh   (from anywhere; needs /usr/bin/python3 with matplotlib)
#        KEEP=1 scripts/test_plot_curves.sh   keeps the temporary folder to look at the PNGs
set -eu
here=$(cd "$(dirname "$0")" && pwd)
plot="$here/plot_curves.py"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/test_plot_curves.XXXXXX")
if [ -n "${KEEP:-}" ]; then echo "keeping $tmp" >&2; else trap 'rm -rf "$tmp"' EXIT; fi
fail() { echo "FAIL: $*" >&2; exit 1; }

# synthetic runs: gppo learns faster than ppo; seeds differ in length; gppo has genetic.csv
/usr/bin/python3 - "$tmp/runs" <<'EOF'
import math, os, random, sys
root = sys.argv[1]
def make(task, algo, seed, episodes, speed, genetic):
    rng = random.Random(f"{algo}{seed}")
    d = os.path.join(root, f"{task}__{algo}__{seed}__20260101-000000")
    os.makedirs(d)
    with open(os.path.join(d, "config.toml"), "w") as f:
        f.write(f"[run]\n# task\ntask = '{task}'\nalgo = '{algo}'\nseed = {seed}\n"
                f"episodes = {episodes}\n\n[ppo]\nhorizon = 256\n")
    wall, steps, window, cum = 0.0, 0, [], 0
    with open(os.path.join(d, "episodes.csv"), "w") as f, \
         open(os.path.join(d, "genetic.csv") if genetic else os.devnull, "w") as g:
        f.write("episode,env_steps,steps,reward,dense_reward,success,reason,success_rate,"
                "exploration,wall_s\n")
        g.write("episode,generation,mut_p,agent_fitness,best_fitness,winner,updated,"
                "cumulative_updates,transitions_shared,eval_wall_s\n")
        for e in range(1, episodes + 1):
            p = 1.0 - math.exp(-speed * e)
            ok = rng.random() < p
            n = 40 if ok else 100
            steps += n
            wall += 0.01 * n * (1.5 if genetic else 1.0)
            window = (window + [ok])[-100:]
            f.write(f"{e},{steps},{n},{1.0 if ok else -1.0:.6f},{rng.gauss(0, 5):.6f},"
                    f"{int(ok)},{'success' if ok else 'timeout'},"
                    f"{sum(window) / len(window):.4f},0.5,{wall:.3f}\n")
            if genetic and e % 10 == 0:
                up = rng.random() < 0.7
                cum += up
                g.write(f"{e},{e // 10 - 1},0.750,3,{4 if up else 3},{1 if up else 0},"
                        f"{int(up)},{cum},0,0.5\n")
    with open(os.path.join(d, "summary.json"), "w") as f:
        f.write("{}\n")
for s, n in ((1, 400), (2, 380), (3, 400)):
    make("aquatic", "gppo", s, n, 0.02, True)
    make("aquatic", "ppo", s, n, 0.006, False)
EOF

runs="$tmp/runs"
out="$tmp/curves.png"
"$plot" "$runs"/aquatic__* --out "$out" >"$tmp/table.txt" 2>"$tmp/err.txt" ||
  { cat "$tmp/err.txt" >&2; fail "plot_curves.py exited with $?"; }

# PNG signature and a size a blank canvas never has
check_png() {
  [ -f "$1" ] || fail "$1 was not written"
  sig=$(od -An -tx1 -N8 "$1" | tr -d ' \n')
  [ "$sig" = "89504e470d0a1a0a" ] || fail "$1 is not a PNG"
  size=$(wc -c <"$1")
  [ "$size" -gt 30000 ] || fail "$1 is only $size bytes"
}
check_png "$out"
check_png "$tmp/curves_genetic.png"

grep -q '^gppo  *3 ' "$tmp/table.txt" || fail "no gppo row in the table: $(cat "$tmp/table.txt")"
grep -q '^ppo  *3 ' "$tmp/table.txt" || fail "no ppo row in the table"
grep -q 'not reached' "$tmp/table.txt" || fail "ppo should not reach 0.95 in the table"
gppo_ep=$(awk '$1 == "gppo" { print $8 }' "$tmp/table.txt")
[ -n "$gppo_ep" ] && [ "$gppo_ep" -ge 100 ] 2>/dev/null ||
  fail "gppo should reach 0.95 at an episode >= 100, table says '$gppo_ep'"

# episode-only and wall-only variants, custom window and title
"$plot" "$runs"/aquatic__gppo__* --out "$tmp/wall.png" --x wall --window 50 --title "T" \
  >/dev/null 2>&1 || fail "--x wall failed"
check_png "$tmp/wall.png"
"$plot" "$runs"/aquatic__ppo__1__* --out "$tmp/ep.png" --x episode >/dev/null 2>&1 ||
  fail "--x episode on one ppo run failed"
check_png "$tmp/ep.png"
[ ! -e "$tmp/ep_genetic.png" ] || fail "a genetic figure was written for ppo only"

# fallback to the folder name when config.toml is missing
cp -r "$runs/aquatic__ppo__1__20260101-000000" "$tmp/aquatic__ppo__9__x"
rm "$tmp/aquatic__ppo__9__x/config.toml"
"$plot" "$tmp/aquatic__ppo__9__x" --out "$tmp/nocfg.png" >"$tmp/t2.txt" 2>/dev/null ||
  fail "a run without config.toml failed"
grep -q '^ppo ' "$tmp/t2.txt" || fail "algo not taken from the folder name"

# bad input: not a run folder, empty CSV -> one message naming it, exit 2
mkdir "$tmp/notarun"
set +e
"$plot" "$tmp/notarun" --out "$tmp/x.png" >/dev/null 2>"$tmp/e1.txt"; rc=$?
set -e
[ "$rc" = 2 ] || fail "not-a-run folder: exit $rc, expected 2"
grep -q "notarun.*episodes.csv" "$tmp/e1.txt" || fail "message does not name the folder: $(cat "$tmp/e1.txt")"
[ "$(wc -l <"$tmp/e1.txt")" = 1 ] || fail "more than one line of error: $(cat "$tmp/e1.txt")"
[ ! -e "$tmp/x.png" ] || fail "a figure was written for bad input"

mkdir "$tmp/aquatic__ppo__5__empty"
head -1 "$runs/aquatic__ppo__1__20260101-000000/episodes.csv" >"$tmp/aquatic__ppo__5__empty/episodes.csv"
set +e
"$plot" "$tmp/aquatic__ppo__5__empty" --out "$tmp/x.png" >/dev/null 2>"$tmp/e2.txt"; rc=$?
set -e
[ "$rc" = 2 ] || fail "empty episodes.csv: exit $rc, expected 2"
grep -q "episodes.csv: empty CSV" "$tmp/e2.txt" || fail "empty CSV message: $(cat "$tmp/e2.txt")"

: >"$tmp/aquatic__ppo__5__empty/episodes.csv"
set +e
"$plot" "$tmp/aquatic__ppo__5__empty" --out "$tmp/x.png" >/dev/null 2>"$tmp/e3.txt"; rc=$?
set -e
[ "$rc" = 2 ] || fail "zero-byte episodes.csv: exit $rc, expected 2"
grep -q "empty CSV" "$tmp/e3.txt" || fail "zero-byte CSV message: $(cat "$tmp/e3.txt")"

echo "ok: plot_curves.py (figures, table, --x, fallbacks, errors)"
