// What the web page needs beyond the basic API: spectra readable while their job runs, the ROI
// route, edit answers with only the ROI's rows, and ARAP answers that depend on the request only
// (warm starts per named drag).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, client, json, expectError, meshBytes, waitForJob } from './harness.mjs';

const post = (body, accept) => ({
  method: 'POST',
  body: typeof body === 'string' ? body : JSON.stringify(body),
  headers: accept ? { Accept: accept } : {},
});
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

let server;
let api;
// One server for every test: a mesh stored by an earlier test answers 200 rather than 201.
const upload = async (_, name) => {
  const response = await api(`/api/meshes?name=${name}`, { method: 'POST', body: meshBytes(name) });
  return json(response, response.status === 201 ? 201 : 200);
};
before(async () => {
  server = await startServer();
  api = client(server);
});
after(async () => {
  await server.stop();
});

async function objOf(id) {
  const lines = (await (await api(`/api/meshes/${id}/mesh.obj`)).text()).split('\n');
  const vertices = lines
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(1).map(Number));
  const faces = lines
    .filter((l) => l.startsWith('f '))
    .map((l) =>
      l
        .split(' ')
        .slice(1)
        .map((t) => Number(t.split('/')[0]) - 1),
    );
  return { vertices, faces };
}

const float32 = async (response) => {
  assert.equal(response.status, 200, await response.clone().text());
  assert.equal(response.headers.get('content-type'), 'application/octet-stream');
  return new Float32Array(await response.arrayBuffer());
};

test('a running block-method job serves the pairs locked so far, and they are the final ones', async () => {
  // nefertiti (50k vertices) at k = 200 takes seconds, long enough to watch it fill up.
  const mesh = await upload(api, 'nefertiti.obj');
  const spectrumUrl = `/api/meshes/${mesh.id}/spectra/cotan`;
  const started = await json(
    await api(`/api/meshes/${mesh.id}/spectra`, post({ laplacian: 'cotan', k: 200 })),
    202,
  );
  const jobUrl = started.job.url;
  assert.equal(started.job.pairs, 0);

  let partial = null;
  let sawNotComputed = false;
  const deadline = Date.now() + 300000;
  while (!partial) {
    assert.ok(Date.now() < deadline, 'no partial spectrum within 300 s');
    const response = await api(spectrumUrl);
    if (response.status === 404) {
      assert.equal((await expectError(response, 404)).code, 'not_computed');
      sawNotComputed = true;
    } else {
      const body = await json(response, 200);
      assert.equal(body.complete, false, 'the job ended before any partial answer was seen');
      assert.equal(body.requested_k, 200);
      assert.ok(body.k > 0 && body.k < 200, `partial k = ${body.k}`);
      assert.equal(body.eigenvalues.length, body.k);
      assert.equal(body.laplacian, 'cotan');
      assert.equal(body.mass, 'voronoi');
      assert.ok(body.computed_seconds > 0);
      partial = body;
    }
    if (!partial) await sleep(20);
  }
  assert.ok(sawNotComputed, 'before any pair is locked the spectrum is 404 not_computed');
  const k = partial.k;

  // The partial basis works like a complete one of its size; past it, the usual errors.
  const job = await json(await api(jobUrl), 200);
  assert.equal(job.state, 'running');
  assert.ok(job.pairs >= k && job.pairs < 200, `job pairs ${job.pairs}, partial k ${k}`);
  const phi1 = await float32(
    await api(`${spectrumUrl}/eigenvectors/1`, { headers: { Accept: 'application/octet-stream' } }),
  );
  assert.equal(phi1.length, mesh.vertices);
  const last = await json(await api(`${spectrumUrl}/eigenvectors/${k - 1}`), 200);
  assert.equal(last.values.length, mesh.vertices);
  const glb = await api(`${spectrumUrl}/eigenvectors/${k - 1}.glb`);
  assert.equal(glb.status, 200);
  assert.equal(glb.headers.get('content-type'), 'model/gltf-binary');
  await glb.arrayBuffer();
  const lowpass = await json(
    await api(`/api/meshes/${mesh.id}/filter`, post({ type: 'lowpass', k }, 'application/json')),
    200,
  );
  assert.equal(lowpass.positions.length, mesh.vertices);
  const heat = await api(
    `/api/meshes/${mesh.id}/filter`,
    post({ type: 'heat', t: 1e-4 }, 'application/octet-stream'),
  );
  assert.equal((await float32(heat)).length, 3 * mesh.vertices);
  const beyond = await api(`${spectrumUrl}/eigenvectors/199`);
  const tooMany = await api(
    `/api/meshes/${mesh.id}/filter`,
    post({ type: 'lowpass', k: 200 }, 'application/json'),
  );
  // Still partial after these requests, so they were all served by a partial basis.
  const after = await json(await api(spectrumUrl), 200);
  assert.equal(
    after.complete,
    false,
    'the job finished during the test; the partial checks prove nothing',
  );
  assert.ok(after.k >= k);
  await expectError(beyond, 404, 'not_found');
  await expectError(tooMany, 409, 'spectrum_required');

  const done = await waitForJob(api, jobUrl, 300000);
  assert.equal(done.state, 'done', done.message);
  assert.equal(done.pairs, 200);
  const final = await json(await api(spectrumUrl), 200);
  assert.equal(final.complete, true);
  assert.equal(final.k, 200);
  assert.equal(final.requested_k, 200);
  const scale = final.eigenvalues[1];
  partial.eigenvalues.forEach((value, i) => {
    const expected = final.eigenvalues[i];
    assert.ok(
      Math.abs(value - expected) <= 1e-8 * Math.max(Math.abs(expected), scale),
      `λ${i}: ${value} vs ${expected}`,
    );
  });
  // The eigenvector read from the partial basis is the final one.
  const finalPhi1 = await float32(
    await api(`${spectrumUrl}/eigenvectors/1`, { headers: { Accept: 'application/octet-stream' } }),
  );
  const size = finalPhi1.reduce((m, v) => Math.max(m, Math.abs(v)), 0);
  const sign = Math.sign(phi1.reduce((s, v, i) => s + v * finalPhi1[i], 0));
  phi1.forEach((v, i) => assert.ok(Math.abs(sign * v - finalPhi1[i]) <= 1e-5 * size, `φ1[${i}]`));
  // Nothing partial is left behind: GET answers the complete spectrum from now on.
  assert.equal((await json(await api(spectrumUrl), 200)).complete, true);
});

test('a dense solve (small mesh) has nothing partial: 404 until it is complete', async () => {
  const mesh = await upload(api, 'spot_low_resolution.obj');
  const spectrumUrl = `/api/meshes/${mesh.id}/spectra/graph`;
  const started = await api(`/api/meshes/${mesh.id}/spectra`, post({ laplacian: 'graph', k: 40 }));
  const { job } = await json(started, 202);
  for (let polls = 0; ; polls++) {
    assert.ok(polls < 20000, 'job never finished');
    const state = await json(await api(job.url), 200);
    const response = await api(spectrumUrl);
    if (response.status === 404) {
      await expectError(response, 404, 'not_computed');
      assert.equal(state.pairs, 0);
    } else {
      const body = await json(response, 200);
      assert.equal(body.complete, true);
      assert.equal(body.k, 40);
      assert.equal((await json(await api(job.url), 200)).pairs, 40);
      break;
    }
    await sleep(5);
  }
});

// Dijkstra over edge lengths from `center`, the server's ROI definition, computed here.
function within(mesh, center, radius) {
  const n = mesh.vertices.length;
  const neighbours = Array.from({ length: n }, () => new Set());
  for (const f of mesh.faces) {
    for (let c = 0; c < 3; c++) {
      neighbours[f[c]].add(f[(c + 1) % 3]);
      neighbours[f[(c + 1) % 3]].add(f[c]);
    }
  }
  const distance = new Array(n).fill(Infinity);
  const done = new Array(n).fill(false);
  distance[center] = 0;
  for (;;) {
    let best = -1;
    for (let v = 0; v < n; v++)
      if (!done[v] && distance[v] <= radius && (best < 0 || distance[v] < distance[best])) best = v;
    if (best < 0) break;
    done[best] = true;
    for (const w of neighbours[best]) {
      const d =
        distance[best] + Math.hypot(...mesh.vertices[best].map((x, c) => x - mesh.vertices[w][c]));
      if (d < distance[w]) distance[w] = d;
    }
  }
  return distance
    .map((d, v) => [d, v])
    .filter(([d]) => d <= radius)
    .map(([, v]) => v);
}

test('ROI route: the vertices within the radius along edges, as JSON or uint32', async () => {
  const mesh = await upload(api, 'spot_low_resolution.obj');
  const geometry = await objOf(mesh.id);
  const roiUrl = `/api/meshes/${mesh.id}/roi`;
  const answer = await api(roiUrl, post({ center: 261, radius: 0.4 }));
  assert.equal(answer.headers.get('content-type'), 'application/json');
  const body = await json(answer, 200);
  assert.deepEqual(Object.keys(body).sort(), ['count', 'vertices']);
  assert.equal(body.count, body.vertices.length);
  assert.equal(answer.headers.get('x-roi-count'), String(body.count));
  assert.ok(body.count > 10 && body.count < mesh.vertices);
  assert.deepEqual(body.vertices, within(geometry, 261, 0.4));
  const raw = await api(roiUrl, post({ center: 261, radius: 0.4 }, 'application/octet-stream'));
  assert.equal(raw.headers.get('content-type'), 'application/octet-stream');
  assert.deepEqual(Array.from(new Uint32Array(await raw.arrayBuffer())), body.vertices);
  assert.deepEqual(
    (await json(await api(roiUrl, post({ center: 5, radius: 0 })), 200)).vertices,
    [5],
  );

  for (const bad of [
    { center: 261 },
    { radius: 0.4 },
    { center: 261, radius: -1 },
    { center: 261, radius: 'far' },
    { center: mesh.vertices, radius: 0.1 },
    { center: -1, radius: 0.1 },
    { center: 1.5, radius: 0.1 },
    { center: 261, radius: 0.4, anchors: [] },
  ]) {
    await expectError(await api(roiUrl, post(bad)), 422, 'invalid_parameter');
  }
  await expectError(await api(roiUrl, post('[1]')), 400, 'invalid_json');
  await expectError(
    await api(`/api/meshes/${'c'.repeat(32)}/roi`, post({ center: 1, radius: 1 })),
    404,
    'not_found',
  );
});

test("edits can answer only the ROI rows, in the ROI route's order, as float32 or JSON", async () => {
  const mesh = await upload(api, 'spot_low_resolution.obj');
  const geometry = await objOf(mesh.id);
  const edit = (body, accept) => api(`/api/meshes/${mesh.id}/edit`, post(body, accept));
  const ball = { center: 261, radius: 0.4 };
  const { vertices: roi } = await json(await api(`/api/meshes/${mesh.id}/roi`, post(ball)), 200);
  const target = geometry.vertices[261].map((x, c) => x + (c === 1 ? 0.1 : 0));
  for (const method of ['laplacian', 'arap']) {
    const request = {
      method,
      roi: ball,
      handles: [{ vertex: 261, position: target }],
      iterations: method === 'arap' ? 3 : undefined,
    };
    const full = await edit(request, 'application/json');
    assert.equal(full.headers.get('x-roi-count'), String(roi.length));
    const all = (await json(full, 200)).positions;
    const answer = await edit({ ...request, answer: 'roi' }, 'application/json');
    assert.equal(answer.headers.get('x-roi-count'), String(roi.length));
    const rows = await json(answer, 200);
    assert.deepEqual(Object.keys(rows).sort(), ['positions', 'vertices']);
    assert.deepEqual(rows.vertices, roi);
    assert.deepEqual(
      rows.positions,
      roi.map((v) => all[v]),
      method,
    );
    const raw = await float32(
      await edit({ ...request, answer: 'roi' }, 'application/octet-stream'),
    );
    assert.equal(raw.length, 3 * roi.length);
    roi.forEach((v, i) => all[v].forEach((x, c) => assert.equal(raw[3 * i + c], Math.fround(x))));
    // "all" is the default and answers every vertex.
    assert.equal(
      (await float32(await edit({ ...request, answer: 'all' }, 'application/octet-stream'))).length,
      3 * mesh.vertices,
    );
    await expectError(
      await edit({ ...request, answer: 'roi' }, 'model/gltf-binary'),
      422,
      'invalid_parameter',
    );
    await expectError(await edit({ ...request, answer: 'roi' }), 422, 'invalid_parameter');
    await expectError(
      await edit({ ...request, answer: 'some' }, 'application/json'),
      422,
      'invalid_parameter',
    );
    await expectError(
      await edit({ ...request, answer: 1 }, 'application/json'),
      422,
      'invalid_parameter',
    );
  }
  // An explicit ROI list, unsorted with repeats: the answer's ids are ascending and unique.
  const list = [265, 261, 262, 263, 261, 264];
  const rows = await json(
    await edit(
      {
        method: 'laplacian',
        roi: list,
        handles: [{ vertex: 261, position: target }],
        answer: 'roi',
      },
      'application/json',
    ),
    200,
  );
  assert.deepEqual(rows.vertices, [261, 262, 263, 264, 265]);
});

test('ARAP answers depend only on the request; a named drag continues from its last frame', async () => {
  const mesh = await upload(api, 'hand_lowres.obj');
  const geometry = await objOf(mesh.id);
  const edit = async (body) =>
    (await json(await api(`/api/meshes/${mesh.id}/edit`, post(body, 'application/json')), 200))
      .positions;
  const handle = 200;
  const moved = (dx, dy) => geometry.vertices[handle].map((x, c) => x + [dx, dy, 0][c]);
  const request = (position, extra = {}) => ({
    method: 'arap',
    roi: { center: handle, radius: 0.1 },
    handles: [{ vertex: handle, position }],
    iterations: 2,
    ...extra,
  });
  const A = moved(0.03, 0.02);
  const B = moved(-0.04, 0.01);
  const first = await edit(request(A));
  await edit(request(B));
  await edit(request(B));
  const again = await edit(request(A));
  assert.deepEqual(again, first, 'the same request gives the same answer whatever came before');

  // A drag: frame 2 starts where frame 1 stopped, so it gets closer to the converged answer than
  // frame 1 did, and another drag in between changes nothing.
  const frame1 = await edit(request(A, { drag: 'drag-1' }));
  assert.deepEqual(frame1, first, 'a new drag starts from rest');
  await edit(request(B, { drag: 'drag-2' }));
  await edit(request(B));
  const frame2 = await edit(request(A, { drag: 'drag-1' }));
  const converged = await edit(request(A, { iterations: 200 }));
  const distance = (x) =>
    Math.max(...x.map((p, i) => Math.hypot(...p.map((v, c) => v - converged[i][c]))));
  assert.ok(
    distance(frame2) < 0.5 * distance(frame1),
    `frame 1 ${distance(frame1)}, frame 2 ${distance(frame2)} from converged`,
  );
  // Replayed from rest, the same two frames give the same answers.
  const replay1 = await edit(request(A, { drag: 'drag-3' }));
  const replay2 = await edit(request(A, { drag: 'drag-3' }));
  assert.deepEqual(replay1, frame1);
  assert.deepEqual(replay2, frame2);

  for (const drag of ['', 'x'.repeat(65), 'tab\there', 'é', 7, null]) {
    await expectError(
      await api(`/api/meshes/${mesh.id}/edit`, post(request(A, { drag }), 'application/json')),
      422,
      'invalid_parameter',
    );
  }
  assert.equal((await edit(request(A, { drag: 'x'.repeat(64) }))).length, mesh.vertices);
  // The Laplacian method has no warm start; a drag name is accepted and changes nothing.
  const linear = {
    method: 'laplacian',
    roi: { center: handle, radius: 0.1 },
    handles: [{ vertex: handle, position: A }],
  };
  assert.deepEqual(await edit({ ...linear, drag: 'drag-1' }), await edit(linear));
});
