#!/usr/bin/env bash
# Side-by-side training runs on the same seeds and episode budgets, then the curves and the
# time-to-threshold table. A benchmark, not a test: it takes a while.
#
#   scripts/compare.sh aquatic "ppo gppo" "1 2 3" [episodes] [out]
#   scripts/compare.sh indoor "rainbow grainbow sgrainbow" "1 2 3" [episodes] [out]
#
# Runs one training at a time (each uses all cores for its genetic evaluation).
set -euo pipefail
cd "$(dirname "$0")/.."
task=${1:?task}
algos=${2:?algos}
seeds=${3:-"1 2 3"}
episodes=${4:-}
out=${5:-runs/compare-$task}
make --no-print-directory superl >/dev/null
mkdir -p "$out"
folders=()
for algo in $algos; do
  for seed in $seeds; do
    args=(--task "$task" --algo "$algo" --seed "$seed" --out "$out" --no-lcm --quiet)
    [ -n "$episodes" ] && args+=(--episodes "$episodes")
    folder=$(./superl "${args[@]}" | sed -n 's/^run: //p')
    folders+=("$folder")
    printf '%-10s seed %-3s %s\n' "$algo" "$seed" "$(tr -d '\n ' < "$folder/summary.json")" >&2
  done
done
scripts/plot_curves.py "${folders[@]}" --out "$out/curves.png"
echo "curves: $out/curves.png"
