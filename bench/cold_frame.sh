#!/usr/bin/env bash
# A cold frame against a warm one: one `penumbra render SCENE --algo ALGO` process per
# run (page faults from /usr/bin/time, stage times from its stats.json), against the
# same frame rendered REPEAT times in one process (a one-cell study with
# settings.repeat; its medians are the steady state). Prints a markdown table.
#
#   bench/cold_frame.sh [PENUMBRA [SCENE [ALGO [RUNS]]]]   defaults: build/app/penumbra mobile_bunny hard 8
set -euo pipefail
exe=${1:-build/app/penumbra}
scene=${2:-mobile_bunny}
algo=${3:-hard}
runs=${4:-8}
repeat=9
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

for ((i = 0; i < runs; ++i)); do
  /usr/bin/time -f "%e %R" -o "$work/time.$i" "$exe" render "$scene" --algo "$algo" --out "$work/r$i" -q >/dev/null
done
# A study resolves scene files beside itself, so a file is given by its absolute path.
scene_ref=$scene
[ -f "$scene" ] && scene_ref=$(realpath "$scene")
cat >"$work/warm.json" <<JSON
{"name": "warm", "scenes": ["$scene_ref"], "algorithms": ["$algo"], "settings": {"repeat": $repeat},
 "truth": {"algorithm": "reference", "samples": 1}}
JSON
"$exe" study "$work/warm.json" --out "$work/warm" --no-report -q >/dev/null

/usr/bin/python3 - "$work" "$runs" "$scene" "$algo" "$repeat" <<'PY'
import csv, json, statistics, sys
work, runs, scene, algo, repeat = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
stages = ["view_raster", "light_raster", "map_build", "shadow", "shade", "total"]
cold = {s: [] for s in stages}
wall, faults = [], []
for i in range(runs):
    t = json.load(open(f"{work}/r{i}/stats.json"))["timings_ms"]
    for s in stages:
        cold[s].append(t[s])
    w, f = open(f"{work}/time.{i}").read().split()
    wall.append(float(w)); faults.append(int(f))
row = next(csv.DictReader(open(f"{work}/warm/results.csv")))
warm = {s: float(row[f"{s}_ms"]) for s in stages if f"{s}_ms" in row}
med = {s: statistics.median(v) for s, v in cold.items()}
print(f"`{scene}`, `--algo {algo}`: {runs} cold processes (medians; min-max in brackets) against "
      f"one process rendering the frame {repeat} times (medians)\n")
print("| stage | cold ms | warm ms | cold / warm |")
print("|---|---|---|---|")
for s in stages:
    w = warm.get(s)
    ratio = f"{med[s] / w:.2f}x" if w and w > 0.01 else ""
    ws = f"{w:.1f}" if w is not None else ""
    print(f"| {s} | {med[s]:.1f} ({min(cold[s]):.1f}-{max(cold[s]):.1f}) | {ws} | {ratio} |")
print(f"\nProcess wall time {statistics.median(wall):.2f} s ({min(wall):.2f}-{max(wall):.2f}), "
      f"minor page faults {statistics.median(faults):.0f} ({min(faults)}-{max(faults)}).")
PY
