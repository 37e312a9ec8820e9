// A flat-shaded, textured GLB (tests/data/textured/icosphere_textured.glb: 240 split corners, 42
// welded vertices, a red/blue checker PNG) uploaded in the page shows its texture, is one
// component, and filters without tearing at its seams.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { testDataDir, waitForJob } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  screenshot,
  uploadThroughInput,
  assertNoProblems,
  viewPixels,
  apiOf,
} from './browser.mjs';

let ctx;
before(async () => {
  ctx = await openPage();
});
after(async () => {
  await ctx?.close();
});

// The share of the view's pixels that are the checker's red and blue (the default material, a
// light grey, has none; the model covers about half the view).
async function colours(page) {
  const { data } = await viewPixels(page);
  let red = 0,
    blue = 0;
  for (let i = 0; i < data.length; i += 4) {
    const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
    if (r > 90 && g < 40 && b < 40) ++red;
    else if (b > 90 && r < 40 && g < 40) ++blue;
  }
  const pixels = data.length / 4;
  return { red: red / pixels, blue: blue / pixels };
}

test('a textured GLB shows its texture, one component, and filters without tearing', async () => {
  const { page, server } = ctx;
  await uploadThroughInput(page, path.join(testDataDir, 'textured', 'icosphere_textured.glb'));
  // The skins first: the hook's state() reads the view's positions, which exist only once the GLB
  // (here with an image to decode) is loaded.
  await page.waitForFunction(() => window.lapmesh.skins()?.visible === true, null, {
    timeout: 60000,
  });
  const s = await waitForState(page, (s) => s.meshId && s.vertexCount > 0, { what: 'the mesh' });
  assert.equal(s.vertexCount, 42); // welded, not 240 corners
  assert.equal(s.report.components, 1);
  const skins = await page.evaluate(() => window.lapmesh.skins());
  assert.equal(skins.vertices, 240);
  assert.equal(skins.gap, 0);
  await page.waitForTimeout(300); // the texture decodes asynchronously
  const seen = await colours(page);
  await screenshot(page, 'textured');
  assert.ok(seen.red > 0.1 && seen.blue > 0.1, JSON.stringify(seen));

  // A heat-kernel filter through the page (t = 0.1 shrinks the sphere about its centre by
  // e^(−0.1 λ₁): x, y, z lie in its l = 1 eigenspace; a low-pass with k = 3 would flatten it into
  // a disc that the view may see edge-on), and the skins follow the welded positions exactly.
  const api = apiOf(server);
  const job = await (
    await api(`/api/meshes/${s.meshId}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'cotan', k: 20 }),
      headers: { 'Content-Type': 'application/json' },
    })
  ).json();
  if (job.job) await waitForJob((route) => api(route), job.job.url);
  await page.goto(`${server.url}/#mesh=${s.meshId}&panel=filter`);
  await waitForState(page, (t) => t.meshId === s.meshId && t.spectrum?.count >= 20, {
    what: 'the spectrum',
  });
  await page.locator('#heat-slider').fill('-1');
  const filtered = await waitForState(page, (t) => !t.busy && t.appliedFilter?.type === 'heat', {
    what: 'the heat kernel',
  });
  const moved = filtered.positions.some((x, i) => Math.abs(x - s.positions[i]) > 1e-3);
  assert.ok(moved, 'the filter moved the vertices');
  const after = await page.evaluate(() => window.lapmesh.skins());
  assert.equal(after.gap, 0, 'every split copy sits on its welded vertex');
  assert.equal(after.visible, true);
  const still = await colours(page);
  await screenshot(page, 'textured-filtered');
  assert.ok(still.red > 0.05 && still.blue > 0.05, JSON.stringify(still));
  assertNoProblems(ctx.problems);
});
