// Small defects: what the user types stays in its field while answers arrive, a step is selected
// or the spectrum streams in (web/js/dom.js's showValue), and goes with the action that applies
// it: band-reject indices typed while an earlier step's answer is on its way (Apply sends them);
// smoothing settings typed while the smoothing's answer is on its way, and a step selected
// meanwhile (Change step sends them); the low-pass number typed while a heat kernel's answer
// arrives (Enter sends it); ARAP iterations typed while the drag's step is made (the next drag
// uses them); a stretch rate or axis typed while the stretch's answer is on its way (the step
// follows it, in the same undo step); an edit that cannot be prepared on the shape shown (a
// low-pass that collapsed it) says so in words, naming what to do, rather than failing silently.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  openSpotWithSpectrum,
  waitForState,
  settled,
  screenshot,
  assertNoProblems,
  holdRequests,
  until,
  allComputed,
  stepNames,
  assertChain,
} from './browser.mjs';

test('band-reject indices typed before Apply survive an answer arriving meanwhile', async () => {
  const { ctx } = await openSpotWithSpectrum({ panel: 'filter' });
  try {
    const { page } = ctx;
    await waitForState(page, (s) => !s.busy, { what: 'the page idle' });
    // The low-pass's answer comes from the real server, a second late: time to type.
    await page.route('**/filter', async (route) => {
      await new Promise((resolve) => setTimeout(resolve, 1000));
      await route.continue();
    });
    await page.locator('#lowpass-slider').fill('6');
    await page.locator('#reject-text').fill('3, 5');
    let s = await waitForState(page, (s) => s.appliedFilter?.k === 6 && !s.busy, {
      what: 'the low-pass answer',
    });
    assert.equal(s.history.length, 2);
    assert.equal(await page.locator('#reject-text').inputValue(), '3, 5', 'the typed indices stay');
    await page.locator('#reject-apply').click();
    s = await waitForState(page, (s) => s.appliedFilter?.type === 'bandreject' && !s.busy, {
      what: 'the band-reject',
    });
    assert.deepEqual(s.appliedFilter.frequencies, [3, 5]);
    assert.deepEqual(s.rejected, [3, 5]);
    assert.equal(await page.locator('#reject-text').inputValue(), '3, 5');
    // Another step shown (undo) shows its own values again: nothing typed is pending.
    await page.locator('#panel-edit summary').click();
    await page.locator('#undo').click();
    await waitForState(page, (s) => s.appliedFilter?.type === 'lowpass', { what: 'undo' });
    assert.equal(await page.locator('#reject-text').inputValue(), '');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

// A request body the page sent as JSON (a step on the original), or null (a form: its base's
// positions beside it).
const jsonBody = (request) => {
  try {
    return JSON.parse(request.postData() ?? '');
  } catch {
    return null;
  }
};

test('smoothing settings typed while the smoothing is made, and a step selected meanwhile, stay until Change step', async () => {
  const { ctx, id } = await openSpotWithSpectrum({ panel: 'filter' });
  try {
    const { page, server } = ctx;
    await waitForState(page, (s) => !s.busy, { what: 'the page idle' });
    const field = (id) => page.locator(id).inputValue();
    const hold = await holdRequests(
      page,
      '**/filter',
      (request) => jsonBody(request)?.type === 'laplacian_explicit',
    );
    await page.locator('#smooth-apply').click();
    await until(() => hold.held === 1, 'the smoothing request');
    // Typed while its answer is on its way: the iterations left (not focused), λ being typed.
    await page.locator('#smooth-iterations').fill('20');
    await page.locator('#smooth-lambda').fill('0.3');
    hold.release();
    await page.unroute('**/filter');
    let s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, {
      what: 'the smoothing step',
    });
    assert.deepEqual(stepNames(s), ['original', 'explicit smoothing ×10 λ = 0.5']);
    assert.equal(await field('#smooth-iterations'), '20', 'the iterations typed stay');
    assert.equal(await field('#smooth-lambda'), '0.3', 'the λ being typed stays');
    // The original shown, then the smoothing step again: what is typed and not applied stays.
    await page.locator('#step-list li').nth(0).locator('.step-select').click();
    await waitForState(page, (s) => s.shownStep === 0, { what: 'the original shown' });
    await page.locator('#step-list li').nth(1).locator('.step-select').click();
    s = await waitForState(page, (s) => s.shownStep === 1 && !s.busy, { what: 'the step shown' });
    assert.equal(await field('#smooth-iterations'), '20');
    assert.equal(await field('#smooth-lambda'), '0.3');
    // Change step sends them: the step is the API's smoothing with them.
    await page.locator('#smooth-change').click();
    s = await waitForState(page, (s) => allComputed(s) && s.steps[1].request.iterations === 20, {
      what: 'the step changed to the typed settings',
    });
    assert.equal(s.steps[1].request.lambda, 0.3);
    assert.deepEqual(stepNames(s), ['original', 'explicit smoothing ×20 λ = 0.3']);
    await assertChain(page, server, id, 'the changed smoothing');
    await screenshot(page, 'pending-input-smoothing');
    // Undo: the smoothing as first made, and nothing typed is pending: the fields show its values.
    await page.locator('#panel-edit summary').click();
    await page.locator('#undo').click();
    s = await waitForState(page, (s) => allComputed(s) && s.steps[1]?.request.iterations === 10, {
      what: 'undo of the change',
    });
    assert.equal(await field('#smooth-iterations'), '10');
    assert.equal(await field('#smooth-lambda'), '0.5');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('the low-pass number being typed when a heat kernel is shown stays, and Enter applies it', async () => {
  const { ctx, id } = await openSpotWithSpectrum({ panel: 'filter' });
  try {
    const { page, server } = ctx;
    await waitForState(page, (s) => !s.busy, { what: 'the page idle' });
    const hold = await holdRequests(
      page,
      '**/filter',
      (request) => jsonBody(request)?.type === 'heat',
    );
    await page.locator('#heat-slider').fill('-3');
    await until(() => hold.held === 1, 'the heat request');
    await page.locator('#lowpass-number').fill('6');
    hold.release();
    await page.unroute('**/filter');
    let s = await waitForState(page, (s) => allComputed(s) && s.appliedFilter?.type === 'heat', {
      what: 'the heat kernel shown',
    });
    // The heat step shown sets the low-pass controls to its default (all 16 kept), but not the
    // number being typed.
    assert.equal(await page.locator('#lowpass-slider').inputValue(), '16');
    assert.equal(await page.locator('#lowpass-number').inputValue(), '6', 'the number typed stays');
    await page.locator('#lowpass-number').press('Enter');
    s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 3, {
      what: 'the low-pass on the heat kernel',
    });
    assert.deepEqual(stepNames(s), ['original', 'heat kernel t = 1.0e-3', 'low-pass k = 6']);
    assert.equal(await page.locator('#lowpass-slider').inputValue(), '6');
    await assertChain(page, server, id, 'heat then low-pass');
    // Undo, then the heat slider moved again: that change of the step shown joins the heat's own
    // undo step (a slider's moves are one), and like any change it drops the low-pass undone:
    // redo would bring back a low-pass made on the heat kernel it replaced.
    await page.locator('#heat-slider').focus();
    await page.keyboard.press('Control+z');
    await waitForState(page, (s) => s.shownStep === 1 && s.history.index === 1, { what: 'undo' });
    await page.locator('#heat-slider').fill('-2');
    s = await waitForState(page, (s) => allComputed(s) && s.appliedFilter?.t === 0.01, {
      what: 'the heat kernel changed',
    });
    assert.deepEqual(stepNames(s), ['original', 'heat kernel t = 1.0e-2']);
    assert.deepEqual(s.history, { index: 1, length: 2 }, 'nothing to redo');
    assert.ok(await page.locator('#redo').isDisabled());
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('ARAP iterations typed while the drag’s step is made stay, and the next drag uses them', async () => {
  const { ctx } = await openSpotWithSpectrum({ panel: 'edit' });
  try {
    const { page } = ctx;
    await waitForState(page, (s) => !s.busy, { what: 'the page idle' });
    await page.locator('#edit-method').selectOption('arap');
    const box = await page.locator('#view').boundingBox();
    await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
    let s = await waitForState(page, (s) => s.handle !== null && s.roiCount > 0 && !s.busy, {
      what: 'a handle',
    });
    // The step a drag ends with (every vertex, no "answer": "roi") is held.
    const isStep = (request) => {
      const body = jsonBody(request);
      return body?.method === 'arap' && body.answer === undefined;
    };
    const hold = await holdRequests(page, '**/api/meshes/*/edit', isStep);
    const drag = async (dx, dy) => {
      // The handle marker, in the view's pixels.
      const at = (await page.evaluate(() => window.lapmesh.state())).handleScreen;
      const [x, y] = [box.x + at.x, box.y + at.y];
      await page.mouse.move(x, y);
      await page.mouse.down();
      await page.mouse.move(x + dx, y + dy, { steps: 3 });
      await page.mouse.up();
    };
    await drag(20, -15);
    await until(() => hold.held === 1, 'the edit step request');
    await page.locator('#arap-iterations').fill('9');
    hold.release();
    await page.unroute('**/api/meshes/*/edit');
    s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, {
      what: 'the edit step',
    });
    assert.equal(s.steps[1].request.iterations, 5, 'the step is the drag as made');
    assert.equal(await page.locator('#arap-iterations').inputValue(), '9', 'the typed value stays');
    await page.locator('#arap-iterations').scrollIntoViewIfNeeded();
    await screenshot(page, 'pending-input-arap');
    // The next drag continues the edit with the typed iterations.
    await drag(10, -10);
    s = await waitForState(
      page,
      (s) => allComputed(s) && s.steps.length === 2 && s.steps[1].request.iterations === 9,
      { what: 'the edit continued with 9 iterations' },
    );
    assert.equal(await page.locator('#arap-iterations').inputValue(), '9');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('a stretch rate typed while its answer is on its way stays, and the step follows it', async () => {
  const { ctx, id } = await openSpotWithSpectrum({ panel: 'edit' });
  try {
    const { page, server } = ctx;
    await waitForState(page, (s) => !s.busy, { what: 'the page idle' });
    const isStretch = (request) => JSON.parse(request.postData() ?? '{}').method === 'stretch';
    const field = (id) => page.locator(id).inputValue();

    // Typing into the rate (focus in it, not committed) when the answer arrives: the digits stay;
    // Enter then changes the step to them.
    let hold = await holdRequests(page, '**/api/meshes/*/edit', isStretch);
    await page.locator('#stretch').click();
    await until(() => hold.held === 1, 'the stretch request');
    await page.locator('#stretch-rate').fill('0.6');
    hold.release();
    await page.unroute('**/api/meshes/*/edit');
    let s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, {
      what: 'the stretch',
    });
    assert.equal(s.steps[1].request.rate, 0.3, 'the step is what was asked');
    assert.equal(await field('#stretch-rate'), '0.6', 'the rate being typed stays');
    await page.locator('#stretch-rate').press('Enter');
    s = await waitForState(page, (s) => allComputed(s) && s.steps[1].request.rate === 0.6, {
      what: 'the stretch changed to the typed rate',
      timeoutMs: 20000,
    });
    assert.deepEqual(stepNames(s), ['original', 'stretch y ×1.6']);
    assert.equal(await field('#stretch-rate'), '0.6');

    // Axis and rate committed (Tab) before the answer of the Stretch they follow: the fields keep
    // them, and the step is made again with them once it exists.
    await page.locator('#panel-filter summary').click();
    await page.locator('#reset-original').click();
    await waitForState(page, (s) => s.steps.length === 1 && s.shownStep === 0 && !s.busy, {
      what: 'the original',
    });
    hold = await holdRequests(page, '**/api/meshes/*/edit', isStretch);
    await page.locator('#stretch').click();
    await until(() => hold.held === 1, 'the second stretch request');
    await page.locator('#stretch-axis').selectOption('z');
    await page.locator('#stretch-rate').fill('0.45');
    await page.locator('#stretch-rate').press('Tab');
    hold.release();
    await page.unroute('**/api/meshes/*/edit');
    s = await waitForState(
      page,
      (s) =>
        allComputed(s) &&
        s.steps.length === 2 &&
        s.steps[1].request.axis === 'z' &&
        s.steps[1].request.rate === 0.45,
      { what: 'the stretch made with the typed axis and rate', timeoutMs: 20000 },
    );
    assert.equal(await field('#stretch-axis'), 'z');
    assert.equal(await field('#stretch-rate'), '0.45');
    assert.deepEqual(stepNames(s), ['original', 'stretch z ×1.45']);
    assert.equal(s.shownStep, 1);
    // What the page shows is the API's stretch of the original with the typed values.
    await assertChain(page, server, id, 'the followed stretch');
    await screenshot(page, 'pending-input-stretch');
    // One change (a stretch with the values typed) is one undo step: undo goes back to the
    // original, before the Stretch, and redo brings the stretch the fields asked for; the fields
    // show the step shown (nothing typed is pending).
    await page.locator('#undo').click();
    s = await waitForState(page, (s) => allComputed(s) && s.shownStep === 0, {
      what: 'undo of the stretch',
      timeoutMs: 20000,
    });
    assert.deepEqual(stepNames(s), ['original'], 'undo goes back to before the Stretch');
    assert.deepEqual(s.positions, await page.evaluate(() => window.lapmesh.stepShape(0)));
    await page.locator('#redo').click();
    s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, {
      what: 'redo of the stretch',
      timeoutMs: 20000,
    });
    assert.deepEqual(stepNames(s), ['original', 'stretch z ×1.45']);
    assert.equal(s.shownStep, 1);
    assert.equal(s.history.index, s.history.length - 1, 'nothing left to redo');
    assert.equal(await field('#stretch-axis'), 'z');
    assert.equal(await field('#stretch-rate'), '0.45');
    await assertChain(page, server, id, 'the stretch redone');
    // Undo twice: the stretch y ×1.6 of the first part (its own undo step), then the one before.
    await page.locator('#undo').click();
    await page.locator('#undo').click();
    s = await waitForState(
      page,
      (s) => allComputed(s) && stepNames(s).join() === 'original,stretch y ×1.6',
      { what: 'undo past the reset', timeoutMs: 20000 },
    );
    assert.equal(await field('#stretch-axis'), 'y');
    assert.equal(await field('#stretch-rate'), '0.6');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('an edit on a collapsed shape says what to do', async () => {
  const { ctx } = await openSpotWithSpectrum({ panel: 'edit' });
  try {
    const { page } = ctx;
    await waitForState(page, (s) => !s.busy, { what: 'the page idle' });
    const box = await page.locator('#view').boundingBox();
    await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
    let s = await waitForState(page, (s) => s.handle !== null && s.roiCount > 0 && !s.busy, {
      what: 'a handle',
    });
    assert.equal(s.banner, null);
    // A low-pass keeping only the constant frequency: every vertex at the centroid, no area.
    await page.locator('#panel-filter summary').click();
    await page.locator('#lowpass-slider').fill('1');
    s = await waitForState(page, (s) => s.appliedFilter?.k === 1 && !s.busy && s.banner, {
      what: 'the message',
    });
    assert.match(s.banner, /^The shape shown cannot be edited with these handles: /);
    assert.match(s.banner, /zero area/);
    assert.match(s.banner, /robust Laplacian \(Laplacian: robust, in the Spectrum panel\)/);
    assert.match(s.banner, /undo the last step \(Ctrl\+Z\)/);
    assert.doesNotMatch(s.banner, /\/api|laplacian "|^\w+: /);
    await screenshot(page, 'edit-collapsed-message');
    // Undo: the shape before it edits as ever.
    await page.keyboard.press('Control+z');
    await page.locator('#banner-close').click();
    s = await waitForState(page, (s) => s.history.index === 0, { what: 'undo' });
    await settled(page);
    assert.equal((await page.evaluate(() => window.lapmesh.state())).banner, null);
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
