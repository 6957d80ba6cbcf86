#!/usr/bin/env bash
# A single-node Slurm cluster in a temporary directory, from Debian's slurm-wlm and
# munge packages, for testing `penumbra study --executor slurm` (no systemd, no
# system-wide configuration touched; run as root).
#
#   eval "$(scripts/slurm-local.sh start DIR)"   # starts munged, slurmctld, slurmd;
#                                                  prints `export SLURM_CONF=...`
#   scripts/slurm-local.sh stop DIR               # stops them
#
# Everything lives in DIR: munge's key, socket and logs, slurm.conf, the state and
# spool directories, the daemons' logs and pid files. The node is this machine with
# all its CPUs; one partition, `debug`. Authentication is munge with its own socket
# (AuthInfo=socket=...), processes are tracked with proctrack/linuxproc and no task
# plugin is loaded, which is what works inside a container without cgroups.
set -euo pipefail

cmd=${1:-}
dir=${2:-}
if [ -z "$cmd" ] || [ -z "$dir" ]; then
  echo "usage: $0 start|stop DIR" >&2
  exit 2
fi
dir=$(mkdir -p "$dir" && cd "$dir" && pwd)

stop() {
  # SIGTERM, then wait for each daemon to exit: slurmctld saves its state into
  # $dir/state on shutdown, so returning early races a caller's `rm -rf $dir`
  # (CI once failed on "cannot remove .../state: Directory not empty").
  local pids=() f p
  for f in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    if [ -f "$f" ]; then
      p=$(cat "$f")
      if [ -n "$p" ] && kill "$p" 2>/dev/null; then pids+=("$p"); fi
      rm -f "$f"
    fi
  done
  for p in "${pids[@]}"; do
    for _ in $(seq 1 100); do  # up to 10 s each, then SIGKILL
      kill -0 "$p" 2>/dev/null || break
      sleep 0.1
    done
    if kill -0 "$p" 2>/dev/null; then
      kill -9 "$p" 2>/dev/null || true
      sleep 0.2
    fi
  done
}

if [ "$cmd" = stop ]; then
  stop
  exit 0
fi
if [ "$cmd" != start ]; then
  echo "$0: unknown command $cmd (start or stop)" >&2
  exit 2
fi
for b in munged mungekey slurmctld slurmd sbatch squeue; do
  command -v "$b" >/dev/null || { echo "$0: $b not found (install slurm-wlm and munge)" >&2; exit 2; }
done

stop
mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
chmod 700 "$dir/munge"
[ -f "$dir/munge/munge.key" ] || mungekey --create --keyfile="$dir/munge/munge.key" >/dev/null 2>&1 ||
  dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munge.seed"

# Two free TCP ports (another test cluster, or a real Slurm, may hold the defaults).
listening() {  # port: is anything listening on it?
  local hex
  hex=$(printf ':%04X ' "$1")
  awk 'NR > 1 && $4 == "0A" {print $2 " "}' /proc/net/tcp /proc/net/tcp6 2>/dev/null | grep -q "$hex"
}
port=$((20000 + RANDOM % 20000))
while listening "$port" || listening $((port + 1)); do port=$((port + 2)); done

host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
cat >"$dir/slurm.conf" <<EOF
ClusterName=penumbra-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=$port
SlurmdPort=$((port + 1))
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=10
Waittime=0
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$dir/slurm.conf"
slurmctld -f "$SLURM_CONF" >>"$dir/log/slurmctld.out" 2>&1
slurmd -f "$SLURM_CONF" >>"$dir/log/slurmd.out" 2>&1
# Wait for the node to come up.
for _ in $(seq 1 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    echo "export SLURM_CONF=$SLURM_CONF"
    exit 0
  fi
  sleep 0.5
done
echo "$0: the Slurm node did not come up; logs in $dir/log" >&2
tail -n 5 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
exit 1
