#!/usr/bin/python3
"""Tabulates `penumbra compare` output directories, one line per entry:

  scripts/compare-table.py OUT_DIR [OUT_DIR ...]

- `stages_ms`: the median over frames of the shadow stages' wall time from each
  entry's stats.json (timings_ms.map_build + light_raster + shadow), skipping the
  first frame when there are several (it also pays first-touch allocation), and
  `min`, the least disturbed of those frames (other processes only add time);
- `predicted`: the same median of algorithm_report.predicted_ms.total, for
  algorithms with a cost model (projection shadows);
- the mean over frames and lights of metrics.csv's rmse, receiver_rmse,
  receiver_penumbra_rmse and receiver_temporal_instability (nan when absent);
- `tiers`: projection shadows' tier counts summed over those frames.
"""
import csv
import glob
import json
import os
import statistics
import sys

COLUMNS = ["rmse", "receiver_rmse", "receiver_penumbra_rmse", "receiver_temporal_instability"]


def main(dirs):
    for out in dirs:
        rows = list(csv.DictReader(open(os.path.join(out, "metrics.csv"))))
        ids = []
        for r in rows:
            if r["algorithm"] not in ids:
                ids.append(r["algorithm"])
        for i in ids:
            stats = sorted(glob.glob(os.path.join(out, i, "stats.json")) +
                           glob.glob(os.path.join(out, i, "frame_*", "stats.json")))
            if len(stats) > 1:
                stats = stats[1:]
            times, predicted, tiers = [], [], {}
            for f in stats:
                s = json.load(open(f))
                t = s["timings_ms"]
                times.append(t["map_build"] + t["light_raster"] + t["shadow"])
                rep = s.get("algorithm_report")
                if rep:
                    predicted.append(rep["predicted_ms"]["total"])
                    for k, v in rep["tiers"].items():
                        tiers[k] = tiers.get(k, 0) + v
            line = (f"{os.path.basename(out.rstrip('/'))} {i} frames {len(times)} stages_ms {statistics.median(times):.3f}"
                    f" min {min(times):.3f}")
            line += f" predicted {statistics.median(predicted):.3f}" if predicted else " predicted -"
            for c in COLUMNS:
                vals = [float(r[c]) for r in rows if r["algorithm"] == i and r.get(c) not in (None, "")]
                line += f" {c} {statistics.mean(vals):.5f}" if vals else f" {c} nan"
            if tiers:
                line += " tiers " + ",".join(f"{k}={v}" for k, v in sorted(tiers.items()))
            print(line)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
