# A single-node Slurm cluster on this machine, for the Slurm test and bench/slurm_bench.sh
# (source this file). Debian's slurm-wlm and munge, run as root: munged with a generated key,
# slurmctld and slurmd on localhost on free ports, with a configuration written into DIR
# (proctrack/linuxproc, task/none, select/cons_tres, no accounting). Every daemon started is
# stopped by slurm_cluster_stop, which the caller puts in its EXIT trap.
#
#   slurm_cluster_missing          prints why the cluster cannot start here (not root, a
#                                  missing command), nothing when it can
#   slurm_cluster_start DIR        starts the daemons, exports SLURM_CONF, waits for the node
#   slurm_cluster_stop             cancels the jobs, stops the daemons it started (by pid)
#   slurm_wait_job ID SECONDS      waits until job ID (or every task of an array) has ended;
#                                  prints its final state(s)

SLURM_CLUSTER_DIR=""
SLURM_CLUSTER_PIDS=()

slurm_cluster_missing() {
  if [ "$(id -u)" -ne 0 ]; then echo "not root (slurmctld, slurmd and munged run as root here)"; return; fi
  local c
  for c in munged slurmctld slurmd sbatch squeue scancel scontrol sinfo; do
    if ! command -v "$c" >/dev/null 2>&1 && [ ! -x "/usr/sbin/$c" ]; then
      echo "$c not found (Debian packages slurm-wlm and munge; scripts/setup installs them)"
      return
    fi
  done
}

_slurm_free_port() { # a TCP port nothing listens on
  local p
  while :; do
    p=$((20000 + RANDOM % 30000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then echo "$p"; return; fi
  done
}

_slurm_log() { echo "slurm-cluster: $*" >&2; }

slurm_cluster_start() {
  local d=$1 host cpus p1 p2 i
  PATH=$PATH:/usr/sbin
  SLURM_CLUSTER_DIR=$d
  mkdir -p "$d/state" "$d/spool" "$d/munge"
  chmod 755 "$d" "$d/munge"
  head -c 1024 /dev/urandom >"$d/munge/munge.key"
  chmod 400 "$d/munge/munge.key"
  munged -f --key-file="$d/munge/munge.key" --socket="$d/munge/munge.sock" \
    --pid-file="$d/munge/munged.pid" --log-file="$d/munge/munged.log" --seed-file="$d/munge/seed" ||
    { _slurm_log "munged failed to start: $(tail -n 3 "$d/munge/munged.log" 2>/dev/null)"; return 1; }
  SLURM_CLUSTER_PIDS+=("$(cat "$d/munge/munged.pid")")
  host=$(hostname -s)
  cpus=$(nproc)
  p1=$(_slurm_free_port)
  p2=$(_slurm_free_port)
  while [ "$p2" = "$p1" ]; do p2=$(_slurm_free_port); done
  cat >"$d/slurm.conf" <<CONF
ClusterName=cubisttest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$p1
SlurmdPort=$p2
AuthType=auth/munge
AuthInfo=socket=$d/munge/munge.sock
CredType=cred/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$d/slurm.conf
  slurmctld -c -f "$SLURM_CONF" || { _slurm_log "slurmctld failed: $(tail -n 3 "$d/slurmctld.log" 2>/dev/null)"; return 1; }
  for i in $(seq 50); do [ -s "$d/slurmctld.pid" ] && break; sleep 0.1; done
  SLURM_CLUSTER_PIDS+=("$(cat "$d/slurmctld.pid")")
  slurmd -f "$SLURM_CONF" -N "$host" || { _slurm_log "slurmd failed: $(tail -n 3 "$d/slurmd.log" 2>/dev/null)"; return 1; }
  for i in $(seq 50); do [ -s "$d/slurmd.pid" ] && break; sleep 0.1; done
  SLURM_CLUSTER_PIDS+=("$(cat "$d/slurmd.pid")")
  for i in $(seq 300); do
    case $(sinfo -h -o %T 2>/dev/null) in idle*) _slurm_log "node $host idle ($cpus CPUs, ports $p1 $p2)"; return 0 ;; esac
    sleep 0.1
  done
  _slurm_log "the node did not become idle in 30 s: $(sinfo 2>&1 | tail -n 1); slurmd.log: $(tail -n 3 "$d/slurmd.log")"
  return 1
}

slurm_cluster_stop() {
  [ -n "$SLURM_CLUSTER_DIR" ] || return 0
  local i p alive
  if [ -n "${SLURM_CONF:-}" ] && [ ${#SLURM_CLUSTER_PIDS[@]} -ge 3 ]; then
    scancel --full --quiet --user=root 2>/dev/null || true
    for i in $(seq 50); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.1; done
  fi
  # slurmd, slurmctld, munged: the reverse order of their start, each by its pid.
  for ((i = ${#SLURM_CLUSTER_PIDS[@]} - 1; i >= 0; i--)); do
    p=${SLURM_CLUSTER_PIDS[i]}
    [ -n "$p" ] && kill "$p" 2>/dev/null || continue
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && kill -9 "$p" 2>/dev/null
  done
  alive=()
  for p in "${SLURM_CLUSTER_PIDS[@]}"; do
    # a zombie (reaped by its parent later) is stopped
    if kill -0 "$p" 2>/dev/null && ! grep -q '^State:.*Z' "/proc/$p/status" 2>/dev/null; then alive+=("$p"); fi
  done
  [ ${#alive[@]} -eq 0 ] || _slurm_log "still running after stop: ${alive[*]}"
  SLURM_CLUSTER_PIDS=()
  SLURM_CLUSTER_DIR=""
}

slurm_wait_job() { # ID SECONDS
  local id=$1 limit=$2 end=$((SECONDS + $2)) states
  while [ $SECONDS -lt $end ]; do
    states=$(scontrol show job "$id" -o 2>/dev/null | sed -n 's/.* JobState=\([A-Z_]*\) .*/\1/p' | sort | uniq -c | awk '{print $2 "x" $1}' | paste -sd' ' -)
    if [ -n "$states" ] && ! echo "$states" | grep -qE 'PENDING|RUNNING|CONFIGURING|COMPLETING|SUSPENDED|REQUEUED|RESIZING'; then
      echo "$states"
      return 0
    fi
    sleep 0.2
  done
  _slurm_log "job $id did not end in $limit s: $states"
  return 1
}
