// What the page says and shows while something is in flight, on the real page and server: the
// status line during a drag names the edit being made; a stretch answer that comes in after a
// newer value, or after another step is shown, leaves the picture and the controls with what is
// shown; a spectrum job that ends without its spectrum (cancelled while queued, or failed) while
// steps wait for it has those steps say what happened and what to do, and undo brings the steps
// before back; the plot of a job with no pairs yet says that it waits for them (no axis).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes, waitForJob } from '../server/harness.mjs';
import {
  openSpotWithSpectrum,
  state,
  waitForState,
  screenshot,
  assertNoProblems,
  assertSamePositions,
  nearestVertex,
  allComputed,
  stepNames,
  separateTriangles,
  apiOf,
  holdRequests,
  until,
} from './browser.mjs';

const K = 16;
let ctx, api;
before(async () => {
  ({ ctx } = await openSpotWithSpectrum({ k: K, panel: 'filter' }));
  api = apiOf(ctx.server);
});
after(async () => {
  await ctx?.close();
});

const select = async (page, i) => {
  await page.locator('#step-list > li').nth(i).locator('.step-select').click();
  return waitForState(page, (s) => s.shownStep === i && !s.busy, { what: `step ${i} shown` });
};
const shape = (page, i) => page.evaluate((j) => window.lapmesh.stepShape(j), i);
const statusText = (page) => page.locator('#steps-info').textContent();
test('during a drag the status names the edit being made, not the step it started from', async () => {
  const { page } = ctx;
  await page.locator('#lowpass-slider').fill('8');
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, { what: 'the low-pass' });
  await page.locator('#panel-edit summary').click();
  const { vertex, at } = nearestVertex(await state(page));
  await page.mouse.click(at.x, at.y);
  await waitForState(page, (s) => s.handle === vertex && s.roiCount > 0 && !s.busy, {
    what: 'the handle',
  });
  const lowpass = await shape(page, 1);
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  await page.mouse.move(at.x + 30, at.y - 40, { steps: 4 });
  // The view shows the edit (not the low-pass any more) while the button is still down.
  const dragging = await waitForState(
    page,
    (s) => s.resultKind === 'edit' && s.positions.some((x, j) => x !== lowpass[j]),
    { what: 'the drag moving the surface' },
  );
  assert.equal(dragging.steps.length, 2, 'no step made yet');
  const during = await statusText(page);
  await screenshot(page, 'in-flight-dragging');
  await page.mouse.up();
  const s = await waitForState(page, (s) => allComputed(s) && s.steps.length === 3, {
    what: 'the edit step',
  });
  assert.equal(during, 'shown: original → low-pass k = 8 → edit (1 handle) (being dragged)');
  assert.equal(stepNames(s).at(-1), 'edit (1 handle)');
  assert.equal(await statusText(page), 'shown: original → low-pass k = 8 → edit (1 handle)');
  await page.locator('#panel-edit summary').click();
  assertNoProblems(ctx.problems);
});

test('a stretch answer that comes in late leaves the picture and the controls with what is shown', async () => {
  const { page } = ctx;
  await page.locator('#reset-original').click();
  await waitForState(page, (s) => s.steps.length === 1 && !s.busy, { what: 'the original' });
  await page.locator('#panel-edit summary').click();
  await page.locator('#stretch').click();
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, { what: 'the stretch' });
  await page.locator('#lowpass-slider').fill('8');
  await waitForState(page, (s) => allComputed(s) && s.steps.length === 3, { what: 'low-pass' });
  await select(page, 1);
  // A rate typed and committed at once (a held answer landing between the two would write the
  // field in between).
  const setRate = (rate) =>
    page.locator('#stretch-rate').evaluate((input, value) => {
      input.value = value;
      input.dispatchEvent(new Event('change'));
    }, String(rate));
  const isStretch = (request) => JSON.parse(request.postData() ?? '{}').method === 'stretch';

  // A newer rate typed while the answer to the one before is held: that answer's step shown
  // must not drop the newer rate waiting behind it.
  let hold = await holdRequests(page, '**/api/meshes/*/edit', isStretch);
  await setRate(0.5);
  await until(() => hold.held === 1, 'the first stretch request');
  await setRate(0.7);
  hold.release();
  await page.unroute('**/api/meshes/*/edit');
  // Settled: nothing in flight or waiting.
  let s = await waitForState(page, (s) => allComputed(s) && s.steps[1].request.rate !== 0.3, {
    what: 'the stretch changed',
  });
  assert.equal(s.steps[1].request.rate, 0.7, 'the newest rate made the step');
  assert.equal(await page.locator('#stretch-rate').inputValue(), '0.7');
  assert.deepEqual(stepNames(s), ['original', 'stretch y ×1.7', 'low-pass k = 8']);
  assert.equal(s.shownStep, 1);
  assertSamePositions(s.positions, await shape(page, 1), 'the view shows the 0.7 stretch');

  // A rate whose answer is held while another step is shown: the shown step stays, with its
  // picture and its controls; the stretch is not changed by the late answer.
  hold = await holdRequests(page, '**/api/meshes/*/edit', isStretch);
  await setRate(0.9);
  await until(() => hold.held === 1, 'the held stretch request');
  await page.locator('#step-list > li').nth(2).locator('.step-select').click();
  hold.release();
  await page.unroute('**/api/meshes/*/edit');
  await waitForState(page, (s) => s.shownStep === 2 && !s.busy, { what: 'step 2 shown' });
  await page.waitForTimeout(300); // time for a late answer to (wrongly) land
  s = await state(page);
  assert.equal(s.shownStep, 2);
  assert.equal(s.steps[1].request.rate, 0.7, 'the late answer changed no step');
  assert.equal(s.steps.length, 3, 'nor added one');
  assert.equal(await page.locator('#lowpass-slider').inputValue(), '8');
  assertSamePositions(s.positions, await shape(page, 2), 'the view shows the low-pass');
  await screenshot(page, 'in-flight-stretch-late');
  await page.locator('#panel-edit summary').click();
  assertNoProblems(ctx.problems);
});

test('a job cancelled while steps wait for it: the plot waits in words, the steps say what happened, undo brings them back', async () => {
  const { page } = ctx;
  await page.locator('#reset-original').click();
  await waitForState(page, (s) => s.steps.length === 1 && !s.busy, { what: 'the original' });
  await page.locator('#lowpass-slider').fill('8');
  const cotan = await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, {
    what: 'the low-pass',
  });
  const cotanShape = await shape(page, 1);

  // A long job (nefertiti, k = 500) holds the server's one job worker, so that the page's job
  // for the graph spectrum waits in the queue, where a Cancel always reaches it.
  const upload = await api('/api/meshes?name=nefertiti.obj', {
    method: 'POST',
    body: meshBytes('nefertiti.obj'),
  });
  const big = (await upload.json()).id;
  const blocker = (
    await (
      await api(`/api/meshes/${big}/spectra`, {
        method: 'POST',
        body: JSON.stringify({ k: 500 }),
        headers: { 'Content-Type': 'application/json' },
      })
    ).json()
  ).job;
  try {
    await page.locator('#panel-spectrum summary').click();
    await page.locator('#laplacian').selectOption('graph');
    const queued = await waitForState(
      page,
      (s) => s.job?.state === 'queued' && /waiting/.test(s.stepsStatus),
      { what: 'the graph job queued, the steps waiting', timeoutMs: 60000 },
    );
    assert.equal(queued.spectrum, null);
    // No pairs yet: the plot says so in words, with no axis or scale.
    assert.deepEqual(queued.plotTexts, ['waiting for the first eigenvalues…']);
    assert.deepEqual(queued.plotBars, []);
    await screenshot(page, 'in-flight-queued');
    await page.locator('#cancel').click();
    const cancelled = await waitForState(page, (s) => s.job === null && !!s.steps[1].error, {
      what: 'the cancel',
      timeoutMs: 60000,
    });
    assert.equal((await (await api(`/api/jobs/${queued.job.id}`)).json()).state, 'cancelled');
    assert.match(
      cancelled.stepRows[1].note,
      /^failed: it needs the spectrum of this Laplacian, whose job was cancelled: press Compute in the Spectrum panel to compute it again, or undo \(Ctrl\+Z\) to go back to the steps before$/,
    );
    assert.match(await statusText(page), /\(failed: the view still shows the shape before\)$/);
    assertSamePositions(cancelled.positions, cotanShape, 'the view keeps the cotangent low-pass');
    await screenshot(page, 'in-flight-cancelled');
  } finally {
    await api(`/api/jobs/${blocker.id}`, { method: 'DELETE' });
  }

  // Undo: the cotangent step as it was, and the cotangent Laplacian with it.
  await page.keyboard.press('Control+z');
  const undone = await waitForState(
    page,
    (s) => !s.busy && s.laplacian === 'cotan' && s.spectrum?.count === K,
    { what: 'undo of the switch', timeoutMs: 60000 },
  );
  assert.equal(await page.locator('#laplacian').inputValue(), 'cotan');
  assert.deepEqual(stepNames(undone), stepNames(cotan));
  assert.equal(undone.steps[1].error, null);
  assertSamePositions(await shape(page, 1), cotanShape, 'the cotangent low-pass back');
  assertSamePositions(undone.positions, cotanShape, 'and shown');
  assert.deepEqual(undone.plotBars.length, K);
  assertNoProblems(ctx.problems);
});

test('a job that fails while steps wait for it: the steps say why and what to do, undo brings them back', async () => {
  const { page } = ctx;
  // 600 separate triangles, the last one flat: its graph spectrum is fine, the cotangent one
  // fails (a vertex with no area).
  const upload = await api('/api/meshes?name=triangles.obj', {
    method: 'POST',
    body: separateTriangles(),
  });
  const tris = (await upload.json()).id;
  const job = await (
    await api(`/api/meshes/${tris}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'graph', k: K }),
      headers: { 'Content-Type': 'application/json' },
    })
  ).json();
  await waitForJob((route) => api(route), job.job.url);
  await page.goto(`${ctx.server.url}/#mesh=${tris}&L=graph&panel=filter`);
  await waitForState(page, (s) => s.meshId === tris && s.spectrum?.count === K && !s.busy, {
    what: 'the triangles and their graph spectrum',
  });
  await page.locator('#lowpass-slider').fill('8');
  const graph = await waitForState(page, (s) => allComputed(s) && s.steps.length === 2, {
    what: 'the graph low-pass',
  });
  const graphShape = await shape(page, 1);
  await page.locator('#panel-spectrum').evaluate((panel) => (panel.open = true));
  await page.locator('#laplacian').selectOption('cotan');
  const failed = await waitForState(page, (s) => s.job === null && !!s.steps[1].error, {
    what: 'the cotangent job to fail',
    timeoutMs: 60000,
  });
  const note = failed.stepRows[1].note;
  assert.match(
    note,
    /^failed: it needs the spectrum of this Laplacian, whose job failed \(.*no area.*\): press Compute in the Spectrum panel to compute it again, or undo \(Ctrl\+Z\) to go back to the steps before$/,
  );
  assert.doesNotMatch(note, /\/api\/|POST|GET/, 'no API words');
  assert.match(await page.locator('#job-text').getAttribute('class'), /\berror\b/);
  assertSamePositions(failed.positions, graphShape, 'the view keeps the graph low-pass');
  await screenshot(page, 'in-flight-failed');

  await page.keyboard.press('Control+z');
  const undone = await waitForState(
    page,
    (s) => !s.busy && s.laplacian === 'graph' && s.spectrum?.count === K,
    { what: 'undo of the switch', timeoutMs: 60000 },
  );
  assert.deepEqual(stepNames(undone), stepNames(graph));
  assert.equal(undone.steps[1].error, null);
  assertSamePositions(await shape(page, 1), graphShape, 'the graph low-pass back');
  assertSamePositions(undone.positions, graphShape, 'and shown');
  assertNoProblems(ctx.problems.filter((p) => !/spectrum/i.test(p)));
});

test('no BVH refit while the next answer is on its way: it comes once the positions stop changing', async () => {
  const { page } = ctx;
  const refits = async () => (await page.evaluate(() => window.lapmesh.light())).refits;
  // Low-pass k applied; then at once (in the same task as the answer's check) the slider on `next`.
  const lowpass = (k, next = null) =>
    page.evaluate(
      async ({ k, next }) => {
        const input = document.querySelector('#lowpass-slider');
        const set = (value) => {
          input.value = String(value);
          input.dispatchEvent(new Event('input'));
        };
        set(k);
        while (window.lapmesh.light().appliedFilter?.k !== k)
          await new Promise((r) => setTimeout(r, 0));
        if (next !== null) set(next);
      },
      { k, next },
    );
  // A step whose positions stay: refitted once, 250 ms after they came.
  const before = await refits();
  await lowpass(11);
  await page.waitForFunction((n) => window.lapmesh.light().refits > n, before, { timeout: 10000 });
  const settled = await refits();
  // A step applied and the next one's answer held: no refit while it is held (its answer would
  // wait for it); one after it came.
  const hold = await holdRequests(page, '**/api/meshes/*/filter', (r) =>
    /"k":13\b/.test(r.postData() ?? ''),
  );
  await lowpass(12, 13);
  await until(() => hold.held === 1, 'the held low-pass request');
  await page.waitForTimeout(1500);
  assert.equal(await refits(), settled, 'no refit while an answer is on its way');
  hold.release();
  await page.unroute('**/api/meshes/*/filter');
  await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 13, { what: 'low-pass 13' });
  await page.waitForFunction((n) => window.lapmesh.light().refits === n + 1, settled, {
    timeout: 10000,
  });
  assertNoProblems(ctx.problems);
});
