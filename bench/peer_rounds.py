#!/usr/bin/env python3
"""Alternating rounds of llvmpipe's and Penumbra's 2048^2 light pass (2 threads),
each timing tagged with the machine state it ran in.

The benchmark VMs move between states (bench/machine_state.h, bench/README.md): a
cache line passes between the two vCPUs in about 35 ns, 50-80 ns or 150-220 ns, and
two-thread times differ by up to 1.6x between the states. This script alternates
the two renderers in short runs (medians of 3 repetitions), so that most rounds see
both in one state, and prints each round's ratio with both runs' c2c_ns; compare
ratios only between rows whose two c2c_ns agree.

    bench/peer_rounds.py [--build build] [--rounds 4] [--tile 128] [--scenes 0,1,2,3]

Needs bench_llvmpipe (the optional peer) and bench_raster in <build>/bench.
Standard library only.
"""
import argparse
import json
import os
import subprocess
import sys


def run(binary, args):
    out = subprocess.run([binary, "--benchmark_format=json", "--benchmark_repetitions=3",
                          "--benchmark_report_aggregates_only=true"] + args,
                         check=True, capture_output=True, text=True).stdout
    rows = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            rows[b["run_name"]] = (b["real_time"], b.get("c2c_ns", float("nan")))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default="build", help="CMake build directory (default: build)")
    ap.add_argument("--rounds", type=int, default=4, help="alternating rounds (default: 4)")
    ap.add_argument("--tile", type=int, default=128, help="Penumbra's tile size (default: 128, the default tile)")
    ap.add_argument("--scenes", default="0,1,2,3", help="bench scene indices (default: 0,1,2,3)")
    a = ap.parse_args()
    peer = os.path.join(a.build, "bench", "bench_llvmpipe")
    ours = os.path.join(a.build, "bench", "bench_raster")
    for b in (peer, ours):
        if not os.access(b, os.X_OK):
            sys.exit(f"peer_rounds.py: {b} is not built")
    scenes = [int(s) for s in a.scenes.split(",")]
    sel = "|".join(str(s) for s in scenes)
    print("round scene  llvmpipe_ms (c2c_ns)  penumbra_ms (c2c_ns)  ratio")
    for r in range(a.rounds):
        lp = run(peer, ["--lp-threads=2", f"--benchmark_filter=BM_LlvmpipeLightDepth/scene:({sel})/"])
        pe = run(ours, [f"--benchmark_filter=BM_LightDepth/scene:({sel})/tile:{a.tile}/threads:2/"])
        for s in scenes:
            l = lp[f"BM_LlvmpipeLightDepth/scene:{s}/real_time"]
            p = pe[f"BM_LightDepth/scene:{s}/tile:{a.tile}/threads:2/real_time"]
            print(f"{r + 1:5d} {s:5d}  {l[0]:8.2f} ({l[1]:5.0f})      {p[0]:8.2f} ({p[1]:5.0f})      {l[0] / p[0]:5.2f}",
                  flush=True)


if __name__ == "__main__":
    main()
