#!/usr/bin/env bash
# Tear down a cluster started by scripts/slurm-up.sh: kill the daemons by the PIDs recorded in
# RUN_DIR/pids (slurmd, slurmctld, then munged), wait for them to exit (SIGKILL after 10 s), and
# remove RUN_DIR unless --keep is given or SLURM_KEEP=1.
#
# Usage: scripts/slurm-down.sh [--keep] RUN_DIR
#
# Only those PIDs are signalled, never processes found by name; a PID whose /proc/PID/comm no
# longer names the daemon (recycled PID) is left alone.
set -euo pipefail

keep=${SLURM_KEEP:-0}
if [ "${1:-}" = --keep ]; then
    keep=1
    shift
fi
[ $# = 1 ] || { echo "usage: $0 [--keep] RUN_DIR" >&2; exit 2; }
run_dir=$1
[ -d "$run_dir/pids" ] || { echo "slurm-down: $run_dir/pids not found: nothing to stop" >&2; exit 0; }

is_ours() { # PID NAME: PID is alive and still that daemon
    [ -r "/proc/$1/comm" ] && [ "$(cat "/proc/$1/comm" 2>/dev/null)" = "$2" ]
}

for d in slurmd slurmctld munged; do
    f=$run_dir/pids/$d.pid
    [ -f "$f" ] || continue
    pid=$(cat "$f")
    if is_ours "$pid" "$d"; then
        kill -TERM "$pid" 2>/dev/null || true
        for _ in $(seq 1 100); do
            is_ours "$pid" "$d" || break
            sleep 0.1
        done
        if is_ours "$pid" "$d"; then
            echo "slurm-down: $d ($pid) ignored SIGTERM for 10 s: SIGKILL" >&2
            kill -KILL "$pid" 2>/dev/null || true
        fi
        # Reap zombies of our own shell if any (no-op otherwise).
        wait "$pid" 2>/dev/null || true
        echo "slurm-down: stopped $d ($pid)" >&2
    fi
    rm -f "$f"
done

if [ "$keep" = 1 ]; then
    echo "slurm-down: kept $run_dir" >&2
else
    rm -rf "$run_dir"
fi
