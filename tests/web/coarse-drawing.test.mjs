// Drawing less while a slider moves (web/js/coarse.js): a large mesh draws a coarser surface (an
// index over the same vertices) while sliders move and their answers come, and the whole mesh once
// input has stopped. Forced here on a small mesh (coarseDrawing.from lowered before it opens).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { openPage, waitForState, assertNoProblems, uploadWithSpectrum } from './browser.mjs';

let ctx;
before(async () => {
  ctx = await openPage();
  await ctx.page.evaluate(() =>
    Object.assign(window.lapmesh.coarseDrawing, { from: 0, vertices: 200, settleMs: 600000 }),
  );
  const id = await uploadWithSpectrum(ctx.server, 'spot_low_resolution.obj', { k: 16 });
  await ctx.page.goto(`${ctx.server.url}/#mesh=${id}&panel=filter`);
  await waitForState(ctx.page, (s) => s.meshId === id && s.spectrum?.count === 16 && !s.busy, {
    what: 'the mesh and its spectrum',
  });
});
after(async () => {
  await ctx?.close();
});

const coarse = () => ctx.page.evaluate(() => window.lapmesh.coarse());

test('while a slider moves the view draws the coarse surface, the whole mesh once input stops', async () => {
  const { page } = ctx;
  // Built in a worker once the mesh is open.
  await page.waitForFunction(() => window.lapmesh.coarse().indexCount !== null, null, {
    timeout: 10000,
  });
  const rest = await coarse();
  assert.equal(rest.lastDrawn, 'full');
  assert.ok(rest.drawnCounts.includes(rest.fullCount), `drew ${rest.drawnCounts}`);

  await page.locator('#lowpass-slider').fill('6');
  await waitForState(page, (s) => s.appliedFilter?.k === 6, { what: 'the low-pass' });
  await page.evaluate(() => new Promise(requestAnimationFrame));
  const moving = await coarse();
  assert.equal(moving.coarseNow, true);
  assert.equal(moving.lastDrawn, 'coarse');
  assert.ok(
    moving.indexCount > 0 && moving.indexCount < moving.fullCount / 2,
    `coarse ${moving.indexCount} of ${moving.fullCount}`,
  );
  assert.ok(
    moving.drawnCounts.includes(moving.indexCount) &&
      !moving.drawnCounts.includes(moving.fullCount),
    `drew ${moving.drawnCounts}`,
  );
  assert.equal(moving.repeated, 0, 'no coarse triangle has a repeated corner');
  // It covers the surface: the box of the vertices it uses is the whole mesh's, within a cell.
  const extent = Math.max(...moving.fullBox.hi.map((x, k) => x - moving.fullBox.lo[k]));
  for (const end of ['lo', 'hi'])
    for (let k = 0; k < 3; ++k)
      assert.ok(
        Math.abs(moving.box[end][k] - moving.fullBox[end][k]) < 0.1 * extent,
        `box ${end}[${k}]: ${moving.box[end][k]} vs ${moving.fullBox[end][k]}`,
      );

  // Another move, after which input stops: the whole mesh again, once the wait (shortened here)
  // has passed.
  await page.evaluate(() => (window.lapmesh.coarseDrawing.settleMs = 300));
  await page.locator('#lowpass-slider').fill('7');
  await waitForState(page, (s) => s.appliedFilter?.k === 7, { what: 'the second low-pass' });
  await page.waitForFunction(() => window.lapmesh.coarse().lastDrawn === 'full', null, {
    timeout: 10000,
  });
  const stopped = await coarse();
  assert.equal(stopped.coarseNow, false);
  assert.ok(stopped.drawnCounts.includes(stopped.fullCount), `drew ${stopped.drawnCounts}`);
  assert.ok(!stopped.drawnCounts.includes(stopped.indexCount), `drew ${stopped.drawnCounts}`);
  assertNoProblems(ctx.problems);
});
