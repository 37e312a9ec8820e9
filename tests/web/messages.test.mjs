// Plain language: the controls that need a spectrum are disabled until it exists, with the
// reason in their tooltip; a failed job shows as failed (red, what to try); a filter needing more
// pairs than the spectrum has says how many; and what the page says (text, tooltips, the banner)
// names no API route, no NaN and no prefix twice.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { meshBytes } from '../server/harness.mjs';
import {
  openPage,
  waitForState,
  screenshot,
  assertNoProblems,
  separateTriangles,
} from './browser.mjs';

// Everything the page shows a person: the visible text and every control's tooltip.
const said = (page) =>
  page.evaluate(() =>
    [
      document.body.innerText,
      ...[...document.querySelectorAll('[title]')].map((e) => e.title),
    ].join('\n'),
  );
function assertPlain(text, where) {
  assert.doesNotMatch(text, /\/api\//, `${where}: an API route`);
  assert.doesNotMatch(text, /NaN/, `${where}: NaN`);
  assert.doesNotMatch(text, /\b([\w ]+): \1:/, `${where}: a prefix twice`);
  assert.doesNotMatch(text, /100 % failed/, `${where}: a full bar that failed`);
}

test('messages: disabled with a reason, a failed job in red, no API routes or NaN', async () => {
  const ctx = await openPage();
  try {
    const { page, server } = ctx;
    const upload = async (name, body) =>
      (
        await (
          await fetch(`${server.url}/api/meshes?name=${name}`, {
            method: 'POST',
            body,
            headers: { Connection: 'close' },
          })
        ).json()
      ).id;
    const tris = await upload('triangles.obj', separateTriangles());
    const hand = await upload('hand_lowres.obj', meshBytes('hand_lowres.obj'));

    // A link with a heat filter on a mesh without a spectrum: the server answers 409.
    const heat = encodeURIComponent(JSON.stringify({ type: 'heat', t: 0.001 }));
    await page.goto(`${server.url}/#mesh=${tris}&panel=filter&filter=${heat}`);
    await waitForState(page, (s) => s.meshId === tris && !s.busy && s.banner, {
      what: 'the heat filter refused',
    });
    const banner = await page.locator('#banner-text').textContent();
    assert.match(banner, /Compute/, `the banner names the next step: ${banner}`);
    for (const id of ['heat-slider', 'lowpass-slider', 'reject-text', 'reject-apply']) {
      const control = page.locator(`#${id}`);
      assert.ok(await control.isDisabled(), `${id} disabled without a spectrum`);
      assert.match(await control.getAttribute('title'), /compute the spectrum first/, id);
    }
    await page.locator('#panel-eigen summary').click();
    assert.ok(await page.locator('#eig-slider').isDisabled());
    assertPlain(await said(page), 'no spectrum');
    await screenshot(page, 'messages-no-spectrum');

    // A job that fails (the cotangent Laplacian of triangles one of which is flat, k = 5).
    await page.locator('#panel-spectrum summary').click();
    await page.locator('#k').fill('5');
    await page.locator('#compute').click();
    await waitForState(page, (s) => s.job === null && s.banner?.includes('failed'), {
      what: 'the failed job',
    });
    const jobText = page.locator('#job-text');
    assert.match(await jobText.textContent(), /^failed: .+ — try /);
    const color = await jobText.evaluate((e) => getComputedStyle(e).color);
    const [r, g, b] = color.match(/\d+/g).map(Number);
    assert.ok(r > 150 && g < 80 && b < 80, `the failure is red: ${color}`);
    assert.ok(await page.locator('#job-progress').isHidden(), 'no progress bar for a failed job');
    assertPlain(await said(page), 'failed job');
    await screenshot(page, 'messages-failed-job');

    // Band-reject indices that are not frequencies.
    await page.locator('#stored-select').selectOption(hand);
    await waitForState(page, (s) => s.meshId === hand && !s.busy, { what: 'the hand' });
    await page.locator('#k').fill('12');
    await page.locator('#compute').click();
    await waitForState(page, (s) => s.spectrum?.count === 12 && s.job === null, {
      what: 'the spectrum',
    });
    // The Filters panel is still open from the link (panels open together).
    assert.ok(await page.locator('#heat-slider').isEnabled(), 'the heat slider with a spectrum');
    await page.locator('#reject-text').fill('a, 99, 3');
    await page.locator('#reject-apply').click();
    await waitForState(page, (s) => s.banner?.includes('Band-reject'), { what: 'the refusal' });
    const refusal = await page.locator('#banner-text').textContent();
    assert.match(refusal, /“a”, “99”/);
    assert.match(refusal, /0 to 11/);
    assertPlain(await said(page), 'bad indices');
    await screenshot(page, 'messages-bad-indices');

    // A link's low-pass that needs more pairs than the spectrum has: what to do, not "Compute".
    await page.locator('#banner-close').click();
    await page.goto(`${server.url}/#mesh=${hand}&panel=filter&filter=lowpass;k=30`);
    await waitForState(page, (s) => s.banner?.includes('eigenpairs'), { what: 'the refusal' });
    const tooFew = await page.locator('#banner-text').textContent();
    assert.match(tooFew, /needs 30 eigenpairs and the spectrum has 12 — set k to 30 or more/);
    assertPlain(await said(page), 'too few pairs');
    await screenshot(page, 'messages-too-few-pairs');
    assertNoProblems(ctx.problems);
  } finally {
    await ctx.close();
  }
});
