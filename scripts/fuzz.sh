#!/usr/bin/env bash
# Runs one libFuzzer target for a while:
#
#   scripts/fuzz.sh TARGET SECONDS [libFuzzer options...]     e.g. scripts/fuzz.sh scene 600
#
# SECONDS = 0 runs every input of the corpus once and stops (a replay).
# TARGET is a name registered in fuzz/CMakeLists.txt (scene, mesh; `penumbra_fuzz_target(<name>
# <harness>)` adds one, see fuzz/README.md). The script configures and builds the `fuzz`
# preset (clang 14, libFuzzer, UBSan + float-cast-overflow, no ASan: fast, for campaigns) if
# needed, or uses the build directory in $FUZZ_BUILD_DIR: CI passes the asan preset's
# build-asan (ASan + UBSan + float-cast-overflow), which has the targets too, and
# `FUZZ_WORK=build-fuzz/fuzz-work/mesh FUZZ_BUILD_DIR=build-asan scripts/fuzz.sh mesh 0`
# replays a campaign's corpus under ASan. The corpus grows in $FUZZ_WORK (default <build>/fuzz-work/TARGET/corpus) and
# starts from the committed seeds (fuzz/seeds/TARGET/), the regression inputs
# (fuzz/regressions/TARGET/) and seeds generated now by fuzz/make-seeds.py (the built-in
# scenes; small pieces of the shared meshes, never committed). Findings (crash-*, leak-*,
# oom-*, timeout-*) are written to <build>/fuzz-work/TARGET/findings/; the script exits
# non-zero when libFuzzer found one. The last line reports the executions run.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ $# -lt 2 ]; then
  echo "usage: scripts/fuzz.sh TARGET SECONDS [libFuzzer options...]" >&2
  exit 2
fi
target=$1
seconds=$2
shift 2
case "$seconds" in (*[!0-9]*|'') echo "fuzz.sh: SECONDS must be a whole number, got '$seconds'" >&2; exit 2 ;; esac

build=${FUZZ_BUILD_DIR:-build-fuzz}
if [ -z "${FUZZ_BUILD_DIR:-}" ]; then
  [ -f "$build/CMakeCache.txt" ] || cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz --target "fuzz_$target"
fi
exe="$build/fuzz/fuzz_$target"
if [ ! -x "$exe" ]; then
  echo "fuzz.sh: no fuzz target '$target' ($exe missing); known: $(ls "$build/fuzz" 2>/dev/null | sed -n 's/^fuzz_//p' | tr '\n' ' ')" >&2
  exit 2
fi

work=${FUZZ_WORK:-$build/fuzz-work/$target}
mkdir -p "$work/corpus" "$work/generated" "$work/findings"
/usr/bin/python3 fuzz/make-seeds.py "$target" "$work/generated" "${PENUMBRA_MESHES:-$(pwd)/../shared/data/meshes}" >&2
dirs=("$work/corpus" "$work/generated")
for d in "fuzz/seeds/$target" "fuzz/regressions/$target"; do [ -d "$d" ] && dirs+=("$d"); done

# detect_leaks: the libraries Penumbra links (TBB, Embree, OpenImageIO) keep process-wide
# singletons that LeakSanitizer would report at every exit; leaks of Penumbra's own code show
# up in the replay test under the asan preset instead.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
log="$work/last-run.log"
set +e
if [ "$seconds" -eq 0 ]; then
  limit=(-runs=0)  # replay: run every input of the corpus once (e.g. a campaign's corpus under ASan)
else
  limit=(-max_total_time="$seconds")
fi
"$exe" "${limit[@]}" -print_final_stats=1 -timeout=30 -rss_limit_mb=4096 -max_len=65536 \
  -artifact_prefix="$work/findings/" "$@" "${dirs[@]}" 2>&1 | tee "$log" | grep -E "^#[0-9]+ +(INITED|DONE|pulse)|ERROR|SUMMARY|Test unit written|stat::" >&2
status=${PIPESTATUS[0]}
set -e
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
echo "fuzz.sh: $target: ${execs:-?} executions in ${seconds} s, exit status $status (log: $log)"
exit "$status"
