// The first view and navigation (the up axis, view presets, double-click to focus, orbit about
// the focused point) and sharing (a readable hash that restores the camera, Copy link, the
// earlier JSON links still read).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  settled,
  screenshot,
  assertNoProblems,
  uploadWithSpectrum,
} from './browser.mjs';

// hand_lowres.obj turned so that its Y (its longest extent) is Z: a Z-up file.
const zUpHand = () =>
  meshBytes('hand_lowres.obj')
    .toString()
    .split('\n')
    .map((line) => {
      if (!line.startsWith('v ')) return line;
      const [x, y, z] = line.split(/\s+/).slice(1, 4).map(Number);
      return `v ${x} ${-z} ${y}`;
    })
    .join('\n');

const sub = (a, b) => a.map((v, i) => v - b[i]);
const norm = (a) => Math.hypot(...a);
const unit = (a) => a.map((v) => v / norm(a));
// The camera's up and viewing direction (from the target to the camera) in world coordinates.
const cameraUp = (s) => s.camera.matrixWorld.slice(4, 7);
const fromTarget = (s) => unit(sub(s.camera.position, s.camera.target));

test('the up axis from the mesh, with a choice; view presets; double-click focuses and orbit turns about that point', async () => {
  const ctx = await openPage();
  try {
    const { page } = ctx;
    const yUp = await uploadWithSpectrum(ctx.server, 'hand_lowres.obj');
    const zUp = await uploadWithSpectrum(ctx.server, 'hand_z_up.obj', { bytes: zUpHand() });

    await page.goto(`${ctx.server.url}/#mesh=${yUp}`);
    let s = await waitForState(page, (s) => s.meshId === yUp && !s.busy, { what: 'the Y-up hand' });
    assert.equal(s.upAxis, '+y');
    assert.ok(cameraUp(s)[1] > 0.9, `Y up on the screen: ${cameraUp(s)}`);
    // The stats overlay (s): the counts and the last frame's time.
    assert.ok(await page.locator('#stats').isHidden());
    await page.keyboard.press('s');
    await page.mouse.move(10, 400); // any frame updates it
    await page.locator('#view-preset').selectOption('front');
    await page.waitForFunction(() => document.getElementById('stats').textContent !== '');
    assert.match(
      await page.locator('#stats').textContent(),
      /^810 vertices · 1,602 faces · frame \d+\.\d ms$/,
    );
    await screenshot(page, 'navigation-y-up');
    await page.keyboard.press('s');

    await page.locator('#stored-select').selectOption(zUp);
    s = await waitForState(page, (s) => s.meshId === zUp && !s.busy, { what: 'the Z-up hand' });
    assert.equal(s.upAxis, '+z', 'a mesh clearly tallest along Z stands on Z');
    assert.ok(cameraUp(s)[2] > 0.9, `Z up on the screen: ${cameraUp(s)}`);
    await screenshot(page, 'navigation-z-up');
    // The same picture as the Y-up file's: the hand stands in both.
    await page.locator('#up-axis').selectOption('+y');
    s = await waitForState(page, (s) => s.upAxis === '+y', { what: 'Y chosen' });
    assert.ok(cameraUp(s)[1] > 0.9, `Y up once chosen: ${cameraUp(s)}`);
    await page.locator('#up-axis').selectOption('auto');

    // Presets: top looks down the up axis, front along the front axis (Y for Z up).
    await page.locator('#view-preset').selectOption('top');
    s = await waitForState(page, (s) => fromTarget(s)[2] > 0.99, { what: 'the top view' });
    await page.locator('#view-preset').selectOption('front');
    s = await waitForState(page, (s) => Math.abs(fromTarget(s)[1]) > 0.99, {
      what: 'the front view',
    });
    assert.equal(await page.locator('#view-preset').inputValue(), '', 'the menu is ready again');
    await page.keyboard.press('7');
    s = await waitForState(page, (s) => fromTarget(s)[2] > 0.99, { what: 'the top view (7)' });
    await page.keyboard.press('1');
    const front = await waitForState(page, (s) => Math.abs(fromTarget(s)[1]) > 0.99, {
      what: 'the front view (1)',
    });

    // Double-click off centre on the surface: the point becomes the target, the camera closer.
    const box = await page.locator('#view').boundingBox();
    let at = null;
    for (const [dx, dy] of [
      [0.05, 0.1],
      [-0.05, 0.1],
      [0.05, -0.1],
      [0, 0.05],
    ]) {
      await page.mouse.dblclick(box.x + box.width * (0.5 + dx), box.y + box.height * (0.5 + dy));
      s = await page.evaluate(() => window.lapmesh.state());
      if (norm(sub(s.camera.target, front.camera.target)) > 1e-6) {
        at = s;
        break;
      }
    }
    assert.ok(at, 'a double-click on the surface moved the target');
    const nearest = Math.min(
      ...Array.from({ length: at.vertexCount }, (_, v) =>
        norm(sub(at.positions.slice(3 * v, 3 * v + 3), at.camera.target)),
      ),
    );
    const radius = norm(sub(front.camera.position, front.camera.target));
    assert.ok(nearest < 0.05 * radius, `the target is on the surface: ${nearest}`);
    const distance = norm(sub(at.camera.position, at.camera.target));
    assert.ok(Math.abs(distance / radius - 0.6) < 1e-6, `closer: ${distance} of ${radius}`);
    await screenshot(page, 'navigation-focused');

    // An orbit (left drag) turns about that point: the target stays, the distance too.
    await page.mouse.move(box.x + box.width * 0.7, box.y + box.height * 0.5);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.6, box.y + box.height * 0.45, { steps: 5 });
    await page.mouse.up();
    const orbited = await page.evaluate(() => window.lapmesh.state());
    assert.ok(norm(sub(orbited.camera.position, at.camera.position)) > 1e-3 * radius, 'it turned');
    assert.ok(norm(sub(orbited.camera.target, at.camera.target)) < 1e-9, 'about the point');
    closeRel(norm(sub(orbited.camera.position, orbited.camera.target)), distance, 'distance');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});

const closeRel = (a, b, what) =>
  assert.ok(Math.abs(a - b) <= 1e-4 * Math.abs(b), `${what}: ${a} vs ${b}`);
const assertSameVector = (a, b, what) =>
  a.forEach((v, i) =>
    assert.ok(Math.abs(v - b[i]) <= 1e-4 * norm(b) + 1e-9, `${what}: ${a} vs ${b}`),
  );

test('the link: a readable hash with the camera and up axis, Copy link, the earlier JSON links', async () => {
  const ctx = await openPage();
  try {
    const { page, browser } = ctx;
    await page.context().grantPermissions(['clipboard-read', 'clipboard-write']);
    const id = await uploadWithSpectrum(ctx.server, 'hand_z_up.obj', { bytes: zUpHand() });
    await page.goto(`${ctx.server.url}/#mesh=${id}&panel=filter`);
    await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === 16 && !s.busy, {
      what: 'the mesh and its spectrum',
    });
    await page.locator('#up-axis').selectOption('-x');
    await page.locator('#lowpass-slider').fill('6');
    await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 6, { what: 'low-pass 6' });
    const box = await page.locator('#view').boundingBox();
    await page.mouse.move(box.x + box.width * 0.6, box.y + box.height * 0.5);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.4, { steps: 5 });
    await page.mouse.up();
    await page.mouse.wheel(0, -200);
    await settled(page);
    await page.locator('#copy-link').click();
    await page.waitForFunction(() => document.getElementById('copy-link').textContent === 'Copied');
    const before = await page.evaluate(() => window.lapmesh.state());
    const link = await page.evaluate(() => navigator.clipboard.readText());
    assert.equal(link, page.url(), 'Copy link copies the page as it is');
    const hash = new URL(link).hash;
    assert.doesNotMatch(hash, /%7B|%22|%2C|%3B/i, `readable: ${hash}`);
    assert.match(hash, /step=lowpass;k=6(&|$)/);
    assert.match(hash, /up=-x/);
    assert.match(hash, /cam=[-\d.e,]+;[-\d.e,]+/);
    await screenshot(page, 'navigation-link-before');

    const other = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    other.setDefaultNavigationTimeout(120000);
    await other.goto(link);
    const after = await waitForState(
      other,
      (s) => s.meshId === id && !s.busy && s.appliedFilter?.k === 6,
      { what: 'the link restored' },
    );
    assert.equal(after.upAxis, '-x');
    assertSameVector(after.camera.position, before.camera.position, 'camera position');
    assertSameVector(after.camera.target, before.camera.target, 'camera target');
    assert.deepEqual(after.positions, before.positions, 'the same filtered shape');
    await screenshot(other, 'navigation-link-after');

    // A link of the earlier form: the filter as URL-encoded JSON.
    const old = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    old.setDefaultNavigationTimeout(120000);
    const json = encodeURIComponent(JSON.stringify({ type: 'lowpass', k: 5 }));
    await old.goto(`${ctx.server.url}/#mesh=${id}&L=cotan&panel=filter&filter=${json}`);
    const restored = await waitForState(
      old,
      (s) => s.meshId === id && !s.busy && s.appliedFilter?.k === 5,
      { what: 'the earlier link restored' },
    );
    assert.equal(restored.appliedFilter.type, 'lowpass');
    assert.match(old.url(), /step=lowpass;k=5/, 'rewritten in the readable form (a step)');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
