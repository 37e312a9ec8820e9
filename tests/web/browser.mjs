// Browser-test helpers: the real `lapmesh serve` (tests/server/harness.mjs) and Debian's chromium
// driven by playwright-core, headless on SwiftShader. Screenshots go to LAPMESH_WEB_TEST_OUTPUT
// (tests/CMakeLists.txt: <build>/web-test-output).
import fs from 'node:fs';
import path from 'node:path';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { startServer, sourceDir, meshBytes, waitForJob } from '../server/harness.mjs';

export const outputDir =
  process.env.LAPMESH_WEB_TEST_OUTPUT ?? path.join(sourceDir, 'build', 'web-test-output');
fs.mkdirSync(outputDir, { recursive: true });

const executablePath = process.env.LAPMESH_CHROMIUM ?? '/usr/bin/chromium';

// The page loads its test hook (web/js/test-hook.js: window.lapmesh, what the tests read) only
// when this is set before its scripts run.
const loadTestHook = () => {
  window.lapmeshTestHook = true;
};

// Starts a server (serving this source tree's web/) and a browser page at 1280×800 (or
// `viewport`) with the page's test hook; answers {server, browser, page, close}. Pages from
// browser.newPage() get the test hook too.
export async function openPage({
  args = [],
  viewport = { width: 1280, height: 800 },
  hash = '',
} = {}) {
  const server = await startServer({ args: ['--web-dir', path.join(sourceDir, 'web'), ...args] });
  const browser = await chromium.launch({
    executablePath,
    headless: true,
    // Chromium's sandbox cannot start as root (CI, containers); elsewhere it stays on.
    args: [
      '--use-angle=swiftshader',
      '--enable-unsafe-swiftshader',
      ...(process.getuid?.() === 0 ? ['--no-sandbox'] : []),
    ],
  });
  const newPage = browser.newPage.bind(browser);
  browser.newPage = async (options) => {
    const page = await newPage(options);
    page.lapmeshServer = server; // for waitForState's message
    await page.addInitScript(loadTestHook);
    return page;
  };
  const page = await browser.newPage({ viewport });
  // Page loads on a busy 2-core machine (and under the ASan server) can take a while.
  page.setDefaultNavigationTimeout(120000);
  const problems = [];
  page.on('pageerror', (error) => problems.push(`page error: ${error.message}`));
  page.on('console', (message) => {
    if (message.type() === 'error') problems.push(`console: ${message.text()}`);
  });
  await page.goto(`${server.url}/${hash}`);
  // Until the page has listed the stored meshes it may still open "the only stored mesh" by
  // itself: wait, so that what a test uploads next is opened only when the test says so. (With
  // --token the page first waits for the token the test types.)
  if (!args.includes('--token')) await pageReady(page);
  return {
    server,
    browser,
    page,
    problems,
    async close() {
      await browser.close();
      await server.stop();
    },
  };
}

// Waits until the page has its test hook and has opened what its URL names (lapmesh.ready). After
// a load or reload, wait for it before reading window.lapmesh: main.js imports the hook in its
// top-level await, which the load event (where page.goto and page.reload resolve) does not wait
// for, so the hook may be missing for a moment; and page.waitForFunction rejects at once when
// its predicate throws ("window.lapmesh is undefined") rather than trying again.
export const pageReady = (page) =>
  page.waitForFunction(() => window.lapmesh?.ready === true, null, { timeout: 120000 });

export const state = (page) => page.evaluate(() => window.lapmesh.state());

// A state for a failure's message: what says why a wait did not end first (busy and its parts,
// the stack, the steps' rows and status, the last log lines), then the rest, bounded.
function dump(s) {
  if (!s) return 'no page state (the page is not ready)';
  const { positions, busy, busyParts, steps, stepRows, stepsStatus, shownStep, log, ...rest } = s;
  const first = { busy, busyParts, steps, stepRows, stepsStatus, shownStep, log: log?.slice(0, 5) };
  return `${JSON.stringify(first).slice(0, 3000)} … ${JSON.stringify(rest).slice(0, 1500)}`;
}

// Polls the page's state until predicate(state) holds (bounded); answers that state.
export async function waitForState(page, predicate, { timeoutMs = 60000, what = 'state' } = {}) {
  const start = Date.now();
  let last;
  for (;;) {
    last = await page.evaluate(() => (window.lapmesh?.ready ? window.lapmesh.state() : null));
    if (last && predicate(last)) return last;
    if (Date.now() - start > timeoutMs)
      throw new Error(
        `timed out waiting for ${what}: ${dump(last)}; ${page.lapmeshServer?.status() ?? ''}`,
      );
    await new Promise((r) => setTimeout(r, 50));
  }
}

// Waits until no request of the page is in flight or waiting.
export const settled = (page, what = 'the page to settle') =>
  waitForState(page, (s) => !s.busy, { what });

export async function screenshot(page, name) {
  const file = path.join(outputDir, `${name}.png`);
  await page.screenshot({ path: file });
  return file;
}

// RGBA pixels of a PNG screenshot of the 3D view (every second pixel each way), decoded by the
// browser.
export async function viewPixels(page) {
  const box = await page.locator('#view').boundingBox();
  const png = await page.screenshot({ clip: box });
  const { width, height, base64 } = await page.evaluate(async (encoded) => {
    const bytes = Uint8Array.from(atob(encoded), (c) => c.charCodeAt(0));
    const bitmap = await createImageBitmap(new Blob([bytes], { type: 'image/png' }));
    const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    const g = canvas.getContext('2d');
    g.drawImage(bitmap, 0, 0);
    const all = g.getImageData(0, 0, bitmap.width, bitmap.height).data;
    const w = Math.floor(bitmap.width / 2),
      h = Math.floor(bitmap.height / 2);
    const out = new Uint8Array(w * h * 4);
    for (let y = 0; y < h; ++y)
      for (let x = 0; x < w; ++x)
        out.set(
          all.subarray((2 * y * bitmap.width + 2 * x) * 4, (2 * y * bitmap.width + 2 * x) * 4 + 4),
          (y * w + x) * 4,
        );
    let text = '';
    for (let i = 0; i < out.length; i += 8192)
      text += String.fromCharCode(...out.subarray(i, i + 8192));
    return { width: w, height: h, base64: btoa(text) };
  }, png.toString('base64'));
  return { width, height, data: new Uint8Array(Buffer.from(base64, 'base64')) };
}

export async function uploadThroughInput(page, file) {
  await page.locator('#file-input').setInputFiles(file);
}

export function assertNoProblems(problems) {
  assert.deepEqual(
    problems.filter((p) => !/Failed to load resource/.test(p)),
    [],
  );
}

export function closeTo(actual, expected, tolerance, message) {
  assert.ok(
    Math.abs(actual - expected) <= tolerance,
    `${message}: ${actual} vs ${expected} (± ${tolerance})`,
  );
}

// 4×4 column-major matrix times (x, y, z, w).
export const applyMatrix = (m, [x, y, z, w]) =>
  [0, 1, 2, 3].map((r) => m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r] * w);

// Page (CSS pixel) position and depth of a world point, with the page's camera (state().camera).
export function project(camera, p) {
  const view = applyMatrix(camera.matrixWorldInverse, [...p, 1]);
  const clip = applyMatrix(camera.projectionMatrix, view);
  const [x, y] = [clip[0] / clip[3], clip[1] / clip[3]];
  return {
    x: camera.rect.left + ((x + 1) / 2) * camera.rect.width,
    y: camera.rect.top + ((1 - y) / 2) * camera.rect.height,
    depth: -view[2],
  };
}

// POSTs `body` to the page's server and answers the float32 positions it sends back
// (Accept: application/octet-stream); asserts a 200. With `positions` (numbers) the request starts
// from that shape: a form of the JSON body ("request") and the positions as float32
// ("positions"), as the page sends a step's base; without, the body goes as JSON.
export async function postFloat32(server, route, body, positions = null) {
  let payload = JSON.stringify(body);
  const headers = { Connection: 'close', Accept: 'application/octet-stream' };
  if (positions) {
    payload = new FormData();
    payload.append('request', new Blob([JSON.stringify(body)], { type: 'application/json' }));
    payload.append('positions', new Blob([new Float32Array(positions)]));
  } else headers['Content-Type'] = 'application/json';
  const answer = await fetch(server.url + route, { method: 'POST', body: payload, headers });
  assert.equal(
    answer.status,
    200,
    `${route} ${JSON.stringify(body)}: ${await answer.clone().text()}`,
  );
  return Array.from(new Float32Array(await answer.arrayBuffer()));
}

// The page's positions equal the expected ones exactly (the same float32 values).
export function assertSamePositions(actual, expected, what) {
  assert.equal(actual.length, expected.length, what);
  let worst = 0;
  for (let j = 0; j < actual.length; ++j)
    worst = Math.max(worst, Math.abs(actual[j] - expected[j]));
  assert.ok(worst === 0, `${what}: largest difference ${worst}`);
}

// 600 separate triangles (`count`, 30 a row), the last one flat (its corners on a line): its
// vertices have no area, so a job for the cotangent spectrum fails ("vertex … has no area"; the
// robust Laplacian would not). With `flatLast` false every triangle is the right isosceles one
// with legs 1, and the mesh has a cotangent spectrum: `count` zeros first.
export function separateTriangles(count = 600, { flatLast = true } = {}) {
  const lines = [];
  for (let t = 0; t < count; ++t) {
    const [x, y] = [(t % 30) * 3, Math.floor(t / 30) * 3];
    const third = t === count - 1 && flatLast ? `v ${x + 2} ${y} 0` : `v ${x} ${y + 1} 0`;
    lines.push(`v ${x} ${y} 0`, `v ${x + 1} ${y} 0`, third);
    lines.push(`f ${3 * t + 1} ${3 * t + 2} ${3 * t + 3}`);
  }
  return lines.join('\n') + '\n';
}

// Requests to `server`, each on a connection of its own.
export const apiOf =
  (server) =>
  (route, init = {}) =>
    fetch(server.url + route, {
      ...init,
      headers: { Connection: 'close', ...(init.headers ?? {}) },
    });

// Uploads `bytes` (a test mesh's, by default) as `name` and computes its cotan spectrum of `k`
// pairs, waiting for the job; answers the mesh id.
export async function uploadWithSpectrum(server, name, { bytes = meshBytes(name), k = 16 } = {}) {
  const api = apiOf(server);
  const upload = await api(`/api/meshes?name=${name}`, { method: 'POST', body: bytes });
  assert.ok(upload.ok, `upload of ${name}: ${upload.status}`);
  const { id } = await upload.json();
  const job = await (
    await api(`/api/meshes/${id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ k }),
      headers: { 'Content-Type': 'application/json' },
    })
  ).json();
  if (job.job) await waitForJob((route) => api(route), job.job.url);
  return id;
}

// A GLB's JSON chunk.
export const glbJson = (bytes) =>
  JSON.parse(bytes.toString('utf8', 20, 20 + bytes.readUInt32LE(12)));

// Rows of a GLB's float accessor (`index`; the BIN chunk holds it).
export function glbFloats(bytes, index) {
  const gltf = glbJson(bytes);
  const accessor = gltf.accessors[index];
  const view = gltf.bufferViews[accessor.bufferView];
  assert.equal(accessor.componentType, 5126, `accessor ${index} is float`);
  const size = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4 }[accessor.type];
  const start =
    20 + bytes.readUInt32LE(12) + 8 + (view.byteOffset ?? 0) + (accessor.byteOffset ?? 0);
  const stride = view.byteStride ?? 4 * size;
  return Array.from({ length: accessor.count }, (_, j) =>
    Array.from({ length: size }, (_, c) => bytes.readFloatLE(start + j * stride + 4 * c)),
  );
}

// The bytes of a GLB's image `index`.
export function glbImage(bytes, index = 0) {
  const gltf = glbJson(bytes);
  const view = gltf.bufferViews[gltf.images[index].bufferView];
  const start = 20 + bytes.readUInt32LE(12) + 8 + (view.byteOffset ?? 0);
  return bytes.subarray(start, start + view.byteLength);
}

// Clicks a download button; answers the file's suggested name and bytes (also saved under
// outputDir).
export async function download(page, button) {
  const [file] = await Promise.all([page.waitForEvent('download'), page.locator(button).click()]);
  const bytes = fs.readFileSync(await file.path());
  fs.writeFileSync(path.join(outputDir, file.suggestedFilename()), bytes);
  return { name: file.suggestedFilename(), bytes };
}

// The vertex of `s` (a state()) nearest the camera and where it is on the page.
export function nearestVertex(s) {
  let best = -1,
    bestDepth = Infinity;
  for (let v = 0; v < s.vertexCount; ++v) {
    const p = project(s.camera, s.positions.slice(3 * v, 3 * v + 3));
    if (p.depth < bestDepth) [best, bestDepth] = [v, p.depth];
  }
  return { vertex: best, at: project(s.camera, s.positions.slice(3 * best, 3 * best + 3)) };
}

// The API's chain of the page's stack on mesh `id`: each step's request on the answer to the one
// before, from the stored mesh; every shape the page holds equal to it. Answers the state.
export async function assertChain(page, server, id, what) {
  const s = await state(page);
  let positions = null;
  for (let i = 1; i < s.steps.length; ++i) {
    const step = s.steps[i];
    assert.ok(step.computed, `${what}: step ${i} computed`);
    const route = `/api/meshes/${id}${step.kind === 'filter' ? '/filter' : '/edit'}`;
    positions = await postFloat32(server, route, step.request, positions);
    const shape = await page.evaluate((j) => window.lapmesh.stepShape(j), i);
    assertSamePositions(shape, positions, `${what}: step ${i} (${step.kind})`);
  }
  return s;
}

// A page (openPage) showing spot_low_resolution.obj with its cotan spectrum of `k` pairs and
// `panel` open; answers openPage's answer and the mesh id.
export async function openSpotWithSpectrum({ k = 16, panel = 'filter' } = {}) {
  const ctx = await openPage();
  const id = await uploadWithSpectrum(ctx.server, 'spot_low_resolution.obj', { k });
  await ctx.page.goto(`${ctx.server.url}/#mesh=${id}&panel=${panel}`);
  await waitForState(ctx.page, (s) => s.meshId === id && s.spectrum?.count === k, {
    what: 'the mesh and its spectrum',
  });
  return { ctx, id };
}

// The Steps panel's row names, and whether every step is made (or failed) with nothing in flight.
export const stepNames = (s) => s.stepRows.map((r) => r.text);
export const allComputed = (s) => !s.busy && s.steps.every((step) => step.computed || step.error);

// Holds the page's requests to `pattern` for which `hold(request)` says so until release() (the
// others go on at once); `held` counts those held so far.
export async function holdRequests(page, pattern, hold = () => true) {
  let release;
  const gate = new Promise((resolve) => (release = resolve));
  const holder = { held: 0, release: () => release() };
  await page.route(pattern, async (route) => {
    if (hold(route.request())) {
      ++holder.held;
      await gate;
    }
    await route.continue().catch(() => {}); // the page may have moved on
  });
  return holder;
}
// Waits (30 s at most) until predicate() holds.
export const until = async (predicate, what) => {
  for (const start = Date.now(); !predicate();) {
    if (Date.now() - start > 30000) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 20));
  }
};
