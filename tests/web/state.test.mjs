// The URL hash restores the same view after a reload; with --token the page asks for the token,
// keeps it for the session and asks again after a 401.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes, waitForJob } from '../server/harness.mjs';
import { openPage, state, waitForState, screenshot, assertNoProblems } from './browser.mjs';

// A page on a fresh server with hand_lowres.obj stored (uploaded through the API); answers the
// page's context with `api` (loopback fetch, no keep-alive), `upload(name)` (stores a test mesh,
// answers its id), `id` and `spectrum(laplacian, k)` (computes one through the API and waits).
async function pageWithHand() {
  const ctx = await openPage();
  const api = (route, init = {}) =>
    fetch(ctx.server.url + route, {
      ...init,
      headers: { Connection: 'close', ...(init.headers ?? {}) },
    });
  const upload = async (name) =>
    (
      await (
        await api(`/api/meshes?name=${name}`, { method: 'POST', body: meshBytes(name) })
      ).json()
    ).id;
  let id;
  try {
    id = await upload('hand_lowres.obj');
  } catch (error) {
    await ctx.close();
    throw error;
  }
  const spectrum = async (laplacian, k) => {
    const job = await (
      await api(`/api/meshes/${id}/spectra`, {
        method: 'POST',
        body: JSON.stringify({ laplacian, k }),
        headers: { 'Content-Type': 'application/json' },
      })
    ).json();
    if (job.job) await waitForJob((route) => api(route), job.job.url);
  };
  return { ...ctx, close: () => ctx.close(), api, upload, id, spectrum };
}

test('reload with the URL hash: the same mesh, operator, panel, eigenvector and filter', async () => {
  const ctx = await pageWithHand();
  try {
    const { page, id } = ctx;
    await ctx.spectrum('graph', 16);
    // Choose everything through the page's controls (a reload lists the new mesh).
    await page.reload();
    await page.locator('#stored-select').selectOption(id);
    await waitForState(page, (s) => s.meshId === id, { what: 'the mesh' });
    await page.locator('#panel-spectrum summary').click();
    await page.locator('#laplacian').selectOption('graph');
    await waitForState(page, (s) => s.spectrum?.count === 16, { what: 'the graph spectrum' });
    await page.locator('#panel-filter summary').click();
    await page.locator('#lowpass-slider').fill('6');
    await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 6, { what: 'low-pass 6' });
    await page.locator('#panel-eigen summary').click();
    await page.locator('#eig-on').check();
    await page.locator('#eig-slider').fill('4');
    const before = await waitForState(
      page,
      (s) => !s.busy && s.eig.i === 4 && s.colorbar !== null,
      { what: 'φ_4' },
    );
    const url = page.url();
    assert.match(url, new RegExp(`mesh=${id}`));
    await page.waitForTimeout(100);
    await screenshot(page, 'state-before-reload');

    // A fresh tab on that URL shows the same thing.
    const other = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
    other.setDefaultNavigationTimeout(120000);
    await other.goto(url);
    const after = await waitForState(
      other,
      (s) =>
        s.meshId === id &&
        s.spectrum?.count === 16 &&
        s.colorbar !== null &&
        s.appliedFilter?.k === 6 &&
        !s.busy,
      { what: 'the restored view' },
    );
    assert.equal(after.laplacian, 'graph');
    assert.equal(after.panel, 'eigen');
    assert.deepEqual(after.eig, before.eig);
    assert.deepEqual(after.filter, before.filter);
    assert.deepEqual(after.positions, before.positions);
    assert.equal(await other.locator('#panel-eigen').getAttribute('open'), '');
    await other.waitForTimeout(100);
    await screenshot(other, 'state-after-reload');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('the Laplacian menu: robust computes the robust spectrum, and the hash keeps it', async () => {
  const ctx = await pageWithHand();
  try {
    const { page, id } = ctx;
    await page.goto(`${ctx.server.url}/#mesh=${id}&panel=spectrum`);
    await waitForState(page, (s) => s.meshId === id && !s.busy, { what: 'the mesh' });
    await page.locator('#laplacian').selectOption('robust');
    await page.locator('#k').fill('12');
    await page.locator('#compute').click();
    const s = await waitForState(
      page,
      (s) => s.laplacian === 'robust' && s.spectrum?.complete && s.spectrum.count === 12,
      { what: 'the robust spectrum' },
    );
    const answer = await (await ctx.api(`/api/meshes/${id}/spectra/robust`)).json();
    assert.equal(answer.laplacian, 'robust');
    assert.deepEqual(s.spectrum.eigenvalues, answer.eigenvalues);
    assert.match(page.url(), /L=robust/);
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('reload with the URL hash: the heat and smoothing controls come back with their values', async () => {
  const ctx = await pageWithHand();
  try {
    const { page, id } = ctx;
    await ctx.spectrum('cotan', 16);
    await page.goto(`${ctx.server.url}/#mesh=${id}&panel=filter`);
    await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === 16, {
      what: 'the mesh and its spectrum',
    });
    const reopen = async (what) => {
      const other = await ctx.browser.newPage({ viewport: { width: 1280, height: 800 } });
      other.setDefaultNavigationTimeout(120000);
      await other.goto(page.url());
      await waitForState(
        other,
        (s) => s.meshId === id && s.appliedFilter?.type === what && !s.busy,
        { what: `the restored ${what}` },
      );
      return other;
    };
    const values = (p, ids) => Promise.all(ids.map((i) => p.locator(`#${i}`).inputValue()));

    await page.locator('#heat-slider').fill('-2.5');
    const heat = await waitForState(page, (s) => !s.busy && s.appliedFilter?.type === 'heat', {
      what: 'the heat filter',
    });
    let other = await reopen('heat');
    assert.equal(await other.locator('#heat-slider').inputValue(), '-2.5');
    assert.equal(
      await other.locator('#heat-value').textContent(),
      await page.locator('#heat-value').textContent(),
    );
    assert.deepEqual((await state(other)).positions, heat.positions);
    await other.close();

    const smoothing = [
      'smooth-type',
      'smooth-weights',
      'smooth-iterations',
      'smooth-lambda',
      'smooth-mu',
    ];
    await page.locator('#smooth-type').selectOption('taubin');
    await page.locator('#smooth-weights').selectOption('cotan');
    await page.locator('#smooth-iterations').fill('7');
    await page.locator('#smooth-lambda').fill('0.4');
    await page.locator('#smooth-mu').fill('-0.45');
    await page.locator('#smooth-apply').click();
    const taubin = await waitForState(page, (s) => !s.busy && s.appliedFilter?.type === 'taubin', {
      what: 'Taubin smoothing',
    });
    other = await reopen('taubin');
    assert.deepEqual(await values(other, smoothing), ['taubin', 'cotan', '7', '0.4', '-0.45']);
    assert.deepEqual((await state(other)).positions, taubin.positions);
    await other.close();
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('--token: the page asks for the token, keeps it, and asks again after a 401', async () => {
  const token = 'secret-token-for-the-page';
  const ctx = await openPage({ args: ['--token', token] });
  try {
    const { page } = ctx;
    // The first API request answers 401: the dialog asks.
    await page.locator('#token-dialog').waitFor({ state: 'visible' });
    await screenshot(page, 'state-token-prompt');
    await page.locator('#token-input').fill('wrong');
    await page.locator('#token-submit').click();
    // Wrong token: asked again.
    await page.waitForFunction(() =>
      document.querySelector('#token-reason').textContent.includes('not accepted'),
    );
    await page.locator('#token-input').fill(token);
    await page.locator('#token-submit').click();
    await waitForState(page, (s) => s.tokenPrompts === 2, { what: 'the page to start' });
    assert.equal(await page.evaluate(() => sessionStorage.getItem('lapmesh-token')), token);
    // An upload with the stored token works; a reload does not ask again.
    await page.locator('#file-input').setInputFiles({
      name: 'hand.obj',
      mimeType: 'text/plain',
      buffer: meshBytes('hand_lowres.obj'),
    });
    const s = await waitForState(page, (s) => s.meshId !== null, { what: 'the upload' });
    await page.waitForURL(new RegExp(`mesh=${s.meshId}`));
    await page.reload();
    const reloaded = await waitForState(page, (r) => r.meshId === s.meshId, { what: 'the reload' });
    assert.equal(reloaded.tokenPrompts, 0);
    // The token goes stale (another value in the session): the page asks again on the 401.
    await page.evaluate(() => sessionStorage.setItem('lapmesh-token', 'stale'));
    await page.reload();
    await page.locator('#token-dialog').waitFor({ state: 'visible' });
    await page.locator('#token-input').fill(token);
    await page.locator('#token-submit').click();
    const again = await waitForState(page, (r) => r.meshId === s.meshId, {
      what: 'the page after the new token',
    });
    assert.equal(again.tokenPrompts, 1);
  } finally {
    await ctx.close();
  }
});

test('a link to a mesh the page opened before its spectrum existed shows the spectrum', async () => {
  const ctx = await pageWithHand();
  try {
    const { page, server, id } = ctx;
    await page.reload(); // the only stored mesh opens by itself, without a spectrum
    await waitForState(page, (s) => s.meshId === id && !s.busy, {
      what: 'the mesh, opened by itself',
    });
    assert.equal((await state(page)).spectrum, null);
    await ctx.spectrum('cotan', 12);
    await page.goto(`${server.url}/#mesh=${id}&panel=filter`); // the same mesh: a hash change only
    await waitForState(page, (s) => s.spectrum?.count === 12, {
      what: 'the spectrum computed meanwhile',
    });
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

test('a link pasted while the page writes its own state into the hash is opened, not overwritten', async () => {
  const ctx = await pageWithHand();
  try {
    const { page, id } = ctx;
    const other = await ctx.upload('spot_low_resolution.obj');
    await page.goto(`${ctx.server.url}/#mesh=${id}&panel=mesh`);
    await page.reload();
    await waitForState(page, (s) => s.meshId === id && !s.busy, { what: 'the hand, opened' });
    // The new hash is set and, before its hashchange is handled, the page writes its state (as a
    // camera coming to rest does): before, the hand's hash replaced the link and it was lost.
    await page.evaluate((other) => {
      location.hash = `#mesh=${other}&panel=mesh`;
      window.lapmesh.writeHash();
    }, other);
    await waitForState(page, (s) => s.meshId === other && !s.busy, {
      what: 'the pasted link’s mesh',
      timeoutMs: 20000,
    });
    assert.match(await page.evaluate(() => location.hash), new RegExp(`mesh=${other}`));
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
