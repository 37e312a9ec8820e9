// The page's features the other browser tests leave out, each checked against the REST API's
// own answer for the same request: the Sample menu, colouring and low-pass on a partial spectrum,
// drag-and-drop (on the view or beside it), upload progress, the weld of an upload ("Join
// vertices"), the report's warnings; the heat-kernel, band-gain, typed band-reject and
// explicit/implicit smoothing filters; the log line; the PNG/GLB/OBJ downloads;
// the Original toggle, Reset view and the eigenvector number field.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { meshBytes, sourceDir, waitForJob } from '../server/harness.mjs';
import {
  openPage,
  state,
  waitForState,
  screenshot,
  uploadThroughInput,
  assertNoProblems,
  closeTo,
  postFloat32,
  assertSamePositions,
  download,
  separateTriangles,
  holdRequests,
  until,
} from './browser.mjs';

const K = 30;
let ctx, id, originalPositions;
const api = (route, init = {}) =>
  fetch(ctx.server.url + route, {
    ...init,
    headers: { Connection: 'close', ...(init.headers ?? {}) },
  });
const json = async (route, init) => {
  const answer = await api(route, init);
  assert.ok(answer.ok, `${route}: ${answer.status}`);
  return answer.json();
};
const upload = (name, bytes) =>
  json(`/api/meshes?name=${encodeURIComponent(name)}`, { method: 'POST', body: bytes });

const apiFilter = (body) => postFloat32(ctx.server, `/api/meshes/${id}/filter`, body);

const minMax = (values) =>
  values.reduce(([lo, hi], v) => [Math.min(lo, v), Math.max(hi, v)], [Infinity, -Infinity]);
const phi = async (mesh, i) =>
  minMax((await json(`/api/meshes/${mesh}/spectra/cotan/eigenvectors/${i}`)).values);

// The report fields the page's table shows as counts.
const COUNTS = {
  vertices: 'vertices',
  faces: 'faces',
  components: 'components',
  boundary_loops: 'boundary loops',
  non_manifold_edges: 'non-manifold edges',
  non_manifold_vertices: 'non-manifold vertices',
  negative_cotan_weights: 'negative cotan weights',
  welded_vertices: 'welded vertices',
};
async function assertReport(page, s, report) {
  for (const field of Object.keys(COUNTS)) assert.equal(s.report[field], report[field], field);
  assert.deepEqual(s.report.warnings, report.warnings);
  assert.equal(s.vertexCount, report.vertices);
  // The table shows the same numbers.
  for (const [field, label] of Object.entries(COUNTS)) {
    assert.equal(
      await page.locator(`#report td[data-field="${label}"]`).textContent(),
      report[field].toLocaleString('en'),
      label,
    );
  }
}

before(async () => {
  ctx = await openPage();
  id = (await upload('spot_low_resolution.obj', meshBytes('spot_low_resolution.obj'))).id;
  const job = await json(`/api/meshes/${id}/spectra`, {
    method: 'POST',
    body: JSON.stringify({ laplacian: 'cotan', k: K }),
    headers: { 'Content-Type': 'application/json' },
  });
  if (job.job) await waitForJob((route) => api(route), job.job.url);
});
after(async () => {
  await ctx?.close();
});

// ---------------------------------------------------------------------------------------------
// Loading

test("Sample menu: the page uploads the sample's bytes and shows the API's report", async () => {
  const { page } = ctx;
  await page.locator('#sample-select').selectOption('spot.obj');
  const s = await waitForState(
    page,
    (s) => s.meshId !== null && s.report?.name === 'spot.obj' && !s.busy,
    { what: 'the sample' },
  );
  // The same bytes uploaded by the test name the same mesh (ids are content digests).
  const report = await upload(
    'spot.obj',
    fs.readFileSync(path.join(sourceDir, 'data', 'spot.obj')),
  );
  assert.equal(s.meshId, report.id);
  assert.ok(report.vertices > 10000);
  await assertReport(page, s, report);
});

test("a partial spectrum: colouring and low-pass with the pairs locked so far equal the API's answers", async () => {
  const { page } = ctx;
  // nefertiti (50k vertices) with k = 500 stays partial for many seconds on a quiet machine,
  // while the checks below take a few (spot with k = 300 ended too soon on a quiet 2-core CI).
  const file = path.join(sourceDir, 'tests', 'data', 'meshes', 'nefertiti.obj');
  await uploadThroughInput(page, file);
  const opened = await waitForState(
    page,
    (s) => s.meshId !== null && s.report?.name === 'nefertiti.obj' && !s.busy,
    { what: 'nefertiti', timeoutMs: 60000 },
  );
  const mesh = opened.meshId;
  const K_PARTIAL = 500; // the test server's --max-k
  await page.locator('#panel-spectrum summary').click();
  await page.locator('#k').fill(String(K_PARTIAL));
  await page.locator('#compute').click();
  const partial = await waitForState(
    page,
    (s) => s.job !== null && s.spectrum?.complete === false && s.spectrum.count > 1,
    { what: 'a partial spectrum', timeoutMs: 120000 },
  );
  const count = partial.spectrum.count;
  assert.ok(count < K_PARTIAL);
  const jobRunning = async () => (await json(`/api/jobs/${partial.job.id}`)).state === 'running';
  // A slider's range is the pairs available (more may lock between two reads).
  const assertRange = async (selector, offset) => {
    const max = Number(await page.locator(selector).getAttribute('max'));
    const now = (await state(page)).spectrum.count;
    assert.ok(
      max >= count + offset && max <= now + offset,
      `${selector} max ${max}: ${count} to ${now} pairs`,
    );
  };

  // The eigenvector slider reaches the last pair available.
  await page.locator('#panel-eigen summary').click();
  await assertRange('#eig-slider', -1);
  await page.locator('#eig-on').check();
  const i = count - 1;
  await page.locator('#eig-slider').fill(String(i));
  // The job keeps the page busy: wait for φ_i's answer itself (until then the colour bar may
  // still show φ_0's, from the check box).
  await page.waitForFunction((i) => window.lapmesh.light().eigApplied === i, i, { timeout: 60000 });
  let s = await state(page);
  assert.equal(s.eig.i, i);
  assert.ok(
    await jobRunning(),
    'the job is still running (else this machine is too fast for the test: raise k)',
  );
  const [min, max] = await phi(mesh, i);
  closeTo(s.colorbar.min, min, 1e-6 * Math.abs(min), `colour bar min of φ_${i}`);
  closeTo(s.colorbar.max, max, 1e-6 * Math.abs(max), `colour bar max of φ_${i}`);

  // The low-pass slider keeps all the pairs available.
  await page.locator('#panel-filter summary').click();
  await assertRange('#lowpass-slider', 0);
  await page.locator('#lowpass-slider').fill(String(count));
  s = await waitForState(
    page,
    (s) => s.appliedFilter?.type === 'lowpass' && s.appliedFilter.k === count,
    { what: `low-pass ${count}` },
  );
  assert.ok(
    await jobRunning(),
    'the job is still running (else this machine is too fast for the test: raise k)',
  );
  assertSamePositions(
    s.positions,
    await postFloat32(ctx.server, `/api/meshes/${mesh}/filter`, { type: 'lowpass', k: count }),
    `low-pass ${count} of a partial spectrum`,
  );
  await api(`/api/jobs/${partial.job.id}`, { method: 'DELETE' });
  await waitForState(page, (s) => s.job === null, { what: 'the job to end' });
  assertNoProblems(ctx.problems);
});

// A DataTransfer in the page holding the file `name` with `bytes`, as a drag from the desktop.
const fileTransfer = (page, name, bytes) =>
  page.evaluateHandle(
    ({ base64, name }) => {
      const transfer = new DataTransfer();
      transfer.items.add(new File([Uint8Array.from(atob(base64), (c) => c.charCodeAt(0))], name));
      return transfer;
    },
    { base64: bytes.toString('base64'), name },
  );

test('drag-and-drop: a file dropped on the view is uploaded and opened', async () => {
  const { page } = ctx;
  const bytes = meshBytes('hand_lowres.obj');
  const dataTransfer = await fileTransfer(page, 'hand_lowres.obj', bytes);
  await page.dispatchEvent('#viewport', 'dragover', { dataTransfer });
  assert.equal(await page.locator('#viewport').getAttribute('class'), 'drop');
  await page.dispatchEvent('#viewport', 'drop', { dataTransfer });
  const s = await waitForState(page, (s) => s.report?.name === 'hand_lowres.obj' && !s.busy, {
    what: 'the dropped mesh',
  });
  const report = await upload('hand_lowres.obj', bytes);
  assert.equal(s.meshId, report.id);
  await assertReport(page, s, report);
  assert.equal(await page.locator('#viewport').getAttribute('class'), '');
});

test('drag-and-drop: a file dropped beside the view opens too, never replacing the page', async () => {
  const { page } = ctx;
  const bytes = Buffer.from(separateTriangles(20, { flatLast: false }));
  const dataTransfer = await fileTransfer(page, 'triangles.obj', bytes);
  // Dropped on the panels: the page takes the drop (the browser's own would open the file in
  // place of the page) and opens the mesh.
  const taken = await page.evaluate((transfer) => {
    const panels = document.getElementById('panels');
    const over = new DragEvent('dragover', {
      dataTransfer: transfer,
      bubbles: true,
      cancelable: true,
    });
    const drop = new DragEvent('drop', { dataTransfer: transfer, bubbles: true, cancelable: true });
    return { over: !panels.dispatchEvent(over), drop: !panels.dispatchEvent(drop) };
  }, dataTransfer);
  assert.deepEqual(taken, { over: true, drop: true }, 'the page takes the dragover and the drop');
  const s = await waitForState(page, (s) => s.report?.name === 'triangles.obj' && !s.busy, {
    what: 'the mesh dropped on the panels',
    timeoutMs: 30000,
  });
  assert.equal(s.meshId, (await upload('triangles.obj', bytes)).id);
  assert.equal(await page.locator('#viewport').getAttribute('class'), '');
});

// Throttles the page's uploads to `bytesPerSecond` (Chromium's network emulation); answers the
// function that lifts the throttle.
async function throttleUploads(page, bytesPerSecond) {
  const cdp = await page.context().newCDPSession(page);
  await cdp.send('Network.enable');
  const emulate = (uploadThroughput) =>
    cdp.send('Network.emulateNetworkConditions', {
      offline: false,
      latency: 0,
      downloadThroughput: -1,
      uploadThroughput,
    });
  await emulate(bytesPerSecond);
  return async () => {
    await emulate(-1);
    await cdp.detach();
  };
}

test('upload progress: the bar rises to 100 % while a large file goes up', async () => {
  const { page } = ctx;
  // Every value the bar takes (the page sets the reflected `value` attribute) and its visibility,
  // from the mutation records' old values: exact whenever the observer's callbacks run.
  await page.evaluate(() => {
    const bar = document.getElementById('upload-progress');
    window.progressStart = { value: bar.getAttribute('value'), hidden: bar.getAttribute('hidden') };
    window.progressRecords = [];
    window.progressObserver = new MutationObserver((records) => {
      for (const r of records)
        window.progressRecords.push({ name: r.attributeName, old: r.oldValue });
    });
    window.progressObserver.observe(bar, {
      attributes: true,
      attributeOldValue: true,
      attributeFilter: ['value', 'hidden'],
    });
  });
  // Throttled uploads, so the upload's progress events come during the upload, not all at its end.
  const unthrottle = await throttleUploads(page, 3e6);
  const file = path.join(process.env.LAPMESH_TEST_DATA_DIR, 'meshes', 'stanford-bunny.obj');
  await uploadThroughInput(page, file);
  const s = await waitForState(page, (s) => s.report?.name === 'stanford-bunny.obj' && !s.busy, {
    what: 'the bunny',
  });
  await unthrottle();
  // The bar's state after each change: a record's new value is the next record's old value of
  // the same attribute, or the attribute as it is now.
  const seen = await page.evaluate(() => {
    const bar = document.getElementById('upload-progress');
    const records = [
      ...window.progressRecords,
      ...window.progressObserver
        .takeRecords()
        .map((r) => ({ name: r.attributeName, old: r.oldValue })),
    ];
    window.progressObserver.disconnect();
    const now = { value: bar.getAttribute('value'), hidden: bar.getAttribute('hidden') };
    const attributes = { ...window.progressStart };
    return records.map((r, i) => {
      const next = records.slice(i + 1).find((q) => q.name === r.name);
      attributes[r.name] = next ? next.old : now[r.name];
      return { value: Number(attributes.value), hidden: attributes.hidden !== null };
    });
  });
  const log = (await page.evaluate(() => window.lapmesh.state().log)).filter(
    (e) => e.method === 'POST',
  );
  const values = seen.filter((e) => !e.hidden).map((e) => e.value);
  assert.ok(
    values.some((v) => v > 0 && v < 1),
    `a value between 0 and 1: ${JSON.stringify(values)}; the uploads: ${JSON.stringify(log.slice(0, 2))}`,
  );
  assert.equal(Math.max(...values), 1);
  for (let j = 1; j < values.length; ++j)
    assert.ok(
      values[j] >= values[j - 1] || values[j] === 0,
      `never goes back: ${JSON.stringify(values)}`,
    );
  assert.equal(seen.at(-1).hidden, true, 'hidden once the mesh is open');
  assert.equal(seen.findLast((e) => !e.hidden).value, 1, 'at 100 % when it was last shown');
  const report = await json(`/api/meshes/${s.meshId}`);
  assert.equal(report.name, 'stanford-bunny.obj');
  await assertReport(page, s, report);
});

test("upload progress: an earlier upload's end neither hides nor moves a later upload's bar", async () => {
  const { page } = ctx;
  const meshes = path.join(process.env.LAPMESH_TEST_DATA_DIR, 'meshes');
  // The first upload's request is held until the second is well under way, then goes on: its
  // mesh opens while the second still goes up (throttled), as when a user drops two files.
  const first = await holdRequests(page, '**/api/meshes?name=spot_low_resolution.obj*');
  const unthrottle = await throttleUploads(page, 4e5);
  const bar = async () =>
    page.evaluate(() => {
      const el = document.getElementById('upload-progress');
      return { value: el.value, hidden: el.hidden };
    });
  try {
    await uploadThroughInput(page, path.join(meshes, 'spot_low_resolution.obj'));
    await until(() => first.held === 1, 'the first upload held');
    await uploadThroughInput(page, path.join(meshes, 'stanford-bunny.obj'));
    for (let b = await bar(); b.value < 0.1; b = await bar())
      await new Promise((r) => setTimeout(r, 20));
    first.release();
    await waitForState(page, (s) => s.report?.name === 'spot_low_resolution.obj', {
      what: 'the first mesh opened',
    });
    // The first upload's end (its open done) has run: the bar is the second's, still shown.
    await new Promise((r) => setTimeout(r, 300));
    const during = await bar();
    const s = await waitForState(page, (s) => s.report?.name === 'stanford-bunny.obj' && !s.busy, {
      what: 'the second mesh',
    });
    assert.ok(s.report.name === 'stanford-bunny.obj');
    assert.equal(during.hidden, false, 'shown while the second upload goes on');
    assert.ok(during.value >= 0.1, `the second upload's fraction: ${during.value}`);
    assert.equal((await bar()).hidden, true, 'hidden once the second mesh is open');
  } finally {
    await page.unroute('**/api/meshes?name=spot_low_resolution.obj*');
    await unthrottle();
  }
});

test("Join vertices: an upload welded exactly, not at all or within a tolerance has the API's counts", async () => {
  const { page } = ctx;
  if ((await page.locator('#panel-mesh').getAttribute('open')) === null)
    await page.locator('#panel-mesh summary').click();
  // Each choice, then an upload through the file input; the same bytes and weld through the API
  // name the same mesh (the weld is part of the id) with the same report.
  const through = async (weld, name, buffer) => {
    // The API first: the page's upload of the same bytes and weld must name this mesh.
    const report = await json(`/api/meshes?name=${name}&weld=${weld}`, {
      method: 'POST',
      body: buffer,
    });
    if (typeof weld === 'string') await page.locator('#weld').selectOption(weld);
    else {
      await page.locator('#weld').selectOption('tolerance');
      await page.locator('#weld-tolerance').fill(String(weld));
    }
    await page.locator('#file-input').setInputFiles({ name, mimeType: 'text/plain', buffer });
    // Opened once the view holds it too (the report is shown before its GLB has loaded).
    const s = await waitForState(
      page,
      (s) => s.meshId === report.id && s.vertexCount === report.vertices && !s.busy,
      { what: `${name} welded ${weld}` },
    );
    // (the report writes a tolerance as the shortest text of its double: 0.00001 as 1e-05)
    assert.ok([s.report.weld, Number(s.report.weld)].includes(weld), `weld ${s.report.weld}`);
    assert.equal(s.meshId, report.id, `${name}, weld ${weld}`);
    await assertReport(page, s, report);
    assert.equal(await page.locator('#report td[data-field="weld"]').textContent(), report.weld);
    return report;
  };
  // The flat-shaded icosphere: every triangle its own three vertices (240), 42 where they meet.
  const icosphere = fs.readFileSync(
    path.join(process.env.LAPMESH_TEST_DATA_DIR, 'textured', 'icosphere_textured.glb'),
  );
  const off = await through('off', 'icosphere_textured.glb', icosphere);
  assert.deepEqual([off.vertices, off.welded_vertices, off.components], [240, 0, 80]);
  const exact = await through('exact', 'icosphere_textured.glb', icosphere);
  assert.deepEqual([exact.vertices, exact.welded_vertices, exact.components], [42, 198, 1]);
  // A square's two triangles whose seam copies lie 1e-7 apart (a file's rounding): apart when
  // welded exactly, one vertex each within 1e-5 of the diagonal.
  const square = Buffer.from(
    'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0.0000001 0 0\nv 1 1.0000001 0\nv 0 1 0\n' + 'f 1 2 3\nf 4 5 6\n',
  );
  assert.equal((await through('exact', 'seam.obj', square)).vertices, 6);
  const near = await through(0.00001, 'seam.obj', square);
  assert.deepEqual([near.vertices, near.welded_vertices, near.components], [4, 2, 1]);
  await page.locator('#weld').scrollIntoViewIfNeeded();
  await screenshot(page, 'features-weld');
  // The next uploads as by default.
  await page.locator('#weld').selectOption('exact');
  assert.ok(await page.locator('#weld-tolerance').isHidden());
  assertNoProblems(ctx.problems);
});

test("the report's warnings: the page shows the API's warnings for a mesh with flaws", async () => {
  const { page } = ctx;
  // Three faces on the edge 1–2 (non-manifold), a second component (an obtuse triangle: one
  // negative cotangent weight) and a vertex no face uses.
  const obj =
    'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 -1 0\nv 5 5 5\nv 3 0 0\nv 4 0 0\nv 3.5 0.1 0\n' +
    'f 1 2 3\nf 1 2 4\nf 1 2 5\nf 7 8 9\n';
  await page
    .locator('#file-input')
    .setInputFiles({ name: 'flawed.obj', mimeType: 'text/plain', buffer: Buffer.from(obj) });
  const s = await waitForState(page, (s) => s.report?.name === 'flawed.obj' && !s.busy, {
    what: 'the flawed mesh',
  });
  const report = await upload('flawed.obj', Buffer.from(obj));
  assert.equal(s.meshId, report.id);
  assert.ok(report.warnings.length >= 3, JSON.stringify(report.warnings));
  await assertReport(page, s, report);
  assert.deepEqual(
    await page.locator('#report p.warning').allTextContents(),
    report.warnings.map((w) => `⚠ ${w}`),
  );
  // The negative weight: the page suggests the robust Laplacian.
  assert.equal(report.negative_cotan_weights, 1);
  assert.equal(await page.locator('#report p.warning', { hasText: 'robust' }).count(), 1);
  await page.locator('#panel-mesh summary').click();
  await screenshot(page, 'features-warnings');
  assertNoProblems(ctx.problems);
});

test("opening another mesh clears the previous mesh's filter from the Filters panel", async () => {
  const { page } = ctx;
  const s = await state(page);
  assert.equal(s.report.name, 'flawed.obj');
  assert.equal(s.filter, null);
  assert.equal(s.resultKind, 'original');
  assert.equal(await page.locator('#filter-info').textContent(), '');
});

// ---------------------------------------------------------------------------------------------
// Filters (spot, low resolution, with its K pairs)

test("heat kernel: the t slider sends e^(−tλ) with t = 10^slider and the page holds the API's answer", async () => {
  const { page } = ctx;
  await page.goto(`${ctx.server.url}/#mesh=${id}&panel=filter`);
  originalPositions = (
    await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === K && !s.busy, {
      what: 'the mesh and its spectrum',
    })
  ).positions;
  await page.locator('#heat-slider').fill('-2.5');
  const s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.type === 'heat', {
    what: 'the heat kernel',
  });
  const { t, ...rest } = s.appliedFilter;
  assert.deepEqual(rest, { type: 'heat', laplacian: 'cotan', mass: 'voronoi' });
  closeTo(t, 10 ** -2.5, 1e-15, 'heat t');
  assert.equal(await page.locator('#heat-value').textContent(), '3.2e-3');
  assertSamePositions(s.positions, await apiFilter({ type: 'heat', t }), 'heat kernel');
  assert.notDeepEqual(s.positions, originalPositions);
});

// Filters stack (each applies to the shape shown): a test of one filter starts from the
// original, so that the API's filter of the stored mesh is what the page must hold.
async function fromOriginal(page) {
  await page.locator('#reset-original').click();
  await waitForState(page, (s) => s.resultKind === 'original' && !s.busy, { what: 'the original' });
}

test("band gains: each band's slider sets the gains of its frequencies", async () => {
  const { page } = ctx;
  await fromOriginal(page);
  // K = 30 in four bands: 0–6, 7–14, 15–21, 22–29.
  assert.deepEqual(await page.locator('#gains label').allTextContents(), [
    '0–6',
    '7–14',
    '15–21',
    '22–29',
  ]);
  await page.locator('#gain-1').fill('2');
  await page.locator('#gain-3').fill('0');
  const gains = [...Array(K).keys()].map((i) => (i >= 7 && i < 15 ? 2 : i >= 22 ? 0 : 1));
  const s = await waitForState(
    page,
    (s) => !s.busy && s.appliedFilter?.type === 'transfer' && s.appliedFilter.gains[29] === 0,
    { what: 'the band gains' },
  );
  assert.deepEqual(s.appliedFilter, {
    type: 'transfer',
    gains,
    laplacian: 'cotan',
    mass: 'voronoi',
  });
  assertSamePositions(s.positions, await apiFilter({ type: 'transfer', gains }), 'band gains');
});

test('band-reject typed in the text field: Apply and Enter send those frequencies; a bad index is refused', async () => {
  const { page } = ctx;
  await fromOriginal(page);
  await page.locator('#reject-text').fill('9 2,5');
  await page.locator('#reject-apply').click();
  let s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.type === 'bandreject', {
    what: 'band-reject',
  });
  assert.deepEqual(s.appliedFilter.frequencies, [2, 5, 9]);
  assert.deepEqual(s.rejected, [2, 5, 9]);
  assert.equal(await page.locator('#reject-text').inputValue(), '2, 5, 9');
  assertSamePositions(
    s.positions,
    await apiFilter({ type: 'bandreject', frequencies: [2, 5, 9] }),
    'band-reject [2, 5, 9]',
  );

  await page.locator('#reject-text').fill('12; 4');
  await page.locator('#reject-text').press('Enter');
  s = await waitForState(page, (s) => !s.busy && s.appliedFilter?.frequencies?.length === 2, {
    what: 'band-reject by Enter',
  });
  assert.deepEqual(s.appliedFilter.frequencies, [4, 12]);
  assertSamePositions(
    s.positions,
    await apiFilter({ type: 'bandreject', frequencies: [4, 12] }),
    'band-reject [4, 12]',
  );

  await page.locator('#reject-text').fill('3, 30');
  await page.locator('#reject-apply').click();
  const refused = await waitForState(page, (s) => s.banner !== null, { what: 'the banner' });
  assert.match(refused.banner, /“30” is not a frequency .* from 0 to 29/);
  assert.deepEqual(refused.appliedFilter.frequencies, [4, 12]);
  assertSamePositions(refused.positions, s.positions, 'nothing sent');
  await page.locator('#banner-close').click();
});

async function smooth(page, { type, weights, iterations, lambda, t }) {
  await page.locator('#smooth-type').selectOption(type);
  await page.locator('#smooth-weights').selectOption(weights);
  await page.locator('#smooth-iterations').fill(String(iterations));
  if (lambda !== undefined) await page.locator('#smooth-lambda').fill(String(lambda));
  if (t !== undefined) await page.locator('#smooth-t').fill(String(t));
  await page.locator('#smooth-apply').click();
  return waitForState(page, (s) => !s.busy && s.appliedFilter?.type === type, { what: type });
}

test("explicit smoothing: the page holds the API's answer for its parameters", async () => {
  const { page } = ctx;
  await fromOriginal(page);
  const s = await smooth(page, {
    type: 'laplacian_explicit',
    weights: 'cotan',
    iterations: 3,
    lambda: 0.3,
  });
  const body = { type: 'laplacian_explicit', weights: 'cotan', iterations: 3, lambda: 0.3 };
  assert.deepEqual(s.appliedFilter, body);
  assertSamePositions(s.positions, await apiFilter(body), 'explicit smoothing');
});

test("implicit smoothing: the page holds the API's answer for its parameters", async () => {
  const { page } = ctx;
  await fromOriginal(page);
  const s = await smooth(page, {
    type: 'laplacian_implicit',
    weights: 'uniform',
    iterations: 2,
    t: 0.5,
  });
  const body = { type: 'laplacian_implicit', weights: 'uniform', iterations: 2, t: 0.5 };
  assert.deepEqual(s.appliedFilter, body);
  const expected = await apiFilter(body);
  assertSamePositions(s.positions, expected, 'implicit smoothing');
  // Not the same as the explicit result before it, nor the original.
  assert.notDeepEqual(
    expected,
    await apiFilter({ type: 'laplacian_explicit', weights: 'cotan', iterations: 3, lambda: 0.3 }),
  );
  assert.notDeepEqual(expected, originalPositions);
  assertNoProblems(ctx.problems);
});

// ---------------------------------------------------------------------------------------------
// Log

test("log: the filter request's line holds its status, the Server-Timing time and the total time", async () => {
  const { page } = ctx;
  await fromOriginal(page);
  const timings = [];
  const listener = (r) => {
    if (r.url().endsWith('/filter')) timings.push(r.headers()['server-timing']);
  };
  page.on('response', listener);
  const t0 = Date.now();
  await page.locator('#lowpass-number').fill('9');
  await page.locator('#lowpass-number').press('Enter');
  const s = await waitForState(
    page,
    (s) => !s.busy && s.appliedFilter?.type === 'lowpass' && s.appliedFilter.k === 9,
    { what: 'low-pass 9' },
  );
  const wall = Date.now() - t0;
  page.off('response', listener);
  assertSamePositions(s.positions, await apiFilter({ type: 'lowpass', k: 9 }), 'low-pass 9');
  // The newest line is the last answer's (one request at a time).
  const server = Number(/dur=([\d.]+)/.exec(timings.at(-1))[1]);
  const entry = s.log.find((e) => e.method === 'POST' && e.path.endsWith('/filter'));
  assert.ok(entry, JSON.stringify(s.log.slice(0, 3)));
  assert.equal(entry.path, `/api/meshes/${id}/filter`);
  assert.equal(entry.status, 200);
  assert.equal(entry.serverMs, server);
  assert.ok(
    entry.totalMs >= server && entry.totalMs <= wall,
    `server ${server} ≤ total ${entry.totalMs} ≤ ${wall} ms`,
  );
  assert.equal(entry.bytes, 829 * 3 * 4);
  assert.equal(
    entry.line,
    `POST /api/meshes/${id.slice(0, 6)}…/filter · 200 · server ${server.toFixed(1)} ms` +
      ` · total ${entry.totalMs.toFixed(1)} ms · 9948 B`,
  );
  assert.ok(
    (await page.locator('#log li').allTextContents()).includes(entry.line),
    'the log panel shows the line',
  );
});

// ---------------------------------------------------------------------------------------------
// Downloads (of the low-pass result above)

test("downloads: the PNG has the canvas size, the GLB and the OBJ hold the result's positions", async () => {
  const { page } = ctx;
  const s = await state(page);
  assert.equal(s.resultKind, 'filter');
  const expected = await apiFilter({ type: 'lowpass', k: 9 });

  const png = await download(page, '#screenshot');
  assert.equal(png.name, 'spot_low_resolution-filter.png');
  assert.deepEqual([...png.bytes.subarray(0, 8)], [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]);
  assert.equal(png.bytes.toString('latin1', 12, 16), 'IHDR');
  const box = await page.locator('#view').boundingBox();
  const ratio = await page.evaluate(() => window.devicePixelRatio);
  assert.deepEqual(
    [png.bytes.readUInt32BE(16), png.bytes.readUInt32BE(20)],
    [Math.round(box.width * ratio), Math.round(box.height * ratio)],
  );

  const glb = await download(page, '#download-glb');
  assert.equal(glb.name, 'spot_low_resolution-filter.glb');
  const b = glb.bytes;
  assert.equal(b.toString('latin1', 0, 4), 'glTF');
  assert.equal(b.readUInt32LE(4), 2);
  assert.equal(b.readUInt32LE(8), b.length);
  const jsonLength = b.readUInt32LE(12);
  assert.equal(b.toString('latin1', 16, 20), 'JSON');
  const gltf = JSON.parse(b.toString('utf8', 20, 20 + jsonLength));
  const binStart = 20 + jsonLength;
  assert.equal(b.readUInt32LE(binStart + 4), 0x004e4942); // 'BIN\0'
  const accessor = gltf.accessors[gltf.meshes[0].primitives[0].attributes.POSITION];
  assert.equal(accessor.count, s.report.vertices);
  assert.equal(accessor.componentType, 5126);
  const view = gltf.bufferViews[accessor.bufferView];
  const offset = binStart + 8 + (view.byteOffset ?? 0) + (accessor.byteOffset ?? 0);
  const glbPositions = Array.from(
    new Float32Array(
      b.buffer.slice(b.byteOffset + offset, b.byteOffset + offset + accessor.count * 12),
    ),
  );
  assertSamePositions(glbPositions, expected, "the GLB's positions");
  assert.equal(gltf.accessors[gltf.meshes[0].primitives[0].indices].count, 3 * s.report.faces);

  const obj = await download(page, '#download-obj');
  assert.equal(obj.name, 'spot_low_resolution-filter.obj');
  const lines = obj.bytes.toString('utf8').split('\n');
  const objPositions = lines
    .filter((l) => l.startsWith('v '))
    .flatMap((l) => l.split(/\s+/).slice(1, 4).map(Number));
  assertSamePositions(objPositions.map(Math.fround), expected, "the OBJ's vertex lines");
  assertSamePositions(objPositions, s.positions, "the OBJ's vertex lines and the page's positions");
  assert.equal(lines.filter((l) => l.startsWith('f ')).length, s.report.faces);
});

// ---------------------------------------------------------------------------------------------
// View

const canvasDigest = (page) =>
  page.evaluate(async () => {
    const bitmap = await createImageBitmap(await (await fetch(window.lapmesh.canvasPng())).blob());
    const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    const g = canvas.getContext('2d');
    g.drawImage(bitmap, 0, 0);
    return Array.from(
      g.getImageData(0, 0, bitmap.width, bitmap.height).data.filter((_, j) => j % 97 === 0),
    );
  });
const differingFraction = (a, b) => a.filter((v, j) => Math.abs(v - b[j]) > 10).length / a.length;

test('Original toggle: the original positions and pixels while a result exists, the result again after', async () => {
  const { page } = ctx;
  const result = await apiFilter({ type: 'lowpass', k: 9 });
  // The API's own original positions (its OBJ export of the stored mesh).
  const obj = await (await api(`/api/meshes/${id}/mesh.obj`)).text();
  const apiOriginal = obj
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .flatMap((l) => l.split(/\s+/).slice(1, 4).map(Number));
  const filteredPixels = await canvasDigest(page);
  await page.locator('#show-original').check();
  let s = await waitForState(page, (s) => s.positions[0] === originalPositions[0], {
    what: 'the original shown',
  });
  assertSamePositions(s.positions, originalPositions, 'the Original toggle');
  assert.equal(s.positions.length, apiOriginal.length);
  s.positions.forEach((v, j) =>
    closeTo(v, apiOriginal[j], 1e-6, `the API's original, coordinate ${j}`),
  );
  assert.equal(s.resultKind, 'filter', 'the result is kept');
  const originalPixels = await canvasDigest(page);
  assert.ok(differingFraction(filteredPixels, originalPixels) > 0.01, 'the view changes');
  await screenshot(page, 'features-original-toggle');
  await page.locator('#show-original').uncheck();
  s = await state(page);
  assertSamePositions(s.positions, result, 'the result again');
  assert.ok(
    differingFraction(await canvasDigest(page), filteredPixels) < 0.001,
    "the result's pixels again",
  );
});

test('Reset view: after an orbit (a drag on the canvas) the camera the mesh opened with comes back', async () => {
  const { page } = ctx;
  // A fresh page on the original mesh: its camera is the one the mesh opened with.
  await page.goto(`${ctx.server.url}/#mesh=${id}&panel=filter`);
  await page.reload();
  const initial = (
    await waitForState(page, (s) => s.meshId === id && s.spectrum?.count === K && !s.busy, {
      what: 'the mesh again',
    })
  ).camera;
  const box = await page.locator('#view').boundingBox();
  const [x, y] = [box.x + box.width / 2, box.y + box.height / 2];
  await page.mouse.move(x, y);
  await page.mouse.down();
  await page.mouse.move(x + 150, y + 60, { steps: 8 });
  await page.mouse.up();
  const orbited = (await state(page)).camera;
  const distance = (a, b) => Math.hypot(...a.map((v, j) => v - b[j]));
  assert.ok(
    distance(orbited.position, initial.position) > 0.1 * Math.hypot(...initial.position),
    'the drag orbits',
  );
  await page.locator('#reset-view').click();
  const reset = (await state(page)).camera;
  assert.ok(
    distance(reset.position, initial.position) < 1e-9,
    `${reset.position} vs ${initial.position}`,
  );
  assert.ok(distance(reset.matrixWorld, initial.matrixWorld) < 1e-9, 'the same orientation');
});

test('eigenvector number field: sets the same index as the slider, colours by that φ_i', async () => {
  const { page } = ctx;
  await page.locator('#panel-eigen summary').click();
  await page.locator('#eig-on').check();
  await page.locator('#eig-number').fill('4');
  await page.locator('#eig-number').press('Tab');
  const s = await waitForState(page, (s) => s.eig.i === 4 && s.colorbar !== null && !s.busy, {
    what: 'φ_4',
  });
  assert.equal(await page.locator('#eig-slider').inputValue(), '4');
  const [min, max] = await phi(id, 4);
  closeTo(s.colorbar.min, min, 1e-6 * Math.abs(min), 'colour bar min of φ_4');
  closeTo(s.colorbar.max, max, 1e-6 * Math.abs(max), 'colour bar max of φ_4');
  assert.match(await page.locator('#eig-info').textContent(), /^λ_4 = /);
  await screenshot(page, 'features-eigenvector-4');
  assertNoProblems(ctx.problems);
});
