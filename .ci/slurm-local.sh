#!/usr/bin/env bash
# Run a command against a one-node SLURM cluster on localhost, started for it and stopped after.
#   bash .ci/slurm-local.sh COMMAND [ARGS...]
# Installs Debian's slurmctld, slurmd, slurm-client and munge if missing (needs root), writes
# /etc/slurm/slurm.conf (the previous one is put back after) from this machine's real core
# count and memory, starts munged, slurmctld and
# slurmd, waits until the node is idle, runs COMMAND, and stops every daemon it started, by pid,
# whether COMMAND succeeded or not. Exits with COMMAND's status.
set -euo pipefail

state=$(mktemp -d /tmp/guardrl-slurm.XXXXXX)
pids=()

conf=/etc/slurm/slurm.conf   # where srun inside a job looks, whatever the environment says
backup=""

stop() {
  for pid in "${pids[@]}"; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  echo "slurm-local: stopped ${#pids[@]} daemons (${pids[*]:-none})"
  if [ -n "$backup" ]; then mv "$backup" "$conf"; else rm -f "$conf"; fi
}
trap stop EXIT

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
  echo "slurm-local: installing slurmctld slurmd slurm-client munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurmctld slurmd slurm-client munge >/dev/null
fi

# munge: a key of our own, its socket and pid in our state folder.
mkdir -p "$state/munge" "$state/spool/ctld" "$state/spool/d" "$state/log"
dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
chmod 700 "$state/munge"; chmod 400 "$state/munge/munge.key"
munged --force --key-file="$state/munge/munge.key" --socket="$state/munge/munge.socket" \
  --pid-file="$state/munge/munged.pid" --log-file="$state/log/munged.log" --seed-file="$state/munge/seed"
for _ in $(seq 50); do [ -s "$state/munge/munged.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$state/munge/munged.pid")")

host=$(hostname -s)
cpus=$(nproc)
mem_mb=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
mkdir -p "$(dirname "$conf")"
if [ -e "$conf" ]; then backup="$state/slurm.conf.before"; cp -p "$conf" "$backup"; fi
cat > "$conf" <<CONF
ClusterName=guardrl-local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$state/munge/munge.socket
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MinJobAge=86400
ReturnToService=2
StateSaveLocation=$state/spool/ctld
SlurmdSpoolDir=$state/spool/d
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$conf"
echo "slurm-local: $host with $cpus CPUs and $mem_mb MB, config $conf"

slurmctld -f "$conf"
for _ in $(seq 100); do [ -s "$state/slurmctld.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$state/slurmctld.pid")")
slurmd -f "$conf"
for _ in $(seq 100); do [ -s "$state/slurmd.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$state/slurmd.pid")")

for i in $(seq 120); do
  node_state=$(sinfo -h -N -o %T 2>/dev/null | head -1 || true)
  [ "$node_state" = "idle" ] && break
  sleep 0.5
done
if [ "$node_state" != "idle" ]; then
  echo "slurm-local: the node did not become idle (state: '${node_state:-none}')"
  tail -20 "$state/log/slurmctld.log" "$state/log/slurmd.log" || true
  exit 1
fi
echo "slurm-local: node idle; running: $*"
set +e
"$@"
status=$?
set -e
exit $status
