// Resident memory of `lapmesh serve` against its cache budget over many edit sessions (issue 11,
// item 8): each session is a new ROI (a new factorisation, evicting older ones) with a few ARAP
// drag frames, from several clients at once, so the HTTP threads allocate in parallel.
// usage: node bench/bench_memory.mjs BINARY MESH [SESSIONS=60] [CACHE_MB=64] [CLIENTS=4]
//   e.g. env MALLOC_ARENA_MAX=1 node bench/bench_memory.mjs build/cli/lapmesh tests/data/meshes/nefertiti.obj
// Prints VmRSS every 10 sessions and at the end, with /metrics' cache bytes.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const [binary, meshPath, sessionsText = '60', cacheText = '64', clientsText = '4'] =
  process.argv.slice(2);
if (!binary || !meshPath) {
  console.error('usage: node bench/bench_memory.mjs BINARY MESH [SESSIONS] [CACHE_MB] [CLIENTS]');
  process.exit(2);
}
const sessions = Number(sessionsText);
const RADIUS = Number(process.env.BENCH_RADIUS ?? 0.08); // the smallest ROI radius, of the diagonal
const clients = Number(clientsText);
const dataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'lapmesh-bench-memory-'));
const env = Object.fromEntries(
  Object.entries(process.env).filter(([name]) => !name.startsWith('LAPMESH_')),
);
const child = spawn(
  binary,
  ['serve', '--port', '0', '--data-dir', dataDir, '--cache-mb', cacheText],
  { stdio: ['ignore', 'pipe', 'inherit'], env },
);
const base = await new Promise((resolve, reject) => {
  let out = '';
  child.stdout.on('data', (chunk) => {
    out += chunk;
    const match = out.match(/listening on (http:\/\/\S+?)\/?\n/);
    if (match) resolve(match[1]);
  });
  child.on('exit', (code) => reject(new Error(`server exited ${code}`)));
});
const rssMb = () => {
  const status = fs.readFileSync(`/proc/${child.pid}/status`, 'utf8');
  const kb = (name) => Number(status.match(new RegExp(`${name}:\\s+(\\d+)`))[1]);
  return { rss: kb('VmRSS') / 1024, peak: kb('VmHWM') / 1024 };
};
const metric = async (name) => {
  const text = await (await fetch(`${base}/metrics`)).text();
  const line = text.split('\n').find((l) => l.startsWith(`${name} `));
  return line ? Number(line.split(' ')[1]) : NaN;
};

const mesh = await (
  await fetch(`${base}/api/meshes?name=${path.basename(meshPath)}`, {
    method: 'POST',
    body: fs.readFileSync(meshPath),
  })
).json();
const vertices = mesh.vertices;
const diagonal = Math.hypot(...mesh.bbox.max.map((x, i) => x - mesh.bbox.min[i]));
const edit = (body) =>
  fetch(`${base}/api/meshes/${mesh.id}/edit`, {
    method: 'POST',
    body: JSON.stringify(body),
    headers: { Accept: 'application/octet-stream', Connection: 'close' },
  }).then(async (r) => {
    await r.arrayBuffer();
    if (r.status !== 200) throw new Error(`edit: ${r.status}`);
  });

const start = Date.now();
let next = 0;
const report = (done) => {
  const { rss, peak } = rssMb();
  return metric('lapmesh_cache_bytes').then((cache) =>
    console.log(
      `${done} sessions: RSS ${rss.toFixed(0)} MB (peak ${peak.toFixed(0)} MB), cache ${(cache / 2 ** 20).toFixed(0)} MB, ` +
        `${((Date.now() - start) / 1000).toFixed(0)} s`,
    ),
  );
};
await Promise.all(
  Array.from({ length: clients }, async () => {
    while (next < sessions) {
      const s = next++;
      // A spread of centres and radii: factorisations of different sizes, each new.
      const center = Math.floor((s * 7919) % vertices);
      const roi = { center, radius: diagonal * (RADIUS + 0.04 * (s % 5)) };
      const drag = `bench-${s}`;
      for (let frame = 1; frame <= 3; ++frame)
        await edit({
          method: 'arap',
          roi,
          handles: [{ vertex: center, position: [0, 0.001 * frame, 0] }],
          iterations: 5,
          drag,
        }).catch(() =>
          edit({
            method: 'laplacian',
            roi,
            handles: [{ vertex: center, position: [0, 0.001 * frame, 0] }],
          }),
        );
      if ((s + 1) % 10 === 0) await report(s + 1);
    }
  }),
);
await new Promise((r) => setTimeout(r, 500));
await report(`after ${sessions}`);
child.kill('SIGTERM');
await new Promise((r) => child.on('exit', r));
fs.rmSync(dataDir, { recursive: true, force: true });
