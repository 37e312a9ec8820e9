// Narrow windows (a tablet at 700 px, a phone at 390 px) and a desktop one: the view, its
// toolbar, the colour bar, the plot and the panels do not overlap; every toolbar control and
// panel header is on top where it is drawn (a click reaches it); nothing runs off to the side.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  openPage,
  waitForState,
  screenshot,
  assertNoProblems,
  uploadWithSpectrum,
} from './browser.mjs';

// Boxes of the elements shown, page coordinates (scroll included).
const boxes = (page, selector) =>
  page.evaluate((selector) => {
    return [...document.querySelectorAll(selector)]
      .filter((el) => el.offsetParent !== null || el.tagName === 'BODY')
      .map((el) => {
        const r = el.getBoundingClientRect();
        return {
          what: el.id || `${el.parentElement.id} ${el.tagName.toLowerCase()}`,
          left: r.left + scrollX,
          top: r.top + scrollY,
          right: r.right + scrollX,
          bottom: r.bottom + scrollY,
        };
      });
  }, selector);
const overlap = (a, b) =>
  Math.min(a.right, b.right) - Math.max(a.left, b.left) > 0.5 &&
  Math.min(a.bottom, b.bottom) - Math.max(a.top, b.top) > 0.5;

// Whether the element itself (or something inside it) is what a click at its centre reaches,
// once scrolled into view.
const onTop = (page, selector) =>
  page.evaluate((selector) => {
    return [...document.querySelectorAll(selector)]
      .filter((el) => el.offsetParent !== null)
      .map((el) => {
        el.scrollIntoView({ block: 'center', inline: 'center' });
        const r = el.getBoundingClientRect();
        const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
        const label = el.closest('label');
        const ok = hit && (el.contains(hit) || (label && label.contains(hit)));
        return { what: el.id || el.textContent.trim(), ok, hit: hit?.id || hit?.tagName };
      });
  }, selector);

// (At 1280 px the panels are beside the view and its toolbar over its bottom, under the colour
// bar however many lines the toolbar takes.)
for (const [width, height] of [
  [390, 844],
  [700, 800],
  [1280, 800],
]) {
  const narrow = width <= 800;
  test(`layout at ${width} × ${height}: the view and every control usable, nothing overlapping`, async () => {
    const ctx = await openPage({ viewport: { width, height } });
    try {
      const { page, server } = ctx;
      const id = await uploadWithSpectrum(server, 'spot_low_resolution.obj');
      await page.goto(`${server.url}/#mesh=${id}&panel=filter&eig=3`);
      await waitForState(page, (s) => s.meshId === id && s.colorbar !== null && !s.busy, {
        what: 'φ_3 shown',
      });
      await page.evaluate(() => scrollTo(0, 0));
      await screenshot(page, `layout-${width}`);

      // The view: the full width, most of a screen's height.
      const [view] = await boxes(page, '#view');
      assert.ok(
        view.right - view.left >= (narrow ? width - 2 : 0.6 * width),
        `the view's width: ${JSON.stringify(view)}`,
      );
      assert.ok(
        view.bottom - view.top >= 0.4 * height,
        `the view's height: ${JSON.stringify(view)}`,
      );
      assert.equal(
        await page.evaluate(() => document.documentElement.scrollWidth),
        width,
        'nothing wider than the window',
      );

      // No two of these overlap.
      const parts = await boxes(
        page,
        'header, #view-toolbar, #colorbar, #plot-box, #panels > details > summary, #panel-filter fieldset',
      );
      const clashes = [];
      for (let a = 0; a < parts.length; ++a)
        for (let b = a + 1; b < parts.length; ++b)
          if (overlap(parts[a], parts[b])) clashes.push(`${parts[a].what} / ${parts[b].what}`);
      assert.deepEqual(clashes, [], 'overlapping elements');
      // The toolbar and the colour bar are over the canvas only where the canvas is not needed:
      // the toolbar not at all, the colour bar inside the view.
      const [toolbar] = await boxes(page, '#view-toolbar');
      if (narrow) assert.ok(!overlap(toolbar, view), 'the toolbar under the view, not over it');

      // A click reaches every control of the toolbar, every panel header, the open panel's
      // controls and the plot.
      const blocked = (
        await onTop(
          page,
          '#view-toolbar button, #view-toolbar select, #view-toolbar input, #panels summary, #panel-filter input, #panel-filter select, #panel-filter button, #plot, #plot-mode, header button, header select',
        )
      ).filter((r) => !r.ok);
      assert.deepEqual(blocked, [], 'controls a click does not reach');
      await page.evaluate(() => scrollTo(0, document.body.scrollHeight));
      await screenshot(page, `layout-${width}-scrolled`);
      assertNoProblems(ctx.problems);
    } finally {
      await ctx.close();
    }
  });
}
