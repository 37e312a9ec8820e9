// The PNG export: opaque (alpha 255 everywhere), the colour legend drawn in at the bottom left,
// and the handle marker only when "markers" is ticked.
import fs from 'node:fs';
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes, waitForJob } from '../server/harness.mjs';
import { openPage, waitForState, settled, outputDir, assertNoProblems } from './browser.mjs';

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
    const api = (route, init = {}) =>
      fetch(server.url + route, {
        ...init,
        headers: { Connection: 'close', ...(init.headers ?? {}) },
      });
    const upload = await api('/api/meshes?name=spot_low_resolution.obj', {
      method: 'POST',
      body: meshBytes('spot_low_resolution.obj'),
    });
    const id = (await upload.json()).id;
    const job = await (
      await api(`/api/meshes/${id}/spectra`, {
        method: 'POST',
        body: JSON.stringify({ k: 16 }),
        headers: { 'Content-Type': 'application/json' },
      })
    ).json();
    if (job.job) await waitForJob((route) => api(route), job.job.url);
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
