#!/usr/bin/env bash
#SBATCH --job-name=trackdet
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --output=slurm-%A_%a.out
#
# Run one shard of a trackdet forecast as one task of a Slurm job array.
#
# Every #SBATCH line above is a default: options given to sbatch on the command line win, e.g.
# `sbatch --cpus-per-task=8 --time=1-00:00:00 --partition=long ...`.
#
# Usage (N shards, shard K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN, so use --array=0-(N-1)
# or any contiguous range):
#
#   export TRACKDET=$PWD/target/release/trackdet   # binary (default: `trackdet` on PATH)
#   export SCENARIO=$PWD/scenarios/my.toml         # scenario file (default: embedded default)
#   export PARTS=$PWD/parts/my                     # part dirs go to $PARTS/part-<task id>
#   sbatch --array=0-7 --wait scripts/slurm-array.sh          # 8 shards, wait for all of them
#   "$TRACKDET" merge "$PARTS"/part-* --out out/my            # combine into one forecast
#
# Without --wait, chain the merge as a dependent job:
#   jid=$(sbatch --parsable --array=0-7 scripts/slurm-array.sh)
#   sbatch --dependency=afterok:${jid%%;*} --wrap "$TRACKDET merge $PARTS/part-* --out out/my"
#
# sbatch exports the submitting shell's environment to the job (its default --export=ALL), which
# is how TRACKDET, SCENARIO, PARTS and TRACKDET_ARGS reach this script. Relative paths are taken
# from the submission directory (the job's working directory; change it with sbatch --chdir).
#
# Environment:
#   TRACKDET       trackdet binary                                    (default: trackdet)
#   SCENARIO       scenario TOML; empty or unset = the embedded default (default: unset)
#   PARTS          directory for the part directories                 (default: parts)
#   TRACKDET_ARGS  extra `trackdet run` arguments, split on spaces, e.g. "--realisations 400"
#   TRACKDET_THREADS  --threads value (default: SLURM_CPUS_PER_TASK, else 1)
#
# Re-submitting after a failure: the lead's `--resume` can be passed in TRACKDET_ARGS.
set -euo pipefail

: "${SLURM_ARRAY_TASK_ID:?not running as a Slurm array task: submit with sbatch --array=0-(N-1)}"
: "${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT not set (Slurm too old?)}"

trackdet=${TRACKDET:-trackdet}
parts=${PARTS:-parts}
threads=${TRACKDET_THREADS:-${SLURM_CPUS_PER_TASK:-1}}
part_dir=$parts/part-$SLURM_ARRAY_TASK_ID

args=(run)
[ -n "${SCENARIO:-}" ] && args+=("$SCENARIO")
args+=(--shard auto --out "$part_dir" --threads "$threads" --quiet)
if [ -n "${TRACKDET_ARGS:-}" ]; then
    read -r -a extra <<<"$TRACKDET_ARGS"
    args+=("${extra[@]}")
fi

mkdir -p "$parts"
echo "trackdet shard: task ${SLURM_ARRAY_TASK_ID} (min ${SLURM_ARRAY_TASK_MIN:-0}, count" \
    "${SLURM_ARRAY_TASK_COUNT}) of job ${SLURM_ARRAY_JOB_ID:-?} on $(hostname -s):" \
    "$trackdet ${args[*]}" >&2
start=$SECONDS
"$trackdet" "${args[@]}"
echo "trackdet shard: task ${SLURM_ARRAY_TASK_ID} done in $((SECONDS - start)) s -> $part_dir" >&2
