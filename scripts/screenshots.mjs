// Remakes the README's two screenshots (docs/images/eigenvector.png and edit.png) from the real
// page and server, at 1100×640: spot.obj coloured by φ_9 of its cotangent Laplacian, and an edit
// in the middle of a drag (vertex 3898 on the back, ROI tinted).
//
//   LAPMESH_BINARY=build/cli/lapmesh LAPMESH_SOURCE_DIR=$PWD LAPMESH_TEST_DATA_DIR=$PWD/tests/data \
//     node scripts/screenshots.mjs
import fs from 'node:fs';
import path from 'node:path';
import { openPage, state, waitForState, settled, project } from '../tests/web/browser.mjs';
import { sourceDir, waitForJob } from '../tests/server/harness.mjs';

const images = path.join(sourceDir, 'docs', 'images');
const ctx = await openPage({ viewport: { width: 1100, height: 640 } });
try {
  const { page, server } = ctx;
  const api = (route, init = {}) =>
    fetch(server.url + route, {
      ...init,
      headers: { Connection: 'close', ...(init.headers ?? {}) },
    });
  const mesh = await (
    await api('/api/meshes?name=spot.obj', {
      method: 'POST',
      body: fs.readFileSync(path.join(sourceDir, 'data', 'spot.obj')),
    })
  ).json();
  const job = await (
    await api(`/api/meshes/${mesh.id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'cotan', k: 40 }),
      headers: { 'Content-Type': 'application/json' },
    })
  ).json();
  if (job.job) await waitForJob((route) => api(route), job.job.url, 600000);

  await page.goto(`${server.url}/#mesh=${mesh.id}&L=cotan&panel=eigen&eig=9`);
  await waitForState(
    page,
    (s) => s.meshId === mesh.id && s.eig.i === 9 && s.colorbar !== null && !s.busy,
    { what: 'φ_9' },
  );
  await page.waitForTimeout(300);
  await page.screenshot({ path: path.join(images, 'eigenvector.png') });

  // The edit: a vertex on the back as the handle, dragged up; the shot mid-drag.
  await page.locator('#panel-edit summary').click();
  await page.locator('#roi-slider').fill('0.387');
  const s0 = await state(page);
  const best = 3898;
  const at = project(s0.camera, s0.positions.slice(3 * best, 3 * best + 3));
  await page.mouse.click(at.x, at.y);
  await waitForState(page, (s) => s.handle === best && s.roiCount > 0, { what: 'the handle' });
  await settled(page, 'the ROI');
  await page.mouse.move(at.x, at.y);
  await page.mouse.down();
  await page.mouse.move(at.x + 10, at.y - 100, { steps: 8 });
  await waitForState(
    page,
    (s) =>
      s.handleTarget &&
      !s.busy &&
      Math.hypot(...s.handleTarget.map((c, i) => c - s.positions[3 * best + i])) < 1e-4,
    { what: 'the surface at the handle' },
  );
  await page.waitForTimeout(300);
  await page.screenshot({ path: path.join(images, 'edit.png') });
  await page.mouse.up();
  console.log(`wrote ${path.join(images, 'eigenvector.png')} and edit.png`);
} finally {
  await ctx.close();
}
