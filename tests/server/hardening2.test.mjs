// Hostile and careless clients, round 2 (issue 19): answers that are right or refused, slow
// readers served whole, replicas that lose no upload, strict framing, bounded tables and slots.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, client, json, upload } from './harness.mjs';

// A server for this test, stopped when it ends, passed or failed.
async function serverFor(t, options) {
  const server = await startServer(options);
  t.after(() => server.stop());
  return server;
}

test('a result beyond ±1e15 is a 422 in every answer format, its number printed short', async (t) => {
  const server = await serverFor(t);
  const api = client(server);
  const mesh = await upload(api, 'spot_low_resolution.obj');
  const requests = [
    // Finite in double precision (1.6e300), infinite as float32, refused by GLB.
    { method: 'stretch', axis: 'y', rate: 1e300 },
    // Within float32 but beyond what an upload may hold.
    { method: 'stretch', axis: 'y', rate: 1e20 },
  ];
  for (const body of requests) {
    for (const accept of ['application/json', 'application/octet-stream', 'model/gltf-binary']) {
      const what = `stretch rate ${body.rate} as ${accept}`;
      const response = await api(`/api/meshes/${mesh.id}/edit`, {
        method: 'POST', body: JSON.stringify(body), headers: { Accept: accept },
      });
      const text = await response.text();
      assert.equal(response.status, 422, `${what}: ${text.slice(0, 200)}`);
      const { error } = JSON.parse(text);
      assert.equal(error.code, 'invalid_parameter', what);
      assert.match(error.message, /the result has a coordinate of \d\.\d*e\+\d+, beyond ±1e15/, what);
      assert.ok(error.message.length < 200, `${what}: ${error.message}`);
    }
  }
  // The ROI-only answer of a drag follows the same rule.
  const roi = await api(`/api/meshes/${mesh.id}/edit`, {
    method: 'POST',
    body: JSON.stringify({ method: 'laplacian', roi: { center: 0, radius: 0.3 }, handles: [{ vertex: 0, position: [1e200, 0, 0] }], answer: 'roi' }),
    headers: { Accept: 'application/octet-stream' },
  });
  assert.equal(roi.status, 422, await roi.text());
  // In range, still answered.
  const fine = await api(`/api/meshes/${mesh.id}/edit`, {
    method: 'POST', body: JSON.stringify({ method: 'stretch', axis: 'y', rate: 1e6 }), headers: { Accept: 'application/json' },
  });
  assert.equal(fine.status, 200);
});
