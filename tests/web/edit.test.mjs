// Editing with the mouse: a click picks the vertex the test computes by projecting it with the
// page's camera, a drag moves it to the point the test computes on the camera-facing plane, the
// surface equals the API's edit for that target, and undo restores the original.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes } from '../server/harness.mjs';
import {
  openPage,
  state,
  waitForState,
  settled,
  screenshot,
  assertNoProblems,
  closeTo,
  project,
  applyMatrix as apply,
  postFloat32,
} from './browser.mjs';

let ctx, id;
const api = (route, init = {}) =>
  fetch(ctx.server.url + route, {
    ...init,
    headers: { Connection: 'close', ...(init.headers ?? {}) },
  });

const sub = (a, b) => a.map((v, i) => v - b[i]);
const dot = (a, b) => a.reduce((s, v, i) => s + v * b[i], 0);
const norm = (a) => Math.sqrt(dot(a, a));

// Where the ray through page pixel (x, y) meets the camera-facing plane through `point`.
function onViewPlane(camera, x, y, point) {
  const ndc = [
    ((x - camera.rect.left) / camera.rect.width) * 2 - 1,
    -((y - camera.rect.top) / camera.rect.height) * 2 + 1,
  ];
  const v = apply(camera.projectionMatrixInverse, [ndc[0], ndc[1], 0.5, 1]);
  const world = apply(camera.matrixWorld, [v[0] / v[3], v[1] / v[3], v[2] / v[3], 1]).slice(0, 3);
  const origin = camera.position;
  const direction = sub(world, origin).map((c) => c / norm(sub(world, origin)));
  const m = camera.matrixWorld;
  const normal = [-m[8], -m[9], -m[10]];
  const t = dot(normal, sub(point, origin)) / dot(normal, direction);
  return origin.map((o, i) => o + t * direction[i]);
}

// The API's edit for `body` of `start` (a form with the float32 positions), as float32.
const apiEditOf = (start, body) => postFloat32(ctx.server, `/api/meshes/${id}/edit`, body, start);

// The page's positions equal the API's edit for the same request (of `start`'s shape when given;
// float32 answers: to 1e-5) and moved away from `original`; answers the API's positions.
async function expectApiEdit(positions, body, original, start = null) {
  const expected = await postFloat32(ctx.server, `/api/meshes/${id}/edit`, body, start);
  let worst = 0,
    moved = 0;
  for (let j = 0; j < expected.length; ++j) {
    worst = Math.max(worst, Math.abs(positions[j] - expected[j]));
    moved = Math.max(moved, Math.abs(positions[j] - original[j]));
  }
  assert.ok(worst < 1e-5, `page vs API: ${worst}`);
  assert.ok(moved > 0.01, `the surface moved: ${moved}`);
  return expected;
}

before(async () => {
  ctx = await openPage();
  const answer = await api('/api/meshes?name=spot_low_resolution.obj', {
    method: 'POST',
    body: meshBytes('spot_low_resolution.obj'),
  });
  id = (await answer.json()).id;
  await ctx.page.goto(`${ctx.server.url}/#mesh=${id}&panel=edit`);
  await waitForState(ctx.page, (s) => s.meshId === id, { what: 'the mesh' });
  await ctx.page.waitForTimeout(200);
});
after(async () => {
  await ctx?.close();
});

test("pick, drag, the API's edit for the same drag, undo", async () => {
  const { page } = ctx;
  const s0 = await state(page);
  const original = s0.positions;
  const camera = s0.camera;
  // The vertex nearest the camera: nothing hides it.
  let best = -1,
    bestDepth = Infinity;
  for (let v = 0; v < s0.vertexCount; ++v) {
    const p = project(camera, original.slice(3 * v, 3 * v + 3));
    if (p.depth < bestDepth) {
      bestDepth = p.depth;
      best = v;
    }
  }
  const vertex = original.slice(3 * best, 3 * best + 3);
  const at = project(camera, vertex);
  // The handle vertex alone (no handle region: edit-region.test.mjs has that).
  await page.locator('#region-slider').fill('0');
  await page.mouse.click(at.x, at.y);
  let s = await waitForState(page, (s) => s.handle !== null && s.roiCount > 0, {
    what: 'the handle',
  });
  assert.equal(s.handle, best);
  await page.waitForTimeout(100);
  await screenshot(page, 'edit-handle-roi');

  // Drag with mouse events: press on the handle, move in steps, release.
  const to = { x: at.x + 70, y: at.y - 50 };
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  await page.mouse.move(at.x + 35, at.y - 25, { steps: 4 });
  await settled(page, 'the first half of the drag');
  await page.waitForTimeout(100);
  await screenshot(page, 'edit-drag-in-progress');
  await page.mouse.move(to.x, to.y, { steps: 4 });
  await page.mouse.up();
  s = await waitForState(page, (s) => !s.busy && s.history.length === 2, {
    what: 'the edit to finish',
  });

  const target = onViewPlane(camera, to.x, to.y, vertex);
  // Chromium keeps pointer coordinates in float32: a few 1e-5 pixels.
  s.handleTarget.forEach((c, i) => closeTo(c, target[i], 1e-6, `handle target ${i}`));
  // The handle vertex is where the drag put it (float32 answer).
  s.positions
    .slice(3 * best, 3 * best + 3)
    .forEach((c, i) => closeTo(c, target[i], 1e-5, `handle vertex ${i}`));
  // The same edit from the API.
  const body = {
    method: 'laplacian',
    laplacian: 'cotan',
    roi: s.lastEdit.roi,
    anchors: [],
    handles: [{ vertex: best, position: target }],
  };
  assert.equal(s.lastEdit.roi.center, best);
  const expected = await expectApiEdit(s.positions, body, original);
  // During the drag the page asked for the ROI's rows only (a named drag) and scattered them.
  assert.equal(s.lastEditAnswer, 'roi');
  assert.equal(s.lastEdit.answer, 'roi');
  assert.equal(typeof s.lastEdit.drag, 'string');
  // The frames after the first updated only the ROI's rows and the normals around them: the
  // same normals as a pass over the whole mesh.
  assert.equal(await page.evaluate(() => window.lapmesh.normalsDeviation()), 0);
  await screenshot(page, 'edit-after-drag');

  // Undo restores the original; redo the edit.
  await page.locator('#undo').click();
  s = await waitForState(page, (s) => s.history.index === 0, { what: 'undo' });
  assert.deepEqual(s.positions, original);
  await page.keyboard.press('Control+y');
  s = await waitForState(page, (s) => s.history.index === 1, { what: 'redo' });
  assert.ok(Math.abs(s.positions[3 * best] - expected[3 * best]) < 1e-6);
  await page.keyboard.press('Control+z');
  s = await waitForState(page, (s) => s.history.index === 0, { what: 'undo by key' });
  assert.deepEqual(s.positions, original);
  assertNoProblems(ctx.problems);
});

test('anchors by shift-click, an ARAP drag', async () => {
  const { page } = ctx;
  await page.locator('#clear-edit').click();
  await page.locator('#edit-method').selectOption('arap');
  const s0 = await state(page);
  const camera = s0.camera;
  const order = [...Array(s0.vertexCount).keys()]
    .map((v) => ({ v, p: project(camera, s0.positions.slice(3 * v, 3 * v + 3)) }))
    .sort((a, b) => a.p.depth - b.p.depth);
  const handle = order[0];
  // An anchor: a front vertex 40-80 px away on the screen (inside the ROI, not the handle).
  const anchor = order.find(
    (o) =>
      Math.hypot(o.p.x - handle.p.x, o.p.y - handle.p.y) > 40 &&
      Math.hypot(o.p.x - handle.p.x, o.p.y - handle.p.y) < 80,
  );
  await page.mouse.click(handle.p.x, handle.p.y);
  await waitForState(page, (s) => s.handle === handle.v && s.roiCount > 0, { what: 'the handle' });
  await page.keyboard.down('Shift');
  await page.mouse.click(anchor.p.x, anchor.p.y);
  await page.keyboard.up('Shift');
  let s = await waitForState(page, (s) => s.anchors.length === 1, { what: 'the anchor' });
  assert.equal(s.handle, handle.v);
  assert.equal(s.anchors[0], anchor.v);
  await page.mouse.move(handle.p.x, handle.p.y);
  await page.mouse.down();
  await page.mouse.move(handle.p.x - 40, handle.p.y - 30, { steps: 5 });
  await page.mouse.up();
  s = await waitForState(
    page,
    (s) => !s.busy && s.lastEdit?.method === 'arap' && s.history.index >= 1,
    { what: 'the ARAP drag' },
  );
  assert.equal(s.banner, null);
  assert.deepEqual(s.lastEdit.anchors, [anchor.v]);
  // Anchored and dragged vertices are where they were told to be.
  s.positions
    .slice(3 * anchor.v, 3 * anchor.v + 3)
    .forEach((c, i) => closeTo(c, s0.positions[3 * anchor.v + i], 1e-5, `anchor ${i}`));
  s.positions
    .slice(3 * handle.v, 3 * handle.v + 3)
    .forEach((c, i) => closeTo(c, s.handleTarget[i], 1e-5, `handle ${i}`));
  await page.waitForTimeout(100);
  await screenshot(page, 'edit-arap-anchor');
  await page.locator('#edit-method').selectOption('laplacian');
});

test('side by side, a click on the right half picks on the result', async () => {
  const { page } = ctx;
  await page.locator('#clear-edit').click();
  await page.locator('#compare').check();
  const s0 = await waitForState(page, (s) => s.comparing, { what: 'side by side' });
  const camera = s0.camera;
  const full = await page.locator('#view').boundingBox();
  assert.ok(
    camera.rect.left > full.x + full.width / 3,
    `the result is the right half: ${JSON.stringify(camera.rect)}`,
  );
  let best = -1,
    bestDepth = Infinity;
  for (let v = 0; v < s0.vertexCount; ++v) {
    const p = project(camera, s0.positions.slice(3 * v, 3 * v + 3));
    if (p.depth < bestDepth) {
      bestDepth = p.depth;
      best = v;
    }
  }
  const at = project(camera, s0.positions.slice(3 * best, 3 * best + 3));
  // The same vertex drawn on the original's (left) half: a click there hits no result.
  await page.mouse.click(at.x - camera.rect.width, at.y);
  await page.waitForTimeout(200);
  assert.equal((await state(page)).handle, null, 'a click on the original picks nothing');
  await page.mouse.click(at.x, at.y);
  const s = await waitForState(page, (s) => s.handle !== null && s.roiCount > 0, {
    what: 'the handle',
  });
  assert.equal(s.handle, best);
  await page.locator('#compare').uncheck();
  await waitForState(page, (s) => !s.comparing, { what: 'one view again' });
  await page.locator('#clear-edit').click();
  assertNoProblems(ctx.problems);
});

test('stretch preset is one button, stretches the shape shown and is undoable', async () => {
  const { page } = ctx;
  const s0 = await state(page);
  const before = s0.positions;
  assert.equal(s0.resultKind, 'edit', 'the ARAP edit is shown');
  await page.locator('#stretch').click();
  const s = await waitForState(page, (s) => s.history.length === s0.history.index + 2 && !s.busy, {
    what: 'the stretch',
  });
  const body = { method: 'stretch', axis: 'y', rate: 0.3, laplacian: 'cotan' };
  assert.deepEqual(s.positions, await apiEditOf(before, body));
  await page.locator('#undo').click();
  const undone = await waitForState(page, (s) => s.history.index === s.history.length - 2, {
    what: 'undo',
  });
  assert.deepEqual(undone.positions, before);
});

test("an edit after the stretch starts from the stretched shape: no tear at the ROI's border", async () => {
  const { page } = ctx;
  await page.locator('#clear-edit').click();
  const s0 = await waitForState(page, (s) => s.handle === null && !s.busy, {
    what: 'a clear edit',
  });
  const original = s0.positions;
  await page.locator('#stretch').click();
  const stretched = await waitForState(
    page,
    (s) => s.history.index === s0.history.index + 1 && s.resultKind === 'stretch' && !s.busy,
    { what: 'the stretch' },
  );
  assert.equal(stretched.resultKind, 'stretch');
  const camera = stretched.camera;
  let best = -1,
    bestDepth = Infinity;
  for (let v = 0; v < stretched.vertexCount; ++v) {
    const p = project(camera, stretched.positions.slice(3 * v, 3 * v + 3));
    if (p.depth < bestDepth) {
      bestDepth = p.depth;
      best = v;
    }
  }
  const at = project(camera, stretched.positions.slice(3 * best, 3 * best + 3));
  await page.mouse.click(at.x, at.y);
  let s = await waitForState(page, (s) => s.handle === best && s.roiCount > 0, {
    what: 'the handle',
  });
  // The stretched surface stays: the edit starts from it.
  assert.equal(s.resultKind, 'stretch');
  assert.deepEqual(s.positions, stretched.positions);
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  await page.mouse.move(at.x + 30, at.y - 40, { steps: 4 });
  await page.mouse.up();
  s = await waitForState(
    page,
    (s) => !s.busy && s.history.length === stretched.history.length + 1,
    { what: 'the drag' },
  );
  // Everywhere, inside the ROI and out, the page holds the API's edit of the stretched shape.
  const { answer: _answer, drag: _drag, ...body } = s.lastEdit;
  await expectApiEdit(s.positions, body, stretched.positions, stretched.positions);
  assert.notDeepEqual(s.positions.slice(0, 3 * 50), original.slice(0, 3 * 50));
  // Undo brings the stretch back.
  await page.locator('#undo').click();
  s = await waitForState(page, (s) => s.history.index === stretched.history.index, {
    what: 'undo',
  });
  assert.equal(s.resultKind, 'stretch');
  assert.deepEqual(s.positions, stretched.positions);
  assertNoProblems(ctx.problems);
});
