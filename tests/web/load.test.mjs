// The page loads its libraries from lapmesh (no internet), uploads a mesh through the file
// input and shows its report; a corrupt file shows the server's own message.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import fs from 'node:fs';
import { testDataDir } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  screenshot,
  uploadThroughInput,
  assertNoProblems,
  outputDir,
} from './browser.mjs';

let ctx;
before(async () => {
  ctx = await openPage();
});
after(async () => {
  await ctx?.close();
});

test('vendor files: allowlisted npm packages with JavaScript and WebAssembly types, nothing else', async () => {
  const get = (route) => fetch(ctx.server.url + route, { headers: { Connection: 'close' } });
  const three = await get('/vendor/three/build/three.module.js');
  assert.equal(three.status, 200);
  assert.match(three.headers.get('content-type'), /^application\/javascript/);
  assert.equal(three.headers.get('content-encoding'), null);
  await three.arrayBuffer();
  const wasm = await get('/vendor/three/examples/jsm/libs/draco/draco_decoder.wasm');
  assert.equal(wasm.status, 200);
  assert.equal(wasm.headers.get('content-type'), 'application/wasm');
  await wasm.arrayBuffer();
  const bvh = await get('/vendor/three-mesh-bvh/build/index.module.js');
  assert.equal(bvh.status, 200);
  await bvh.arrayBuffer();
  for (const route of [
    '/vendor/yaml/package.json',
    '/vendor/../package.json',
    '/vendor/three/../../package.json',
  ]) {
    const response = await get(route);
    assert.notEqual(response.status, 200, route);
    await response.arrayBuffer();
  }
  const sample = await get('/samples/spot_low_resolution.obj');
  assert.equal(sample.status, 200);
  await sample.arrayBuffer();
});

test('the page refers to no other host', () => {
  const web = path.join(path.dirname(new URL(import.meta.url).pathname), '..', '..', 'web');
  for (const file of fs.readdirSync(web, { recursive: true })) {
    if (!/\.(html|js|css)$/.test(file)) continue;
    assert.doesNotMatch(fs.readFileSync(path.join(web, file), 'utf8'), /https?:\/\//, file);
  }
});

test('the page as served loads no test hook: window.lapmesh and test-hook.js are for the tests only', async () => {
  // A context of its own: the pages openPage makes load the hook.
  const context = await ctx.browser.newContext();
  try {
    const page = await context.newPage();
    const problems = [];
    page.on('pageerror', (error) => problems.push(`page error: ${error.message}`));
    const scripts = [];
    page.on('request', (request) => {
      if (request.url().includes('/js/')) scripts.push(new URL(request.url()).pathname);
    });
    await page.goto(`${ctx.server.url}/`, { waitUntil: 'networkidle' });
    // The page started (main.js wrote the Eigenvectors panel's hint) without the hook.
    assert.equal(
      await page.locator('#eig-info').textContent(),
      'No spectrum yet: open a mesh first.',
    );
    assert.ok(scripts.includes('/js/main.js'), scripts.join(' '));
    assert.ok(!scripts.some((s) => s.includes('test-hook')), scripts.join(' '));
    assert.equal(await page.evaluate(() => typeof window.lapmesh), 'undefined');
    assertNoProblems(problems);
  } finally {
    await context.close();
  }
});

test('upload through the file input: the report shows the right counts', async () => {
  const { page } = ctx;
  await waitForState(page, () => true, { what: 'the page to start' });
  await uploadThroughInput(page, path.join(testDataDir, 'meshes', 'spot_low_resolution.obj'));
  const s = await waitForState(page, (s) => s.meshId && s.vertexCount > 0, { what: 'the mesh' });
  // The server's own report for the same bytes.
  const report = await (
    await fetch(`${ctx.server.url}/api/meshes/${s.meshId}`, { headers: { Connection: 'close' } })
  ).json();
  assert.equal(report.vertices, 829);
  assert.equal(s.vertexCount, report.vertices);
  // The report the page holds (the test hook) has the server's counts.
  for (const field of [
    'vertices',
    'faces',
    'components',
    'boundary_loops',
    'non_manifold_edges',
    'non_manifold_vertices',
  ]) {
    assert.equal(s.report[field], report[field], field);
  }
  // And the table shows them.
  const cell = (field) => page.locator(`#report td[data-field="${field}"]`).textContent();
  assert.deepEqual(
    await Promise.all(
      ['vertices', 'faces', 'components', 'boundary loops', 'non-manifold edges'].map(cell),
    ),
    [
      report.vertices,
      report.faces,
      report.components,
      report.boundary_loops,
      report.non_manifold_edges,
    ].map((n) => n.toLocaleString('en')),
  );
  // The view shows the mesh: some pixels differ from the background.
  await page.waitForTimeout(200);
  await screenshot(page, 'load-report');
  // The stored-meshes menu lists it.
  assert.equal(await page.locator('#stored-select').inputValue(), s.meshId);
  assertNoProblems(ctx.problems);
});

test("a corrupt file: the banner shows the server's message", async () => {
  const { page } = ctx;
  const bad = path.join(outputDir, 'corrupt.obj');
  fs.writeFileSync(bad, 'v 0 0 0\nv 1 0 0\nf 1 2 7\nthis is not a mesh\n');
  const answer = await fetch(`${ctx.server.url}/api/meshes?name=corrupt.obj`, {
    method: 'POST',
    body: fs.readFileSync(bad),
    headers: { Connection: 'close' },
  });
  const expected = (await answer.json()).error.message;
  assert.ok(answer.status >= 400 && answer.status < 500);
  await uploadThroughInput(page, bad);
  const s = await waitForState(page, (s) => s.banner !== null, { what: 'the error banner' });
  assert.ok(s.banner.includes(expected), `${s.banner} should contain ${expected}`);
  assert.equal(await page.locator('#banner').isVisible(), true);
  await screenshot(page, 'load-corrupt-banner');
});

test('a narrow window keeps the view and the panels usable', async () => {
  const { page } = ctx;
  await page.setViewportSize({ width: 420, height: 800 });
  await page.waitForTimeout(300);
  const view = await page.locator('#view').boundingBox();
  assert.ok(view.width >= 400 && view.height > 200, JSON.stringify(view));
  await page.locator('#panel-spectrum summary').click();
  assert.equal(await page.locator('#compute').isVisible(), true);
  await screenshot(page, 'load-narrow');
  await page.setViewportSize({ width: 1280, height: 800 });
});

test('keyboard: ? shows the shortcuts, w and f toggle wireframe and flat shading', async () => {
  const { page } = ctx;
  await page.locator('#view').click({ position: { x: 5, y: 5 } });
  await page.keyboard.press('?');
  assert.equal(await page.locator('#help-dialog').isVisible(), true);
  await screenshot(page, 'load-shortcuts');
  await page.keyboard.press('Escape');
  assert.equal(await page.locator('#help-dialog').isVisible(), false);
  await page.keyboard.press('w');
  await page.keyboard.press('f');
  assert.equal(await page.locator('#wireframe').isChecked(), true);
  assert.equal(await page.locator('#flat').isChecked(), true);
  await page.waitForTimeout(100);
  await screenshot(page, 'load-wireframe-flat');
});
