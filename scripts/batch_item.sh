#!/usr/bin/env bash
# One task of a batch job array: the eigenbasis and a low-pass filter of the INDEX-th mesh (from 0)
# of LIST. The same command under every scheduler: Slurm passes $SLURM_ARRAY_TASK_ID
# (scripts/slurm_array.sbatch), a Kubernetes Indexed Job $JOB_COMPLETION_INDEX
# (docker/k8s-indexed-job.yaml; the image has this script as lapmesh-batch-item).
#   scripts/batch_item.sh INDEX LIST OUTDIR
# LIST has one mesh path a line (relative to LIST's folder); file names must be unique. Writes
#   OUTDIR/NAME.spectrum.json   `lapmesh spectrum --json` (eigenvalues, timings, peak memory)
#   OUTDIR/NAME.basis           the eigenbasis (reusable: lapmesh filter --basis)
#   OUTDIR/NAME.lowpass.obj     the mesh low-pass filtered with the first LAPMESH_LOWPASS pairs
# Each file is written under a temporary name and renamed, so a killed task leaves no partial
# output; a task whose outputs all exist does nothing, so a requeued or repeated array redoes only
# what is missing. Exit status: 0 done or already done, 2 bad arguments or a bad mesh, 1 otherwise.
# Environment: LAPMESH (the binary; default lapmesh on PATH), LAPMESH_LAPLACIAN (cotan),
# LAPMESH_K (eigenpairs, 100), LAPMESH_LOWPASS (frequencies kept, 50; at most LAPMESH_K).
set -euo pipefail

[ $# -eq 3 ] || { echo "usage: $0 INDEX LIST OUTDIR" >&2; exit 2; }
index=$1 list=$2 out=$3
lapmesh=${LAPMESH:-lapmesh}
k=${LAPMESH_K:-100}
lowpass=${LAPMESH_LOWPASS:-50}
laplacian=${LAPMESH_LAPLACIAN:-cotan}
[[ $index =~ ^[0-9]+$ ]] || { echo "batch_item: INDEX must be a number, got '$index'" >&2; exit 2; }
[ -r "$list" ] || { echo "batch_item: cannot read $list" >&2; exit 2; }
mesh=$(sed -n "$((index + 1))p" "$list")
[ -n "$mesh" ] || { echo "batch_item: $list has no line $((index + 1)) (INDEX $index)" >&2; exit 2; }
case $mesh in /*) ;; *) mesh="$(dirname "$list")/$mesh" ;; esac
name=$(basename "$mesh")
name=${name%.*}

mkdir -p "$out"
spectrum="$out/$name.spectrum.json" basis="$out/$name.basis" filtered="$out/$name.lowpass.obj"
if [ -f "$spectrum" ] && [ -f "$basis" ] && [ -f "$filtered" ]; then
  echo "batch_item $index: $name already done"
  exit 0
fi
tmp="$out/.tmp-$name-$$"
trap 'rm -f "$tmp".*' EXIT
echo "batch_item $index: $mesh (k = $k, $laplacian)"
"$lapmesh" spectrum "$mesh" --laplacian "$laplacian" --k "$k" --json "$tmp.json" --basis "$tmp.basis"
"$lapmesh" filter "$mesh" --type lowpass --k "$lowpass" --laplacian "$laplacian" --basis "$tmp.basis" --out "$tmp.obj"
# The spectrum last: its presence says the task finished.
mv "$tmp.basis" "$basis"
mv "$tmp.obj" "$filtered"
mv "$tmp.json" "$spectrum"
