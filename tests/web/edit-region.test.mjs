// The handle region: a drag moves a small disc around the picked vertex as one piece (every
// region vertex by the handle's displacement, as the API's answer for the page's request has
// it), the region's size is shown in the panel with the ROI and anchor explanations, and the
// bump it raises is no spike: the faces around the handle keep their angles (a lone ARAP handle
// folds them) and more of the surface rises with it.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  openPage,
  waitForState,
  screenshot,
  assertNoProblems,
  closeTo,
  project,
  postFloat32,
  apiOf,
} from './browser.mjs';
import { meshBytes } from '../server/harness.mjs';

// The largest change (radians) of the angle between the normals of two faces sharing an edge,
// from `rest` to `moved`, over the faces with a corner in `near`.
function creaseChange(rest, moved, faces, near) {
  const normal = (positions, f) => {
    const [a, b, c] = faces[f].map((v) => positions.slice(3 * v, 3 * v + 3));
    const u = b.map((x, k) => x - a[k]),
      w = c.map((x, k) => x - a[k]);
    const n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
    const length = Math.hypot(...n);
    return n.map((x) => x / length);
  };
  const angle = (positions, [f, g]) => {
    const [n1, n2] = [normal(positions, f), normal(positions, g)];
    return Math.acos(Math.min(1, Math.max(-1, n1[0] * n2[0] + n1[1] * n2[1] + n1[2] * n2[2])));
  };
  const edges = new Map();
  faces.forEach((face, f) => {
    if (!face.some((v) => near.has(v))) return;
    for (let k = 0; k < 3; ++k) {
      const [a, b] = [face[k], face[(k + 1) % 3]].sort((x, y) => x - y);
      const key = `${a},${b}`;
      edges.set(key, [...(edges.get(key) ?? []), f]);
    }
  });
  let worst = 0;
  for (const pair of edges.values())
    if (pair.length === 2)
      worst = Math.max(worst, Math.abs(angle(moved, pair) - angle(rest, pair)));
  return worst;
}

const faceList = (obj) =>
  obj
    .split('\n')
    .filter((line) => line.startsWith('f '))
    .map((line) =>
      line
        .split(/\s+/)
        .slice(1, 4)
        .map((t) => Number(t.split('/')[0]) - 1),
    );

test('a handle region moves as one piece, shown and explained, and raises a bump, not a spike', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const api = apiOf(server);
    const bytes = meshBytes('spot.obj');
    const id = (
      await (await api('/api/meshes?name=spot.obj', { method: 'POST', body: bytes })).json()
    ).id;
    await page.goto(`${server.url}/#mesh=${id}&panel=edit`);
    let s = await waitForState(page, (s) => s.meshId === id && !s.busy, { what: 'spot' });
    const original = s.positions;
    const camera = s.camera;

    // The panel explains the handle region, the ROI and anchors before anything is picked.
    const explanation = await page.locator('#panel-edit > p.muted').first().innerText();
    assert.match(explanation, /handle region \(yellow disc\) moves with it as one piece/);
    assert.match(
      explanation,
      /outside the ROI stays where it is, so anchors only matter inside it/,
    );
    assert.match(
      await page.locator('#region-value').textContent(),
      /^5 % of the mesh's radius \([\d.]+\)$/,
    );

    await page.locator('#region-slider').fill('0.08');
    let best = -1,
      bestDepth = Infinity;
    for (let v = 0; v < s.vertexCount; ++v) {
      const p = project(camera, original.slice(3 * v, 3 * v + 3));
      if (p.depth < bestDepth) [bestDepth, best] = [p.depth, v];
    }
    const at = project(camera, original.slice(3 * best, 3 * best + 3));
    await page.mouse.click(at.x, at.y);
    s = await waitForState(page, (s) => s.handle === best && s.regionIds.length > 3 && !s.busy, {
      what: 'the handle and its region',
    });
    const region = s.regionIds;
    const roi = new Set(s.roiIds);
    assert.ok(
      region.every((v) => roi.has(v)),
      'the region lies in the ROI',
    );
    assert.ok(region.length < roi.size / 4, `a small disc: ${region.length} of ${roi.size}`);
    const label = await page.locator('#region-value').textContent();
    assert.match(
      label,
      new RegExp(`^8 % of the mesh's radius \\([\\d.]+\\), ${region.length} vertices$`),
    );
    assert.match(
      await page.locator('#edit-info').textContent(),
      new RegExp(`\\(${region.length} vertices moving with them\\)`),
    );
    await page.waitForTimeout(100);
    await screenshot(page, 'edit-region-picked');

    await page.mouse.move(at.x, at.y);
    await page.mouse.down();
    await page.mouse.move(at.x + 10, at.y - 70, { steps: 5 });
    await page.mouse.up();
    s = await waitForState(page, (s) => !s.busy && s.history.length === 2, { what: 'the drag' });
    await page.waitForTimeout(100);
    await screenshot(page, 'edit-region-dragged');

    // The request names the region by its radius (one handle, not one per region vertex); the
    // server moves the vertices the page tints by the handle's displacement.
    const d = [0, 1, 2].map((k) => s.handleTarget[k] - original[3 * best + k]);
    assert.ok(Math.hypot(...d) > 0.05, `the drag moved the handle: ${d}`);
    assert.deepEqual(s.lastEdit.handles, [
      { vertex: best, position: s.handleTarget, region: s.regionRadii[0] },
    ]);
    // The API's answer to the same request, and the page's surface, move them so.
    const { answer: _a, drag: _d, ...body } = s.lastEdit;
    const expected = await postFloat32(server, `/api/meshes/${id}/edit`, body);
    let worst = 0;
    for (let j = 0; j < expected.length; ++j)
      worst = Math.max(worst, Math.abs(s.positions[j] - expected[j]));
    assert.ok(worst < 1e-5, `page vs API: ${worst}`);
    for (const v of region)
      for (let k = 0; k < 3; ++k)
        closeTo(expected[3 * v + k] - original[3 * v + k], d[k], 1e-5, `API, vertex ${v}`);

    // One vertex dragged alone pulls a spike, plainly so under ARAP (a membrane): the faces around
    // the handle fold, and little around it follows. The region's handle sits on a plateau whose
    // faces keep their angles, and a wider patch rises with it. (A linear edit is biharmonic, as
    // smooth at a lone handle as around a region: there only the width grows.)
    const faces = faceList(bytes.toString());
    const handleFaces = new Set([best]);
    const lone = { ...body, handles: [{ vertex: best, position: s.handleTarget }] };
    const dLength = Math.hypot(...d);
    for (const method of ['arap', 'laplacian']) {
      const request = (b) => ({ ...b, method, ...(method === 'arap' ? { iterations: 10 } : {}) });
      const withRegion = await postFloat32(server, `/api/meshes/${id}/edit`, request(body));
      const alone = await postFloat32(server, `/api/meshes/${id}/edit`, request(lone));
      const spike = (p) => creaseChange(original, p, faces, handleFaces);
      const risen = (p) => {
        let count = 0;
        for (let v = 0; v < p.length / 3; ++v)
          if (
            Math.hypot(...[0, 1, 2].map((k) => p[3 * v + k] - original[3 * v + k])) >=
            dLength / 2
          )
            ++count;
        return count;
      };
      const [regionSpike, loneSpike] = [spike(withRegion), spike(alone)];
      const [regionWidth, loneWidth] = [risen(withRegion), risen(alone)];
      assert.ok(
        regionSpike < 1e-3,
        `${method}: the handle's faces keep their angles: ${regionSpike}`,
      );
      if (method === 'arap')
        assert.ok(loneSpike > 0.3, `ARAP: a lone handle folds its faces: ${loneSpike}`);
      assert.ok(regionWidth > loneWidth, `${method}: a wider bump: ${regionWidth} vs ${loneWidth}`);
    }

    // The link carries the region; a new tab makes the same shape.
    const tab = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
    await tab.goto(await page.evaluate(() => location.href));
    const restored = await waitForState(
      tab,
      (t) => t.meshId === id && t.history.length === 2 && !t.busy,
      {
        what: 'the link restored',
      },
    );
    assert.deepEqual(restored.regionRadii, s.regionRadii);
    let gap = 0;
    for (let j = 0; j < expected.length; ++j)
      gap = Math.max(gap, Math.abs(restored.positions[j] - s.positions[j]));
    assert.ok(gap < 1e-5, `the link's edit vs the page's: ${gap}`);
    await tab.close();
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
