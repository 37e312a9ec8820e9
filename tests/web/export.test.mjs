// The PNG export: opaque (alpha 255 everywhere), the colour legend drawn in at the bottom left,
// and the handle marker only when "markers" is ticked. GLB and OBJ downloads with the φ_i
// colouring as vertex colours when "colours" is ticked (the GLB checked by the Khronos
// validator).
import fs from 'node:fs';
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  openPage,
  waitForState,
  settled,
  screenshot,
  outputDir,
  assertNoProblems,
  apiOf,
  uploadWithSpectrum,
  glbJson,
  glbFloats,
  download,
} from './browser.mjs';
import { validateGlb } from '../tools/validate_gltf.mjs';

// Downloads the PNG and counts its pixels: transparent ones, and the legend's blue and red ends
// (bottom-left corner) and the handle's yellow (anywhere).
async function downloadPng(page, name) {
  const [file] = await Promise.all([
    page.waitForEvent('download'),
    page.locator('#screenshot').click(),
  ]);
  const bytes = fs.readFileSync(await file.path());
  fs.writeFileSync(`${outputDir}/${name}.png`, bytes);
  return page.evaluate(async (encoded) => {
    const data = Uint8Array.from(atob(encoded), (c) => c.charCodeAt(0));
    const bitmap = await createImageBitmap(new Blob([data], { type: 'image/png' }));
    const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    const g = canvas.getContext('2d');
    g.drawImage(bitmap, 0, 0);
    const { width, height } = bitmap;
    const pixels = g.getImageData(0, 0, width, height).data;
    const scale = window.devicePixelRatio;
    const counts = { translucent: 0, legendBlue: 0, legendRed: 0, yellow: 0, width, height };
    for (let y = 0; y < height; ++y)
      for (let x = 0; x < width; ++x) {
        const p = 4 * (y * width + x);
        const [r, gr, b, a] = pixels.subarray(p, p + 4);
        if (a !== 255) ++counts.translucent;
        if (r > 200 && gr > 150 && b < 40) ++counts.yellow;
        if (x < 340 * scale && y > height - 50 * scale) {
          if (b > 150 && r < 90) ++counts.legendBlue;
          if (r > 150 && b < 90 && gr < 90) ++counts.legendRed;
        }
      }
    return counts;
  }, bytes.toString('base64'));
}

test('PNG export: opaque, the colour legend drawn in, markers only when asked', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const id = await uploadWithSpectrum(server, 'spot_low_resolution.obj');
    await page.goto(`${server.url}/#mesh=${id}&panel=edit`);
    await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === 16 && !s.busy, {
      what: 'the mesh and its spectrum',
    });
    // A handle, then the Edit panel closed (no ROI tint) and φ_3 coloured.
    const box = await page.locator('#view').boundingBox();
    await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
    await waitForState(page, (s) => s.handle !== null && s.handleScreen !== null, {
      what: 'a handle',
    });
    await page.locator('#panel-edit summary').click();
    await page.locator('#panel-eigen summary').click();
    await page.locator('#eig-on').check();
    await page.locator('#eig-number').fill('3');
    await page.locator('#eig-number').dispatchEvent('change');
    await waitForState(page, (s) => s.eig.i === 3 && s.colorbar !== null, { what: 'φ_3' });
    await settled(page);

    const plain = await downloadPng(page, 'export-png');
    const ratio = await page.evaluate(() => window.devicePixelRatio);
    assert.deepEqual(
      [plain.width, plain.height],
      [Math.round(box.width * ratio), Math.round(box.height * ratio)],
    );
    assert.equal(plain.translucent, 0, 'alpha 255 everywhere');
    assert.ok(
      plain.legendBlue > 100 && plain.legendRed > 100,
      `the legend: ${JSON.stringify(plain)}`,
    );
    assert.equal(plain.yellow, 0, 'no handle marker by default');

    await page.locator('#png-markers').check();
    const marked = await downloadPng(page, 'export-png-markers');
    assert.equal(marked.translucent, 0);
    assert.ok(marked.yellow > 20, `the handle marker when asked: ${JSON.stringify(marked)}`);
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

// A GLB's accessor of the first primitive, by attribute name.
const glbAccessor = (bytes, name) =>
  glbFloats(bytes, glbJson(bytes).meshes[0].primitives[0].attributes[name]);

const srgbToLinear = (c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4));

test('GLB and OBJ downloads carry the φ_i colours as vertex colours when asked, and validate', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const api = apiOf(server);
    const id = await uploadWithSpectrum(server, 'spot_low_resolution.obj');
    await page.goto(`${server.url}/#mesh=${id}&panel=eigen`);
    await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === 16 && !s.busy, {
      what: 'the mesh and its spectrum',
    });
    assert.ok(await page.locator('#export-colors').isDisabled(), 'no colours to write yet');
    const plainGlb = await download(page, '#download-glb');
    assert.doesNotMatch(plainGlb.bytes.toString('latin1', 20, 2000), /COLOR_0/);

    await page.locator('#eig-on').check();
    await page.locator('#eig-number').fill('3');
    await page.locator('#eig-number').dispatchEvent('change');
    await waitForState(page, (s) => s.eig.i === 3 && s.colorbar !== null && !s.busy, {
      what: 'φ_3',
    });
    await page.locator('#export-colors').check();
    const glb = await download(page, '#download-glb');
    assert.equal(glb.name, 'spot_low_resolution-phi3.glb');
    const report = await validateGlb(glb.bytes);
    assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages));
    const colors = glbAccessor(glb.bytes, 'COLOR_0');

    // The expected colours, from the API's φ_3 and the map's definition: blue (0.23, 0.299,
    // 0.754) at the minimum, white 0.969 at zero, red (0.706, 0.016, 0.15) at the maximum,
    // linear in sRGB between, each half of the bar over its own half of the values.
    const phi = new Float32Array(
      await (
        await api(`/api/meshes/${id}/spectra/cotan/eigenvectors/3`, {
          headers: { Accept: 'application/octet-stream' },
        })
      ).arrayBuffer(),
    );
    const min = Math.min(...phi),
      max = Math.max(...phi);
    const white = [0.969, 0.969, 0.969];
    const expected = [...phi].map((v) => {
      const [end, u] = v < 0 ? [[0.23, 0.299, 0.754], v / min] : [[0.706, 0.016, 0.15], v / max];
      return white.map((w, c) => w + u * (end[c] - w));
    });
    const positions = glbAccessor(glb.bytes, 'POSITION');
    assert.equal(colors.length, phi.length);
    assert.equal(positions.length, phi.length);
    let worst = 0;
    colors.forEach((c, j) =>
      c.forEach((x, k) => (worst = Math.max(worst, Math.abs(x - srgbToLinear(expected[j][k]))))),
    );
    assert.ok(worst < 1e-5, `COLOR_0 is φ_3's colouring (linear): worst ${worst}`);

    // OBJ: "v x y z r g b", the colours in sRGB.
    const obj = await download(page, '#download-obj');
    const rows = obj.bytes
      .toString()
      .split('\n')
      .filter((l) => l.startsWith('v '))
      .map((l) => l.split(' ').slice(1).map(Number));
    assert.equal(rows.length, phi.length);
    let worstObj = 0;
    rows.forEach((r, j) => {
      assert.equal(r.length, 6, 'x y z r g b');
      r.slice(3).forEach((x, k) => (worstObj = Math.max(worstObj, Math.abs(x - expected[j][k]))));
    });
    assert.ok(worstObj < 1e-4, `the OBJ's colours are φ_3's (sRGB): worst ${worstObj}`);

    // Viridis: from its dark violet at φ_3's minimum to its yellow at the maximum.
    await page.locator('#color-map').selectOption('viridis');
    await page.waitForTimeout(100);
    await screenshot(page, 'export-viridis');
    const viridis = (await download(page, '#download-obj')).bytes
      .toString()
      .split('\n')
      .filter((l) => l.startsWith('v '))
      .map((l) => l.split(' ').slice(4).map(Number));
    const argmin = phi.indexOf(min),
      argmax = phi.indexOf(max);
    const near = (a, b, what) =>
      assert.ok(
        a.every((x, k) => Math.abs(x - b[k]) < 1e-3),
        `${what}: ${a} vs ${b}`,
      );
    near(viridis[argmin], [0.267, 0.005, 0.329], 'viridis at the minimum');
    near(viridis[argmax], [0.993, 0.906, 0.144], 'viridis at the maximum');

    // Unticked, no colours.
    await page.locator('#export-colors').uncheck();
    const again = await download(page, '#download-obj');
    assert.equal(
      again.bytes
        .toString()
        .split('\n')
        .find((l) => l.startsWith('v '))
        .split(' ').length,
      4,
    );
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
