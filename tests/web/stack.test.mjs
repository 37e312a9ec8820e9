// The Steps panel on the real page and server: its rows against the stack the page holds, every
// step's shape against the API's own chain of answers (each request sent the positions of the
// one before, as float32), a change in the middle recomputing the later steps (with the
// "recomputing i of n" state seen), a removal, undo and redo of both, a failure shown on the
// step that failed, the link restoring the stack and the step shown; and a drag on a result
// whose frames name the server's copy of it instead of carrying its positions.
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
  nearestVertex,
  assertChain as assertChainOf,
  allComputed,
  stepNames,
} from './browser.mjs';

const K = 16;
let ctx, id;
before(async () => {
  ({ ctx, id } = await openSpotWithSpectrum({ k: K, panel: 'filter' }));
});
after(async () => {
  await ctx?.close();
});

const assertChain = (page, what) => assertChainOf(page, ctx.server, id, what);
const rows = stepNames;
const shownRow = (s) => s.stepRows.findIndex((r) => r.shown);
const value = (page, selector) => page.locator(selector).inputValue();

test('the Steps panel: rows, select, change in the middle, remove, undo, a failure, the link; drag frames carry no positions', async () => {
  const { page } = ctx;
  // A fresh mesh: one row, the original, shown.
  assert.deepEqual((await state(page)).stepRows, [{ text: 'original', note: '', shown: true }]);
  // A low-pass, then a drag on its result.
  await page.locator('#lowpass-slider').fill('8');
  let s = await waitForState(page, (s) => !s.busy && s.steps.length === 2 && s.steps[1].computed, {
    what: 'the low-pass',
  });
  assert.match(s.steps[1].resultId, /^[0-9a-f]{32}$/, 'the server holds the step');

  await page.locator('#panel-edit summary').click();
  const frames = [];
  page.on('request', (request) => {
    if (request.method() === 'POST' && request.url().endsWith('/edit'))
      frames.push({ bytes: request.postDataBuffer()?.length ?? 0, body: request.postData() });
  });
  s = await state(page);
  const { vertex: best, at } = nearestVertex(s);
  await page.mouse.click(at.x, at.y);
  await waitForState(page, (s) => s.handle === best && s.roiCount > 0 && !s.busy, {
    what: 'the handle',
  });
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  await page.mouse.move(at.x + 30, at.y - 40, { steps: 5 });
  await page.mouse.up();
  s = await waitForState(page, (s) => !s.busy && s.steps.length === 3 && s.steps[2].computed, {
    what: 'the edit step',
  });
  // Every request of the edit on the low-pass named its base; none carried the 829 positions.
  const positionsBytes = 12 * s.vertexCount;
  assert.ok(frames.length >= 3, `edit requests seen: ${frames.length}`);
  for (const frame of frames) {
    assert.ok(frame.bytes < positionsBytes / 4, `an edit request of ${frame.bytes} bytes`);
    assert.ok(JSON.parse(frame.body).base === s.steps[1].resultId, 'the frame names its base');
  }

  // Smoothing, a band-reject and a heat kernel on top: five steps.
  await page.locator('#smooth-apply').click();
  await waitForState(page, (s) => !s.busy && s.steps.length === 4, { what: 'the smoothing' });
  await page.locator('#reject-text').fill('3, 5');
  await page.locator('#reject-apply').click();
  await waitForState(page, (s) => !s.busy && s.steps.length === 5, { what: 'the band-reject' });
  await page.locator('#heat-slider').fill('-2');
  s = await waitForState(page, (s) => !s.busy && s.steps.length === 6 && allComputed(s), {
    what: 'the heat kernel',
  });
  const names = [
    'original',
    'low-pass k = 8',
    'edit (1 handle)',
    'explicit smoothing ×10 λ = 0.5',
    'band-reject 3, 5',
    'heat kernel t = 1.0e-2',
  ];
  assert.deepEqual(rows(s), names);
  assert.equal(shownRow(s), 5);
  const built = await assertChain(page, 'the stack built');
  assertSamePositions(
    built.positions,
    await page.evaluate(() => window.lapmesh.stepShape(5)),
    'the view shows step 5',
  );
  const statesBefore = built.history.length;

  // Selecting a row shows its step, its values in the controls.
  await page.locator('#step-list > li').nth(4).locator('.step-select').click();
  s = await waitForState(page, (s) => s.shownStep === 4, { what: 'step 4 selected' });
  assertSamePositions(
    s.positions,
    await page.evaluate(() => window.lapmesh.stepShape(4)),
    'step 4 shown',
  );
  assert.equal(await value(page, '#reject-text'), '3, 5');
  assert.equal(await value(page, '#heat-slider'), '-4');
  await page.locator('#step-list > li').nth(1).locator('.step-select').click();
  s = await waitForState(page, (s) => s.shownStep === 1, { what: 'step 1 selected' });
  assert.equal(await value(page, '#lowpass-number'), '8');
  assert.equal(shownRow(s), 1);
  assertSamePositions(
    s.positions,
    await page.evaluate(() => window.lapmesh.stepShape(1)),
    'step 1 shown',
  );

  // Changing it: step 1 becomes k = 12, steps 2–5 are recomputed in order on it (each request
  // held back a little, so that the state in between is seen).
  await page.route('**/filter', async (route) => {
    await new Promise((r) => setTimeout(r, 250));
    // Unrouting while a request is held hands it on already; its continue then only throws.
    await route.continue().catch(() => {});
  });
  await page.locator('#lowpass-number').fill('12');
  await page.locator('#lowpass-number').dispatchEvent('change');
  const during = await waitForState(page, (s) => /^recomputing [2-5] of 5$/.test(s.stepsStatus), {
    what: 'the recomputation under way',
  });
  assert.ok(during.stepRows.some((r) => r.note === 'recomputing…'));
  await screenshot(page, 'stack-recomputing');
  await page.unroute('**/filter');
  s = await waitForState(page, (s) => allComputed(s) && s.stepsStatus === '', {
    what: 'the recomputation done',
  });
  assert.deepEqual(rows(s), ['original', 'low-pass k = 12', ...names.slice(2)]);
  assert.equal(s.shownStep, 1, 'the changed step stays shown');
  assert.equal(s.history.length, statesBefore + 1, 'one undo step');
  const changed = await assertChain(page, 'after the change');
  const heat12 = await page.evaluate(() => window.lapmesh.stepShape(5));
  assert.ok(
    heat12.some((x, j) => Math.abs(x - built.positions[j]) > 1e-4),
    'the top step was recomputed',
  );
  await page.waitForTimeout(100);
  await screenshot(page, 'stack-changed-in-the-middle');

  // Removing the smoothing (row 3): the band-reject and the heat kernel recomputed on the edit.
  await page.locator('#step-list > li').nth(3).locator('.step-remove').click();
  s = await waitForState(page, (s) => s.steps.length === 5 && allComputed(s), {
    what: 'the smoothing removed',
  });
  assert.deepEqual(rows(s), ['original', 'low-pass k = 12', 'edit (1 handle)', ...names.slice(4)]);
  await assertChain(page, 'after the removal');

  // Undo brings the smoothing back, exactly as it was; redo removes it again.
  await page.keyboard.press('Control+z');
  s = await waitForState(page, (s) => s.steps.length === 6 && allComputed(s), {
    what: 'undo of the removal',
  });
  assert.deepEqual(rows(s), rows(changed));
  assertSamePositions(await page.evaluate(() => window.lapmesh.stepShape(5)), heat12, 'undone');
  await page.keyboard.press('Control+z');
  s = await waitForState(page, (s) => allComputed(s) && s.stepRows[1]?.text === 'low-pass k = 8', {
    what: 'undo of the change',
  });
  assert.deepEqual(rows(s), names);
  assertSamePositions(
    await page.evaluate(() => window.lapmesh.stepShape(5)),
    built.positions,
    'the stack before the change',
  );
  await page.keyboard.press('Control+y');
  await page.keyboard.press('Control+y');
  s = await waitForState(page, (s) => s.steps.length === 5 && allComputed(s), { what: 'redo' });
  assert.deepEqual(rows(s), ['original', 'low-pass k = 12', 'edit (1 handle)', ...names.slice(4)]);

  // A failure stays on its step: a low-pass of one frequency collapses the shape to its centroid,
  // on which the later steps cannot all be made.
  await page.locator('#step-list > li').nth(1).locator('.step-select').click();
  await waitForState(page, (s) => s.shownStep === 1, { what: 'step 1 selected again' });
  await page.locator('#lowpass-number').fill('1');
  await page.locator('#lowpass-number').dispatchEvent('change');
  s = await waitForState(page, (s) => !s.busy && s.steps.some((step) => step.error), {
    what: 'a step failing',
  });
  const failed = s.steps.findIndex((step) => step.error);
  assert.match(s.stepRows[failed].note, /^failed: /);
  assert.doesNotMatch(s.stepRows[failed].note, /\/api\//, 'in words, without routes');
  for (const row of s.stepRows.slice(failed + 1))
    assert.equal(row.note, 'waits for the steps above');
  assert.equal(s.stepsStatus, `step ${failed} failed (its row says why): change or remove it`);
  await page.waitForTimeout(100);
  await screenshot(page, 'stack-failed-step');
  // Back to 12: every step made again.
  await page.locator('#lowpass-number').fill('12');
  await page.locator('#lowpass-number').dispatchEvent('change');
  await waitForState(
    page,
    (s) =>
      allComputed(s) &&
      s.steps.every((step) => !step.error) &&
      s.stepRows[1].text === 'low-pass k = 12',
    { what: 'the failure repaired' },
  );
  const final = await assertChain(page, 'repaired');

  // The link carries the stack and the step shown: a new tab makes the same steps, shows step 3.
  await page.locator('#step-list > li').nth(3).locator('.step-select').click();
  await waitForState(page, (s) => s.shownStep === 3, { what: 'step 3 selected' });
  await settled(page);
  const link = page.url();
  assert.match(new URL(link).hash, /&step=lowpass;k=12&step=edit;.*&step=heat;t=[^&]*&shown=3/);
  const other = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
  other.setDefaultNavigationTimeout(120000);
  await other.goto(link);
  const restored = await waitForState(
    other,
    (s) =>
      s.meshId === id &&
      s.steps.length === final.steps.length &&
      allComputed(s) &&
      s.shownStep === 3,
    { what: 'the stack restored' },
  );
  assert.deepEqual(rows(restored), rows(final));
  assertSamePositions(
    restored.positions,
    await page.evaluate(() => window.lapmesh.stepShape(3)),
    'the restored step shown',
  );
  await other.waitForTimeout(100);
  await screenshot(other, 'stack-link-restored');
  await other.close();
  assertNoProblems(ctx.problems);
});
