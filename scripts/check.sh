#!/usr/bin/env bash
# Everything CI checks, in the three build configurations of CMakePresets.json:
#
#   release  GCC Release build: the whole test suite (benchmarks are built, not run)
#   asan     clang 14, ASan + UBSan + float-cast-overflow: the whole test suite again
#   fuzz     each libFuzzer target for $FUZZ_RUNS inputs (default 1500; seed $FUZZ_SEED, default 1),
#            at most $FUZZ_SECONDS (default 60) s, from the asan build
#
# The README's test command is `./scripts/install-deps.sh && ./scripts/check.sh`, which
# .ci/run runs verbatim in a fresh clone. `scripts/check.sh release` (or asan, fuzz, in any
# combination) runs only those stages. Each stage prints its wall time; the script stops at
# the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."

stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(release asan fuzz)
fuzz_seconds=${FUZZ_SECONDS:-60}

timed() {
  local name=$1
  shift
  local t0=$SECONDS
  echo "=== check: $name"
  "$@"
  echo "=== check: $name passed in $((SECONDS - t0)) s"
}

release() {
  cmake --preset release
  cmake --build --preset release
  ctest --preset release
}
asan() {
  cmake --preset asan
  cmake --build --preset asan
  ctest --preset asan
}
fuzz() {
  [ -x build-asan/fuzz/fuzz_scene ] || { cmake --preset asan && cmake --build --preset asan; }
  for exe in $(find build-asan/fuzz -maxdepth 1 -type f -name 'fuzz_*' -perm -u+x | sort); do
    t=${exe##*/fuzz_}
    # A fixed seed and run count make CI's fuzzing reproducible: the same inputs on
    # every machine (a slower one runs a prefix of them within the time limit), so
    # a green run here is a green run there. Campaigns vary the seed (fuzz/README.md).
    FUZZ_BUILD_DIR=build-asan scripts/fuzz.sh "$t" "$fuzz_seconds" -seed="${FUZZ_SEED:-1}" -runs="${FUZZ_RUNS:-1500}"
  done
}

t_all=$SECONDS
for s in "${stages[@]}"; do
  case "$s" in
    release|asan|fuzz) timed "$s" "$s" ;;
    *) echo "check.sh: unknown stage '$s' (release, asan, fuzz)" >&2; exit 2 ;;
  esac
done
echo "=== check: all stages (${stages[*]}) passed in $((SECONDS - t_all)) s"
