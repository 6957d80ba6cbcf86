#!/bin/sh
# The `tiles` study with llvmpipe's light pass beside it, measured in one session
# (docs/tiled-gpu.md): bench_llvmpipe (fixed 64x64 tiles, 2 threads, the 2048^2
# light pass of mobile_bunny, mobile_dragon, mobile_sponza) writes llvmpipe.json into
# the study directory, then the study runs and its report puts both side by side.
# Without the peer build (README, install-deps.sh --with-peer) the report says so.
#
# Usage: scripts/tiles-study.sh [BUILD_DIR] [OUT_DIR]   (defaults: build, out/study_tiles)
set -eu
build=${1:-build}
out=${2:-out/study_tiles}
# The study must be allowed to use "$out" (new, empty, or a study's: a dry run checks
# that and writes nothing); it is marked as the study's before llvmpipe.json goes in.
"$build/app/penumbra" study tiles --out "$out" --dry-run > /dev/null
mkdir -p "$out"
[ -e "$out/.penumbra-study" ] || : > "$out/.penumbra-study"
if [ -x "$build/bench/bench_llvmpipe" ]; then
  "$build/bench/bench_llvmpipe" --lp-threads=2 --benchmark_filter='scene:[012]' --benchmark_repetitions=5 \
    --benchmark_report_aggregates_only=true --benchmark_out="$out/llvmpipe.json" --benchmark_out_format=json
else
  echo "tiles-study.sh: $build/bench/bench_llvmpipe not built (needs the peer build); no llvmpipe column" >&2
  rm -f "$out/llvmpipe.json"
fi
exec "$build/app/penumbra" study tiles --out "$out"
