#!/usr/bin/env bash
# The Slurm job-array test: a real one-node Slurm cluster (Debian's slurm-wlm — its slurmctld,
# slurmd and slurm-client, without the optional plugins — and munge, run as root with no systemd
# and no cgroups) renders a 4-task array of partial files and a merge job that depends on it
# (scripts/slurm/submit.sh); the merged EXR must be the image of a one-process render (every
# channel's bits and the header attributes but command and seconds: the image_digest example).
# Installs the packages when missing, starts munged (unless one runs), slurmctld and slurmd on a
# private configuration and free ports, and always stops what it started. It skips (exit 0,
# saying why) only when slurmctld cannot start.
#
# Usage: scripts/test-slurm.sh [EMBRACE_BINARY]   (default: target/debug/embrace, built if missing)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }
t_start=$(now)
say() { echo "test-slurm: $*" >&2; }
skip() {
  say "SKIP: slurmctld cannot start: $*"
  exit 0
}

bin=${1:-${EMBRACE:-$root/target/debug/embrace}}
if [ ! -x "$bin" ]; then
  cargo build --no-default-features --features obvhs
  bin=$root/target/debug/embrace
fi
bin=$(realpath "$bin")
cargo build --quiet --no-default-features --features obvhs --example image_digest
digest=$root/target/debug/examples/image_digest

[ "$(id -u)" = 0 ] || skip "the test runs the daemons as root, and this is uid $(id -u)"
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
  command -v apt-get >/dev/null || skip "slurmctld, slurmd and munge are not installed and there is no apt-get"
  t0=$(now)
  export DEBIAN_FRONTEND=noninteractive
  if ! apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null 2>&1; then
    apt-get update -qq >/dev/null 2>&1 || true
    apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null 2>&1 || skip "apt-get cannot install slurmctld, slurmd, slurm-client and munge"
  fi
  say "apt-get install slurmctld slurmd slurm-client munge: $(since "$t0") s"
fi

work=$(mktemp -d /tmp/embrace-slurm.XXXXXX)
ctld_pid='' slurmd_pid='' munged_pid=''
export SLURM_CONF=$work/slurm.conf
cleanup() {
  local status=$?
  if [ -n "$ctld_pid$slurmd_pid" ]; then
    scontrol shutdown >/dev/null 2>&1 || true
    for _ in $(seq 50); do
      kill -0 $ctld_pid $slurmd_pid 2>/dev/null || break
      sleep 0.1
    done
    for p in $ctld_pid $slurmd_pid; do kill -9 "$p" 2>/dev/null || true; done
  fi
  if [ -n "$munged_pid" ]; then kill "$munged_pid" 2>/dev/null || true; fi
  if [ $status -ne 0 ]; then
    for f in "$work"/*.log "$work"/*.out; do
      [ -f "$f" ] && { echo "--- $f" >&2; tail -n 15 "$f" >&2; }
    done
  fi
  rm -rf "$work"
  exit $status
}
trap cleanup EXIT

# munge: the one that runs, else our own.
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  mkdir -p /run/munge /var/log/munge /var/lib/munge
  chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
  if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then
      mungekey --create --keyfile=/etc/munge/munge.key >/dev/null 2>&1 || true
    fi
    chown munge:munge /etc/munge/munge.key 2>/dev/null || true
    chmod 600 /etc/munge/munge.key 2>/dev/null || true
  fi
  runuser -u munge -- /usr/sbin/munged >/dev/null 2>&1 || skip "munged (which slurmctld authenticates with) does not start"
  munged_pid=$(cat /run/munge/munged.pid 2>/dev/null || true)
  munge -n | unmunge >/dev/null 2>&1 || skip "munge does not answer"
fi

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
node=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/^MemTotal:/ { print int($2 / 1024 * 0.8) }' /proc/meminfo)
mkdir -p "$work/state" "$work/spool"
cat >"$SLURM_CONF" <<CONF
ClusterName=embrace-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
MpiDefault=none
MailProg=/bin/true
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

t_cluster=$(now)
slurmctld -D -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
ctld_pid=$!
for _ in $(seq 100); do
  kill -0 "$ctld_pid" 2>/dev/null || { ctld_pid=''; skip "$(tail -n 1 "$work/slurmctld.log" 2>/dev/null || tail -n 1 "$work/slurmctld.out")"; }
  scontrol ping 2>/dev/null | grep -q UP && break
  sleep 0.1
done
scontrol ping 2>/dev/null | grep -q UP || skip "no answer to scontrol ping after 10 s"
slurmd -D -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
slurmd_pid=$!
for _ in $(seq 300); do
  [ "$(sinfo -h -N -o %t 2>/dev/null)" = idle ] && break
  kill -0 "$slurmd_pid" 2>/dev/null || { say "FAIL: slurmd exited"; exit 1; }
  sleep 0.1
done
[ "$(sinfo -h -N -o %t)" = idle ] || { say "FAIL: the node is $(sinfo -h -N -o %t), not idle, after 30 s"; exit 1; }
say "cluster up in $(since "$t_cluster") s ($cpus CPUs on $node)"

cd "$work"
scene=$root/scenes/studio.glb
size=(--width 48 --height 32)
"$bin" render "$scene" "${size[@]}" --spp 40 --threads 1 -o reference.exr --quiet
t_jobs=$(now)
read -r array merge < <(EMBRACE=$bin "$root/scripts/slurm/submit.sh" "$scene" 40 4 merged.exr "${size[@]}")
say "submitted array $array (4 tasks) and merge $merge (afterok:$array)"
for _ in $(seq 1200); do
  [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
  sleep 0.1
done
[ -z "$(squeue -h -o %i)" ] || { say "FAIL: jobs still queued after 120 s: $(squeue -h -o '%i %T %r' | tr '\n' ';')"; exit 1; }
say "array and merge done in $(since "$t_jobs") s"
states=$(scontrol -o show job "$array" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr -s ' \n' ' ')
merge_state=$(scontrol -o show job "$merge" | grep -o 'JobState=[A-Z_]*')
[ "$states" = " 4 JobState=COMPLETED " ] || { say "FAIL: array tasks: $states"; exit 1; }
[ "$merge_state" = JobState=COMPLETED ] || { say "FAIL: merge: $merge_state"; exit 1; }
[ "$(ls merged.parts/part-*.part | wc -l)" = 4 ] || { say "FAIL: not 4 parts"; exit 1; }
[ "$("$digest" reference.exr | cut -d' ' -f1)" = "$("$digest" merged.exr | cut -d' ' -f1)" ] \
  || { say "FAIL: the merged EXR differs from the one-process render"; exit 1; }
grep -q '"spp": 40' merged.json || { say "FAIL: merge stats: $(tr -d '\n' <merged.json)"; exit 1; }
say "PASS: 4 array tasks merged to the image of the one-process render (total $(since "$t_start") s)"
