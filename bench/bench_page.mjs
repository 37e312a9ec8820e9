// The page's speed in headless Chromium (SwiftShader) against the real `lapmesh serve`:
// first view of a freshly uploaded mesh, low-pass and eigenvector slider steps (input event to
// new positions/colours in the geometry), pick, and drag frames with a ~10k-vertex ROI (linear).
//
//   LAPMESH_BINARY=build/cli/lapmesh LAPMESH_SOURCE_DIR=$PWD LAPMESH_TEST_DATA_DIR=$PWD/tests/data \
//     node bench/bench_page.mjs [MESH.obj]
//
// Without MESH, stanford-bunny.obj subdivided once at edge midpoints (139k vertices, as in the
// README's HTTP figures) is made in a temporary folder.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { openPage, waitForState } from '../tests/web/browser.mjs';
import { testDataDir, waitForJob } from '../tests/server/harness.mjs';

let mesh = process.argv[2];
if (!mesh) {
  mesh = path.join(os.tmpdir(), 'lapmesh-bench-bunny-x4.obj');
  if (!fs.existsSync(mesh)) {
    fs.writeFileSync(mesh, subdivide(fs.readFileSync(path.join(testDataDir, 'meshes/stanford-bunny.obj'), 'utf8')));
  }
}
// Every triangle into four at its edge midpoints (bench/subdivide_obj.py's rule); OBJ text.
function subdivide(text) {
  const vertices = [], faces = [];
  for (const line of text.split('\n')) {
    const parts = line.trim().split(/\s+/);
    if (parts[0] === 'v') vertices.push(parts.slice(1, 4).map(Number));
    else if (parts[0] === 'f') faces.push(parts.slice(1, 4).map((p) => parseInt(p, 10) - 1));
  }
  const midpoints = new Map();
  const mid = (a, b) => {
    const key = a < b ? `${a},${b}` : `${b},${a}`;
    if (!midpoints.has(key)) { vertices.push(vertices[a].map((x, i) => (x + vertices[b][i]) / 2)); midpoints.set(key, vertices.length - 1); }
    return midpoints.get(key);
  };
  const out = [];
  for (const [a, b, c] of faces) {
    const ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.push([a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]);
  }
  return vertices.map((v) => `v ${v.join(' ')}`).join('\n') + '\n' + out.map((f) => `f ${f.map((i) => i + 1).join(' ')}`).join('\n') + '\n';
}

const K = 50;
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
const p90 = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.min(s.length - 1, Math.floor(s.length * 0.9))]; };
const fmt = (xs) => `median ${median(xs).toFixed(1)} ms, p90 ${p90(xs).toFixed(1)} ms (n = ${xs.length})`;

const ctx = await openPage({ viewport: { width: 1280, height: 800 } });
const { page, server } = ctx;
const api = (route, init = {}) => fetch(server.url + route, { ...init, headers: { Connection: 'close', ...(init.headers ?? {}) } });
const light = () => page.evaluate(() => window.lapmesh.light());
try {
  await waitForState(page, () => true);
  // First view: file input to the first frame showing the mesh.
  const start = Date.now();
  await page.locator('#file-input').setInputFiles(mesh);
  await page.waitForFunction(() => window.lapmesh.light().meshId && window.lapmesh.light().framesSinceOpen > 0, null, { timeout: 120000, polling: 'raf' });
  const firstView = Date.now() - start;
  const info = await light();
  console.log(`mesh: ${path.basename(mesh)}, ${info.vertexCount} vertices`);
  console.log(`first view (file input to first frame): ${firstView} ms; ${JSON.stringify(info.openTimings)}`);

  const id = info.meshId;
  const job = await (await api(`/api/meshes/${id}/spectra`, { method: 'POST', body: JSON.stringify({ laplacian: 'cotan', k: K }),
    headers: { 'Content-Type': 'application/json' } })).json();
  if (job.job) await waitForJob((route) => api(route), job.job.url, 600000);
  await page.goto(`${server.url}/#mesh=${id}&panel=filter`);
  await page.reload();
  await page.waitForFunction((k) => window.lapmesh.light().spectrumCount === k, K, { timeout: 120000 });

  // One slider step at a time: set the value, wait for its answer to be in the geometry.
  const step = (selector, value, done) => page.evaluate(async ({ selector, value, done }) => {
    const t0 = performance.now();
    const input = document.querySelector(selector);
    input.value = value;
    input.dispatchEvent(new Event('input'));
    for (let i = 0; i < 6000; ++i) {
      const s = window.lapmesh.light();
      if (done === 'filter' ? s.appliedFilter?.k === Number(value) : s.eigApplied === Number(value)) break;
      await new Promise((r) => setTimeout(r, 0));
    }
    const applied = performance.now() - t0;
    await new Promise(requestAnimationFrame); // the frame that draws it
    return { applied, drawn: performance.now() - t0 };
  }, { selector, value, done });

  const lowpass = [];
  for (let r = 0; r < 20; ++r) lowpass.push(await step('#lowpass-slider', String(10 + ((r * 7) % 40)), 'filter'));
  console.log(`low-pass step, input to positions in the geometry: ${fmt(lowpass.map((x) => x.applied))}; to the next frame: ${fmt(lowpass.map((x) => x.drawn))}`);
  console.log(`  server time of the filter requests: ${fmt((await light()).serverMs.filter)}`);

  await page.locator('#panel-eigen summary').click();
  await page.locator('#eig-on').check();
  const eig = [];
  for (let r = 1; r <= 20; ++r) eig.push(await step('#eig-slider', String(r), 'eig'));
  console.log(`eigenvector step, input to colours in the geometry: ${fmt(eig.map((x) => x.applied))}; to the next frame: ${fmt(eig.map((x) => x.drawn))}`);

  // Pick: the raycast alone (BVH built), at points over the view.
  const picks = await page.evaluate(() => window.lapmesh.benchPick(200));
  console.log(`pick (three-mesh-bvh raycast, firstHitOnly): ${fmt(picks)}`);

  // Drag: a handle in the middle of the view, the ROI grown to ~10k vertices, 30 pointer moves.
  await page.locator('#panel-edit summary').click();
  const box = await page.locator('#view').boundingBox();
  let cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  await page.mouse.click(cx, cy);
  await page.waitForFunction(() => window.lapmesh.light().roiCount > 0);
  for (const fraction of [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6]) {
    await page.locator('#roi-slider').fill(String(fraction));
    await page.waitForTimeout(300);
    if ((await light()).roiCount >= 10000) break;
  }
  const handle = (await light()).handleScreen;
  cx = box.x + handle.x; cy = box.y + handle.y;
  console.log(`drag ROI: ${(await light()).roiCount} vertices`);
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  for (let m = 1; m <= 30; ++m) { await page.mouse.move(cx + m, cy - m); await page.waitForTimeout(30); }
  await page.mouse.up();
  await page.waitForFunction(() => !window.lapmesh.light().busy, null, { timeout: 60000 });
  const drag = await light();
  console.log(`drag frame (pointer move to positions in the geometry, linear): ${fmt(drag.latency.edit.slice(1))}; first (factorisation): ${drag.latency.edit[0]?.toFixed(1)} ms`);
  console.log(`  server time of the edit requests: ${fmt(drag.serverMs.edit.slice(1))}; answers applied ${drag.latency.edit.length} for 30 moves`);
} finally {
  await ctx.close();
}
