#!/usr/bin/env bash
# End-to-end test of `penumbra study --executor slurm` against a real Slurm.
#
#   tests/study/slurm_test.sh PENUMBRA_BINARY
#
# Starts a single-node cluster from Debian's slurm-wlm and munge packages in a temporary
# directory (scripts/slurm-local.sh), runs the quick study at a quarter of its size
# through three-task job arrays (truths, cells, then the report job chained with
# --dependency=afterok), and checks that
#   - every job completed,
#   - results.csv equals a local single-process run's row for row (timing columns
#     aside; the visibility hashes are in the rows),
#   - results.json's rows carry the same visibility hashes,
#   - resubmitting the cells array (a retry) computes nothing: every cell file is
#     unchanged.
# Exit status 77 (CTest's skip) when not root: the daemons need it on these machines.
set -euo pipefail

penumbra=$(readlink -f "${1:?usage: $0 PENUMBRA_BINARY}")
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
py=/usr/bin/python3

if [ "$(id -u)" != 0 ]; then
  echo "slurm_test: skipped: starting slurmctld/slurmd/munged needs root here"
  exit 77
fi
for b in munged slurmctld slurmd sbatch squeue scontrol; do
  command -v "$b" >/dev/null || { echo "slurm_test: $b not found: run scripts/install-deps.sh (slurm-wlm, munge)" >&2; exit 1; }
done

tmp=$(mktemp -d /tmp/penumbra-slurm-test.XXXXXX)
cleanup() {
  "$root/scripts/slurm-local.sh" stop "$tmp/cluster" || true
  # A daemon that outlived stop's wait may still write into the state directory:
  # one retry, and a leftover temporary directory never fails the test.
  if [ "${KEEP_SLURM_TEST:-0}" = 1 ]; then echo "kept $tmp"
  else rm -rf "$tmp" 2>/dev/null || { sleep 1; rm -rf "$tmp" || echo "slurm_test: left $tmp behind" >&2; }; fi
}
trap cleanup EXIT
eval "$("$root/scripts/slurm-local.sh" start "$tmp/cluster")"
export SLURM_CONF

study=quick
scale=0.25

echo "== local run"
"$penumbra" study "$study" --scale "$scale" --out "$tmp/local" -q

echo "== Slurm run, 3 shards"
"$penumbra" study "$study" --scale "$scale" --out "$tmp/slurm" --executor slurm --shards 3 | tee "$tmp/submit.txt"
mapfile -t ids < <(grep -oE '(truths|cells|report) [0-9]+' "$tmp/submit.txt" | awk '{print $2}')
if [ "${#ids[@]}" != 3 ]; then
  echo "slurm_test: expected three job ids (truths, cells, report) in the output above" >&2
  exit 1
fi

wait_for() {  # job ids...: waits until none is pending or running (timeout 10 min)
  for _ in $(seq 1 1200); do
    if [ -z "$(squeue -h -j "$(IFS=,; echo "$*")" -o %i 2>/dev/null)" ]; then return 0; fi
    sleep 0.5
  done
  echo "slurm_test: jobs $* still queued after 10 minutes" >&2
  squeue >&2 || true
  return 1
}
wait_for "${ids[@]}"

fail=0
for id in "${ids[@]}"; do
  # Array jobs: every task's line; MinJobAge keeps finished jobs visible for 5 minutes.
  states=$(scontrol -o show job "$id" | grep -oE 'JobState=[A-Z_]+' | sort | uniq -c || true)
  if [ -z "$states" ] || echo "$states" | grep -qv 'JobState=COMPLETED'; then
    echo "slurm_test: job $id did not complete: $states" >&2
    fail=1
  fi
done
if [ "$fail" != 0 ]; then
  tail -n 20 "$tmp"/slurm/slurm/logs/* >&2 || true
  exit 1
fi
# Three array tasks ran each stage.
for stage in truths cells; do
  n=$(ls "$tmp/slurm/slurm/logs/" | grep -c "^${stage}_")
  [ "$n" = 3 ] || { echo "slurm_test: expected 3 $stage task logs, found $n" >&2; exit 1; }
done

echo "== comparing with the local run"
"$py" - "$tmp/local" "$tmp/slurm" <<'EOF'
import csv, json, sys
local, slurm = sys.argv[1], sys.argv[2]

def timing(c):
    return "_ms" in c or c in ("fps", "cpu_use", "counter.rays_per_second") or c.startswith("counter.ms_")

def rows(d):
    with open(f"{d}/results.csv", newline="") as f:
        r = list(csv.DictReader(f))
    return [{k: v for k, v in row.items() if not timing(k)} for row in r]

a, b = rows(local), rows(slurm)
if len(a) != len(b) or not a:
    sys.exit(f"slurm_test: {len(b)} rows from Slurm, {len(a)} from the local run")
for i, (x, y) in enumerate(zip(a, b)):
    if x != y:
        diff = {k: (x[k], y.get(k)) for k in x if x[k] != y.get(k)}
        sys.exit(f"slurm_test: results.csv row {i + 2} differs (local, slurm): {diff}")

def hashes(d):
    rows = json.load(open(f"{d}/results.json"))["rows"]
    if any(not r.get("visibility_hash") for r in rows):
        sys.exit(f"slurm_test: {d}/results.json has rows without a visibility_hash")
    return [(r["key"], r["visibility_hash"]) for r in rows]

if hashes(local) != hashes(slurm):
    sys.exit("slurm_test: results.json rows differ in keys or visibility hashes")
print(f"slurm_test: {len(a)} rows identical to the local run (timings aside)")
EOF
[ -f "$tmp/slurm/report/index.html" ] || { echo "slurm_test: the report job wrote no report" >&2; exit 1; }

echo "== retry: resubmitting the cells array recomputes nothing"
before=$(cd "$tmp/slurm/cells" && sha256sum -- * | sha256sum)
retry=$(sbatch --parsable "$tmp/slurm/slurm/cells.sbatch")
retry=${retry%%;*}
wait_for "$retry"
after=$(cd "$tmp/slurm/cells" && sha256sum -- * | sha256sum)
if [ "$before" != "$after" ]; then
  echo "slurm_test: the retried array changed stored cells" >&2
  exit 1
fi
# Each retried task reports "(N reused, 0 computed), 0 truths computed".
if [ "$(grep -lE 'reused, 0 computed\), 0 truths computed' "$tmp"/slurm/slurm/logs/cells_"${retry}"_*.out | wc -l)" != 3 ]; then
  echo "slurm_test: the retried array computed cells:" >&2
  cat "$tmp"/slurm/slurm/logs/cells_"${retry}"_*.out >&2
  exit 1
fi
echo "slurm_test: passed"
