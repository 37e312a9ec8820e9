// The Edit panel's ROI radius means the same on every mesh (a fraction of the mesh's radius as
// opened, shown with its unit), whatever filters or a view reset did since; anchors outside the
// ROI are explained; the φ_i colours hidden by the ROI's tint are said to be. The ROI and handle
// region sliders show the radii of the step shown (its current handle's).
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
  state,
  allComputed,
  holdRequests,
  until,
  closeTo,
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

test("the ROI and region sliders show the step shown's radii: select, another handle, undo, the link", async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const { id } = await (
      await apiOf(server)('/api/meshes?name=spot_low_resolution.obj', {
        method: 'POST',
        body: meshBytes('spot_low_resolution.obj'),
      })
    ).json();
    await page.goto(`${server.url}/#mesh=${id}&panel=edit`);
    await waitForState(page, (s) => s.meshId === id && !s.busy, { what: 'the mesh' });
    const sliders = async (p = page) => [
      await p.locator('#roi-slider').inputValue(),
      await p.locator('#region-slider').inputValue(),
    ];
    const expectSliders = async (roi, region, what, p = page) => {
      assert.deepEqual(await sliders(p), [roi, region], what);
      const percent = (x) => `${Math.round(Number(x) * 100)} % `;
      assert.ok((await p.locator('#roi-value').textContent()).startsWith(percent(roi)), what);
      assert.ok((await p.locator('#region-value').textContent()).startsWith(percent(region)), what);
    };
    const setSliders = async (roi, region) => {
      await page.locator('#roi-slider').fill(roi);
      await page.locator('#region-slider').fill(region);
    };
    // The page's vertices front to back, where they are on the page.
    const front = (s) =>
      [...Array(s.vertexCount).keys()]
        .map((v) => ({ v, p: project(s.camera, s.positions.slice(3 * v, 3 * v + 3)) }))
        .sort((a, b) => a.p.depth - b.p.depth);
    const pick = async ({ v, p }) => {
      await page.mouse.click(p.x, p.y);
      return waitForState(page, (s) => s.handle === v && s.roiCount > 0 && !s.busy, {
        what: `handle ${v}`,
      });
    };
    const drag = async ({ p }, [dx, dy]) => {
      await page.mouse.move(p.x, p.y);
      await page.mouse.down();
      await page.mouse.move(p.x + dx, p.y + dy, { steps: 4 });
      await page.mouse.up();
    };
    const select = async (row) => {
      await page.locator('#step-list > li').nth(row).locator('.step-select').click();
      return waitForState(page, (s) => s.shownStep === row && !s.busy, { what: `step ${row}` });
    };

    // Step 1: handle A (ROI 30 %, region 3 %), then B with 20 % and 10 %, dragged away from A.
    await setSliders('0.3', '0.03');
    const order = front(await state(page));
    const [a] = order;
    const b = order.find((o) => {
      const d = Math.hypot(o.p.x - a.p.x, o.p.y - a.p.y);
      return d > 40 && d < 80;
    });
    await pick(a);
    await pick(b);
    await setSliders('0.2', '0.1');
    let s = await waitForState(page, (s) => !s.busy && s.roiRadii.length === 2, { what: 'B' });
    const radius = s.roiRadii[0] / 0.3; // the mesh's
    closeTo(s.roiRadii[1], 0.2 * radius, 1e-9 * radius, "B's ROI");
    const away = [b.p.x - a.p.x, b.p.y - a.p.y].map(
      (d) => (40 * d) / Math.hypot(b.p.x - a.p.x, b.p.y - a.p.y),
    );
    await drag(b, away);
    await waitForState(page, (s) => s.steps.length === 2 && allComputed(s), { what: 'step 1' });

    // Step 2 on it: handle C with 50 % and 8 %. While its step is on its way the ROI slider moves
    // to 60 %: it stays, and is C's ROI (the tint's, the next drag's).
    await page.locator('#clear-edit').click();
    await setSliders('0.5', '0.08');
    const [c] = front(await state(page));
    await pick(c);
    // The step's request (the drag's frames keep nothing).
    const held = await holdRequests(page, '**/edit', (request) =>
      /"keep":true/.test(request.postData() ?? ''),
    );
    await drag(c, [0, -40]);
    await until(() => held.held === 1, 'the step requested');
    await page.locator('#roi-slider').fill('0.6');
    held.release();
    s = await waitForState(page, (s) => s.steps.length === 3 && allComputed(s), { what: 'step 2' });
    await page.unroute('**/edit');
    await expectSliders('0.6', '0.08', 'moved while the step was on its way');
    closeTo(s.roiRadii[0], 0.6 * radius, 1e-9 * radius, "C's ROI after the step");

    // Undo shows step 1, its current handle B's radii; redo step 2's own (C's 50 %).
    await page.locator('#undo').click();
    await waitForState(page, (s) => s.steps.length === 2 && s.shownStep === 1 && !s.busy, {
      what: 'undo',
    });
    await expectSliders('0.2', '0.1', 'undo');
    await page.locator('#redo').click();
    await waitForState(page, (s) => s.steps.length === 3 && s.shownStep === 2 && !s.busy, {
      what: 'redo',
    });
    await expectSliders('0.5', '0.08', 'redo');

    // Smoothing on step 2: step 3 shows the handles of the edit below it, C's.
    await page.locator('#panel-filter summary').click();
    await page.locator('#smooth-apply').click();
    await waitForState(page, (s) => s.steps.length === 4 && allComputed(s), { what: 'smoothing' });
    await page.locator('#panel-filter summary').click();
    await select(1);
    await expectSliders('0.2', '0.1', 'step 1 selected');
    await page.locator('#roi-slider').scrollIntoViewIfNeeded();
    await page.waitForTimeout(100);
    await screenshot(page, 'edit-sliders-step-shown');
    await select(3);
    await expectSliders('0.5', '0.08', 'the smoothing on step 2 selected');

    // Step 1's other handle picked: A's radii. The original has no handle: they stay.
    s = await select(1);
    await pick(front(s).find((o) => o.v === a.v));
    await expectSliders('0.3', '0.03', 'handle A picked');
    await select(0);
    await expectSliders('0.3', '0.03', 'the original');

    // The link with step 1 shown, opened anew: B's radii (not the sliders' defaults); a move of
    // the slider is B's ROI.
    await select(1);
    await settled(page);
    const link = page.url();
    await page.goto('about:blank');
    await page.goto(link);
    s = await waitForState(page, (s) => s.shownStep === 1 && allComputed(s) && s.roiCount > 0, {
      what: 'the link restored',
    });
    await expectSliders('0.2', '0.1', 'the link');
    await page.locator('#roi-slider').fill('0.4');
    s = await waitForState(page, (s) => Math.abs(s.roiRadii[1] - 0.4 * radius) < 1e-6 * radius, {
      what: "B's ROI moved",
    });
    closeTo(s.roiRadii[0], 0.3 * radius, 1e-6 * radius, "A's ROI");
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
