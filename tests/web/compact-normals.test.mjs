// What a whole-mesh step uploads to the GPU. The view's normals on the compact path (surface.js's
// normalAttribute: a mesh of services.js's `answers.compactFrom` vertices or more, forced here on
// a small mesh) are four normalised int8 per vertex instead of three float32, and colours the
// surface already has are not uploaded again, so that a low-pass step's frame uploads 16 bytes a
// vertex (the positions' 12 and the normals' 4) where it uploaded 36 (positions, normals and the
// unchanged colours, 12 each); 24 on the float32 path. Checked against a second page holding
// float32 normals of the same mesh: normals within int8 rounding of them, the same picture
// (within one level of 255 per pixel), and the same GLB and OBJ exports, byte for byte (float32
// normals: export.test.mjs validates them).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import {
  openPage,
  pageReady,
  waitForState,
  screenshot,
  viewPixels,
  assertNoProblems,
  uploadWithSpectrum,
  glbJson,
  glbFloats,
  download,
} from './browser.mjs';

let ctx, id, compact, plain;
// Waits for the page on the mesh and its spectrum.
async function onMesh(page) {
  await page.goto(`${ctx.server.url}/#mesh=${id}&panel=filter`);
  await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === 16 && !s.busy, {
    what: 'the mesh and its spectrum',
  });
  return page;
}

before(async () => {
  // The first page set to compact normals before it opens anything (the stored mesh comes after).
  ctx = await openPage();
  await ctx.page.evaluate(() => (window.lapmesh.answers.compactFrom = 0));
  id = await uploadWithSpectrum(ctx.server, 'spot_low_resolution.obj', { k: 16 });
  compact = await onMesh(ctx.page);
  // The second as it comes: float32 normals below 250k vertices.
  const page = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
  await page.goto(`${ctx.server.url}/`);
  await pageReady(page);
  plain = await onMesh(page);
});
after(async () => {
  await ctx?.close();
});

const normals = (page) => page.evaluate(() => window.lapmesh.normals());
const frame = (page) => page.evaluate(() => new Promise(requestAnimationFrame));
// int8 rounding (half of 1/127) and float32's of the unit vector.
const ROUNDING = 0.5 / 127 + 1e-6;

test('compact normals: int8 within rounding of float32 ones, the same picture', async () => {
  const held = await normals(compact);
  assert.deepEqual(
    { type: held.type, itemSize: held.itemSize, normalized: held.normalized },
    { type: 'Int8Array', itemSize: 4, normalized: true },
  );
  assert.ok(held.error <= ROUNDING && held.error > 0, `within rounding: ${held.error}`);
  const exact = await normals(plain);
  assert.equal(exact.type, 'Float32Array');
  assert.equal(exact.error, 0);
  // The same camera on both pages (the same mesh and window): the pictures differ only where the
  // normals' rounding moves a shade by a level.
  const [a, b] = [await viewPixels(compact), await viewPixels(plain)];
  assert.equal(a.data.length, b.data.length);
  let worst = 0,
    differing = 0,
    covered = 0;
  for (let j = 0; j < a.data.length; j += 4) {
    let d = 0;
    for (let c = 0; c < 3; ++c) d = Math.max(d, Math.abs(a.data[j + c] - b.data[j + c]));
    worst = Math.max(worst, d);
    if (d) ++differing;
    if (a.data[j] < 240) ++covered;
  }
  assert.ok(covered > 1000, `the mesh is in view: ${covered} pixels`);
  assert.ok(worst <= 1, `at most one level apart: ${worst}`);
  assert.ok(differing < 0.2 * covered, `${differing} of ${covered} pixels differ`);
  await screenshot(compact, 'compact-normals-int8');
  await screenshot(plain, 'compact-normals-float32');
});

test('the exports are those of float32 normals held, byte for byte', async () => {
  for (const button of ['#download-glb', '#download-obj']) {
    const [got, expected] = [await download(compact, button), await download(plain, button)];
    assert.ok(got.bytes.equals(expected.bytes), `${got.name}: the same bytes`);
  }
  const glb = (await download(compact, '#download-glb')).bytes;
  const normal = glbJson(glb).meshes[0].primitives[0].attributes.NORMAL;
  assert.equal(
    glbFloats(glb, normal).length,
    (await compact.evaluate(() => window.lapmesh.light())).vertexCount,
  );
});

test("a low-pass step's frame uploads 16 bytes a vertex; the normals stay a whole-mesh pass's", async () => {
  const n = (await compact.evaluate(() => window.lapmesh.light())).vertexCount;
  for (const [page, perVertex] of [
    [compact, 16],
    [plain, 24],
  ]) {
    await frame(page);
    const before = await page.evaluate(() => window.lapmesh.uploadedBytes());
    await page.locator('#lowpass-slider').fill('5');
    await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 5, { what: 'low-pass 5' });
    await frame(page);
    await frame(page);
    const bytes = (await page.evaluate(() => window.lapmesh.uploadedBytes())) - before;
    assert.equal(bytes, perVertex * n, `${bytes} bytes uploaded for ${n} vertices`);
  }
  assert.equal(await compact.evaluate(() => window.lapmesh.normalsDeviation()), 0);
  assert.ok((await normals(compact)).error <= ROUNDING);
  await screenshot(compact, 'compact-normals-lowpass-5');
  assertNoProblems(ctx.problems);
});
