// A fresh start per mesh: after a failed job, another Laplacian, a filter, an eigenvector and an
// edit handle on one mesh, opening the next one shows none of them (state, controls, markers).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes, waitForJob } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  settled,
  screenshot,
  assertNoProblems,
  separateTriangles,
  pageReady,
} from './browser.mjs';

// The controls a test compares between meshes: value (or checked) by id.
const controls = (page) =>
  page.evaluate(() => {
    const out = {};
    for (const el of document.querySelectorAll('#panels input, #panels select'))
      out[el.id] = el.type === 'checkbox' ? el.checked : el.value;
    out['job-text'] = document.getElementById('job-text').textContent;
    out['filter-info'] = document.getElementById('filter-info').textContent;
    return out;
  });

test('opening another mesh: nothing of the previous mesh survives', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const api = (route, init = {}) =>
      fetch(server.url + route, {
        ...init,
        headers: { Connection: 'close', ...(init.headers ?? {}) },
      });
    const upload = async (name, body) =>
      (await (await api(`/api/meshes?name=${name}`, { method: 'POST', body })).json()).id;
    const tris = await upload('triangles.obj', separateTriangles());
    const hand = await upload('hand_lowres.obj', meshBytes('hand_lowres.obj'));
    const spot = await upload('spot_low_resolution.obj', meshBytes('spot_low_resolution.obj'));
    const job = await (
      await api(`/api/meshes/${hand}/spectra`, {
        method: 'POST',
        body: JSON.stringify({ laplacian: 'graph', k: 16 }),
        headers: { 'Content-Type': 'application/json' },
      })
    ).json();
    if (job.job) await waitForJob((route) => api(route), job.job.url);
    await page.reload();
    await pageReady(page);
    // What the page looks like on a mesh with nothing done to it yet.
    await page.locator('#stored-select').selectOption(spot);
    await settled(page);
    await waitForState(page, (s) => s.meshId === spot && !s.busy, { what: 'spot' });
    const pristine = await controls(page);

    // A failed job on the triangles (cotangent Laplacian, k = 5), the mass chosen barycentric.
    await page.locator('#stored-select').selectOption(tris);
    await waitForState(page, (s) => s.meshId === tris, { what: 'the triangles' });
    await page.locator('#panel-spectrum summary').click();
    await page.locator('#mass').selectOption('barycentric');
    await page.locator('#k').fill('5');
    await page.locator('#compute').click();
    await page.locator('#job-text').filter({ hasText: 'failed' }).waitFor();
    await waitForState(page, (s) => s.job === null, { what: 'the failed job' });

    // The hand: graph spectrum, low-pass 6, φ_4, a handle.
    await page.locator('#stored-select').selectOption(hand);
    await waitForState(page, (s) => s.meshId === hand && !s.busy, { what: 'the hand' });
    assert.equal(await page.locator('#job-text').textContent(), '', 'the failed job is not shown');
    assert.equal(await page.locator('#laplacian').inputValue(), 'cotan', 'the Laplacian choice');
    await page.locator('#laplacian').selectOption('graph');
    await waitForState(page, (s) => s.spectrum?.count === 16, { what: 'the graph spectrum' });
    await page.locator('#panel-filter summary').click();
    await page.locator('#lowpass-number').fill('6');
    await page.locator('#lowpass-number').dispatchEvent('change');
    await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 6, { what: 'low-pass 6' });
    await page.locator('#reject-text').fill('3, 4');
    await page.locator('#panel-eigen summary').click();
    await page.locator('#eig-on').check();
    await page.locator('#eig-number').fill('4');
    await page.locator('#eig-number').dispatchEvent('change');
    await waitForState(page, (s) => !s.busy && s.eig.i === 4 && s.colorbar !== null, {
      what: 'φ_4',
    });
    await page.locator('#color-range').selectOption('symmetric');
    await page.locator('#panel-edit summary').click();
    await page.locator('#roi-slider').fill('0.5');
    await page.locator('#region-slider').fill('0.12');
    const box = await page.locator('#view').boundingBox();
    await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
    await waitForState(page, (s) => s.handle !== null && s.handleScreen !== null && !s.busy, {
      what: 'a handle',
    });
    await screenshot(page, 'fresh-start-before');

    // The spot again: as it was the first time.
    await page.locator('#stored-select').selectOption(spot);
    const s = await waitForState(page, (s) => s.meshId === spot && !s.busy, { what: 'spot again' });
    await page.waitForTimeout(100);
    await screenshot(page, 'fresh-start-after');
    assert.deepEqual(await controls(page), pristine);
    assert.equal(s.laplacian, 'cotan');
    assert.equal(s.handle, null);
    assert.equal(s.handleScreen, null, 'no handle marker');
    assert.deepEqual(s.anchors, []);
    assert.equal(s.roiCount, 0);
    assert.equal(s.filter, null);
    assert.deepEqual(s.rejected, []);
    assert.deepEqual(s.eig, { on: false, i: 0, min: null, max: null, range: null });
    assert.deepEqual(s.colorRange, { mode: 'auto', lo: null, hi: null });
    assert.deepEqual(s.regionIds, []);
    assert.equal(s.colorbar, null);
    assert.equal(s.job, null);
    assert.equal(s.progress, 0);
    assert.equal(s.resultKind, 'original');
    assert.deepEqual(s.history, { index: 0, length: 1 });
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
