#!/usr/bin/env bash
# Runs superl on every bad input of tests/bad_inputs.tsv (its header says the format) and checks,
# for each: the exit code, that stderr holds the expected fragment, no crash, sanitizer report,
# "terminate called" or internal error, and for a failing command one "superl: " line (a few
# lines at most) and no file or folder (an empty one too) made, changed or removed anywhere under
# the scratch folder or the scene folder.
#
#   scripts/check_bad_inputs.sh [-v] [-b BINARY] [-c CORPUS] [NAME_SUBSTRING]
#
# -v shows superl's message for passing cases too.
# BINARY defaults to $SUPERL_BIN or ./superl (e.g. build-asan/superl: the corpus under ASan).
# Prints PASS/FAIL per case and a total; exits 1 when any case fails.
set -uo pipefail
cd "$(dirname "$0")/.."
repo=$PWD

bin=${SUPERL_BIN:-./superl}
corpus=tests/bad_inputs.tsv
verbose=0
while getopts "vb:c:" opt; do
  case $opt in
    v) verbose=1 ;;
    b) bin=$OPTARG ;;
    c) corpus=$OPTARG ;;
    *) echo "usage: $0 [-v] [-b BINARY] [-c CORPUS] [NAME_SUBSTRING]" >&2; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
only=${1:-}
case $bin in /*) ;; *) bin=$repo/$bin ;; esac
[ -x "$bin" ] || { echo "check_bad_inputs: no executable $bin (make superl)" >&2; exit 2; }
export SUPERL_MODEL_DIR=${SUPERL_MODEL_DIR:-$repo/model}
# for a sanitized binary: the known leaks of OSMesa (tools/lsan.supp) are not reports
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$repo/tools/lsan.supp:print_suppressions=0}
timeout_s=${BAD_INPUT_TIMEOUT:-120}

root=$(mktemp -d "${TMPDIR:-/tmp}/superl_bad_inputs_XXXXXX")
trap 'rm -rf "$root"' EXIT
io=$root/io
mkdir -p "$io" "$root/cases"

# the finished runs the checkpoint and run-folder cases start from
good_run() {
  local out
  out=$(cd "$root" && "$bin" --task "$1" --algo "$2" --episodes 2 --quiet --no-lcm --out "$root/good" "${@:3}") ||
    { echo "check_bad_inputs: cannot make a $1/$2 run" >&2; exit 2; }
  sed -n 's/^run: //p' <<<"$out"
}
aquatic=$(good_run aquatic gppo) || exit 2
indoor=$(good_run indoor rainbow) || exit 2
aquatic16=$(good_run aquatic gppo --set ppo.actor_hidden=16) || exit 2

subst() {
  local s=$1
  s=${s//\{file\}/$file}
  s=${s//\{tmp\}/$tmp}
  s=${s//\{aquatic16\}/$aquatic16}
  s=${s//\{aquatic\}/$aquatic}
  s=${s//\{indoor\}/$indoor}
  s=${s//\{model\}/$SUPERL_MODEL_DIR}
  printf '%s' "$s"
}

size_of() { stat -c %s "$1"; }
byte_at() { od -An -v -tu1 -j "$2" -N1 "$1" | tr -d ' '; }
u32_at() { od -An -v -tu4 -j "$2" -N4 "$1" | tr -d ' '; }
# writes the unsigned value $3 as $4 little-endian bytes at offset $2 of file $1
put_le() {
  local f=$1 off=$2 v=$3 n=$4 i esc=""
  for ((i = 0; i < n; ++i)); do esc+=$(printf '\\x%02x' $(((v >> (8 * i)) & 255))); done
  printf '%b' "$esc" | dd of="$f" bs=1 seek="$off" conv=notrunc status=none
}
# a v1 checkpoint: the offsets of its checksum and of its payload
v2_offsets() {
  # a format-2 checkpoint: magic, version, task, algo, layer count, sizes, activations, episode,
  # payload size, checksum; the payload's first section is the policy (tag, u64 size, floats)
  local f=$1 l1 l2 n
  l1=$(u32_at "$f" 12)
  l2=$(u32_at "$f" $((16 + l1)))
  n=$(u32_at "$f" $((20 + l1 + l2)))
  checksum_at=$((24 + l1 + l2 + 4 * n + 4 * (n - 1) + 16))
  payload_at=$((checksum_at + 8))
  params_at=$((payload_at + 12))
}
# a format-4 checkpoint: the offset of its head section's content (after the policy floats and
# the HEAD tag and size): nparams from the header's layer sizes
head_offset() {
  local f=$1 l1 l2 n i a b np=0
  v2_offsets "$f"
  l1=$(u32_at "$f" 12)
  l2=$(u32_at "$f" $((16 + l1)))
  n=$(u32_at "$f" $((20 + l1 + l2)))
  for ((i = 0; i + 1 < n; ++i)); do
    a=$(u32_at "$f" $((24 + l1 + l2 + 4 * i)))
    b=$(u32_at "$f" $((28 + l1 + l2 + 4 * i)))
    np=$((np + a * b + b))
  done
  head_at=$((params_at + 4 * np + 12))
}
# 64-bit FNV-1a of file $1 from offset $2, $3 bytes (-1: to the end), starting from hash $4
# (default the FNV offset basis); bash arithmetic wraps at 64 bits
fnv1a64() {
  local h=${4:--3750763034362895579} b count=()  # 0xcbf29ce484222325
  (($3 >= 0)) && count=(-N "$3")
  for b in $(od -An -v -tu1 -j "$2" "${count[@]}" "$1"); do h=$(((h ^ b) * 1099511628211)); done
  printf '%s' "$h"
}
sed_escape() { printf '%s' "$1" | sed -e 's/[]\/$*.^&[]/\\&/g'; }

# applies one fixture step; fails loudly when the step cannot be done
step() {
  local op=${1%% *} arg=""
  [[ $1 == *" "* ]] && arg=${1#* }
  case $op in
    write)
      file=$tmp/case.${arg%% *}
      printf '%b' "${arg#* }" >"$file"
      target=$file ;;
    copy)
      local src
      src=$(subst "$arg")
      if [ -d "$src" ]; then file=$tmp/case; cp -r "$src" "$file"
      else file=$tmp/case.${src##*.}; cp "$src" "$file"; fi
      target=$file ;;
    edit) target=$file/$arg ;;
    replace)
      local old=${arg%% => *} new=${arg#* => }
      LC_ALL=C grep -aqF -- "$old" "$target" || { echo "fixture: '$old' not in $target"; return 1; }
      LC_ALL=C sed -i "0,/$(sed_escape "$old")/s//$(sed_escape "$new")/" "$target" ;;
    truncate)
      local n=$arg
      ((n < 0)) && n=$(($(size_of "$target") + n))
      truncate -s "$n" "$target" ;;
    flip)
      local off=$arg
      ((off < 0)) && off=$(($(size_of "$target") + off))
      put_le "$target" "$off" $(($(byte_at "$target" "$off") ^ 1)) 1 ;;
    u32) put_le "$target" "${arg%% *}" "${arg#* }" 4 ;;
    append) printf '%b' "$arg" >>"$target" ;;
    remove) rm -f "$target" ;;
    param)
      v2_offsets "$target"
      put_le "$target" $((params_at + 4 * ${arg%% *})) $((16#${arg#* })) 4 ;;
    head)
      head_offset "$target"
      put_le "$target" $((head_at + 4 * ${arg%% *})) "${arg#* }" 4 ;;
    rechecksum)
      # the checksum covers the header up to itself, then the payload
      v2_offsets "$target"
      put_le "$target" "$checksum_at" \
        "$(fnv1a64 "$target" "$payload_at" -1 "$(fnv1a64 "$target" 0 "$checksum_at")")" 8 ;;
    *) echo "fixture: unknown step '$op'"; return 1 ;;
  esac
}

fixture() {
  local rest=$1 s
  file=""
  target=""
  [ "$rest" = "-" ] && return 0
  while [ -n "$rest" ]; do
    s=${rest%% ; *}
    if [ "$s" = "$rest" ]; then rest=""; else rest=${rest#* ; }; fi
    step "$s" || return 1
  done
}

# everything under the scratch folder and the scene folder: each folder (an empty one too) by
# its path, each file with its size and time (a folder's own time is left out: its entries say
# what changed). A failing command makes, changes or removes none of them.
snapshot() {
  find "$root/good" "$root/cases" "$SUPERL_MODEL_DIR" \( -type d -printf 'folder %p/\n' \) -o \
    -printf 'file %p %s %T@\n' | sort
}

forbidden='AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|runtime error:|terminate called|Segmentation fault|core dumped|internal error|what\(\)|Aborted'

pass=0 fail=0 n=0
while IFS=$'\t' read -r name want fragment fix args; do
  [[ -z $name || $name == \#* ]] && continue
  [[ -n $only && $name != *"$only"* ]] && continue
  n=$((n + 1))
  tmp=$root/cases/$n
  mkdir -p "$tmp"
  why=""
  err=""
  ms=0
  if ! fixture "$fix" >"$io/fixture" 2>&1; then
    why="fixture: $(head -c 300 "$io/fixture")"
  else
    expect=$(subst "$fragment")
    read -r -a argv <<<"$(subst "$args")"
    before=$(snapshot)
    t0=$(date +%s%N)
    (cd "$tmp" && timeout "$timeout_s" "$bin" "${argv[@]}" >"$io/stdout" 2>"$io/stderr" </dev/null)
    rc=$?
    ms=$((($(date +%s%N) - t0) / 1000000))
    after=$(snapshot)
    err=$(<"$io/stderr")
    if [ "$rc" = 124 ]; then why="timed out after ${timeout_s}s"
    elif [ "$rc" != "$want" ]; then why="exit $rc, expected $want"
    elif [ "$want" = 0 ] && ! grep -qF -- "$expect" "$io/stdout" "$io/stderr"; then
      why="output lacks '$expect'"
    elif [ "$want" != 0 ] && ! grep -qF -- "$expect" "$io/stderr"; then why="stderr lacks '$expect'"
    elif grep -qE -- "$forbidden" "$io/stderr"; then why="crash or sanitizer text"
    elif [ "$want" != 0 ] && [ "$(grep -c '^superl: ' "$io/stderr")" != 1 ]; then
      why="not one 'superl: ' line"
    elif [ "$want" != 0 ] && [ "$(wc -l <"$io/stderr")" -gt 4 ]; then why="more than 4 lines"
    elif [ "$want" != 0 ] && [ "$before" != "$after" ]; then
      why="files or folders made, changed or removed: $(diff <(echo "$before") <(echo "$after") | grep '^[<>]' |
        head -3 | tr '\n' ' ')"
    fi
  fi
  if [ -z "$why" ]; then
    pass=$((pass + 1))
    echo "PASS $name (${ms} ms)"
    [ "$verbose" = 1 ] && grep -m1 '^superl: ' <<<"$err" | sed 's/^/    | /'
  else
    fail=$((fail + 1))
    echo "FAIL $name: $why"
    [ -n "${err:-}" ] && sed 's/^/    | /' <<<"$err" | head -6
  fi
done <"$corpus"

echo "bad inputs: $pass passed, $fail failed, $n cases ($corpus)"
[ "$n" -gt 0 ] && [ "$fail" = 0 ]
