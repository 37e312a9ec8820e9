// The primary action in view and controls that explain themselves: without a spectrum a
// Compute button sits under the plot (no closed panel to find), panels open together, `?`
// covers the filters and the plot, every control has a tooltip, and only the fields of the
// chosen smoothing type or edit method are shown.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes } from '../server/harness.mjs';
import { openPage, waitForState, screenshot, assertNoProblems } from './browser.mjs';

// The ids of the inputs and selects shown inside `selector`.
const shownFields = (page, selector) =>
  page.evaluate(
    (selector) =>
      [...document.querySelectorAll(`${selector} input, ${selector} select`)]
        .filter((e) => e.checkVisibility())
        .map((e) => e.id),
    selector,
  );

test('controls: Compute in view, panels together, help, tooltips, only the fields that apply', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const answer = await fetch(`${server.url}/api/meshes?name=hand_lowres.obj`, {
      method: 'POST',
      body: meshBytes('hand_lowres.obj'),
      headers: { Connection: 'close' },
    });
    const id = (await answer.json()).id;
    await page.goto(`${server.url}/#mesh=${id}&panel=mesh`);
    await waitForState(page, (s) => s.meshId === id && !s.busy, { what: 'the mesh' });

    // Every input, button and select has a tooltip (the dialogs' too).
    const untitled = await page.evaluate(() =>
      [...document.querySelectorAll('input, button, select')]
        .filter((e) => !e.title.trim())
        .map((e) => e.id || e.outerHTML.slice(0, 60)),
    );
    assert.deepEqual(untitled, [], 'controls without a title');

    // No spectrum: the Compute under the plot is in view while the Spectrum panel is closed.
    assert.equal(await page.locator('#panel-spectrum').getAttribute('open'), null);
    const computeNow = page.locator('#compute-now');
    assert.ok(await computeNow.isVisible(), 'a Compute button in view');
    const box = await computeNow.boundingBox();
    assert.ok(box.y + box.height <= 800 && box.x + box.width <= 1280, 'inside the window');
    await screenshot(page, 'controls-no-spectrum');
    await computeNow.click();
    await waitForState(page, (s) => s.spectrum?.count === 50 && s.job === null, {
      what: 'the spectrum',
    });
    assert.ok(await computeNow.isHidden(), 'gone once there is a spectrum');
    assert.equal(
      await page.locator('#panel-spectrum').getAttribute('open'),
      '',
      'its progress shown',
    );
    assert.ok(await page.locator('#heat-slider').isEnabled());

    // Panels open together.
    await page.locator('#panel-filter summary').click();
    await page.locator('#panel-edit summary').click();
    for (const panel of ['mesh', 'spectrum', 'filter', 'edit'])
      assert.equal(await page.locator(`#panel-${panel}`).getAttribute('open'), '', panel);

    // Only the fields of the chosen type.
    const smoothing = {
      laplacian_explicit: ['smooth-lambda'],
      laplacian_implicit: ['smooth-t'],
      taubin: ['smooth-lambda', 'smooth-mu'],
    };
    for (const [type, own] of Object.entries(smoothing)) {
      await page.locator('#smooth-type').selectOption(type);
      const fields = await shownFields(page, '#panel-filter fieldset:last-of-type');
      assert.deepEqual(
        fields,
        ['smooth-type', 'smooth-weights', 'smooth-iterations', ...own],
        type,
      );
    }
    const edit = { laplacian: [], arap: ['arap-iterations'] };
    for (const [method, own] of Object.entries(edit)) {
      await page.locator('#edit-method').selectOption(method);
      const fields = (await shownFields(page, '#panel-edit')).filter(
        (f) => !f.startsWith('stretch'),
      );
      assert.deepEqual(fields, ['edit-method', ...own, 'roi-slider', 'region-slider'], method);
    }
    await screenshot(page, 'controls-panels-together');

    // `?` explains the filters and the plot.
    await page.keyboard.press('?');
    const help = await page.locator('#help-dialog').innerText();
    for (const words of [
      'low-pass',
      'band-reject',
      'heat kernel',
      'band gains',
      'The plot',
      'click a bar',
      'draws a coarser',
    ])
      assert.ok(help.includes(words), `the help says "${words}"`);
    await screenshot(page, 'controls-help');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
