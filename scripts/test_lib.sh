# The shared start of the scripts' self-checks (scripts/test_sweep.sh, scripts/test_mpi.sh),
# sourced with `name` (the check's name) and `here` (the scripts folder) set: `root`, the
# binary under test in `bin` and $SUPERL_BIN ($SUPERL_BIN, else the repository's ./superl,
# made absolute), `fail MESSAGE`, and `tmp`, a fresh folder removed on exit unless KEEP is set.
root=$(dirname "$here")
bin=${SUPERL_BIN:-$root/superl}
case $bin in /*) ;; *) bin=$PWD/$bin ;; esac
[ -x "$bin" ] || { echo "FAIL: no binary $bin (make superl, or SUPERL_BIN)" >&2; exit 1; }
export SUPERL_BIN="$bin"
fail() { echo "FAIL: $*" >&2; exit 1; }
tmp=$(mktemp -d "${TMPDIR:-/tmp}/$name.XXXXXX")
if [ -n "${KEEP:-}" ]; then echo "keeping $tmp" >&2; else trap 'rm -rf "$tmp"' EXIT; fi
