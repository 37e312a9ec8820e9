// The operation stack: each operation applies to the shape shown (a low-pass after an edit is the
// API's low-pass of the edited positions), undo and redo walk the steps exactly, the status names
// the chain, the controls show the values of the step shown, Clear handles keeps the shape, the
// handle marker follows the surface, and a link carries the steps.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import {
  openSpotWithSpectrum,
  state,
  waitForState,
  settled,
  screenshot,
  assertNoProblems,
  assertSamePositions,
  postFloat32,
  nearestVertex,
} from './browser.mjs';

const K = 16;
let ctx, id;
before(async () => {
  ({ ctx, id } = await openSpotWithSpectrum({ k: K, panel: 'edit' }));
});
after(async () => {
  await ctx?.close();
});

// The API's filter of `positions` (float32, sent as a form's "positions" part), as float32.
const apiFilterOf = (positions, body) =>
  postFloat32(ctx.server, `/api/meshes/${id}/filter`, body, positions);
const text = (page, selector) => page.locator(selector).textContent();
const value = (page, selector) => page.locator(selector).inputValue();
const spectral = { laplacian: 'cotan', mass: 'voronoi' };

test('filters after an edit keep it; undo and redo walk the steps; the controls and the status follow; the link carries them', async () => {
  const { page } = ctx;
  const s0 = await state(page);
  // Drag the vertex nearest the camera: an edit step.
  const { vertex: best, at } = nearestVertex(s0);
  await page.mouse.click(at.x, at.y);
  await waitForState(page, (s) => s.handle === best && s.roiCount > 0 && !s.busy, {
    what: 'the handle',
  });
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  await page.mouse.move(at.x + 40, at.y - 50, { steps: 4 });
  await page.mouse.up();
  const edited = await waitForState(page, (s) => !s.busy && s.history.length === 2, {
    what: 'the edit step',
  });
  assert.equal(edited.resultKind, 'edit');
  assert.equal(await text(page, '#steps-info'), 'shown: original → edit (1 handle)');

  // A low-pass of the shape shown: the API's low-pass of the edited positions, not the original's.
  await page.locator('#panel-filter summary').click();
  await page.locator('#lowpass-slider').fill('8');
  const lowpass = await waitForState(
    page,
    (s) => !s.busy && s.history.length === 3 && s.appliedFilter?.k === 8,
    { what: 'the low-pass of the edit' },
  );
  assertSamePositions(
    lowpass.positions,
    await apiFilterOf(edited.positions, { type: 'lowpass', k: 8, ...spectral }),
    'low-pass 8 of the edited shape',
  );
  const ofOriginal = await postFloat32(ctx.server, `/api/meshes/${id}/filter`, {
    type: 'lowpass',
    k: 8,
  });
  assert.ok(
    lowpass.positions.some((x, j) => Math.abs(x - ofOriginal[j]) > 1e-3),
    'the edit is kept: not the low-pass of the original',
  );
  const chain2 = 'shown: original → edit (1 handle) → low-pass k = 8';
  assert.equal(await text(page, '#steps-info'), chain2);
  assert.equal(await text(page, '#filter-info'), chain2);
  // The handle marker sits on the filtered surface.
  assert.deepEqual(lowpass.markers.at(-1), lowpass.positions.slice(3 * best, 3 * best + 3));
  await page.waitForTimeout(100);
  await screenshot(page, 'steps-lowpass-after-edit');

  // A band-reject on top: a new step (another type), the low-pass box back to "all".
  await page.locator('#reject-text').fill('3, 5');
  await page.locator('#reject-apply').click();
  const reject = await waitForState(
    page,
    (s) => !s.busy && s.history.length === 4 && s.appliedFilter?.type === 'bandreject',
    { what: 'the band-reject' },
  );
  assertSamePositions(
    reject.positions,
    await apiFilterOf(lowpass.positions, { type: 'bandreject', frequencies: [3, 5], ...spectral }),
    'band-reject of the low-pass',
  );
  assert.deepEqual(reject.rejected, [3, 5]);
  assert.equal(await value(page, '#lowpass-number'), String(K));
  // A heat kernel on top: the red bars and the typed frequencies go.
  await page.locator('#heat-slider').fill('-2');
  const heat = await waitForState(
    page,
    (s) => !s.busy && s.history.length === 5 && s.appliedFilter?.type === 'heat',
    { what: 'the heat kernel' },
  );
  assert.deepEqual(heat.rejected, []);
  assert.equal(await value(page, '#reject-text'), '');
  const chain4 =
    'shown: original → edit (1 handle) → low-pass k = 8 → band-reject 3, 5 → heat kernel t = 1.0e-2';
  assert.equal(await text(page, '#steps-info'), chain4);
  // Moving the heat slider again changes that step, it adds none.
  await page.locator('#heat-slider').fill('-1.5');
  const heat2 = await waitForState(
    page,
    (s) =>
      !s.busy && s.appliedFilter?.type === 'heat' && s.appliedFilter.t !== heat.appliedFilter.t,
    { what: 'the heat kernel changed' },
  );
  assert.equal(heat2.history.length, 5);
  assertSamePositions(
    heat2.positions,
    await apiFilterOf(reject.positions, { type: 'heat', t: heat2.appliedFilter.t, ...spectral }),
    'heat of the band-reject',
  );
  await page.waitForTimeout(100);
  await screenshot(page, 'steps-heat-on-top');

  // Undo walks back exactly, the controls showing each step's values.
  await page.keyboard.press('Control+z');
  let s = await waitForState(page, (s) => s.history.index === 3, {
    what: 'undo to the band-reject',
  });
  assert.deepEqual(s.positions, reject.positions);
  assert.deepEqual(s.rejected, [3, 5]);
  assert.equal(await value(page, '#reject-text'), '3, 5');
  assert.equal(await value(page, '#heat-slider'), '-4', 'the heat slider at its default');
  await page.locator('#undo').click();
  s = await waitForState(page, (s) => s.history.index === 2, { what: 'undo to the low-pass' });
  assert.deepEqual(s.positions, lowpass.positions);
  assert.deepEqual(s.rejected, []);
  assert.equal(await value(page, '#lowpass-number'), '8');
  assert.equal(await text(page, '#steps-info'), chain2);
  await page.locator('#undo').click();
  s = await waitForState(page, (s) => s.history.index === 1, { what: 'undo to the edit' });
  assert.deepEqual(s.positions, edited.positions);
  assert.equal(s.resultKind, 'edit');
  assert.equal(await value(page, '#lowpass-number'), String(K));
  assert.equal(await text(page, '#filter-info'), 'shown: original → edit (1 handle)');
  await page.waitForTimeout(100);
  await screenshot(page, 'steps-undo-to-edit');
  for (const index of [2, 3, 4]) {
    await page.keyboard.press('Control+y');
    s = await waitForState(page, (s) => s.history.index === index, { what: `redo to ${index}` });
  }
  assert.deepEqual(s.positions, heat2.positions);
  assert.equal(s.appliedFilter.t, heat2.appliedFilter.t);

  // Clear handles forgets the handle, not the shape.
  await page.locator('#clear-edit').click();
  s = await waitForState(page, (s) => s.handle === null, { what: 'the handles cleared' });
  assert.deepEqual(s.positions, heat2.positions);
  assert.deepEqual(s.markers, []);
  assert.equal(s.history.length, 5);

  // The link carries the chain: a new tab makes the same steps again, to the same shape.
  await settled(page);
  const link = page.url();
  assert.match(
    new URL(link).hash,
    /step=edit;method=laplacian;.*&step=lowpass;k=8&step=bandreject;frequencies=3,5&step=heat;t=/,
  );
  const other = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
  other.setDefaultNavigationTimeout(120000);
  await other.goto(link);
  const restored = await waitForState(
    other,
    (s) => s.meshId === id && !s.busy && s.history.length === 5 && s.appliedFilter?.type === 'heat',
    { what: 'the steps restored' },
  );
  assert.deepEqual(
    restored.steps.map((step) => step.kind),
    ['original', 'edit', 'filter', 'filter', 'filter'],
  );
  assertSamePositions(restored.positions, heat2.positions, 'the restored shape');
  assert.equal(await text(other, '#steps-info'), await text(page, '#steps-info'));
  await other.waitForTimeout(100);
  await screenshot(other, 'steps-link-restored');
  await other.close();
  assertNoProblems(ctx.problems);
});
