// The compact answer path (services.js's `answers`, docs/http-api.md's "encoding"), as a mesh of
// 250k vertices or more takes it, forced on a small mesh: the page asks for "quantized" answers,
// shows positions within half a quantisation step of the float32 answer (normals of those), and
// the server holds the float32 result, so the next step on it names the same base as a float32
// page would.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { waitForState, screenshot, assertNoProblems, openSpotWithSpectrum } from './browser.mjs';

let ctx, id;
before(async () => {
  ({ ctx, id } = await openSpotWithSpectrum({ k: 16 }));
  await ctx.page.evaluate(() => (window.lapmesh.answers.compactFrom = 0));
});
after(async () => {
  await ctx?.close();
});

// The float32 answer and X-Result-Id of a filter request, from the API.
async function floatAnswer(body) {
  const answer = await fetch(`${ctx.server.url}/api/meshes/${id}/filter`, {
    method: 'POST',
    body: JSON.stringify(body),
    headers: { Connection: 'close', Accept: 'application/octet-stream' },
  });
  assert.equal(answer.status, 200, await answer.clone().text());
  return {
    positions: new Float32Array(await answer.arrayBuffer()),
    result: answer.headers.get('x-result-id'),
  };
}

// The largest difference of `shown` from `exact`, in quantisation steps of each axis (extent /
// 65535 of `exact`'s box).
function stepsOff(shown, exact) {
  assert.equal(shown.length, exact.length);
  const step = [0, 1, 2].map((c) => {
    let lo = Infinity,
      hi = -Infinity;
    for (let j = c; j < exact.length; j += 3) {
      lo = Math.min(lo, exact[j]);
      hi = Math.max(hi, exact[j]);
    }
    return (hi - lo) / 65535;
  });
  let worst = 0;
  for (let j = 0; j < exact.length; ++j)
    worst = Math.max(worst, Math.abs(shown[j] - exact[j]) / step[j % 3]);
  return worst;
}

test('a low-pass through the compact path shows the float answer within half a step', async () => {
  const { page } = ctx;
  const bodies = [];
  page.on('request', (r) => {
    if (r.url().endsWith('/filter')) bodies.push(JSON.parse(r.postData()));
  });
  await page.locator('#lowpass-slider').fill('5');
  let s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.k === 5, {
    what: 'low-pass 5',
  });
  assert.equal(bodies.at(-1).encoding, 'quantized', JSON.stringify(bodies));
  const exact = await floatAnswer({ type: 'lowpass', k: 5, keep: true });
  const off = stepsOff(s.positions, exact.positions);
  // Half a step, and float32's rounding of the decoded value (far below a step here).
  assert.ok(off <= 0.5 + 1e-3, `within half a step: ${off} steps`);
  assert.ok(off > 0, 'quantised');
  // Normals of the positions shown, and the server's held result the float32 one.
  assert.equal(await page.evaluate(() => window.lapmesh.normalsDeviation()), 0);
  assert.equal(s.steps.at(-1).resultId, exact.result);
  await screenshot(page, 'compact-lowpass-5');

  // A band-reject on it: asked on the held base, so the float32 chain's answer, quantised.
  bodies.length = 0;
  await page.locator('#reject-text').fill('3');
  await page.locator('#reject-apply').click();
  s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.type === 'bandreject', {
    what: 'band-reject 3',
  });
  assert.equal(bodies.at(-1).base, exact.result);
  const chained = await floatAnswer({ type: 'bandreject', frequencies: [3], base: exact.result });
  assert.ok(stepsOff(s.positions, chained.positions) <= 0.5 + 1e-3);
  assertNoProblems(ctx.problems);
});
