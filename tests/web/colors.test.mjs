// The colouring's controls: the value range (auto, symmetric, min–max, typed) with the colours and
// the colour bar's ends it gives, the histogram under the colour bar (counts against the
// eigenvector's values), the Light menu (lit, matcap, unlit: pixels), and a link restoring them.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  openPage,
  waitForState,
  screenshot,
  assertNoProblems,
  apiOf,
  uploadWithSpectrum,
  viewPixels,
  closeTo,
} from './browser.mjs';

// The diverging map's stops (sRGB), as docs/web.md gives them, and sRGB to linear.
const STOPS = [
  [0.0, [0.23, 0.299, 0.754]],
  [0.5, [0.969, 0.969, 0.969]],
  [1.0, [0.706, 0.016, 0.15]],
];
const diverging = (t) => {
  t = Math.min(1, Math.max(0, t));
  const [[t0, c0], [t1, c1]] = t <= 0.5 ? [STOPS[0], STOPS[1]] : [STOPS[1], STOPS[2]];
  return c0.map((c, k) => c + ((t - t0) / (t1 - t0)) * (c1[k] - c));
};
const linear = (c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4));

test('colour range, histogram, lighting, and the link restoring them', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const api = apiOf(server);
    const id = await uploadWithSpectrum(server, 'spot_low_resolution.obj');
    const i = 3;
    const phi = Array.from(
      new Float32Array(
        await (
          await api(`/api/meshes/${id}/spectra/cotan/eigenvectors/${i}`, {
            headers: { Accept: 'application/octet-stream' },
          })
        ).arrayBuffer(),
      ),
    );
    const min = Math.min(...phi),
      max = Math.max(...phi);
    await page.goto(`${server.url}/#mesh=${id}&panel=eigen&eig=${i}`);
    let s = await waitForState(page, (s) => s.meshId === id && s.colorbar && !s.busy, {
      what: `φ${i} shown`,
    });
    assert.deepEqual(s.eig.range, [s.eig.min, s.eig.max], 'auto: the values’ min and max');
    assert.ok(await page.locator('#range-min').isHidden(), 'no typed fields under auto');

    // The colours a range gives: map((v - lo) / (hi - lo)), clamped, as linear RGB.
    const expectColors = async (lo, hi, what) => {
      const colors = await page.evaluate(() => window.lapmesh.vertexColors());
      let worst = 0;
      phi.forEach((v, j) => {
        const c = diverging((v - lo) / (hi - lo)).map(linear);
        for (let k = 0; k < 3; ++k) worst = Math.max(worst, Math.abs(colors[3 * j + k] - c[k]));
      });
      assert.ok(worst < 1e-4, `${what}: colours within ${worst}`);
    };
    // The histogram: 50 bins along the bar, each value inside the range in the bin where its
    // colour sits, those beyond it counted apart.
    const expectHistogram = async (lo, hi, what) => {
      const bins = new Array(50).fill(0);
      let below = 0,
        above = 0;
      for (const v of phi) {
        const t = (v - lo) / (hi - lo);
        if (t < 0) ++below;
        else if (t > 1) ++above;
        else ++bins[Math.min(49, Math.floor(t * 50))];
      }
      const shown = (await page.evaluate(() => window.lapmesh.state())).histogram;
      // float32 values on a bin's edge may fall either side: at most a few vertices move.
      const moved = shown.bins.reduce((sum, count, b) => sum + Math.abs(count - bins[b]), 0);
      assert.ok(moved <= 4, `${what}: histogram ${shown.bins} vs ${bins}`);
      assert.ok(
        Math.abs(shown.below - below) + Math.abs(shown.above - above) <= 2,
        `${what}: beyond`,
      );
      assert.equal(shown.bins.reduce((a, b) => a + b) + shown.below + shown.above, phi.length);
      // Drawn: dark bars on the canvas under the colour bar, the tallest bin full height.
      const drawn = await page.locator('#colorbar-histogram').evaluate((c) => {
        const data = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let ink = 0,
          top = 0;
        for (let x = 0; x < c.width; ++x) if (data[4 * x + 3]) ++top;
        for (let j = 3; j < data.length; j += 4) if (data[j]) ++ink;
        return { ink, top };
      });
      assert.ok(
        drawn.ink > 100 && drawn.top > 0,
        `${what}: the histogram drawn: ${JSON.stringify(drawn)}`,
      );
      assert.ok(await page.locator('#colorbar-histogram').isVisible());
    };

    await page.locator('#color-range').selectOption('symmetric');
    s = await waitForState(page, (s) => s.colorRange.mode === 'symmetric', { what: 'symmetric' });
    const m = Math.max(-min, max);
    closeTo(s.eig.range[0], -m, 1e-7, 'symmetric: −max |φ|');
    closeTo(s.eig.range[1], m, 1e-7, 'symmetric: max |φ|');
    closeTo(Number(s.colorbar.minText), -m, 5e-4, 'the colour bar’s left end');
    await expectColors(-m, m, 'symmetric');
    await expectHistogram(-m, m, 'symmetric');

    await page.locator('#color-range').selectOption('minmax');
    await waitForState(page, (s) => s.colorRange.mode === 'minmax', { what: 'min–max' });
    await expectColors(min, max, 'min–max');
    await expectHistogram(min, max, 'min–max');

    // Typed: the fields start from the range shown; a narrower range saturates the ends.
    await page.locator('#color-range').selectOption('typed');
    assert.ok(await page.locator('#range-min').isVisible());
    assert.equal(Number(await page.locator('#range-min').inputValue()), Number(min.toPrecision(3)));
    const [lo, hi] = [Number((min / 4).toPrecision(2)), Number((max / 4).toPrecision(2))];
    await page.locator('#range-min').fill(String(lo));
    await page.locator('#range-min').dispatchEvent('change');
    await page.locator('#range-max').fill(String(hi));
    await page.locator('#range-max').dispatchEvent('change');
    s = await waitForState(page, (s) => s.eig.range?.[1] === hi && s.eig.range[0] === lo, {
      what: 'the typed range',
    });
    assert.equal(Number(s.colorbar.minText), lo);
    assert.equal(Number(s.colorbar.maxText), hi);
    await expectColors(lo, hi, 'typed');
    await expectHistogram(lo, hi, 'typed');
    assert.ok(s.histogram.below > 0 && s.histogram.above > 0, 'values beyond the range counted');
    await page.waitForTimeout(100);
    await screenshot(page, 'colors-typed-range');

    // Lighting, on the base colour: unlit draws one flat colour, lit and matcap shade.
    await page.locator('#eig-on').uncheck();
    await waitForState(page, (s) => s.colorbar === null, { what: 'the base colour' });
    const flatShare = async (mode) => {
      await page.locator('#lighting').selectOption(mode);
      await waitForState(page, (s) => s.lighting === mode, { what: mode });
      await page.waitForTimeout(300);
      await screenshot(page, `colors-light-${mode}`);
      const { data } = await viewPixels(page);
      // The surface's own colour, sRGB (0.86, 0.84, 0.8), and how many pixels show it unshaded.
      let base = 0;
      for (let j = 0; j < data.length; j += 4) {
        const [r, g, b] = [data[j], data[j + 1], data[j + 2]];
        if (Math.abs(r - 219) <= 2 && Math.abs(g - 214) <= 2 && Math.abs(b - 204) <= 2) ++base;
      }
      return { base, data };
    };
    const unlit = await flatShare('unlit');
    const lit = await flatShare('lit');
    const matcap = await flatShare('matcap');
    assert.ok(unlit.base > 2000, `unlit: the base colour everywhere: ${unlit.base}`);
    assert.ok(lit.base < unlit.base / 4, `lit shades: ${lit.base} vs ${unlit.base}`);
    assert.ok(matcap.base < unlit.base / 4, `matcap shades: ${matcap.base} vs ${unlit.base}`);
    let differ = 0;
    for (let j = 0; j < lit.data.length; j += 4)
      if (Math.abs(lit.data[j] - matcap.data[j]) > 12) ++differ;
    assert.ok(differ > 1000, `matcap is not the lit shading: ${differ} pixels differ`);
    s = await waitForState(page, (s) => s.material === 'MeshMatcapMaterial', { what: 'matcap' });

    // The link carries the colour map, the range and the lighting; a new tab shows them.
    await page.locator('#color-map').selectOption('viridis');
    await page.locator('#eig-on').check();
    await waitForState(page, (s) => s.colorbar !== null && !s.busy, { what: 'φ again' });
    const href = await page.evaluate(() => location.href);
    assert.match(href, new RegExp(`map=viridis&range=${lo},${hi}&light=matcap`));
    const tab = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
    await tab.goto(href);
    const t = await waitForState(tab, (t) => t.meshId === id && t.colorbar && !t.busy, {
      what: 'the link restored',
    });
    assert.deepEqual(t.colorRange, { mode: 'typed', lo, hi });
    assert.deepEqual(t.eig.range, [lo, hi]);
    assert.equal(t.colorMap, 'viridis');
    assert.equal(t.lighting, 'matcap');
    assert.equal(t.material, 'MeshMatcapMaterial');
    assert.equal(await tab.locator('#color-range').inputValue(), 'typed');
    assert.equal(await tab.locator('#color-map').inputValue(), 'viridis');
    assert.equal(await tab.locator('#lighting').inputValue(), 'matcap');
    assert.equal(Number(await tab.locator('#range-max').inputValue()), hi);
    await tab.waitForTimeout(200);
    await screenshot(tab, 'colors-link-restored');
    await tab.close();
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
