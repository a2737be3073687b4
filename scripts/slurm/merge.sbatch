#!/usr/bin/env bash
# Merges the N task folders OUT/shard-0 .. OUT/shard-(N-1) of a cluster run into one
# dataset, OUT/dataset (new or empty), then validates it. submit.sh submits it with
# --dependency=afterok on the generate array, so it starts once every task succeeded.
#
#   sbatch --dependency=afterok:<array job id> scripts/slurm/merge.sbatch OUT N [DEST]
#
# Environment: MORPHGEN (the binary, default `morphgen` on PATH).
#SBATCH --job-name=morphgen-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --output=morphgen-merge-%j.out
set -euo pipefail

usage="usage: sbatch merge.sbatch OUT N [DEST]"
OUT=${1:?$usage}
N=${2:?$usage}
DEST=${3:-$OUT/dataset}
MORPHGEN=${MORPHGEN:-morphgen}
if ! [[ $N =~ ^[0-9]+$ ]] || ((N < 1)); then
  echo "error: N = $N: expected the number of tasks, 1 or more" >&2
  exit 2
fi
dirs=()
for ((i = 0; i < N; i++)); do
  dirs+=("$OUT/shard-$i")
done
"$MORPHGEN" merge "${dirs[@]}" --out "$DEST"
"$MORPHGEN" validate "$DEST"
