// Computing the spectrum from the page (progress to 100 %, k bars) and colouring by φ_i: the
// canvas changes and the colour bar's ends are φ_i's min and max from the API. A spectrum of
// zeros only (more components than k) is said in words, with no scale made of rounding.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes } from '../server/harness.mjs';
import {
  openPage,
  state,
  waitForState,
  screenshot,
  viewPixels,
  assertNoProblems,
  closeTo,
  separateTriangles,
  uploadWithSpectrum,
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

test('a spectrum of zeros only is said in words, with no scale of rounding', async () => {
  const { page, server } = ctx;
  // The bar under the pointer and what the tip under the plot says of it.
  const tipOf = async (i) => {
    const bar = (await state(page)).plotBars[i];
    await page.mouse.move(bar.x, bar.y);
    await page.waitForFunction(
      (i) => /^i = (\d+)/.exec(document.querySelector('#plot-tip').textContent)?.[1] === String(i),
      i,
    );
    return page.locator('#plot-tip').textContent();
  };
  const open = async (count, k) => {
    const bytes = separateTriangles(count, { flatLast: false });
    const mesh = await uploadWithSpectrum(server, `triangles-${count}.obj`, { bytes, k });
    await page.goto(`${server.url}/#mesh=${mesh}&panel=spectrum`);
    const s = await waitForState(page, (s) => s.meshId === mesh && s.spectrum?.count >= k, {
      what: `${count} triangles and their spectrum`,
    });
    return { s, api: await (await get(`/api/meshes/${mesh}/spectra/cotan`)).json() };
  };
  // The note under "All k eigenvalues are 0" (in lines as the plot's width needs).
  const note = (texts) => texts.slice(texts.findIndex((t) => /^All /.test(t)) + 1).join(' ');
  const noScale = (texts) => texts.filter((t) => /e-|\d\.\d/.test(t));

  // 40 triangles, k = 24: 24 zeros (the components' indicators), and a k above 40 shows more.
  let { s, api } = await open(40, 24);
  assert.deepEqual(api.eigenvalues, Array(24).fill(0));
  assert.ok(s.plotTexts.includes('All 24 eigenvalues are 0'), JSON.stringify(s.plotTexts));
  assert.equal(note(s.plotTexts), 'one per component (the mesh has 40): a k above 40 shows more');
  assert.deepEqual(noScale(s.plotTexts), [], 'no axis label of rounding');
  assert.equal(s.plotBars.length, 24, 'the bars are there to hover and click');
  assert.equal(await tipOf(5), 'i = 5, λ = 0');
  assert.match(await page.locator('#eig-info').textContent(), /^λ_0 = 0 \(24 pairs\)/);
  await screenshot(page, 'spectrum-all-zero');

  // 600 triangles: more components than the page's largest k (500).
  ({ s } = await open(600, 16));
  assert.ok(s.plotTexts.includes('All 16 eigenvalues are 0'), JSON.stringify(s.plotTexts));
  assert.equal(
    note(s.plotTexts),
    'one per component: the mesh has 600, more than the largest k (500)',
  );
  assert.deepEqual(noScale(s.plotTexts), []);

  // 10 triangles, k = 24: ten zeros, then each triangle's two frequencies; the axis goes to the
  // largest eigenvalue, and the zero bars say 0. By hand: the right isosceles triangle with legs
  // 1 has the cotangent weights 1/2 on its legs, 0 on the hypotenuse and the Voronoi masses 1/4 at
  // the right angle and 1/8 at the others, so L φ = λ M φ has λ = 0, 4 (φ = (0, 1, −1)) and
  // 8 (φ = (1, −1, −1)), each once per triangle (the clusters returned whole: 30 pairs).
  ({ s, api } = await open(10, 24));
  const values = api.eigenvalues;
  assert.equal(values.length, 30);
  values.forEach((v, i) => closeTo(v, [0, 4, 8][Math.floor(i / 10)], 1e-9, `λ_${i}`));
  assert.equal(values.filter((v) => v === 0).length, 10, 'one zero per triangle, exactly');
  const largest = Math.max(...values);
  assert.ok(s.plotTexts.includes(largest.toPrecision(3)), JSON.stringify(s.plotTexts));
  assert.ok(!s.plotTexts.some((t) => /^All /.test(t)));
  assert.equal(await tipOf(9), 'i = 9, λ = 0');
  assert.equal(await tipOf(10), `i = 10, λ = ${values[10].toPrecision(4)}`);
  await screenshot(page, 'spectrum-ten-components');
  assertNoProblems(ctx.problems);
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
