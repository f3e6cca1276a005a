#!/usr/bin/env bash
# Bring up a throw-away single-node Slurm cluster on this machine (munged + slurmctld + slurmd),
# for the sharded-forecast test and for trying `scripts/slurm-array.sh` by hand.
#
# Usage:
#   scripts/slurm-up.sh [RUN_DIR]        # RUN_DIR defaults to a new mktemp -d directory
#   . RUN_DIR/env                        # exports SLURM_CONF (and TRACKDET_SLURM_RUN_DIR)
#   sbatch --wrap hostname ...
#   scripts/slurm-down.sh RUN_DIR        # kills the daemons by their recorded PIDs
#
# The last line printed on stdout is RUN_DIR (everything else goes to stderr), so a caller can do
#   run_dir=$(scripts/slurm-up.sh | tail -n 1)
#
# Environment (all optional):
#   SLURM_UP_TIMEOUT      seconds to wait for the node to become idle (default 60)
#   SLURM_UP_NO_INSTALL=1 do not apt-get install missing packages (fail instead)
#   SLURMCTLD_PORT / SLURMD_PORT   ports (default 6817 / 6818)
#   SLURM_UP_CPUS         CPUs the node offers (default 2, or nproc if smaller)
#
# What this machine needed, and why (found by trying; Debian 12, slurm-wlm 22.05, munge 0.5.15,
# running as root in a container without systemd and with only partial cgroups):
#   * No systemd: the Debian packages install but start nothing, so each daemon is started here in
#     the foreground (`munged -F`, `slurmctld -D`, `slurmd -D`), backgrounded by this script with
#     stdio sent to log files (otherwise a caller that captures our stdout, e.g. a Rust test via
#     Command::output, would wait forever on the inherited pipe), and `$!` recorded in
#     RUN_DIR/pids/*.pid; slurm-down.sh kills exactly those PIDs.
#   * Nothing under /etc or /run is touched: munged gets its own socket, key copy, pid, seed and
#     log under RUN_DIR (`munged --force` because it runs as root), and slurm.conf points Slurm at
#     that socket with AuthInfo=socket=... (22.05 has no CredInfo key; cred/munge reads AuthInfo). Clients find the cluster via SLURM_CONF=RUN_DIR/slurm.conf
#     (without it they try a DNS SRV lookup for the controller and fail).
#   * No cgroups: ProctrackType=proctrack/linuxproc, TaskPlugin=task/none,
#     JobAcctGatherType=jobacct_gather/none; no accounting storage, no job completion log.
#   * The host name must resolve: NodeName and SlurmctldHost are `hostname -s`, with
#     NodeAddr/ControlAddr 127.0.0.1 so nothing needs DNS.
#   * ReturnToService=2 so a node that was DOWN (e.g. a stale state dir) comes back by itself;
#     the state dir is fresh anyway (RUN_DIR/state), and slurmctld starts with -c (clear state).
#   * SlurmUser=root / SlurmdUser=root: we are root and there is no slurm user to own the dirs.
set -euo pipefail

log() { echo "slurm-up: $*" >&2; }
die() { echo "slurm-up: error: $*" >&2; exit 1; }

timeout_s=${SLURM_UP_TIMEOUT:-60}
ctld_port=${SLURMCTLD_PORT:-6817}
slurmd_port=${SLURMD_PORT:-6818}
# 2 CPUs, or fewer on a smaller machine: slurmd drains a node configured with more than it has.
ncpu=$(nproc)
cpus=${SLURM_UP_CPUS:-$((ncpu < 2 ? ncpu : 2))}

# --- install (only what is missing) -----------------------------------------------------------
export PATH="$PATH:/usr/sbin:/sbin"
need_install() {
    for c in munged slurmctld slurmd sbatch sinfo squeue scontrol; do
        command -v "$c" >/dev/null 2>&1 || [ -x "/usr/sbin/$c" ] || return 0
    done
    return 1
}
if need_install; then
    [ "${SLURM_UP_NO_INSTALL:-0}" = 1 ] && die "Slurm/munge not installed and SLURM_UP_NO_INSTALL=1"
    [ "$(id -u)" = 0 ] || die "Slurm/munge not installed and not root: apt-get install slurm-wlm munge"
    log "installing slurm-wlm munge (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    # Bounded: 3 attempts, each step under `timeout`; wait up to 120 s for another apt's lock.
    # `apt-get update` runs once (again only if it is what failed).
    apt_opts=(-q -o DPkg::Lock::Timeout=120 -o Acquire::Retries=3)
    ok=0
    updated=0
    for attempt in 1 2 3; do
        if [ "$updated" = 1 ] || timeout 300 apt-get "${apt_opts[@]}" update >&2; then
            updated=1
            if timeout 600 apt-get "${apt_opts[@]}" install -y slurm-wlm munge >&2; then
                ok=1
                break
            fi
        fi
        log "apt attempt $attempt failed; retrying in $((attempt * 10)) s"
        sleep $((attempt * 10))
    done
    [ "$ok" = 1 ] || die "apt-get install slurm-wlm munge failed 3 times"
fi
# --- run dir ----------------------------------------------------------------------------------
if [ $# -ge 1 ]; then
    run_dir=$1
    mkdir -p "$run_dir"
else
    run_dir=$(mktemp -d "${TMPDIR:-/tmp}/trackdet-slurm.XXXXXX")
fi
run_dir=$(cd "$run_dir" && pwd -P)
# munged refuses group/world-writable directories on the way to its socket, key and logs, and
# warns unless everyone can traverse to the socket.
chmod 0755 "$run_dir"
mkdir -p "$run_dir"/{pids,log,state,spool,munge}
chmod 0755 "$run_dir/munge"
host=$(hostname -s)

# A half-started cluster from an earlier attempt in the same dir: stop it first.
if compgen -G "$run_dir/pids/*.pid" >/dev/null; then
    log "stopping daemons left in $run_dir"
    "$(dirname "$0")/slurm-down.sh" --keep "$run_dir" || true
fi

on_fail() {
    local rc=$?
    [ $rc = 0 ] && return
    echo "slurm-up: FAILED (exit $rc); daemon logs from $run_dir/log:" >&2
    for f in "$run_dir"/log/*; do
        [ -f "$f" ] || continue
        echo "----- $f (last 40 lines) -----" >&2
        tail -n 40 "$f" >&2 || true
    done
    "$(dirname "$0")/slurm-down.sh" --keep "$run_dir" >&2 || true
    echo "slurm-up: logs kept in $run_dir/log" >&2
}
trap on_fail EXIT

# --- munge ------------------------------------------------------------------------------------
key=$run_dir/munge/munge.key
if [ -r /etc/munge/munge.key ]; then
    cp /etc/munge/munge.key "$key"
else
    # The package's postinst normally creates /etc/munge/munge.key; make our own if it did not.
    dd if=/dev/urandom of="$key" bs=1 count=1024 status=none
fi
chmod 0400 "$key"
socket=$run_dir/munge/munge.socket
munged --force --foreground \
    --socket="$socket" --key-file="$key" \
    --pid-file="$run_dir/munge/munged.pid" --seed-file="$run_dir/munge/munged.seed" \
    --log-file="$run_dir/log/munged.log" \
    </dev/null >>"$run_dir/log/munged.out" 2>&1 &
echo $! >"$run_dir/pids/munged.pid"
for _ in $(seq 1 50); do
    [ -S "$socket" ] && break
    kill -0 "$(cat "$run_dir/pids/munged.pid")" 2>/dev/null || die "munged exited at start"
    sleep 0.1
done
[ -S "$socket" ] || die "munged did not create $socket within 5 s"
munge --socket="$socket" -n </dev/null | unmunge --socket="$socket" >/dev/null ||
    die "munge/unmunge round trip failed"
log "munged up (pid $(cat "$run_dir/pids/munged.pid"))"

# --- slurm.conf -------------------------------------------------------------------------------
conf=$run_dir/slurm.conf
cat >"$conf" <<EOF
# Single-node throw-away cluster written by scripts/slurm-up.sh
ClusterName=trackdet
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$run_dir/state
SlurmdSpoolDir=$run_dir/spool/slurmd-%n
SlurmctldPidFile=$run_dir/state/slurmctld.pid
SlurmdPidFile=$run_dir/spool/slurmd-%n.pid
SlurmctldLogFile=$run_dir/log/slurmctld.log
SlurmdLogFile=$run_dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=300
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
cat >"$run_dir/env" <<EOF
export SLURM_CONF=$conf
export TRACKDET_SLURM_RUN_DIR=$run_dir
EOF
export SLURM_CONF=$conf

# --- slurmctld, slurmd ------------------------------------------------------------------------
slurmctld -D -c -f "$conf" </dev/null >>"$run_dir/log/slurmctld.out" 2>&1 &
echo $! >"$run_dir/pids/slurmctld.pid"
slurmd -D -f "$conf" -N "$host" </dev/null >>"$run_dir/log/slurmd.out" 2>&1 &
echo $! >"$run_dir/pids/slurmd.pid"

# --- wait for the node ------------------------------------------------------------------------
start=$SECONDS
state=
while :; do
    for d in slurmctld slurmd; do
        kill -0 "$(cat "$run_dir/pids/$d.pid")" 2>/dev/null || die "$d exited at start"
    done
    state=$(sinfo -h -n "$host" -o '%T' 2>/dev/null | head -n 1 || true)
    case $state in
    idle) break ;;
    down* | drain* | fail*)
        # ReturnToService=2 should make this transient; help it along once.
        scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
        ;;
    esac
    [ $((SECONDS - start)) -lt "$timeout_s" ] ||
        die "node $host not idle after ${timeout_s} s (state: '${state:-no answer}')"
    sleep 0.5
done
log "node $host idle after $((SECONDS - start)) s (munged $(cat "$run_dir/pids/munged.pid"), slurmctld $(cat "$run_dir/pids/slurmctld.pid"), slurmd $(cat "$run_dir/pids/slurmd.pid"))"
trap - EXIT
echo "$run_dir"
