// The page's speed in headless Chromium (SwiftShader) against the real `lapmesh serve`:
// first view of a freshly uploaded mesh, low-pass and eigenvector slider steps (input event to
// new positions/colours in the geometry), pick, drag frames with a ~10k-vertex ROI (linear) on a
// low-pass result, with where the time goes (server, request, client update), and a stack of five
// steps recomputed after its first one changed.
//
//   LAPMESH_BINARY=build/cli/lapmesh LAPMESH_SOURCE_DIR=$PWD LAPMESH_TEST_DATA_DIR=$PWD/tests/data \
//     node bench/bench_page.mjs [MESH.obj | bunny]
//
// LAPMESH_BENCH_ONLY=lowpass stops after the low-pass steps (for alternated runs of two builds).
//
// Without MESH, fandisk.obj subdivided twice at edge midpoints (103,570 vertices, the targets'
// 100k) is made in a temporary folder; `bunny` makes stanford-bunny.obj subdivided once (139k),
// `bunny2` twice (556k) and `nefertiti2` nefertiti.obj twice (799k: the engine's scale, where the
// issue's targets are 3 s to the first view and 300 ms for a low-pass step).
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { openPage, pageReady, waitForState, project } from '../tests/web/browser.mjs';
import { testDataDir, waitForJob } from '../tests/server/harness.mjs';

let mesh = process.argv[2];
const MADE = {
  undefined: ['fandisk.obj', 2],
  bunny: ['stanford-bunny.obj', 1],
  bunny2: ['stanford-bunny.obj', 2],
  nefertiti2: ['nefertiti.obj', 2],
};
if (!mesh || MADE[mesh]) {
  const [source, times] = MADE[mesh];
  mesh = path.join(
    os.tmpdir(),
    `lapmesh-bench-${path.basename(source, '.obj')}-x${4 ** times}.obj`,
  );
  if (!fs.existsSync(mesh)) {
    let text = fs.readFileSync(path.join(testDataDir, 'meshes', source), 'utf8');
    for (let t = 0; t < times; ++t) text = subdivide(text);
    fs.writeFileSync(mesh, text);
  }
}
// Every triangle into four at its edge midpoints (bench/subdivide_obj.py's rule); OBJ text.
function subdivide(text) {
  const vertices = [],
    faces = [];
  for (const line of text.split('\n')) {
    const parts = line.trim().split(/\s+/);
    if (parts[0] === 'v') vertices.push(parts.slice(1, 4).map(Number));
    else if (parts[0] === 'f') faces.push(parts.slice(1, 4).map((p) => parseInt(p, 10) - 1));
  }
  const midpoints = new Map();
  const mid = (a, b) => {
    const key = a < b ? `${a},${b}` : `${b},${a}`;
    if (!midpoints.has(key)) {
      vertices.push(vertices[a].map((x, i) => (x + vertices[b][i]) / 2));
      midpoints.set(key, vertices.length - 1);
    }
    return midpoints.get(key);
  };
  const out = [];
  for (const [a, b, c] of faces) {
    const ab = mid(a, b),
      bc = mid(b, c),
      ca = mid(c, a);
    out.push([a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]);
  }
  return (
    vertices.map((v) => `v ${v.join(' ')}`).join('\n') +
    '\n' +
    out.map((f) => `f ${f.map((i) => i + 1).join(' ')}`).join('\n') +
    '\n'
  );
}

const K = 50;
const ROI = 10000;
const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.floor(s.length / 2)];
};
const p90 = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(s.length * 0.9))];
};
const fmt = (xs) =>
  `median ${median(xs).toFixed(1)} ms, p90 ${p90(xs).toFixed(1)} ms (n = ${xs.length})`;

const ctx = await openPage({ viewport: { width: 1280, height: 800 } });
const { page, server } = ctx;
const api = (route, init = {}) =>
  fetch(server.url + route, { ...init, headers: { Connection: 'close', ...(init.headers ?? {}) } });
const light = () => page.evaluate(() => window.lapmesh.light());
try {
  await waitForState(page, () => true);
  // First view: file input to the first frame showing the mesh.
  const start = Date.now();
  await page.locator('#file-input').setInputFiles(mesh);
  await page.waitForFunction(
    () => window.lapmesh.light().meshId && window.lapmesh.light().framesSinceOpen > 0,
    null,
    { timeout: 120000, polling: 'raf' },
  );
  const firstView = Date.now() - start;
  const info = await light();
  console.log(
    `mesh: ${path.basename(mesh)}, ${info.vertexCount} vertices; software rasteriser: ${info.software} (no multisampling)`,
  );
  console.log(
    `first view (file input to first frame): ${firstView} ms; ${JSON.stringify(info.openTimings)}`,
  );

  const id = info.meshId;
  const job = await (
    await api(`/api/meshes/${id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'cotan', k: K }),
      headers: { 'Content-Type': 'application/json' },
    })
  ).json();
  if (job.job) await waitForJob((route) => api(route), job.job.url, 600000);
  // The page loaded afresh on the mesh and its stored spectrum (the hash alone changes nothing
  // but the hash: the reload loads the page again). Its test hook comes a moment after the load
  // event: wait for it before polling window.lapmesh.
  await page.goto(`${server.url}/#mesh=${id}&panel=filter`);
  await page.reload();
  await pageReady(page);
  await page.waitForFunction((k) => window.lapmesh.light().spectrumCount === k, K, {
    timeout: 120000,
  });

  // One slider step at a time: set the value, wait for its answer to be in the geometry.
  const step = (selector, value, done) =>
    page.evaluate(
      async ({ selector, value, done }) => {
        const t0 = performance.now();
        const input = document.querySelector(selector);
        input.value = value;
        input.dispatchEvent(new Event('input'));
        for (let i = 0; i < 6000; ++i) {
          const s = window.lapmesh.light();
          if (
            done === 'filter'
              ? s.appliedFilter?.k === Number(value)
              : s.eigApplied === Number(value)
          )
            break;
          await new Promise((r) => setTimeout(r, 0));
        }
        const applied = performance.now() - t0;
        await new Promise(requestAnimationFrame); // the frame that draws it
        const drawn = performance.now() - t0;
        // The picture: one pixel read back from the view's context waits until the frame's
        // drawing is done (on a software rasteriser, most of a large mesh's step).
        const gl = document.getElementById('view').getContext('webgl2');
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
        const picture = performance.now() - t0;
        return { applied, drawn, picture, surface: window.lapmesh.light().drawn ?? 'full' };
      },
      { selector, value, done },
    );

  const framesBefore = (await light()).drawnFrames;
  const lowpass = [];
  for (let r = 0; r < 20; ++r)
    lowpass.push(await step('#lowpass-slider', String(10 + ((r * 7) % 40)), 'filter'));
  console.log(
    `low-pass step, input to positions in the geometry: ${fmt(lowpass.map((x) => x.applied))}; to the next frame: ${fmt(lowpass.map((x) => x.drawn))}`,
  );
  // Large meshes draw a coarser surface while sliders move (web/js/coarse.js): which the steps'
  // frames drew, and one frame's drawing of each on its own (pages that have it).
  const surfaces = lowpass.map((x) => x.surface);
  console.log(
    `  input to the changed picture (its frame drawn): ${fmt(lowpass.map((x) => x.picture))}; drawn coarse ${surfaces.filter((x) => x === 'coarse').length} of ${surfaces.length} (whole: steps ${surfaces.flatMap((x, i) => (x === 'coarse' ? [] : [i + 1])).join(', ') || 'none'})`,
  );
  const framesAfter = (await light()).drawnFrames;
  if (framesAfter.full !== undefined)
    console.log(
      `  frames drawn during the steps: coarse ${framesAfter.coarse - (framesBefore.coarse ?? 0)}, whole mesh ${framesAfter.full - (framesBefore.full ?? 0)}`,
    );
  console.log(`  each step's picture (ms): ${lowpass.map((x) => x.picture.toFixed(0)).join(' ')}`);
  const draws = await page.evaluate(() => window.lapmesh.drawTimes?.({ frames: 3 }) ?? null);
  if (draws)
    console.log(
      `  one frame drawn: whole mesh ${fmt(draws['full@page'])}, coarse (${draws.coarseIndexCount / 3} triangles, at the page's pixel ratio) ${fmt(draws['coarse@page'])}`,
    );
  const f = await light();
  console.log(`  server (Server-Timing): ${fmt(f.serverMs.filter)}`);
  console.log(
    `  request (server + transfer + decode): ${fmt(f.phases.filter.map((x) => x.request))}`,
  );
  console.log(
    `  client update: ${fmt(f.phases.filter.map((x) => x.apply))}; of which copy ${fmt(f.updates.map((x) => x.copy))}, normals ${fmt(f.updates.map((x) => x.normals))}, bounds ${fmt(f.updates.map((x) => x.bounds))}`,
  );
  // The request's parts as Chromium's resource timing has them (each filter POST): sent to the
  // answer's first byte (the server's work and the upload of the request), first to last byte
  // (the body's transfer); the rest of a step: input to the request sent, and what is neither
  // the request nor the page's update (the events, the status, the bench's polling).
  const resources = await page.evaluate(() =>
    performance
      .getEntriesByType('resource')
      .filter((r) => /\/filter$/.test(r.name))
      .slice(-20)
      .map((r) => ({
        first: r.responseStart - r.requestStart,
        body: r.responseEnd - r.responseStart,
        bytes: r.encodedBodySize,
      })),
  );
  const filterPhases = f.phases.filter.slice(-20);
  console.log(
    `  of the request: sent to first byte ${fmt(resources.map((x) => x.first))}, the body (${(resources.at(-1).bytes / 1e6).toFixed(2)} MB) ${fmt(resources.map((x) => x.body))}`,
  );
  console.log(
    `  input to the request sent ${fmt(filterPhases.map((x) => x.wait))}; the rest of the step ${fmt(lowpass.map((x, i) => x.applied - filterPhases[i].wait - filterPhases[i].request - filterPhases[i].apply))}`,
  );
  if (process.env.LAPMESH_BENCH_ONLY === 'lowpass') {
    await ctx.close();
    process.exit(0);
  }
  // The refit runs 250 ms after the last change, when the page is idle: wait for it.
  await page.waitForFunction(() => window.lapmesh.light().lastRefitMs !== null, null, {
    timeout: 5000,
  });
  console.log(
    `  BVH refit (deferred to idle time, once the positions stop changing): ${(await light()).lastRefitMs.toFixed(1)} ms`,
  );

  await page.locator('#panel-eigen summary').click();
  await page.locator('#eig-on').check();
  const eig = [];
  for (let r = 1; r <= 20; ++r) eig.push(await step('#eig-slider', String(r), 'eig'));
  console.log(
    `eigenvector step, input to colours in the geometry: ${fmt(eig.map((x) => x.applied))}; to the next frame: ${fmt(eig.map((x) => x.drawn))}`,
  );

  // Pick: the raycast alone (BVH built), at points over the view.
  const picks = await page.evaluate(() => window.lapmesh.benchPick(200));
  console.log(`pick (three-mesh-bvh raycast, firstHitOnly): ${fmt(picks)}`);

  // Drag: the handle on the vertex nearest the camera (clicked where it projects, as
  // tests/web/edit.test.mjs does), the ROI radius chosen for ~10k vertices, linear.
  await page.locator('#panel-edit summary').click();
  const view = await page.evaluate(() => {
    const s = window.lapmesh.state();
    return { camera: s.camera, positions: s.positions };
  });
  let handle = -1,
    depth = Infinity;
  for (let v = 0; 3 * v < view.positions.length; ++v) {
    const p = project(view.camera, view.positions.slice(3 * v, 3 * v + 3));
    if (p.depth < depth) {
      depth = p.depth;
      handle = v;
    }
  }
  const at = project(view.camera, view.positions.slice(3 * handle, 3 * handle + 3));
  await page.mouse.click(at.x, at.y);
  await page.waitForFunction(() => window.lapmesh.light().roiCount > 0, null, { timeout: 60000 });
  console.log(
    `drag handle: vertex ${(await light()).handle} (the vertex nearest the camera: ${handle})`,
  );
  // The ROI grows with the slider's fraction of the mesh's radius: bisect for ~10k vertices.
  const roiAt = async (fraction) => {
    const before = (await light()).roiUpdates;
    await page.locator('#roi-slider').fill(fraction.toFixed(2));
    await page.waitForFunction((n) => window.lapmesh.light().roiUpdates > n, before, {
      timeout: 60000,
    });
    return (await light()).roiCount;
  };
  let lo = 2,
    hi = 100; // slider steps of 0.01
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if ((await roiAt(mid / 100)) < ROI) lo = mid;
    else hi = mid;
  }
  const roiCount = await roiAt(hi / 100);
  const screen = (await light()).handleScreen;
  const box = await page.locator('#view').boundingBox();
  const hx = box.x + screen.x,
    hy = box.y + screen.y;
  console.log(`drag ROI: ${roiCount} vertices (radius ${hi / 100} of the mesh's)`);
  // The page has the server factorise the ROI's system once the ROI is chosen (not timed here).
  await page.waitForFunction(() => !window.lapmesh.light().busy, null, { timeout: 60000 });

  // One pointer move at a time, each waited for: pointer move to positions in the geometry, and
  // to the frame that draws them.
  const frame = () =>
    page.evaluate(async () => {
      const done = window.lapmesh.light().phases.edit.length;
      for (let i = 0; i < 6000 && window.lapmesh.light().phases.edit.length === done; ++i)
        await new Promise((r) => setTimeout(r, 0));
      await new Promise(requestAnimationFrame);
      return performance.now() - window.lapmesh.light().phases.edit.at(-1).t0;
    });
  await page.mouse.move(hx, hy);
  await page.mouse.down();
  const drawn = [];
  for (let m = 1; m <= 21; ++m) {
    const waiting = frame();
    await page.mouse.move(hx + 2 * m, hy - 2 * m);
    drawn.push(await waiting);
  }
  await page.mouse.up();
  await page.waitForFunction(() => !window.lapmesh.light().busy, null, { timeout: 60000 });
  let d = await light();
  const phases = d.phases.edit.slice(-21),
    updates = d.updates.slice(-21);
  console.log(
    `drag frame (pointer move to positions in the geometry, linear): ${fmt(d.latency.edit.slice(-20))}; to the next frame: ${fmt(drawn.slice(1))}`,
  );
  const prepare = d.serverMs.edit.at(-22);
  console.log(
    `  the ROI's factorisation, asked for when the ROI was chosen: server ${prepare?.toFixed(1)} ms; the first move: ${d.latency.edit.at(-21).toFixed(1)} ms, server ${d.serverMs.edit.at(-21).toFixed(1)} ms`,
  );
  console.log(`  server (Server-Timing): ${fmt(d.serverMs.edit.slice(-20))}`);
  console.log(
    `  request (server + transfer + decode): ${fmt(phases.slice(1).map((x) => x.request))}`,
  );
  console.log(
    `  client update: ${fmt(phases.slice(1).map((x) => x.apply))}; of which rows ${fmt(updates.slice(1).map((x) => x.copy))}, normals ${fmt(updates.slice(1).map((x) => x.normals))}, bounds ${fmt(updates.slice(1).map((x) => x.bounds))}`,
  );

  // A free-running drag (moves every 16 ms, as a pointer sends them): how many answers arrive.
  const applied0 = d.latency.edit.length;
  const hs = (await light()).handleScreen;
  await page.mouse.move(box.x + hs.x, box.y + hs.y);
  await page.mouse.down();
  for (let m = 1; m <= 30; ++m) {
    await page.mouse.move(box.x + hs.x - m, box.y + hs.y + m);
    await page.waitForTimeout(16);
  }
  await page.mouse.up();
  await page.waitForFunction(() => !window.lapmesh.light().busy, null, { timeout: 60000 });
  d = await light();
  const free = d.latency.edit.slice(applied0);
  console.log(
    `free-running drag, 30 moves 16 ms apart: ${free.length} answers applied, ${fmt(free.slice(1))}`,
  );

  // Five steps on top of each other (the low-pass and the edit above, then smoothing, a
  // band-reject and a heat kernel), then the first changed: input to every step after it
  // recomputed in order, each on the server's copy of the one before ("base").
  const untilIdle = (length) =>
    page.waitForFunction(
      (n) => {
        const s = window.lapmesh.light();
        return !s.busy && s.stack.length === n && s.stack.computed === n;
      },
      length,
      { timeout: 120000 },
    );
  const click = (selector) => page.evaluate((sel) => document.querySelector(sel).click(), selector);
  await click('#smooth-apply');
  await untilIdle(4);
  await page.evaluate(() => {
    document.querySelector('#reject-text').value = '3, 5';
    document.querySelector('#reject-apply').click();
  });
  await untilIdle(5);
  await page.evaluate(() => {
    const heat = document.querySelector('#heat-slider');
    heat.value = '-3';
    heat.dispatchEvent(new Event('input'));
  });
  await untilIdle(6);
  const kinds = (await light()).stack.requests.map((r) => r?.type ?? r?.method ?? 'original');
  console.log(`stack: ${kinds.join(' → ')}`);
  await click('#step-list > li:nth-child(2) .step-select');
  let sent = 0;
  const count = (request) => {
    if (request.method() === 'POST' && /\/(filter|edit)$/.test(request.url()))
      sent += request.postDataBuffer()?.length ?? 0;
  };
  page.on('request', count);
  const recomputes = [];
  const before = await light();
  const serverBefore = { filter: before.serverMs.filter.length, edit: before.serverMs.edit.length };
  for (let r = 0; r < 6; ++r) {
    const k = r % 2 ? 12 : 20;
    recomputes.push(
      await page.evaluate(async (k) => {
        const t0 = performance.now();
        const input = document.querySelector('#lowpass-number');
        input.value = k;
        input.dispatchEvent(new Event('change'));
        for (let i = 0; i < 60000; ++i) {
          const s = window.lapmesh.light();
          if (s.stack.requests[1]?.k === k && s.stack.computed === s.stack.length && !s.busy) break;
          await new Promise((resolve) => setTimeout(resolve, 0));
        }
        return performance.now() - t0;
      }, k),
    );
  }
  page.off('request', count);
  d = await light();
  console.log(
    `five-step recompute (step 1 changed, steps 1–5 made again in order): ${fmt(recomputes)}; request bodies ${(sent / 6 / 1024).toFixed(1)} kB a recompute`,
  );
  console.log(
    `  server (Server-Timing): filters ${fmt(d.serverMs.filter.slice(serverBefore.filter))}; edit ${fmt(d.serverMs.edit.slice(serverBefore.edit))}`,
  );
} finally {
  await ctx.close();
}
