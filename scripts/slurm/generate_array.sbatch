#!/usr/bin/env bash
# One task of a cluster run: task I of N computes the shard files k with k mod N = I of a
# campaign into OUT/shard-I (`morphgen generate --shard I/N`). Submit with submit.sh, or:
#
#   sbatch --array=0-15 scripts/slurm/generate_array.sbatch CAMPAIGN OUT
#   sbatch --dependency=afterok:<array job id> scripts/slurm/merge.sbatch OUT 16
#
# The array must be 0-(N-1). A task is safe to repeat (requeue, node failure, a rerun of
# one index): it continues its folder with --resume and reuses every finished shard. To
# rerun some indices only, give N explicitly, since SLURM_ARRAY_TASK_COUNT then counts
# only the rerun ones:
#
#   sbatch --array=3,7 --export=ALL,MORPHGEN_SHARDS=16 scripts/slurm/generate_array.sbatch CAMPAIGN OUT
#
# Environment: MORPHGEN (the binary, default `morphgen` on PATH), MORPHGEN_SHARDS (N).
#SBATCH --job-name=morphgen-generate
#SBATCH --array=0-15
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=4
#SBATCH --time=12:00:00
#SBATCH --requeue
#SBATCH --output=morphgen-generate-%A_%a.out
set -euo pipefail

usage="usage: sbatch --array=0-(N-1) generate_array.sbatch CAMPAIGN OUT"
CAMPAIGN=${1:?$usage}
OUT=${2:?$usage}
MORPHGEN=${MORPHGEN:-morphgen}
I=${SLURM_ARRAY_TASK_ID:?not running as a Slurm array task ($usage)}
if [[ -n ${MORPHGEN_SHARDS:-} ]]; then
  N=$MORPHGEN_SHARDS
else
  N=${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT unset; set MORPHGEN_SHARDS=N}
  # With N taken from the array, the array must be exactly 0-(N-1).
  if [[ ${SLURM_ARRAY_TASK_MIN:-0} != 0 || ${SLURM_ARRAY_TASK_MAX:-$((N - 1))} != $((N - 1)) ]]; then
    echo "error: array ${SLURM_ARRAY_TASK_MIN}-${SLURM_ARRAY_TASK_MAX} with ${N} tasks is not 0-$((N - 1));" \
      "set MORPHGEN_SHARDS=N (the task count of the whole run) to rerun some indices" >&2
    exit 2
  fi
fi
if ! [[ $N =~ ^[0-9]+$ && $I =~ ^[0-9]+$ ]] || ((N < 1 || I >= N)); then
  echo "error: task index $I is not in 0..$((N - 1)) (N = $N)" >&2
  exit 2
fi
DIR=$OUT/shard-$I

# `generate --resume` starts a new or empty folder and continues one that holds a
# manifest. A task killed after creating its folder but before writing its first
# manifest leaves only generate's own leftovers, and generate refuses a non-empty folder
# without a manifest: clear exactly those, nothing else.
if [[ -d $DIR && ! -e $DIR/manifest.json ]]; then
  only_leftovers=1
  for f in "$DIR"/* "$DIR"/.[!.]*; do
    [[ -e $f ]] || continue
    case ${f##*/} in
      campaign.toml | campaign.tmp | manifest.tmp | .write-probe) ;;
      shards)
        for g in "$f"/* "$f"/.[!.]*; do
          [[ -e $g && $g != *.tmp ]] && only_leftovers=0
        done
        ;;
      *) only_leftovers=0 ;;
    esac
  done
  if ((only_leftovers)); then
    echo "$DIR: no manifest, only leftovers of a killed task: clearing them"
    rm -f "$DIR"/campaign.toml "$DIR"/campaign.tmp "$DIR"/manifest.tmp "$DIR"/.write-probe "$DIR"/shards/*.tmp
    rmdir "$DIR"/shards 2>/dev/null || true
  fi
fi

mkdir -p "$OUT"
echo "task $I/$N on $(hostname -s): $MORPHGEN generate $CAMPAIGN --out $DIR --shard $I/$N --resume"
exec "$MORPHGEN" generate "$CAMPAIGN" --out "$DIR" --shard "$I/$N" --resume \
  --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet
