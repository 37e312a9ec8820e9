// Low-pass slider and band-reject by clicking spectrum bars: the positions the page holds equal
// the API's answer, and the request names exactly the clicked frequencies.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes, waitForJob } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  settled,
  screenshot,
  assertNoProblems,
  postFloat32,
  assertSamePositions,
} from './browser.mjs';

const K = 30;
let ctx, id, originalPositions;
const api = (route, init = {}) =>
  fetch(ctx.server.url + route, {
    ...init,
    headers: { Connection: 'close', ...(init.headers ?? {}) },
  });

const apiFilter = (body) => postFloat32(ctx.server, `/api/meshes/${id}/filter`, body);

before(async () => {
  ctx = await openPage();
  const answer = await api('/api/meshes?name=spot_low_resolution.obj', {
    method: 'POST',
    body: meshBytes('spot_low_resolution.obj'),
  });
  id = (await answer.json()).id;
  const job = await (
    await api(`/api/meshes/${id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'cotan', k: K }),
      headers: { 'Content-Type': 'application/json' },
    })
  ).json();
  if (job.job) await waitForJob((route) => api(route), job.job.url);
  await ctx.page.goto(`${ctx.server.url}/#mesh=${id}&panel=filter`);
  originalPositions = (
    await waitForState(ctx.page, (s) => s.meshId === id && s.spectrum?.count === K, {
      what: 'the mesh and its spectrum',
    })
  ).positions;
});
after(async () => {
  await ctx?.close();
});

test("low-pass slider: the page holds the API's low-pass positions", async () => {
  const { page } = ctx;
  const requests = [];
  page.on('request', (r) => {
    if (r.url().endsWith('/filter')) requests.push(JSON.parse(r.postData()));
  });
  // Several steps in a row: the newest value wins, no backlog.
  for (const k of [20, 12, 8, 5]) await page.locator('#lowpass-slider').fill(String(k));
  const s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 5, {
    what: 'low-pass 5',
  });
  assert.deepEqual(s.filter, { type: 'lowpass', k: 5, laplacian: 'cotan', mass: 'voronoi' });
  assertSamePositions(s.positions, await apiFilter({ type: 'lowpass', k: 5 }), 'low-pass k = 5');
  assert.ok(requests.length <= 4 && requests.at(-1).k === 5, JSON.stringify(requests));
  await screenshot(page, 'filters-lowpass-5');
});

test('band-reject: Alt-clicking two bars sends exactly those frequencies', async () => {
  const { page } = ctx;
  await page.locator('#reset-original').click();
  await settled(page);
  const requests = [];
  page.on('request', (r) => {
    if (r.url().endsWith('/filter')) requests.push(JSON.parse(r.postData()));
  });
  let s = await waitForState(page, (s) => s.plotBars.length === K, { what: 'the bars' });
  for (const i of [3, 7]) {
    const bar = s.plotBars.find((b) => b.i === i);
    await page.keyboard.down('Alt');
    await page.mouse.click(bar.x, bar.y);
    await page.keyboard.up('Alt');
  }
  s = await waitForState(
    page,
    (s) =>
      !s.busy && s.appliedFilter?.type === 'bandreject' && s.appliedFilter.frequencies.length === 2,
    { what: 'band-reject' },
  );
  assert.deepEqual(requests.at(-1).frequencies, [3, 7]);
  assert.equal(requests.at(-1).type, 'bandreject');
  assert.deepEqual(s.rejected, [3, 7]);
  assert.equal(await page.locator('#reject-text').inputValue(), '3, 7');
  assertSamePositions(
    s.positions,
    await apiFilter({ type: 'bandreject', frequencies: [3, 7] }),
    'band-reject [3, 7]',
  );
  await screenshot(page, 'filters-bandreject-3-7');
});

test('the plot as a control: hover names i and λ_i, click shows φ_i, shift-click and drag set the cutoff, the menu makes a click band-reject', async () => {
  const { page } = ctx;
  await page.locator('#reset-original').click();
  await settled(page);
  let s = await waitForState(page, (s) => s.plotBars.length === K, { what: 'the bars' });
  const bar = (i) => s.plotBars.find((b) => b.i === i);

  await page.mouse.move(bar(5).x, bar(5).y);
  await page.waitForFunction(() => document.getElementById('plot-tip').textContent !== '');
  assert.equal(
    await page.locator('#plot-tip').textContent(),
    `i = 5, λ = ${s.spectrum.eigenvalues[5].toPrecision(4)}`,
  );
  await screenshot(page, 'filters-plot-hover');

  await page.mouse.click(bar(6).x, bar(6).y);
  s = await waitForState(page, (s) => !s.busy && s.eig.on && s.eig.i === 6 && s.colorbar, {
    what: 'φ_6 from a click',
  });
  assert.equal(s.resultKind, 'original', 'a plain click filters nothing');
  await screenshot(page, 'filters-plot-click-phi6');

  await page.keyboard.down('Shift');
  await page.mouse.click(bar(9).x, bar(9).y);
  await page.keyboard.up('Shift');
  s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 10, {
    what: 'low-pass 10 from a shift-click',
  });
  assert.equal(s.appliedFilter.type, 'lowpass');
  assertSamePositions(s.positions, await apiFilter({ type: 'lowpass', k: 10 }), 'low-pass 10');
  assert.equal(await page.locator('#lowpass-number').inputValue(), '10');

  await page.mouse.move(bar(4).x, bar(4).y);
  await page.mouse.down();
  for (const i of [6, 9, 12]) await page.mouse.move(bar(i).x, bar(i).y, { steps: 3 });
  await page.mouse.up();
  s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 13, {
    what: 'low-pass 13 from a drag',
  });
  assertSamePositions(s.positions, await apiFilter({ type: 'lowpass', k: 13 }), 'low-pass 13');
  await screenshot(page, 'filters-plot-drag-13');

  await page.locator('#plot-mode').selectOption('reject');
  await page.mouse.click(bar(3).x, bar(3).y);
  s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.type === 'bandreject', {
    what: 'band-reject from a click in the reject mode',
  });
  assert.deepEqual(s.appliedFilter.frequencies, [3]);
  await page.locator('#plot-mode').selectOption('show');
  await page.locator('#reset-original').click();
  await settled(page);
});

test('classical smoothing and reset to original', async () => {
  const { page } = ctx;
  await page.locator('#smooth-type').selectOption('taubin');
  await page.locator('#smooth-iterations').fill('5');
  await page.locator('#smooth-apply').click();
  const s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.type === 'taubin', {
    what: 'Taubin',
  });
  assertSamePositions(s.positions, await apiFilter(s.appliedFilter), 'Taubin');
  await page.locator('#reset-original').click();
  const reset = await waitForState(page, (s) => s.resultKind === 'original', {
    what: 'the original',
  });
  assert.equal(reset.filter, null);
  assertSamePositions(reset.positions, originalPositions, 'reset to original');
  assertNoProblems(ctx.problems);
});

// The two halves of the view's canvas (its own pixels, without the page's overlays): the fraction
// of pixels that differ between them, and the left half's bytes.
const halves = (page) =>
  page.evaluate(async () => {
    const bitmap = await createImageBitmap(await (await fetch(window.lapmesh.canvasPng())).blob());
    const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    const g = canvas.getContext('2d');
    g.drawImage(bitmap, 0, 0);
    const half = Math.floor(bitmap.width / 2);
    const left = g.getImageData(0, 0, half, bitmap.height).data,
      right = g.getImageData(half, 0, half, bitmap.height).data;
    let differing = 0,
      covered = 0;
    for (let p = 0; p < left.length; p += 4) {
      if (left[p + 3] || right[p + 3]) ++covered;
      if (
        Math.abs(left[p] - right[p]) +
          Math.abs(left[p + 1] - right[p + 1]) +
          Math.abs(left[p + 2] - right[p + 2]) +
          Math.abs(left[p + 3] - right[p + 3]) >
        30
      )
        ++differing;
    }
    let leftSum = 0;
    for (let p = 0; p < left.length; ++p) leftSum = (leftSum * 31 + left[p]) >>> 0;
    return { differing: differing / covered, covered: covered / (left.length / 4), leftSum };
  });

test('side by side: the original on the left, the result on the right, one camera', async () => {
  const { page } = ctx;
  await page.locator('#reset-original').click();
  await settled(page);
  await page.locator('#compare').check();
  await waitForState(page, (s) => s.comparing, { what: 'side by side' });
  const same = await halves(page);
  assert.ok(same.covered > 0.05, `the mesh covers the halves: ${same.covered}`);
  assert.equal(same.differing, 0, 'the original beside itself: two equal halves');
  await page.locator('#lowpass-slider').fill('3');
  await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 3, { what: 'low-pass 3' });
  const filtered = await halves(page);
  assert.ok(
    filtered.differing > 0.05,
    `the result differs from the original: ${filtered.differing}`,
  );
  assert.equal(filtered.leftSum, same.leftSum, 'the left half still shows the original');
  assert.equal(await page.locator('#compare-labels').isVisible(), true);
  await page.waitForTimeout(100);
  await screenshot(page, 'filters-side-by-side');
  await page.keyboard.press('c');
  await waitForState(page, (s) => !s.comparing, { what: 'one view again' });
  assert.equal(await page.locator('#compare-labels').isVisible(), false);
  assertNoProblems(ctx.problems);
});
