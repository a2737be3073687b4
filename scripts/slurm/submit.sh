#!/usr/bin/env bash
# Submits a cluster run: a Slurm job array of N generate tasks (generate_array.sbatch,
# task I -> OUT/shard-I) and a merge job (merge.sbatch -> OUT/dataset) that runs once
# every task has succeeded (--dependency=afterok).
#
#   scripts/slurm/submit.sh CAMPAIGN OUT N [sbatch options for both jobs...]
#   e.g. MORPHGEN=$PWD/target/release/morphgen CPUS_PER_TASK=8 scripts/slurm/submit.sh \
#          configs/quickstart.toml /scratch/$USER/qs 32 --partition=compute --time=04:00:00
#
# Environment: MORPHGEN (binary path, default `morphgen` on PATH; exported to the jobs),
# CPUS_PER_TASK (threads per task, default 4), MAX_PARALLEL (cap on running tasks, the
# array's %P, default none). Prints ARRAY_JOB=<id> and MERGE_JOB=<id>.
#
# If a task fails, the merge job is not run (its dependency can never be met; clusters
# with kill_invalid_depend cancel it). Rerun the failed indices (they resume) and then
# the merge:
#   sbatch --array=<failed> --export=ALL,MORPHGEN_SHARDS=N,MORPHGEN=... generate_array.sbatch CAMPAIGN OUT
#   sbatch --dependency=afterok:<that job> merge.sbatch OUT N
set -euo pipefail

usage="usage: submit.sh CAMPAIGN OUT N [sbatch options...]"
if (($# < 3)); then
  echo "$usage" >&2
  exit 2
fi
CAMPAIGN=$1
OUT=$2
N=$3
shift 3
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if ! [[ $N =~ ^[0-9]+$ ]] || ((N < 1)); then
  echo "error: N = $N: expected the number of tasks, 1 or more" >&2
  exit 2
fi
if [[ ! -f $CAMPAIGN ]]; then
  echo "error: campaign $CAMPAIGN: no such file" >&2
  exit 2
fi
command -v sbatch >/dev/null || { echo "error: sbatch not found (is Slurm installed?)" >&2; exit 2; }
MORPHGEN=${MORPHGEN:-morphgen}
command -v "$MORPHGEN" >/dev/null || { echo "error: MORPHGEN=$MORPHGEN is not an executable" >&2; exit 2; }
if [[ $MORPHGEN == */* ]]; then
  MORPHGEN=$(cd "$(dirname "$MORPHGEN")" && pwd)/$(basename "$MORPHGEN")
fi
# Jobs may start in another working folder: pass absolute paths.
CAMPAIGN=$(cd "$(dirname "$CAMPAIGN")" && pwd)/$(basename "$CAMPAIGN")
mkdir -p "$OUT/logs"
OUT=$(cd "$OUT" && pwd)
array=0-$((N - 1))
if [[ -n ${MAX_PARALLEL:-} ]]; then
  array+="%$MAX_PARALLEL"
fi
array_job=$(sbatch --parsable --array="$array" --cpus-per-task="${CPUS_PER_TASK:-4}" \
  --export="ALL,MORPHGEN=$MORPHGEN,MORPHGEN_SHARDS=$N" \
  --output="$OUT/logs/generate-%A_%a.out" "$@" \
  "$here/generate_array.sbatch" "$CAMPAIGN" "$OUT")
array_job=${array_job%%;*}
merge_job=$(sbatch --parsable --dependency="afterok:$array_job" \
  --export="ALL,MORPHGEN=$MORPHGEN" \
  --output="$OUT/logs/merge-%j.out" "$@" \
  "$here/merge.sbatch" "$OUT" "$N")
merge_job=${merge_job%%;*}
echo "submitted $N generate tasks ($array) and a merge into $OUT/dataset; logs in $OUT/logs"
echo "ARRAY_JOB=$array_job"
echo "MERGE_JOB=$merge_job"
