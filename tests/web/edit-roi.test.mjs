// The Edit panel's ROI radius means the same on every mesh (a fraction of the mesh's radius as
// opened, shown with its unit), whatever filters or a view reset did since; anchors outside the
// ROI are explained; the φ_i colours hidden by the ROI's tint are said to be.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  settled,
  screenshot,
  assertNoProblems,
  apiOf,
  uploadWithSpectrum,
  project,
} from './browser.mjs';

// spot_low_resolution.obj ten times larger.
const scaled = () =>
  meshBytes('spot_low_resolution.obj')
    .toString()
    .split('\n')
    .map((line) =>
      line.startsWith('v ')
        ? `v ${line
            .split(/\s+/)
            .slice(1, 4)
            .map((x) => 10 * Number(x))
            .join(' ')}`
        : line,
    )
    .join('\n');

test('ROI radius as a fraction of the mesh, anchors outside the ROI explained, hidden colours said', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const api = apiOf(server);
    const up = async (name, body) =>
      (await (await api(`/api/meshes?name=${name}`, { method: 'POST', body })).json()).id;
    const id = await uploadWithSpectrum(server, 'spot_low_resolution.obj');
    const big = await up('spot_x10.obj', scaled());
    await page.goto(`${server.url}/#mesh=${id}&panel=eigen&eig=3`);
    await waitForState(page, (s) => s.meshId === id && s.colorbar !== null && !s.busy, {
      what: 'φ_3 shown',
    });
    const box = await page.locator('#view').boundingBox();
    const centre = [box.x + box.width / 2, box.y + box.height / 2];

    await page.locator('#panel-edit summary').click();
    const label = await page.locator('#roi-value').textContent();
    const match = label.match(/^25 % of the mesh's radius \(([\d.]+) in its units\)$/);
    assert.ok(match, `the ROI radius with its unit: "${label}"`);
    await page.mouse.click(...centre);
    let s = await waitForState(page, (s) => s.handle !== null && s.roiCount > 0 && !s.busy, {
      what: 'a handle and its ROI',
    });
    const [radius] = s.roiRadii;
    const roiCount = s.roiCount;
    assert.ok(Math.abs(radius - Number(match[1])) <= 1e-3 * radius, `${radius} vs ${label}`);

    // The colour bar gives way to a note while the ROI is tinted.
    assert.equal(s.colorbar, null);
    assert.match(await page.locator('#color-note').textContent(), /φ3 colours hidden .*close Edit/);
    assert.ok(await page.locator('#color-note').isVisible());

    // An anchor far from the handle: outside the ROI, which the panel says.
    assert.equal(await page.locator('#anchor-note').textContent(), '');
    let explained = false;
    for (const [fx, fy] of [
      [0.5, 0.22],
      [0.38, 0.3],
      [0.62, 0.78],
      [0.42, 0.8],
      [0.6, 0.3],
    ]) {
      await page.keyboard.down('Shift');
      await page.mouse.click(box.x + box.width * fx, box.y + box.height * fy);
      await page.keyboard.up('Shift');
      await settled(page);
      const note = await page.locator('#anchor-note').textContent();
      if (note) {
        assert.match(note, /^1 anchor is outside the ROI \(orange\).*changes nothing/);
        explained = true;
        break;
      }
      s = await page.evaluate(() => window.lapmesh.state());
      if (s.anchors.length) {
        // Inside the ROI: remove it and try farther.
        await page.keyboard.down('Shift');
        await page.mouse.click(box.x + box.width * fx, box.y + box.height * fy);
        await page.keyboard.up('Shift');
        await settled(page);
      }
    }
    assert.ok(explained, 'an anchor outside the ROI was explained');
    await screenshot(page, 'edit-roi-notes');

    await page.locator('#panel-edit summary').click();
    s = await waitForState(page, (s) => s.colorbar !== null, { what: 'the colour bar back' });
    assert.ok(await page.locator('#color-note').isHidden());

    // A low-pass shrinks the shape, a view reset fits the shrunk one: the ROI radius stays.
    await page.locator('#panel-filter summary').click();
    await page.locator('#lowpass-slider').fill('3');
    await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 3, { what: 'low-pass 3' });
    await page.keyboard.press('r');
    await page.locator('#panel-edit summary').click();
    await page.locator('#clear-edit').click();
    // The shape shown stays the low-pass's (flattened by k = 3): pick its vertex nearest the
    // camera.
    s = await waitForState(page, (s) => s.handle === null && !s.busy, { what: 'cleared' });
    const nearest = [...Array(s.vertexCount).keys()]
      .map((v) => project(s.camera, s.positions.slice(3 * v, 3 * v + 3)))
      .reduce((a, b) => (b.depth < a.depth ? b : a));
    await page.mouse.click(nearest.x, nearest.y);
    s = await waitForState(page, (s) => s.handle !== null && s.roiCount > 0 && !s.busy, {
      what: 'a handle after the low-pass',
    });
    assert.ok(
      Math.abs(s.roiRadii[0] - radius) <= 1e-9 * radius,
      `the same ROI radius: ${s.roiRadii[0]} vs ${radius}`,
    );

    // The same slider on a mesh ten times larger: ten times the radius, the same ROI.
    await page.locator('#stored-select').selectOption(big);
    await waitForState(page, (s) => s.meshId === big && !s.busy, { what: 'the larger spot' });
    // (the panels stay as they were: Edit is open)
    assert.ok(await page.locator('#panel-edit').evaluate((d) => d.open));
    await page.mouse.click(...centre);
    s = await waitForState(page, (s) => s.handle !== null && s.roiCount > 0 && !s.busy, {
      what: 'a handle on the larger spot',
    });
    assert.ok(Math.abs(s.roiRadii[0] / radius - 10) < 1e-3, `${s.roiRadii[0]} vs 10 × ${radius}`);
    assert.equal(s.roiCount, roiCount, 'the same vertices');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
