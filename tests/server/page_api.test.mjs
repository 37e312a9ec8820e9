// What the web page needs beyond the basic API: spectra readable while their job runs.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, client, json, expectError, meshBytes, waitForJob } from './harness.mjs';

const post = (body, accept) => ({
  method: 'POST', body: typeof body === 'string' ? body : JSON.stringify(body),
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
after(async () => { await server.stop(); });

async function objOf(id) {
  const lines = (await (await api(`/api/meshes/${id}/mesh.obj`)).text()).split('\n');
  const vertices = lines.filter((l) => l.startsWith('v ')).map((l) => l.split(' ').slice(1).map(Number));
  const faces = lines.filter((l) => l.startsWith('f ')).map((l) => l.split(' ').slice(1).map((t) => Number(t.split('/')[0]) - 1));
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
  const started = await json(await api(`/api/meshes/${mesh.id}/spectra`, post({ laplacian: 'cotan', k: 200 })), 202);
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
  const phi1 = await float32(await api(`${spectrumUrl}/eigenvectors/1`, { headers: { Accept: 'application/octet-stream' } }));
  assert.equal(phi1.length, mesh.vertices);
  const last = await json(await api(`${spectrumUrl}/eigenvectors/${k - 1}`), 200);
  assert.equal(last.values.length, mesh.vertices);
  const glb = await api(`${spectrumUrl}/eigenvectors/${k - 1}.glb`);
  assert.equal(glb.status, 200);
  assert.equal(glb.headers.get('content-type'), 'model/gltf-binary');
  await glb.arrayBuffer();
  const lowpass = await json(await api(`/api/meshes/${mesh.id}/filter`, post({ type: 'lowpass', k }, 'application/json')), 200);
  assert.equal(lowpass.positions.length, mesh.vertices);
  const heat = await api(`/api/meshes/${mesh.id}/filter`, post({ type: 'heat', t: 1e-4 }, 'application/octet-stream'));
  assert.equal((await float32(heat)).length, 3 * mesh.vertices);
  const beyond = await api(`${spectrumUrl}/eigenvectors/199`);
  const tooMany = await api(`/api/meshes/${mesh.id}/filter`, post({ type: 'lowpass', k: 200 }, 'application/json'));
  // Still partial after these requests, so they were all served by a partial basis.
  const after = await json(await api(spectrumUrl), 200);
  assert.equal(after.complete, false, 'the job finished during the test; the partial checks prove nothing');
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
    assert.ok(Math.abs(value - expected) <= 1e-8 * Math.max(Math.abs(expected), scale), `λ${i}: ${value} vs ${expected}`);
  });
  // The eigenvector read from the partial basis is the final one.
  const finalPhi1 = await float32(await api(`${spectrumUrl}/eigenvectors/1`, { headers: { Accept: 'application/octet-stream' } }));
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
