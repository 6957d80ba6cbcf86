#!/usr/bin/python3
"""Issue 13's targets, each measured in one run of this script, as one table, and the floors under the missed ones.

Usage (from the repository root, after `cmake --build --preset release`):

    bench/issue13.py [--build build] [--reps 3] [--out issue13.md]

It runs, one after another (nothing else should run beside it: the machines are
noisy, so compare only numbers of the same run):
  * bench_samples: the Embree reference, afsm exact, afsm lut and bitmask on
    mobile_bunny, mobile_dragon and mobile_sponza (1280 x 720, N = 256, 2048^2 map,
    2 threads), medians of --reps;
  * bench_shadows: hard and pcss (7 x 7 search, 5 x 5 PCF) in Sponza, map build plus
    shadow pass; the vsm, vsm sat, esm and convolution map builds against a copy loop
    of the same run (BM_MapBuildBandwidth); the bunny's whole PCSS frame; and the
    floors under the missed targets (pcf with one tap, the builds unfiltered, and
    BM_MapBuildTrafficFloor), printed as a second table;
  * bench_llvmpipe: llvmpipe's PCF 5 x 5 frame of the bunny, 2 threads;
  * penumbra render: afsm's memory_mb, against its masks (one pass's: the larger of
    the receivers in front of and behind the light, N / 8 bytes each);
  * penumbra compare: sample agreement of afsm exact and lut with the reference;
  * bench/cold_frame.sh: a cold `render` of mobile_bunny against warm frames.

Every figure in the table comes from this run; "met" compares it with the issue's
target as stated in the last column. The whole run takes about 15 minutes on the
2-core machines.
"""
import argparse
import csv
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

SCENES = ["mobile_bunny", "mobile_dragon", "mobile_sponza"]


def run(cmd, **kw):
    print("+ " + " ".join(cmd), file=sys.stderr, flush=True)
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if r.returncode != 0:
        sys.exit(f"issue13.py: {' '.join(cmd)} exited {r.returncode}:\n{r.stderr[-2000:]}")
    return r.stdout


def medians(exe, flt, reps, extra=()):
    """{benchmark run name: (median real time in ms, counters of the median row)}."""
    out = run([exe, f"--benchmark_filter={flt}", f"--benchmark_repetitions={reps}",
               "--benchmark_report_aggregates_only=true", "--benchmark_format=json", *extra])
    res = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]
        res[b["run_name"]] = (b["real_time"] * scale, b)
    return res


def find(res, prefix):
    hits = [v for k, v in res.items() if k.startswith(prefix)]
    if len(hits) != 1:
        sys.exit(f"issue13.py: expected one benchmark named {prefix}*, found {len(hits)}")
    return hits[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build", help="the CMake build directory (default: build)")
    ap.add_argument("--reps", type=int, default=3, help="benchmark repetitions, of which medians are taken (default 3)")
    ap.add_argument("--out", help="also write the table to this file")
    a = ap.parse_args()
    b = a.build
    penumbra = os.path.join(b, "app", "penumbra")
    for exe in [penumbra] + [os.path.join(b, "bench", n) for n in ("bench_samples", "bench_shadows", "bench_llvmpipe")]:
        if not os.access(exe, os.X_OK):
            sys.exit(f"issue13.py: {exe} is missing: build the release preset first")
    rows = []  # (target, measured, met, required)
    floors = []  # (what, measured)

    def add(target, measured, met, required):
        rows.append((target, measured, "met" if met else "**missed**", required))

    # 1. afsm and bitmask against the reference.
    s = medians(os.path.join(b, "bench", "bench_samples"), "BM_SampleBased/scene:[012]/case:[0123]/", a.reps)
    for i, scene in enumerate(SCENES):
        t = [find(s, f"BM_SampleBased/scene:{i}/case:{c}/")[0] for c in range(4)]
        add(f"afsm exact ≥ 3× the reference, {scene}", f"{t[0]:.0f} / {t[1]:.0f} ms = {t[0] / t[1]:.2f}×",
            t[0] / t[1] >= 3.0, "≥ 3×")
        add(f"afsm lut ≥ 4× the reference, {scene}", f"{t[0]:.0f} / {t[2]:.0f} ms = {t[0] / t[2]:.2f}×",
            t[0] / t[2] >= 4.0, "≥ 4×")
        if i > 0:
            add(f"bitmask no slower than the reference, {scene}", f"{t[3]:.0f} ms against {t[0]:.0f} ms",
                t[3] <= t[0], "≤ the reference")

    # 2. PCSS, the map builds, the bunny frame.
    sh = medians(os.path.join(b, "bench", "bench_shadows"),
                 "BM_Shadow/scene:2/case:(0|4|12)/|BM_MapBuildBandwidth|BM_MapBuildTrafficFloor|BM_BunnyFrame/case:0",
                 a.reps)
    hard, pcss = find(sh, "BM_Shadow/scene:2/case:0/")[0], find(sh, "BM_Shadow/scene:2/case:4/")[0]
    add("pcss (7 × 7 search, 5 × 5 PCF) ≤ 3× hard in Sponza, map build + shadow pass",
        f"{pcss:.1f} / {hard:.1f} ms = {pcss / hard:.1f}×", pcss / hard <= 3.0, "≤ 3×")
    labels = ["vsm 5 × 5", "vsm sat", "esm 5 × 5", "convolution M = 8, 5 × 5"]
    for c, label in enumerate(labels):
        ms, row = find(sh, f"BM_MapBuildBandwidth/scene:2/case:{c}/")
        add(f"{label} map build ≥ 50% of copy bandwidth (Sponza, 2048²)",
            f"{ms:.2f} ms, {row['build_GBps']:.1f} of {row['copy_GBps']:.1f} GB/s = {100 * row['of_copy']:.0f}%",
            row["of_copy"] >= 0.5, "≥ 50%")
    # The floors under the two missed targets (bench/README.md, "The floors under
    # issue 13's last targets"): what PCSS pays per receiver before its own steps,
    # and what each build costs without its prefilter and as bare memory traffic.
    floor = find(sh, "BM_Shadow/scene:2/case:12/")[0]
    floors.append(("pcss in Sponza: pcf 1 tap with the receiver plane (PCSS's per-receiver floor)",
                   f"{floor:.1f} ms = {floor / hard:.2f}× hard; left for the 7 × 7 search and 5 × 5 filter within "
                   f"3× hard: {3 * hard - floor:.1f} ms (now {pcss - floor:.1f} ms)"))
    # Each figure against the copy loop of its own benchmark (as the target's is):
    # the copy rate moves between benchmarks of one run, so times are not compared
    # across them.
    for c, (label, unfiltered, payload) in enumerate([("vsm 5 × 5", 4, 8), ("vsm sat", None, 16),
                                                     ("esm 5 × 5", 5, 4), ("convolution M = 8, 5 × 5", 6, 64)]):
        ms, row = find(sh, f"BM_MapBuildBandwidth/scene:2/case:{c}/")
        text = f"the build {ms:.2f} ms = {100 * row['of_copy']:.0f}% of copy ({row['copy_GBps']:.0f} GB/s)"
        if unfiltered is not None:
            u, urow = find(sh, f"BM_MapBuildBandwidth/scene:2/case:{unfiltered}/")
            text += f"; unfiltered (kernel=1) {u:.2f} ms = {100 * urow['of_copy']:.0f}% ({urow['copy_GBps']:.0f} GB/s)"
        t, trow = find(sh, f"BM_MapBuildTrafficFloor/payload_bytes:{payload}/")
        text += (f"; range pass + bare payload writes {t:.2f} ms = {100 * trow['of_copy']:.0f}% "
                 f"({trow['copy_GBps']:.0f} GB/s): 50% is {trow['of_copy'] / 0.5:.2f}× the bare traffic's time")
        floors.append((f"{label} map build", text))
    frame, frameRow = find(sh, "BM_BunnyFrame/case:0")
    lp = medians(os.path.join(b, "bench", "bench_llvmpipe"), "PcfFrame", a.reps, ["--lp-threads=2"])
    lpFrame, lpRow = find(lp, "BM_LlvmpipePcfFrame")
    # (c2c_ns: the machine's state, bench/README.md; compare only runs whose states agree)
    add("a whole PCSS frame of mobile_bunny faster than llvmpipe's PCF 5 × 5 frame",
        f"{frame:.1f} ms against {lpFrame:.1f} ms (c2c {frameRow['c2c_ns']:.0f} / {lpRow['c2c_ns']:.0f} ns)",
        frame < lpFrame, "< llvmpipe's")

    with tempfile.TemporaryDirectory() as work:
        # 3. afsm's peak memory against its masks.
        for scene in SCENES:
            for test in ("exact", "lut"):
                out = os.path.join(work, f"{scene}-{test}")
                run([penumbra, "render", scene, "--algo", "afsm", "--param", "samples=256", "--param", f"test={test}",
                     "--out", out, "-q"])
                c = json.load(open(os.path.join(out, "stats.json")))["algorithm_counters"][0]
                masks = max(c["receivers_front"], c["receivers_behind_light"]) * c["samples"] / 8 / 2**20
                add(f"afsm {test} peak memory ≤ 2× its masks, {scene}",
                    f"{c['memory_mb']:.2f} MiB, masks {masks:.2f} MiB: {c['memory_mb'] / masks:.2f}×",
                    c["memory_mb"] <= 2.0 * masks, "≤ 2×")

        # 4. Sample agreement.
        for scene in SCENES:
            out = os.path.join(work, f"compare-{scene}")
            run([penumbra, "compare", scene, "--reference-samples", "256", "--algos", "afsm,afsm@lut",
                 "--param", "afsm@lut.test=lut", "--out", out, "-q"])
            got = {r["algorithm"]: float(r["sample_agreement"]) for r in csv.DictReader(open(os.path.join(out, "metrics.csv")))}
            for algo, name, need in (("afsm", "afsm exact", 0.999), ("afsm@lut", "afsm lut", 0.99)):
                add(f"{name} sample agreement, {scene}", f"{got[algo]:.9f}", got[algo] >= need, f"≥ {need}")

    # 5. The cold frame.
    cold = run(["bench/cold_frame.sh", penumbra, "mobile_bunny", "hard", "8"])
    m = re.search(r"^\| total \| ([0-9.]+) .*\| ([0-9.]+) \| ([0-9.]+)x \|$", cold, re.M)
    if not m:
        sys.exit("issue13.py: no total row in cold_frame.sh's output:\n" + cold)
    add("a cold `render` of mobile_bunny within 1.5× of warm frames (stage sums)",
        f"{m.group(1)} ms against {m.group(2)} ms = {m.group(3)}×", float(m.group(3)) <= 1.5, "≤ 1.5×")

    table = ["| target | measured (this run) | status | required |", "|---|---|---|---|"]
    table += [f"| {t} | {v} | {st} | {r} |" for t, v, st, r in rows]
    table += ["", "| floor | measured (this run) |", "|---|---|"]
    table += [f"| {t} | {v} |" for t, v in floors]
    text = "\n".join(table) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
