// Results the server holds ("keep" → X-Result-Id) named as the start of a later filter or edit
// ("base") instead of sending their positions: each answer equal, bit for bit, to the same request
// with the kept answer's positions sent as float32 (start_positions.test.mjs checks those against
// independent computations), the edit sharing that request's factorisation; the errors for a base
// that is malformed, given twice, of another mesh or no longer held.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, client, json, expectError, upload, waitForJob } from './harness.mjs';

let server, api, mesh, other;
const K = 12;
before(async () => {
  server = await startServer();
  api = client(server);
  mesh = await upload(api, 'spot_low_resolution.obj');
  other = await upload(api, 'hand_lowres.obj');
  const started = await api(`/api/meshes/${mesh.id}/spectra`, {
    method: 'POST',
    body: JSON.stringify({ laplacian: 'cotan', k: K }),
  });
  if (started.status === 202) await waitForJob(api, (await started.json()).job.url);
});
after(async () => {
  await server.stop();
});

const octet = { Accept: 'application/octet-stream' };
// A JSON request's float32 answer, with its X-Result-Id (null without "keep").
async function post(route, body, meshId = mesh.id) {
  const answer = await api(`/api/meshes/${meshId}/${route}`, {
    method: 'POST',
    body: JSON.stringify(body),
    headers: octet,
  });
  assert.equal(answer.status, 200, await answer.clone().text());
  return {
    positions: new Float32Array(await answer.arrayBuffer()),
    result: answer.headers.get('x-result-id'),
    factorization: answer.headers.get('x-factorization'),
  };
}
// The same request with `positions` sent as a form's float32 part.
async function withPositions(route, body, positions) {
  const data = new FormData();
  data.append('request', new Blob([JSON.stringify(body)], { type: 'application/json' }));
  data.append('positions', new Blob([positions]));
  const answer = await api(`/api/meshes/${mesh.id}/${route}`, {
    method: 'POST',
    body: data,
    headers: octet,
  });
  assert.equal(answer.status, 200, await answer.clone().text());
  return {
    positions: new Float32Array(await answer.arrayBuffer()),
    factorization: answer.headers.get('x-factorization'),
  };
}
const same = (a, b, what) => {
  assert.equal(a.length, b.length, what);
  const differ = a.findIndex((x, j) => !Object.is(x, b[j]));
  assert.equal(differ, -1, `${what}: first difference at ${differ}: ${a[differ]} vs ${b[differ]}`);
};
const differs = (a, b) => a.some((x, j) => Math.abs(x - b[j]) > 1e-4);

test('a filter, smoothing, an edit and the stretch on a held base answer as on its positions sent', async () => {
  // A chain: low-pass of the stored mesh, kept; then each operation on it, by base and by positions.
  const lowpass = await post('filter', { type: 'lowpass', k: 6, keep: true });
  assert.match(lowpass.result, /^[0-9a-f]{32}$/);
  const unkept = await post('filter', { type: 'lowpass', k: 6 });
  assert.equal(unkept.result, null, 'no id without keep');
  same(lowpass.positions, unkept.positions, 'a kept answer is the answer');
  // The same positions kept again are the same result (the id is their digest).
  assert.equal(
    (await post('filter', { type: 'lowpass', k: 6, keep: true })).result,
    lowpass.result,
  );

  const cases = [
    ['filter', { type: 'bandreject', frequencies: [2, 5] }],
    ['filter', { type: 'heat', t: 0.01 }],
    ['filter', { type: 'taubin', iterations: 4, weights: 'cotan' }],
    ['filter', { type: 'laplacian_implicit', iterations: 2, weights: 'cotan' }],
    ['edit', { method: 'stretch', axis: 'y', rate: 0.3 }],
  ];
  for (const [route, body] of cases) {
    const byBase = await post(route, { ...body, base: lowpass.result });
    const sent = await withPositions(route, body, lowpass.positions);
    same(byBase.positions, sent.positions, `${JSON.stringify(body)} on the base`);
    const ofStored = await post(route, body);
    assert.ok(
      differs(byBase.positions, ofStored.positions),
      `${body.type ?? body.method}: the base was used`,
    );
  }

  // An edit on the base: the same answer as with its positions sent, and the same factorisation
  // (the base's id is the digest a session of those positions is keyed by).
  const edit = {
    method: 'laplacian',
    roi: { center: 130, radius: 0.3 },
    anchors: [],
    handles: [{ vertex: 130, position: [0.1, 0.5, 0.2] }],
  };
  const sent = await withPositions('edit', edit, lowpass.positions);
  assert.equal(sent.factorization, 'computed');
  const byBase = await post('edit', { ...edit, base: lowpass.result, keep: true });
  assert.equal(byBase.factorization, 'reused', 'the session of the positions sent serves the base');
  same(byBase.positions, sent.positions, 'the edit on the base');
  // A drag frame on the base: the ROI's rows, as the whole answer has them.
  const rows = await api(`/api/meshes/${mesh.id}/edit`, {
    method: 'POST',
    body: JSON.stringify({ ...edit, base: lowpass.result, answer: 'roi' }),
    headers: octet,
  });
  assert.equal(rows.status, 200);
  assert.equal(rows.headers.get('x-factorization'), 'reused');
  const roi = (
    await json(
      await api(`/api/meshes/${mesh.id}/roi`, {
        method: 'POST',
        body: JSON.stringify({ center: 130, radius: 0.3 }),
      }),
      200,
    )
  ).vertices;
  const roiRows = new Float32Array(await rows.arrayBuffer());
  same(
    roiRows,
    Float32Array.from(roi.flatMap((v) => [0, 1, 2].map((c) => byBase.positions[3 * v + c]))),
    'the ROI rows on the base',
  );

  // Two steps deep: a band-reject of the kept edit, by base and by positions.
  const body = { type: 'bandreject', frequencies: [3] };
  same(
    (await post('filter', { ...body, base: byBase.result })).positions,
    (await withPositions('filter', body, byBase.positions)).positions,
    'a base of a base',
  );
});

test('a kept JSON answer is the held positions, rounded to float32', async () => {
  const answer = await json(
    await api(`/api/meshes/${mesh.id}/filter`, {
      method: 'POST',
      body: JSON.stringify({ type: 'heat', t: 0.003, keep: true }),
      headers: { Accept: 'application/json' },
    }),
    200,
  );
  const flat = answer.positions.flat();
  assert.ok(
    flat.every((x) => Math.fround(x) === x),
    'every coordinate is a float32 value',
  );
  const octetAnswer = await post('filter', { type: 'heat', t: 0.003, keep: true });
  same(Float32Array.from(flat), octetAnswer.positions, 'JSON and float32 answers');
});

test('a malformed base, a base given twice, of another mesh or no longer held is refused in words', async () => {
  const { result } = await post('filter', { type: 'lowpass', k: 4, keep: true });
  const send = (body, meshId = mesh.id) =>
    api(`/api/meshes/${meshId}/filter`, {
      method: 'POST',
      body: JSON.stringify(body),
      headers: octet,
    });
  let error = await expectError(
    await send({ type: 'lowpass', k: 4, base: 'not-an-id' }),
    422,
    'invalid_parameter',
  );
  assert.match(error.message, /"base" must be the id of a result/);
  error = await expectError(
    await send({ type: 'lowpass', k: 4, base: 7 }),
    422,
    'invalid_parameter',
  );
  assert.match(error.message, /"base" must be a string/);
  error = await expectError(
    await send({ type: 'lowpass', k: 4, base: result, positions: [] }),
    422,
    'invalid_parameter',
  );
  assert.match(error.message, /given twice/);
  const data = new FormData();
  data.append('request', new Blob([JSON.stringify({ type: 'lowpass', k: 4, base: result })]));
  data.append('positions', new Blob([new Float32Array(3 * mesh.vertices)]));
  error = await expectError(
    await api(`/api/meshes/${mesh.id}/filter`, { method: 'POST', body: data }),
    422,
    'invalid_parameter',
  );
  assert.match(error.message, /given twice/);
  error = await expectError(
    await send({ type: 'lowpass', k: 4, keep: 'yes' }),
    422,
    'invalid_parameter',
  );
  assert.match(error.message, /"keep" must be true or false/);
  // Never answered (or dropped): 409, saying what to do.
  error = await expectError(
    await send({ type: 'lowpass', k: 4, base: 'f'.repeat(32) }),
    409,
    'base_unavailable',
  );
  assert.match(error.message, /send its positions instead/);
  // Another mesh's result is not this mesh's.
  {
    const edit = {
      method: 'stretch',
      axis: 'y',
      rate: 0.2,
      base: result,
    };
    const answer = await api(`/api/meshes/${other.id}/edit`, {
      method: 'POST',
      body: JSON.stringify(edit),
      headers: octet,
    });
    await expectError(answer, 409, 'base_unavailable');
  }
  // A deleted mesh takes its results along: uploaded again, the base is gone.
  assert.equal((await api(`/api/meshes/${mesh.id}`, { method: 'DELETE' })).status, 204);
  mesh = await upload(api, 'spot_low_resolution.obj');
  await expectError(
    await send({ type: 'taubin', iterations: 2, base: result }),
    409,
    'base_unavailable',
  );
});

test('held results are evicted as the cache fills, and answer 409 then', async () => {
  // A 1 MB cache: spot's results (24 bytes a vertex) push each other out.
  const small = await startServer({ args: ['--cache-mb', '1'] });
  try {
    const smallApi = client(small);
    const m = await upload(smallApi, 'spot_low_resolution.obj');
    const keep = async (iterations) => {
      const answer = await smallApi(`/api/meshes/${m.id}/filter`, {
        method: 'POST',
        body: JSON.stringify({ type: 'laplacian_explicit', iterations, keep: true }),
        headers: octet,
      });
      assert.equal(answer.status, 200);
      return answer.headers.get('x-result-id');
    };
    const first = await keep(1);
    const count = Math.ceil((1 << 20) / (24 * m.vertices)) + 2;
    for (let j = 2; j < 2 + count; ++j) await keep(j);
    const stale = await smallApi(`/api/meshes/${m.id}/filter`, {
      method: 'POST',
      body: JSON.stringify({ type: 'laplacian_explicit', iterations: 1, base: first }),
      headers: octet,
    });
    await expectError(stale, 409, 'base_unavailable');
  } finally {
    await small.stop();
  }
});
