#!/bin/bash
# A Slurm job array over a list of meshes, one task per line (scripts/batch_item.sh does a task):
#   n=$(wc -l < meshes.txt); mkdir -p logs
#   sbatch --array=0-$((n - 1))%100 scripts/slurm_array.sbatch meshes.txt results
# (%100: at most 100 tasks at once.) Resubmitting the same array redoes only unfinished tasks.
#SBATCH --job-name=lapmesh
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --output=logs/lapmesh-%A_%a.out
set -euo pipefail
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export LAPMESH=${LAPMESH:-$SLURM_SUBMIT_DIR/build/cli/lapmesh}
exec "$SLURM_SUBMIT_DIR/scripts/batch_item.sh" "$SLURM_ARRAY_TASK_ID" "$1" "$2"
