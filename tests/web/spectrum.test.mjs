// Computing the spectrum from the page (progress to 100 %, k bars) and colouring by φ_i: the
// canvas changes and the colour bar's ends are φ_i's min and max from the API.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  screenshot,
  viewPixels,
  assertNoProblems,
  closeTo,
} from './browser.mjs';

const K = 24;
let ctx, id;
const get = (route, headers = {}) =>
  fetch(ctx.server.url + route, { headers: { Connection: 'close', ...headers } });

before(async () => {
  ctx = await openPage();
  const answer = await fetch(`${ctx.server.url}/api/meshes?name=spot_low_resolution.obj`, {
    method: 'POST',
    body: meshBytes('spot_low_resolution.obj'),
    headers: { Connection: 'close' },
  });
  id = (await answer.json()).id;
  await ctx.page.goto(`${ctx.server.url}/#mesh=${id}&panel=spectrum`);
  await waitForState(ctx.page, (s) => s.meshId === id, { what: 'the mesh' });
});
after(async () => {
  await ctx?.close();
});

test('compute: the progress bar reaches 100 % and the plot shows k bars', async () => {
  const { page } = ctx;
  await page.locator('#k').fill(String(K));
  await page.locator('#compute').click();
  const s = await waitForState(page, (s) => s.spectrum?.count === K && s.job === null, {
    what: 'the spectrum',
  });
  assert.equal(s.progress, 1);
  assert.equal(s.progressMax, 1);
  assert.equal(s.plotBars.length, K);
  assert.deepEqual(
    s.plotBars.map((b) => b.i),
    [...Array(K).keys()],
  );
  const api = await (await get(`/api/meshes/${id}/spectra/cotan`)).json();
  assert.deepEqual(s.spectrum.eigenvalues, api.eigenvalues);
  assert.match(await page.locator('#job-text').textContent(), /100 %/);
  await screenshot(page, 'spectrum-computed');
});

// Fraction of pixels whose colour differs between two screenshots of the view.
function changedFraction(a, b) {
  let changed = 0;
  for (let p = 0; p < a.data.length; p += 4) {
    const d =
      Math.abs(a.data[p] - b.data[p]) +
      Math.abs(a.data[p + 1] - b.data[p + 1]) +
      Math.abs(a.data[p + 2] - b.data[p + 2]);
    if (d > 30) ++changed;
  }
  return changed / (a.data.length / 4);
}

// Pixels that are clearly red or clearly blue (the diverging map's ends).
function redBlue(pixels) {
  let red = 0,
    blue = 0;
  for (let p = 0; p < pixels.data.length; p += 4) {
    const [r, g, b] = [pixels.data[p], pixels.data[p + 1], pixels.data[p + 2]];
    if (r > b + 60 && r > g + 40) ++red;
    if (b > r + 60 && b > g + 20) ++blue;
  }
  return { red, blue };
}

// The colour bar's end text (fixed or exponential notation) is `value` to its last digit shown.
async function assertShows(page, selector, value, what) {
  const text = await page.locator(selector).textContent();
  const [mantissa, exponent = '0'] = text.split('e');
  const decimals = (mantissa.split('.')[1] ?? '').length;
  assert.ok(decimals >= 2, `${what}: ${text} shows at least two decimals`);
  closeTo(
    Number(text),
    value,
    0.5 * 10 ** (Number(exponent) - decimals) * 1.001,
    `${what} (shown ${text})`,
  );
}

async function phi(i) {
  const values = (await (await get(`/api/meshes/${id}/spectra/cotan/eigenvectors/${i}`)).json())
    .values;
  return { min: Math.min(...values), max: Math.max(...values) };
}

test('eigenvector slider: the colours change and the colour bar shows min/max of φ_i', async () => {
  const { page } = ctx;
  await page.locator('#panel-eigen summary').click();
  const plain = await viewPixels(page);
  await page.locator('#eig-on').check();
  await page.locator('#eig-slider').fill('1');
  let s = await waitForState(page, (s) => s.eig.i === 1 && s.colorbar !== null && !s.busy, {
    what: 'φ_1',
  });
  await page.waitForTimeout(100);
  const first = await viewPixels(page);
  const expected1 = await phi(1);
  closeTo(s.colorbar.min, expected1.min, 1e-6 * Math.abs(expected1.min), 'colour bar min of φ_1');
  closeTo(s.colorbar.max, expected1.max, 1e-6 * Math.abs(expected1.max), 'colour bar max of φ_1');
  await assertShows(page, '#colorbar-min', expected1.min, "the colour bar's min of φ_1");
  await assertShows(page, '#colorbar-max', expected1.max, "the colour bar's max of φ_1");
  assert.ok(changedFraction(plain, first) > 0.05, 'colouring by φ_1 changes the view');
  const rb = redBlue(first);
  assert.ok(rb.red > 150 && rb.blue > 150, `red and blue regions: ${JSON.stringify(rb)}`);
  await screenshot(page, 'spectrum-eigenvector-1');

  await page.locator('#eig-slider').fill('6');
  s = await waitForState(
    page,
    (s) => s.eig.i === 6 && s.colorbar !== null && !s.busy && s.eig.min !== null,
    { what: 'φ_6' },
  );
  await page.waitForTimeout(100);
  const sixth = await viewPixels(page);
  const expected6 = await phi(6);
  closeTo(s.colorbar.min, expected6.min, 1e-6 * Math.abs(expected6.min), 'colour bar min of φ_6');
  closeTo(s.colorbar.max, expected6.max, 1e-6 * Math.abs(expected6.max), 'colour bar max of φ_6');
  await assertShows(page, '#colorbar-min', expected6.min, "the colour bar's min of φ_6");
  await assertShows(page, '#colorbar-max', expected6.max, "the colour bar's max of φ_6");
  assert.ok(changedFraction(first, sixth) > 0.03, 'φ_6 colours differ from φ_1');
  await screenshot(page, 'spectrum-eigenvector-6');
  assertNoProblems(ctx.problems);
});

test('a stored spectrum is used at once when the page opens the mesh again', async () => {
  const { page } = ctx;
  await page.reload();
  const s = await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === K, {
    what: 'the stored spectrum',
  });
  assert.equal(s.plotBars.length, K);
});

test('a long job: its first pairs are shown while it runs (complete: false), Cancel ends it and the page stays usable', async () => {
  const { page } = ctx;
  // nefertiti (50k vertices) with k = 500 (the test server's --max-k) runs for many seconds on
  // a quiet machine, and its pairs lock in batches (spot with k = 200 could end before Cancel).
  const big = (
    await (
      await fetch(`${ctx.server.url}/api/meshes?name=nefertiti.obj`, {
        method: 'POST',
        body: meshBytes('nefertiti.obj'),
        headers: { Connection: 'close' },
      })
    ).json()
  ).id;
  await page.goto(`${ctx.server.url}/#mesh=${big}&panel=spectrum`);
  await waitForState(page, (s) => s.meshId === big && !s.busy, {
    what: 'nefertiti',
    timeoutMs: 60000,
  });
  await page.locator('#k').fill('500');
  await page.locator('#compute').click();
  const partial = await waitForState(
    page,
    (s) => s.job !== null && s.spectrum?.complete === false && s.spectrum.count > 0,
    { what: 'a partial spectrum', timeoutMs: 120000 },
  );
  const info = await page.locator('#eig-info').textContent();
  // At once, while the job is still running (a screenshot here would take long enough under
  // SwiftShader for the job to finish on a quiet machine).
  await page.locator('#cancel').click();
  assert.ok(partial.spectrum.count < 500, `${partial.spectrum.count} pairs of 500`);
  assert.equal(partial.plotBars.length, partial.spectrum.count);
  assert.match(info, /\(\d+ of 500, computing/);
  const cancelled = await waitForState(page, (s) => s.job === null, {
    what: 'the job to end',
    timeoutMs: 60000,
  });
  assert.equal((await (await get(`/api/jobs/${partial.job.id}`)).json()).state, 'cancelled');
  assert.match(await page.locator('#job-text').textContent(), /cancelled/);
  // Its pairs went with it: the page shows none, as the server has none.
  assert.equal(cancelled.spectrum, null);
  assert.equal((await get(`/api/meshes/${big}/spectra/cotan`)).status, 404);
  assert.equal(await page.locator('#cancel').isDisabled(), true);
  await screenshot(page, 'spectrum-cancelled');

  // Compute works again.
  await page.locator('#k').fill('12');
  await page.locator('#compute').click();
  const s = await waitForState(
    page,
    (s) => s.job === null && s.spectrum?.count === 12 && s.spectrum.complete,
    { what: 'the spectrum after the cancel', timeoutMs: 120000 },
  );
  assert.equal(s.progress, 1);
  assert.equal(s.banner, null);
  assertNoProblems(ctx.problems);
});
