#!/usr/bin/python3
"""The Python package's speed (not a test; figures in docs/python.md):

1. lapmesh.eigs on a ~100k-vertex mesh against `lapmesh spectrum` on the same mesh, and SciPy's
   shift-invert eigsh on the same L and M, in one run, alternating (median of --repeat runs);
2. the client's filter round trip (lowpass, float32 answer) on a cached 100k basis against the
   same request from Node (fetch, keep-alive), alternating batches.

usage: PYTHONPATH=build/python bench/bench_python.py [--mesh fandisk-x16] [--k 50] [--repeat 3]
                                                    [--requests 60]
Run it with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset (both sides pick their own kernels, as
for users): env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE ...
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg

import lapmesh

ROOT = Path(__file__).resolve().parents[1]
BINARY = ROOT / "build" / "cli" / "lapmesh"

NODE_ROUND_TRIPS = r"""
const [url, id, count] = process.argv.slice(1);
const body = JSON.stringify({type: 'lowpass', k: 50});
const times = [];
for (let i = 0; i <= Number(count); ++i) {  // the first (connection, warm-up) is not counted
  const start = performance.now();
  const response = await fetch(`${url}/api/meshes/${id}/filter`, {method: 'POST', body,
    headers: {'Content-Type': 'application/json', Accept: 'application/octet-stream'}});
  const bytes = await response.arrayBuffer();
  if (response.status !== 200 || bytes.byteLength === 0) throw new Error(`status ${response.status}`);
  if (i > 0) times.push(performance.now() - start);
}
console.log(JSON.stringify(times));
"""


def mesh_file(name, work):
    base, _, times = name.partition("-x")
    source = ROOT / "tests" / "data" / "meshes" / f"{base}.obj"
    if not times:
        return source
    out = Path(work) / f"{name}.obj"
    subprocess.run([sys.executable, ROOT / "bench" / "subdivide_obj.py", source, out,
                    str(int(math.log(int(times), 4)))], check=True)
    return out


def cli_spectrum(path, k, work):
    start = time.perf_counter()
    subprocess.run([BINARY, "spectrum", path, "--k", str(k), "--json", f"{work}/s.json"],
                   check=True, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    seconds = json.load(open(f"{work}/s.json"))["seconds"]
    return wall, sum(seconds.values())


def scipy_eigsh(L, M, k):
    sigma = -2.0 * math.pi / M.diagonal().sum()  # lapmesh's shift rule (bench/scipy_eigsh.py)
    start = time.perf_counter()
    scipy.sparse.linalg.eigsh(L.tocsc(), k=k, M=M.tocsc(), sigma=sigma, which="LM", tol=1e-8)
    return time.perf_counter() - start


def median_ms(values):
    return 1000 * statistics.median(values)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--mesh", default="fandisk-x16")
    parser.add_argument("--k", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--requests", type=int, default=60)
    parser.add_argument("--no-scipy", action="store_true")
    args = parser.parse_args()
    for name in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
        if name in os.environ:
            sys.exit(f"unset {name} (env -u {name} ...): both sides pick their own kernels")
    with tempfile.TemporaryDirectory(prefix="lapmesh-bench-python-") as work:
        path = mesh_file(args.mesh, work)
        V, F, report = lapmesh.read(path)
        print(f"{args.mesh}: {report['vertices']} vertices, k = {args.k}; load average "
              f"{os.getloadavg()[0]:.1f} at the start", flush=True)
        L, M = lapmesh.laplacian(V, F), lapmesh.mass(V, F)
        cli_wall, cli_solve, ours, theirs = [], [], [], []
        for _ in range(args.repeat):
            wall, solve = cli_spectrum(path, args.k, work)
            cli_wall.append(wall)
            cli_solve.append(solve)
            start = time.perf_counter()
            lapmesh.eigs(V, F, k=args.k)
            ours.append(time.perf_counter() - start)
            if not args.no_scipy:
                theirs.append(scipy_eigsh(L, M, args.k))
        print("| side | median of runs (s) | runs |\n|---|---:|---|")
        rows = [("`lapmesh spectrum` (assembly + factorisation + iterations)", cli_solve),
                ("`lapmesh spectrum` (process wall time, reading the OBJ included)", cli_wall),
                ("`lapmesh.eigs` (call wall time)", ours)]
        if theirs:
            rows.append(("SciPy `eigsh` shift-invert (tol 1e-8)", theirs))
        for label, values in rows:
            print(f"| {label} | {statistics.median(values):.2f} | "
                  f"{', '.join(f'{v:.2f}' for v in values)} |")
        # Each pair ran back to back, so its ratio is less exposed to the machine's other load.
        ratios = [a / b for a, b in zip(ours, cli_solve)]
        print(f"lapmesh.eigs / lapmesh spectrum: medians {statistics.median(ours) / statistics.median(cli_solve):.3f}, "
              f"median of the pairs' ratios {statistics.median(ratios):.3f} "
              f"({', '.join(f'{r:.3f}' for r in ratios)})\n", flush=True)

        server = subprocess.Popen([BINARY, "serve", "--port", "0", "--data-dir", f"{work}/data"],
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                  env={k: v for k, v in os.environ.items()
                                       if not k.startswith("LAPMESH_")})
        try:
            url = next(line for line in server.stdout if "listening on" in line).split()[-1]
            url = url.rstrip("/")
            client = lapmesh.Client(url)
            mesh = client.upload(path)
            mesh.spectrum(k=50, progress=False)
            mesh.filter("lowpass", k=50)  # the coefficients cached
            python_ms, node_ms = [], []
            batches = 3
            for _ in range(batches):
                mesh.filter("lowpass", k=50)  # as Node's first request, not counted
                for _ in range(args.requests // batches):
                    start = time.perf_counter()
                    mesh.filter("lowpass", k=50)
                    python_ms.append(time.perf_counter() - start)
                done = subprocess.run(["node", "--input-type=module", "-e", NODE_ROUND_TRIPS, url,
                                       mesh.id, str(args.requests // batches)],
                                      capture_output=True, text=True, check=True)
                node_ms += [t / 1000 for t in json.loads(done.stdout)]
            print("| client | median round trip (ms) | p90 (ms) | requests |\n|---|---:|---:|---:|")
            for label, values in (("lapmesh.Client (Python, http.client)", python_ms),
                                  ("Node fetch", node_ms)):
                p90 = 1000 * sorted(values)[int(0.9 * (len(values) - 1))]
                print(f"| {label} | {median_ms(values):.1f} | {p90:.1f} | {len(values)} |")
            print(f"Python / Node: {median_ms(python_ms) / median_ms(node_ms):.3f}; load average "
                  f"{os.getloadavg()[0]:.1f} at the end")
        finally:
            server.terminate()
            server.wait(30)


if __name__ == "__main__":
    main()
