// A filter's or an edit's answer in a compact "encoding" (docs/http-api.md): "quantized" decodes
// to the float32 answer within half a step (extent / 65535 per axis), "quantized_normals" also
// carries octahedral normals within a few degrees of the area-weighted normals computed here from
// the float32 answer; the held result (keep) stays the float32 one; bad values and answers that
// cannot carry an encoding are refused with a message naming what to send.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, client, expectError, upload, waitForJob } from './harness.mjs';

let server, api, mesh;
before(async () => {
  server = await startServer();
  api = client(server);
  mesh = await upload(api, 'spot_low_resolution.obj');
  const started = await api(`/api/meshes/${mesh.id}/spectra`, {
    method: 'POST',
    body: JSON.stringify({ laplacian: 'cotan', k: 12 }),
  });
  if (started.status === 202) await waitForJob(api, (await started.json()).job.url);
});
after(async () => {
  await server.stop();
});

const EDIT = {
  method: 'laplacian',
  roi: { center: 130, radius: 0.3 },
  handles: [{ vertex: 130, position: [0.1, 0.5, 0.2] }],
};
const post = (route, body, accept = 'application/octet-stream') =>
  api(`/api/meshes/${mesh.id}/${route}`, {
    method: 'POST',
    body: JSON.stringify(body),
    headers: accept ? { Accept: accept } : {},
  });
async function answer(route, body) {
  const response = await post(route, body);
  assert.equal(response.status, 200, await response.clone().text());
  return { bytes: await response.arrayBuffer(), result: response.headers.get('x-result-id') };
}

// The answer's layout, read independently of the page's decoder: six float64, 3 uint16 per
// vertex, then (with normals) 2 int8 per vertex.
function decode(bytes, n, withNormals) {
  assert.equal(bytes.byteLength, 48 + 6 * n + (withNormals ? 2 * n : 0), 'answer size');
  const view = new DataView(bytes);
  const low = [0, 1, 2].map((c) => view.getFloat64(8 * c, true));
  const step = [0, 1, 2].map((c) => view.getFloat64(24 + 8 * c, true));
  const positions = new Float64Array(3 * n);
  for (let j = 0; j < 3 * n; ++j)
    positions[j] = low[j % 3] + view.getUint16(48 + 2 * j, true) * step[j % 3];
  const normals = [];
  if (withNormals)
    for (let v = 0; v < n; ++v) {
      let x = view.getInt8(48 + 6 * n + 2 * v) / 127,
        y = view.getInt8(48 + 6 * n + 2 * v + 1) / 127;
      const z = 1 - Math.abs(x) - Math.abs(y);
      if (z < 0) [x, y] = [(1 - Math.abs(y)) * Math.sign(x), (1 - Math.abs(x)) * Math.sign(y)];
      const l = Math.hypot(x, y, z);
      normals.push([x / l, y / l, z / l]);
    }
  return { low, step, positions, normals };
}

// The stored mesh's faces, in its cleaned vertex order (its OBJ download).
async function faces() {
  const list = [];
  const obj = await (await api(`/api/meshes/${mesh.id}/mesh.obj`)).text();
  for (const line of obj.split('\n'))
    if (line.startsWith('f '))
      list.push(
        line
          .trim()
          .split(/\s+/)
          .slice(1)
          .map((p) => parseInt(p, 10) - 1),
      );
  return list;
}

test('"quantized" decodes to the float32 answer within half a step and holds the float32 result', async () => {
  const n = mesh.vertices;
  const body = { type: 'lowpass', k: 6, keep: true };
  const exact = await answer('filter', body);
  const float = new Float32Array(exact.bytes);
  const compact = await answer('filter', { ...body, encoding: 'quantized' });
  const { low, step, positions } = decode(compact.bytes, n, false);
  for (let c = 0; c < 3; ++c) {
    let lo = Infinity,
      hi = -Infinity;
    for (let v = 0; v < n; ++v) {
      lo = Math.min(lo, float[3 * v + c]);
      hi = Math.max(hi, float[3 * v + c]);
    }
    assert.equal(low[c], lo, `axis ${c}: the box's minimum`);
    assert.ok(Math.abs(step[c] - (hi - lo) / 65535) <= 1e-12 * (hi - lo), `axis ${c}: the step`);
  }
  let worst = 0;
  for (let j = 0; j < 3 * n; ++j)
    worst = Math.max(worst, Math.abs(positions[j] - float[j]) / step[j % 3]);
  assert.ok(worst <= 0.5 + 1e-6, `within half a step (worst ${worst} steps)`);
  assert.ok(worst > 0.01, 'quantised, not the float32 values');
  assert.equal(compact.result, exact.result, 'the held result is the float32 answer');

  // An edit's whole-mesh answer too, within half a step.
  const edit = EDIT;
  const editFloat = new Float32Array((await answer('edit', edit)).bytes);
  const editCompact = decode((await answer('edit', { ...edit, encoding: 'quantized' })).bytes, n);
  for (let j = 0; j < 3 * n; ++j)
    assert.ok(
      Math.abs(editCompact.positions[j] - editFloat[j]) <=
        0.5 * editCompact.step[j % 3] * (1 + 1e-6) + 1e-7,
    );
});

test('"quantized_normals" carries the area-weighted normals of the answer', async () => {
  const n = mesh.vertices;
  const body = { type: 'lowpass', k: 8 };
  const float = new Float32Array((await answer('filter', body)).bytes);
  const { normals, positions } = decode(
    (await answer('filter', { ...body, encoding: 'quantized_normals' })).bytes,
    n,
    true,
  );
  assert.ok(Math.abs(positions[3] - float[3]) < 1e-3);
  const sums = new Float64Array(3 * n);
  for (const [a, b, c] of await faces()) {
    const u = [0, 1, 2].map((k) => float[3 * b + k] - float[3 * a + k]);
    const w = [0, 1, 2].map((k) => float[3 * c + k] - float[3 * a + k]);
    const cross = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
    for (const v of [a, b, c]) for (let k = 0; k < 3; ++k) sums[3 * v + k] += cross[k];
  }
  let worst = 0;
  for (let v = 0; v < n; ++v) {
    const l = Math.hypot(sums[3 * v], sums[3 * v + 1], sums[3 * v + 2]);
    const dot = [0, 1, 2].reduce((s, k) => s + (sums[3 * v + k] / l) * normals[v][k], 0);
    worst = Math.max(worst, Math.acos(Math.min(1, dot)));
  }
  // Two int8 of the octahedral map: under a degree and a half on the sphere.
  assert.ok(worst < (1.5 * Math.PI) / 180, `worst angle ${(worst * 180) / Math.PI}°`);
});

test('a bad encoding, or one the answer cannot carry, is refused saying what to send', async () => {
  for (const [encoding, says] of [
    ['int16', /"encoding" must be one of float32, quantized, quantized_normals; got "int16"/],
    ['', /"encoding" must be one of float32, quantized, quantized_normals/],
    [16, /"encoding" must be a string/],
  ]) {
    const error = await expectError(
      await post('filter', { type: 'lowpass', k: 6, encoding }),
      422,
      'invalid_parameter',
    );
    assert.match(error.message, says);
  }
  for (const accept of ['application/json', null]) {
    const error = await expectError(
      await post('filter', { type: 'lowpass', k: 6, encoding: 'quantized' }, accept),
      422,
      'invalid_parameter',
    );
    assert.match(error.message, /Accept: application\/octet-stream/);
  }
  const roi = await expectError(
    await post('edit', {
      ...EDIT,
      answer: 'roi',
      encoding: 'quantized',
    }),
    422,
  );
  assert.match(roi.message, /whole-mesh answers/);
  // "float32" is the default, as if absent.
  const plain = await answer('filter', { type: 'lowpass', k: 6, encoding: 'float32' });
  assert.equal(plain.bytes.byteLength, 12 * mesh.vertices);
});
