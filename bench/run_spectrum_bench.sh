#!/usr/bin/env bash
# Eigenbasis benchmark: lapmesh spectrum against SciPy's eigsh on the same matrices, in the same
# run, and prints a markdown table. Both sides run with OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE
# unset (OpenBLAS picks its own kernels, as it does for users).
#
#   bench/run_spectrum_bench.sh [--meshes "spot nefertiti fandisk-x16"] [--ks "50 200"]
#                               [--methods "auto lanczos block"] [--laplacian cotan|graph]
#                               [--no-scipy]
# Mesh names: the shared meshes without .obj, or NAME-x4 / NAME-x16 for one / two midpoint
# subdivisions (fandisk-x16: 103,594 vertices; nefertiti-x4: 199,876). The default set is quick;
# the full comparison is
#   --meshes "fandisk spot stanford-bunny nefertiti fandisk-x16 nefertiti-x4" --ks "50 200 1000"
# (hours with SciPy at k = 1000).
set -euo pipefail
cd "$(dirname "$0")/.."
meshes="spot nefertiti"
ks="50 200"
methods=auto
laplacian=cotan
scipy=1
while [ $# -gt 0 ]; do
  case "$1" in
    --meshes) meshes=$2; shift 2 ;;
    --ks) ks=$2; shift 2 ;;
    --methods) methods=$2; shift 2 ;;
    --laplacian) laplacian=$2; shift 2 ;;
    --no-scipy) scipy=0; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
lapmesh=build/server/lapmesh
[ -x "$lapmesh" ] || { echo "build lapmesh first (scripts/setup.sh)" >&2; exit 2; }
shared=${LAPMESH_SHARED_DIR:-../shared}
work=$(mktemp -d /tmp/lapmesh-bench-XXXXXX)
trap 'rm -rf "$work"' EXIT
# Debian's python3 has python3-numpy/python3-scipy (a pyenv python on PATH may not).
python=${LAPMESH_PYTHON:-/usr/bin/python3}
run() { env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$@"; }

echo "| mesh | vertices | k | method | lapmesh factorisation s | lapmesh total s | lapmesh peak MB | SciPy splu s | SciPy eigsh s | SciPy peak MB | SciPy / lapmesh | max rel. eigenvalue diff |"
echo "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"
for name in $meshes; do
  base=${name%-x*}
  obj=$shared/meshes/$base.obj
  case "$name" in
    *-x4) "$python" bench/subdivide_obj.py "$obj" "$work/$name.obj" 1; obj=$work/$name.obj ;;
    *-x16) "$python" bench/subdivide_obj.py "$obj" "$work/$name.obj" 2; obj=$work/$name.obj ;;
  esac
  run "$lapmesh" operators "$obj" --laplacian "$laplacian" --out "$work/$name" 2>/dev/null
  for k in $ks; do
    if [ "$scipy" = 1 ]; then
      run "$python" bench/scipy_eigsh.py "$work/$name" "$k" > "$work/scipy.json"
    else
      echo '{"eigenvalues": [], "seconds": {"factorization": null, "eigsh": null}, "peak_memory_mb": null}' > "$work/scipy.json"
    fi
    for method in $methods; do
      run "$lapmesh" spectrum "$obj" --laplacian "$laplacian" --k "$k" --method "$method" \
        --json "$work/ours.json" 2>/dev/null
      python3 - "$name" "$k" "$method" "$work/ours.json" "$work/scipy.json" <<'PY'
import json, sys
name, k, method = sys.argv[1:4]
ours, theirs = json.load(open(sys.argv[4])), json.load(open(sys.argv[5]))
s = ours["seconds"]
total = s["assembly"] + s["factorization"] + s["iterations"]
fmt = lambda x, spec: "–" if x is None else format(x, spec)
sc = theirs["seconds"]
ratio = None if sc["eigsh"] is None else sc["eigsh"] / total
diff = None
if theirs["eigenvalues"]:
    diff = max(abs(a - b) / max(abs(b), ours["eigenvalues"][1]) for a, b in zip(ours["eigenvalues"], theirs["eigenvalues"]))
print(f"| {name} | {ours['vertices']:,} | {k} | {method} | {s['factorization']:.2f} | {total:.2f} | {ours['peak_memory_mb']:.0f} | "
      f"{fmt(sc['factorization'], '.2f')} | {fmt(sc['eigsh'], '.2f')} | {fmt(theirs['peak_memory_mb'], '.0f')} | "
      f"{fmt(ratio, '.1f')} | {fmt(diff, '.1e')} |")
PY
    done
  done
done
