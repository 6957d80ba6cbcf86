#!/usr/bin/python3
"""Plots the texel-footprint histograms of `penumbra compare` runs.

    scripts/plot-footprints.py OUT.png DIR [DIR ...]

Each DIR is a compare output directory holding footprint_histogram.csv
(docs/metrics.md). One panel per DIR (titled with the directory's name), one line per
entry (light 0, the first frame): the fraction of pixels per half-octave bin of the
texel footprint, on a log2 axis from 1/256 to 256 pixels per texel side. Pixels to the
right of 1 are undersampled. Uses Debian's python3-matplotlib (/usr/bin/python3).
"""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    rows = {}
    first = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            if r["light"] != "0":
                continue
            frame = int(r["frame"])
            first.setdefault(r["algorithm"], frame)
            if frame != first[r["algorithm"]]:
                continue
            rows.setdefault(r["algorithm"], []).append(
                (math.sqrt(float(r["texel_px_low"]) * float(r["texel_px_high"])), int(r["pixels"])))
    return rows


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, dirs = sys.argv[1], sys.argv[2:]
    fig, axes = plt.subplots(1, len(dirs), figsize=(5.5 * len(dirs), 4), squeeze=False)
    for ax, d in zip(axes[0], dirs):
        for algo, bins in read(os.path.join(d, "footprint_histogram.csv")).items():
            total = sum(n for _, n in bins)
            if total == 0:
                continue
            ax.plot([c for c, _ in bins], [n / total for _, n in bins], marker=".", label=algo)
        ax.set_xscale("log", base=2)
        ax.axvline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("texel footprint (pixels per texel side)")
        ax.set_ylabel("fraction of pixels")
        ax.set_title(os.path.basename(os.path.normpath(d)))
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
