// A flat-shaded, textured GLB (tests/data/textured/icosphere_textured.glb: 240 split corners, 42
// welded vertices, a red/blue checker PNG) uploaded in the page shows its texture, is one
// component, and filters without tearing at its seams; side by side shows the texture in both
// halves; the GLB and OBJ downloads keep the layout (UVs, material and image; vt).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { validateGlb } from '../tools/validate_gltf.mjs';
import { testDataDir, waitForJob } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  screenshot,
  uploadThroughInput,
  assertNoProblems,
  viewPixels,
  apiOf,
  download,
  glbJson,
  glbFloats,
  glbImage,
} from './browser.mjs';

let ctx;
before(async () => {
  ctx = await openPage();
});
after(async () => {
  await ctx?.close();
});

// The share of the view's pixels (of its left or right half if asked) that are the checker's red
// and blue (the default material, a light grey, has none; the model covers about half the view).
async function colours(page, half = null) {
  const { width, data } = await viewPixels(page);
  let red = 0,
    blue = 0,
    pixels = 0;
  for (let i = 0; i < data.length; i += 4) {
    const x = (i / 4) % width;
    if ((half === 'left' && x >= width / 2) || (half === 'right' && x < width / 2)) continue;
    ++pixels;
    const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
    if (r > 90 && g < 40 && b < 40) ++red;
    else if (b > 90 && r < 40 && g < 40) ++blue;
  }
  return { red: red / pixels, blue: blue / pixels };
}

// An image's RGBA pixels, decoded by the browser.
const pixelsOf = (page, bytes) =>
  page.evaluate(async (encoded) => {
    const data = Uint8Array.from(atob(encoded), (c) => c.charCodeAt(0));
    const bitmap = await createImageBitmap(new Blob([data]));
    const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    const g = canvas.getContext('2d');
    g.drawImage(bitmap, 0, 0);
    return [bitmap.width, bitmap.height, ...g.getImageData(0, 0, bitmap.width, bitmap.height).data];
  }, Buffer.from(bytes).toString('base64'));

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

  // Side by side: the original (left) and the result (right), both textured.
  await page.locator('#compare').check();
  await waitForState(page, (t) => t.comparing, { what: 'side by side' });
  await page.waitForTimeout(300);
  await screenshot(page, 'textured-side-by-side');
  for (const half of ['left', 'right']) {
    const seen = await colours(page, half);
    assert.ok(seen.red > 0.03 && seen.blue > 0.03, `${half} half: ${JSON.stringify(seen)}`);
  }
  await page.locator('#compare').uncheck();

  // The GLB download: the layout at the filtered positions, with the input's UVs, material and
  // image (the same pixels), valid.
  const source = fs.readFileSync(path.join(testDataDir, 'textured', 'icosphere_textured.glb'));
  const sourceGltf = glbJson(source);
  const sourceUv = glbFloats(source, sourceGltf.meshes[0].primitives[0].attributes.TEXCOORD_0);
  const glb = await download(page, '#download-glb');
  assert.equal(glb.name, 'icosphere_textured-filter.glb');
  const report = await validateGlb(glb.bytes);
  assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages));
  const gltf = glbJson(glb.bytes);
  assert.equal(gltf.meshes.length, 1);
  const primitive = gltf.meshes[0].primitives[0];
  assert.deepEqual(glbFloats(glb.bytes, primitive.attributes.TEXCOORD_0), sourceUv);
  const texture = gltf.materials[primitive.material].pbrMetallicRoughness.baseColorTexture;
  assert.equal(gltf.textures[texture.index].source, 0);
  assert.deepEqual(
    await pixelsOf(page, glbImage(glb.bytes)),
    await pixelsOf(page, glbImage(source)),
    'the image has the pixels of the input image',
  );
  const ids = after.ids;
  const layout = glbFloats(glb.bytes, primitive.attributes.POSITION);
  assert.equal(layout.length, 240);
  layout.forEach((p, v) =>
    p.forEach((x, k) => assert.equal(x, filtered.positions[3 * ids[v] + k], `vertex ${v}`)),
  );

  // The OBJ download: the 42 welded vertices, a vt per layout vertex (v up, as OBJ has it: glTF's
  // v runs down), each face's corners naming their welded vertex and their layout vertex's vt.
  const obj = (await download(page, '#download-obj')).bytes.toString().split('\n');
  const rows = (tag) =>
    obj.filter((l) => l.startsWith(`${tag} `)).map((l) => l.split(' ').slice(1));
  const v = rows('v').map((r) => r.map(Number));
  assert.equal(v.length, 42);
  v.forEach((p, j) =>
    p.forEach((x, k) => assert.equal(Math.fround(x), filtered.positions[3 * j + k])),
  );
  const vt = rows('vt').map((r) => r.map(Number));
  assert.deepEqual(
    vt,
    sourceUv.map(([s, t]) => [s, 1 - t]),
  );
  const faces = rows('f');
  assert.equal(faces.length, 80);
  for (const face of faces)
    for (const corner of face) {
      const [vertex, uv, normal] = corner.split('/').map(Number);
      assert.equal(vertex, ids[uv - 1] + 1, corner);
      assert.equal(normal, uv, corner);
    }

  // Coloured by φ_1 with "colours" ticked: the layout's COLOR_0 is each layout vertex's welded
  // vertex's colour (the OBJ's, converted from sRGB), the UVs stay, and the texture gives way to
  // the colours as in the view (glTF would multiply the two).
  await page.locator('#panel-eigen summary').click();
  await page.locator('#eig-on').check();
  await page.locator('#eig-number').fill('1');
  await page.locator('#eig-number').dispatchEvent('change');
  await waitForState(page, (t) => t.eig.i === 1 && t.colorbar !== null && !t.busy, {
    what: 'φ_1',
  });
  await page.locator('#export-colors').check();
  await screenshot(page, 'textured-phi');
  const colored = await download(page, '#download-glb');
  const coloredReport = await validateGlb(colored.bytes);
  assert.equal(coloredReport.issues.numErrors, 0, JSON.stringify(coloredReport.issues.messages));
  const coloredGltf = glbJson(colored.bytes);
  const coloredPrimitive = coloredGltf.meshes[0].primitives[0];
  assert.deepEqual(glbFloats(colored.bytes, coloredPrimitive.attributes.TEXCOORD_0), sourceUv);
  const material = coloredGltf.materials[coloredPrimitive.material];
  assert.equal(material.pbrMetallicRoughness.baseColorTexture, undefined);
  const srgbToLinear = (c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4));
  const objColors = (await download(page, '#download-obj')).bytes
    .toString()
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(4).map(Number).map(srgbToLinear));
  assert.equal(objColors.length, 42);
  assert.ok(new Set(objColors.map(String)).size > 10, 'φ_1 colours vary');
  const layoutColors = glbFloats(colored.bytes, coloredPrimitive.attributes.COLOR_0);
  assert.equal(layoutColors.length, 240);
  layoutColors.forEach((c, v) =>
    c.forEach((x, k) => assert.ok(Math.abs(x - objColors[ids[v]][k]) < 1e-5, `vertex ${v}`)),
  );
  assertNoProblems(ctx.problems);
});
