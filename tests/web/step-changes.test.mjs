// Steps of the stack changed on the real page and server: an edit's handle markers and ROI tint
// only with that edit step or a later one shown, a factorisation asked for once per ROI and rest
// shape however often a step is shown, a stretch step changed in place, and a switch of the
// Laplacian making the steps that use it again (the new spectrum computed first, the steps
// waiting for it), undo bringing the steps and the operator back.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import {
  openSpotWithSpectrum,
  state,
  waitForState,
  screenshot,
  assertNoProblems,
  assertSamePositions,
  assertChain as assertChainOf,
  nearestVertex,
  allComputed,
  stepNames,
} from './browser.mjs';

const K = 16;
let ctx, id;
let vertex; // the edit's handle in the first two tests
before(async () => {
  ({ ctx, id } = await openSpotWithSpectrum({ k: K, panel: 'filter' }));
});
after(async () => {
  await ctx?.close();
});

const assertChain = (page, what) => assertChainOf(page, ctx.server, id, what);
const rows = stepNames;
const select = async (page, i) => {
  await page.locator('#step-list > li').nth(i).locator('.step-select').click();
  return waitForState(page, (s) => s.shownStep === i && !s.busy, { what: `step ${i} shown` });
};
// Whether the surface carries one colour only (no ROI or handle-region tint).
const untinted = async (page) => {
  const c = await page.evaluate(() => window.lapmesh.vertexColors());
  return c.every((x, j) => x === c[j % 3]);
};

test("an edit's markers and tint show with its step and the later ones only", async () => {
  const { page } = ctx;
  // original → low-pass k = 8 → edit → smoothing.
  await page.locator('#lowpass-slider').fill('8');
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, { what: 'the low-pass' });
  await page.locator('#panel-edit summary').click();
  const nearest = nearestVertex(await state(page));
  const at = nearest.at;
  vertex = nearest.vertex;
  await page.mouse.click(at.x, at.y);
  await waitForState(page, (s) => s.handle === vertex && s.roiCount > 0 && !s.busy, {
    what: 'the handle',
  });
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  await page.mouse.move(at.x + 30, at.y - 40, { steps: 4 });
  await page.mouse.up();
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 3, { what: 'the edit' });
  await page.locator('#smooth-apply').click();
  let s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 4, {
    what: 'the smoothing',
  });
  assert.deepEqual(rows(s), [
    'original',
    'low-pass k = 8',
    'edit (1 handle)',
    'explicit smoothing ×10 λ = 0.5',
  ]);
  assert.ok(s.markers.length > 0 && s.roiCount > 0, 'the markers on the smoothed edit');

  // Below the edit: no markers, no tint (the edit has not touched those shapes).
  for (const i of [1, 0]) {
    s = await select(page, i);
    assert.deepEqual(s.markers, [], `no markers with step ${i}`);
    assert.equal(s.roiCount, 0, `no ROI with step ${i}`);
    assert.equal(await untinted(page), true, `no tint with step ${i}`);
    assert.equal(s.handleScreen, null);
  }
  await page.waitForTimeout(100);
  await screenshot(page, 'step-changes-below-the-edit');
  for (const i of [3, 2]) {
    s = await select(page, i);
    assert.equal(s.handle, vertex, `the handle with step ${i}`);
    assert.ok(s.markers.length > 0 && s.roiCount > 0, `markers and tint with step ${i}`);
    assert.equal(await untinted(page), false, `the ROI tinted with step ${i}`);
  }
  await page.waitForTimeout(100);
  await screenshot(page, 'step-changes-the-edit-again');
  assertNoProblems(ctx.problems);
});

test('a step shown again, or another on the same rest shape, asks for no factorisation', async () => {
  const { page } = ctx;
  let s;
  // The factorisations asked for (an edit answering the ROI's rows outside a drag) from now on.
  const prepares = [];
  const count = (request) => {
    if (request.method() !== 'POST' || !request.url().endsWith('/edit')) return;
    const body = JSON.parse(request.postData() ?? '{}');
    if (body.answer === 'roi' && body.drag === undefined) prepares.push(body);
  };
  page.on('request', count);
  for (const i of [2, 3, 2, 3, 3]) {
    s = await select(page, i);
    assert.equal(s.handle, vertex, `the handle with step ${i}`);
    assert.ok(s.markers.length > 0 && s.roiCount > 0, `markers and tint with step ${i}`);
    assert.equal(await untinted(page), false, `the ROI tinted with step ${i}`);
  }
  page.off('request', count);
  assert.equal(prepares.length, 0, 'the edit and the smoothing have their factorisations already');

  await page.locator('#panel-edit summary').click();
  assertNoProblems(ctx.problems);
});

test('a stretch step changed in place: its new value, the later steps made again on it', async () => {
  const { page } = ctx;
  await page.locator('#reset-original').click();
  await waitForState(page, (s) => s.steps.length === 1 && !s.busy, { what: 'the original' });
  await page.locator('#panel-edit summary').click();
  await page.locator('#stretch').click();
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, { what: 'the stretch' });
  await page.locator('#lowpass-slider').fill('8');
  let s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 3, {
    what: 'the low-pass of the stretch',
  });
  assert.deepEqual(rows(s), ['original', 'stretch y ×1.3', 'low-pass k = 8']);
  const before = await assertChain(page, 'the stretch, then the low-pass');
  const states = before.history.length;

  const lowpassBefore = await page.evaluate(() => window.lapmesh.stepShape(2));
  await select(page, 1);
  assert.equal(await page.locator('#stretch-rate').inputValue(), '0.3');
  await page.locator('#stretch-axis').selectOption('x');
  await page.locator('#stretch-rate').fill('0.5');
  await page.locator('#stretch-rate').dispatchEvent('change');
  s = await waitForState(
    page,
    (s) => allComputed(s) && s.steps[1].request.rate === 0.5 && s.steps[1].request.axis === 'x',
    { what: 'the stretch changed' },
  );
  assert.deepEqual(rows(s), ['original', 'stretch x ×1.5', 'low-pass k = 8'], 'no step added');
  assert.equal(s.shownStep, 1, 'the changed stretch stays shown');
  assert.equal(s.history.length, states + 1, 'one undo step');
  await assertChain(page, 'the stretch changed');
  assertSamePositions(
    s.positions,
    await page.evaluate(() => window.lapmesh.stepShape(1)),
    'the new stretch shown',
  );
  await page.waitForTimeout(100);
  await screenshot(page, 'step-changes-stretch-changed');
  // Undo: the stretch before, the low-pass on it, as they were.
  await page.locator('#undo').click();
  await waitForState(page, (s) => allComputed(s) && s.steps[1].request.rate === 0.3, {
    what: 'undo',
  });
  assertSamePositions(
    await page.evaluate(() => window.lapmesh.stepShape(2)),
    lowpassBefore,
    'the low-pass of the stretch before',
  );
  await page.locator('#panel-edit summary').click();
  assertNoProblems(ctx.problems);
});

test('switching the Laplacian makes the steps again with it, after its spectrum; undo brings the cotangent steps back', async () => {
  const { page } = ctx;
  await page.locator('#reset-original').click();
  await waitForState(page, (s) => s.steps.length === 1 && !s.busy, { what: 'the original' });
  // low-pass, smoothing, band-reject on the cotangent spectrum.
  await page.locator('#lowpass-slider').fill('8');
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, { what: 'the low-pass' });
  await page.locator('#smooth-apply').click();
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 3, { what: 'smoothing' });
  await page.locator('#reject-text').fill('3, 5');
  await page.locator('#reject-apply').click();
  const cotan = await waitForState(page, (s) => allComputed(s) && s.steps.length === 4, {
    what: 'the band-reject',
  });
  const cotanShapes = await page.evaluate(() => [1, 2, 3].map(window.lapmesh.stepShape));

  // The graph Laplacian, whose spectrum the server does not have: it is computed (its job's
  // answers held back a little, so that the steps are seen waiting), then the steps made.
  await page.route('**/api/jobs/**', async (route) => {
    await new Promise((r) => setTimeout(r, 300));
    await route.continue().catch(() => {});
  });
  await page.locator('#panel-spectrum summary').click();
  await page.locator('#laplacian').selectOption('graph');
  const waiting = await waitForState(
    page,
    (s) => s.job !== null && /^recomputing 1 of 3: waiting/.test(s.stepsStatus),
    { what: 'the steps waiting for the spectrum' },
  );
  assert.equal(waiting.stepRows[1].note, 'waits for the spectrum being computed');
  assert.match(
    await page.locator('#steps-info').textContent(),
    /\(being recomputed: the view still shows the shape before\)$/,
    'the status says the shape shown is not yet the one named',
  );
  await screenshot(page, 'step-changes-waiting-for-the-spectrum');
  await page.unroute('**/api/jobs/**');
  const graph = await waitForState(
    page,
    (s) => allComputed(s) && s.spectrum?.count === K && s.steps[3]?.computed && !s.stepsStatus,
    { what: 'the steps made with the graph Laplacian' },
  );
  assert.equal(graph.laplacian, 'graph');
  assert.deepEqual(rows(graph), rows(cotan));
  for (const i of [1, 3]) assert.equal(graph.steps[i].request.laplacian, 'graph');
  assert.equal(graph.steps[2].request.laplacian, undefined, 'smoothing has its own weights');
  assert.equal(graph.history.length, cotan.history.length + 1, 'one undo step');
  await assertChain(page, 'with the graph Laplacian');
  const graphShape = await page.evaluate(() => window.lapmesh.stepShape(3));
  assert.ok(
    graphShape.some((x, j) => Math.abs(x - cotanShapes[2][j]) > 1e-4),
    'the graph low-pass differs from the cotangent one',
  );
  assertSamePositions(graph.positions, graphShape, 'the view shows the new top step');
  assert.equal(
    await page.locator('#steps-info').textContent(),
    'shown: original → low-pass k = 8 → explicit smoothing ×10 λ = 0.5 → band-reject 3, 5',
  );
  assert.match(new URL(page.url()).hash, /L=graph/);
  await page.waitForTimeout(100);
  await screenshot(page, 'step-changes-graph-laplacian');

  // Undo: the cotangent steps as they were, and the cotangent Laplacian with them.
  await page.keyboard.press('Control+z');
  const undone = await waitForState(
    page,
    (s) => !s.busy && s.laplacian === 'cotan' && s.spectrum?.count === K,
    { what: 'undo of the switch' },
  );
  assert.equal(await page.locator('#laplacian').inputValue(), 'cotan');
  assert.equal(undone.steps[1].request.laplacian, 'cotan');
  for (const i of [1, 2, 3])
    assertSamePositions(
      await page.evaluate((j) => window.lapmesh.stepShape(j), i),
      cotanShapes[i - 1],
      `undone step ${i}`,
    );
  assertSamePositions(undone.positions, cotanShapes[2], 'the view shows the cotangent top step');
  assertNoProblems(ctx.problems);
});
