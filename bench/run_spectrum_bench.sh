#!/usr/bin/env bash
# Eigenbasis benchmark: lapmesh spectrum against SciPy's eigsh on the same matrices, in the same
# run, and prints a markdown table. Both sides run with OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE
# unset (OpenBLAS picks its own kernels, as it does for users).
#
#   bench/run_spectrum_bench.sh [--meshes "spot nefertiti fandisk-x16"] [--ks "50 200"]
#                               [--methods "auto lanczos block"] [--laplacian cotan|graph]
#                               [--no-scipy] [--repeat N]
# --repeat N runs each side N times, alternating, and reports each side's median run (this VM's
# timings drift by 10-20 % between runs).
# Mesh names: the meshes in tests/data/meshes without .obj, or NAME-x4 / NAME-x16 for one / two midpoint
# subdivisions (fandisk-x16: 103,594 vertices; stanford-bunny-x4: 139,122, the issue's ~134k
# size; nefertiti-x4: 199,876). Each row ends with the load average before and after it.
# The split of the block method's iterations: build/bench/bench_spectrum_split (one run). The default set is quick;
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
repeat=1
while [ $# -gt 0 ]; do
  case "$1" in
    --meshes) meshes=$2; shift 2 ;;
    --ks) ks=$2; shift 2 ;;
    --methods) methods=$2; shift 2 ;;
    --laplacian) laplacian=$2; shift 2 ;;
    --no-scipy) scipy=0; shift ;;
    --repeat) repeat=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
lapmesh=build/cli/lapmesh
[ -x "$lapmesh" ] || { echo "build lapmesh first (scripts/setup.sh)" >&2; exit 2; }
test_data=$(cd "$(dirname "$0")/.." && pwd)/tests/data
work=$(mktemp -d /tmp/lapmesh-bench-XXXXXX)
trap 'rm -rf "$work"' EXIT
# Debian's python3 has python3-numpy/python3-scipy (a pyenv python on PATH may not).
python=${LAPMESH_PYTHON:-/usr/bin/python3}
run() { env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$@"; }

echo "| mesh | vertices | k | method | lapmesh factorisation s | lapmesh total s | lapmesh peak MB | SciPy splu s | SciPy eigsh s | SciPy peak MB | SciPy / lapmesh | max rel. eigenvalue diff | load |"
echo "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"
# The 1-minute load average (/proc/loadavg) before and after a row's runs: the machine has 2
# cores, so a row measured above ~1 shares them and its times are upper bounds.
load() { cut -d' ' -f1 /proc/loadavg; }
for name in $meshes; do
  base=${name%-x*}
  obj=$test_data/meshes/$base.obj
  case "$name" in
    *-x4) "$python" bench/subdivide_obj.py "$obj" "$work/$name.obj" 1; obj=$work/$name.obj ;;
    *-x16) "$python" bench/subdivide_obj.py "$obj" "$work/$name.obj" 2; obj=$work/$name.obj ;;
  esac
  run "$lapmesh" operators "$obj" --laplacian "$laplacian" --out "$work/$name" 2>/dev/null
  for k in $ks; do
    for method in $methods; do
      load_before=$(load)
      for run_index in $(seq "$repeat"); do
        if [ "$scipy" = 1 ]; then
          run "$python" bench/scipy_eigsh.py "$work/$name" "$k" > "$work/scipy.$run_index.json"
        else
          echo '{"eigenvalues": [], "seconds": {"factorization": null, "eigsh": null}, "peak_memory_mb": null}' > "$work/scipy.$run_index.json"
        fi
        run "$lapmesh" spectrum "$obj" --laplacian "$laplacian" --k "$k" --method "$method" \
          --json "$work/ours.$run_index.json" 2>/dev/null
      done
      python3 - "$name" "$k" "$method" "$work" "$repeat" "$load_before" "$(load)" <<'PY'
import json, sys
name, k, method, work, repeat, load_before, load_after = sys.argv[1:8]
total_of = lambda run: run["seconds"]["assembly"] + run["seconds"]["factorization"] + run["seconds"]["iterations"]
def median_run(prefix, key):
    runs = sorted((json.load(open(f"{work}/{prefix}.{i}.json")) for i in range(1, int(repeat) + 1)), key=key)
    return runs[len(runs) // 2]
ours = median_run("ours", total_of)
theirs = median_run("scipy", lambda run: run["seconds"]["eigsh"] or 0)
s = ours["seconds"]
total = total_of(ours)
fmt = lambda x, spec: "–" if x is None else format(x, spec)
sc = theirs["seconds"]
ratio = None if sc["eigsh"] is None else sc["eigsh"] / total
diff = None
if theirs["eigenvalues"]:
    diff = max(abs(a - b) / max(abs(b), ours["eigenvalues"][1]) for a, b in zip(ours["eigenvalues"], theirs["eigenvalues"]))
print(f"| {name} | {ours['vertices']:,} | {k} | {method} | {s['factorization']:.2f} | {total:.2f} | {ours['peak_memory_mb']:.0f} | "
      f"{fmt(sc['factorization'], '.2f')} | {fmt(sc['eigsh'], '.2f')} | {fmt(theirs['peak_memory_mb'], '.0f')} | "
      f"{fmt(ratio, '.1f')} | {fmt(diff, '.1e')} | {load_before}–{load_after} |")
PY
    done
  done
done
