// Small defects: band-reject indices typed while an earlier step's answer is on its way stay in
// the box (and Apply sends them); a stretch rate or axis typed while the stretch's answer is on its
// way stays in its field, and the step follows it; an edit that cannot be prepared on the shape
// shown (a low-pass that collapsed it) says so in words, naming what to do, rather than failing
// silently.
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
    // Undo: the stretch as the button made it, before it followed the fields; with nothing typed
    // pending the fields show its values again.
    await page.locator('#undo').click();
    s = await waitForState(
      page,
      (s) => allComputed(s) && stepNames(s).join() === 'original,stretch y ×1.6',
      { what: 'undo of the change', timeoutMs: 20000 },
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
