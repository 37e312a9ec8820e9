// Welding on upload: a flat-shaded export (every triangle its own three vertices) is stored as
// the connected mesh by default, `weld` says otherwise, and a restart reads it back the same way.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import {
  startServer,
  client,
  json,
  expectError,
  meshBytes,
  tempDir,
  waitForJob,
} from './harness.mjs';

// spot_low_resolution.obj (829 vertices, 1,654 triangles) with every corner its own vertex.
function splitObj(name) {
  const vertices = [],
    lines = [];
  let corner = 0;
  for (const line of meshBytes(name).toString().split('\n')) {
    const parts = line.trim().split(/\s+/);
    if (parts[0] === 'v') vertices.push(parts.slice(1, 4).join(' '));
    if (parts[0] !== 'f') continue;
    const ids = parts.slice(1).map((p) => parseInt(p.split('/')[0], 10) - 1);
    const face = [];
    for (const id of ids) {
      lines.push(`v ${vertices[id]}`);
      face.push(++corner);
    }
    lines.push(`f ${face.join(' ')}`);
  }
  return Buffer.from(lines.join('\n') + '\n');
}

const objVertices = (text) => text.split('\n').filter((l) => l.startsWith('v ')).length;

test('uploads are welded unless weld says otherwise, and read back alike after a restart', async () => {
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  let api = client(server);
  const bytes = splitObj('spot_low_resolution.obj');
  const post = (query, body = bytes) =>
    api(`/api/meshes?name=split.obj${query}`, { method: 'POST', body });
  const welded = await json(await post(''), 201);
  assert.equal(welded.vertices, 829);
  assert.equal(welded.welded_vertices, 3 * 1654 - 829);
  assert.equal(welded.components, 1);
  assert.equal(welded.weld, 'exact');
  assert.equal((await json(await post('&weld=exact'), 200)).id, welded.id);
  const kept = await json(await post('&weld=off'), 201);
  assert.notEqual(kept.id, welded.id); // one file, two meshes
  assert.equal(kept.vertices, 3 * 1654);
  assert.equal(kept.welded_vertices, 0);
  assert.equal(kept.components, 1654);
  assert.equal(kept.weld, 'off');
  const form = new FormData();
  form.append('file', new Blob([bytes]), 'split.obj');
  form.append('weld', '1e-6');
  const near = await json(await api('/api/meshes', { method: 'POST', body: form }), 201);
  assert.equal(near.vertices, 829);
  assert.equal(near.weld, '1e-06');
  const refused = await expectError(await post('&weld=0.5'), 422, 'invalid_parameter');
  assert.match(refused.message, /weld must be a tolerance from 0 to 0.01/);
  await expectError(await post('&weld=yes'), 422, 'invalid_parameter');

  const before = {};
  for (const mesh of [welded, kept, near])
    before[mesh.id] = await (await api(`/api/meshes/${mesh.id}/mesh.obj`)).text();
  assert.equal(objVertices(before[welded.id]), 829);
  assert.equal(objVertices(before[kept.id]), 3 * 1654);
  await server.stop();
  server = await startServer({ dataDir });
  api = client(server);
  for (const mesh of [welded, kept, near]) {
    assert.deepEqual(await json(await api(`/api/meshes/${mesh.id}`), 200), mesh);
    assert.equal(await (await api(`/api/meshes/${mesh.id}/mesh.obj`)).text(), before[mesh.id]);
  }
  // The split mesh's 1,654 components: k = 20 is twenty indicator functions, answered at once.
  const { job } = await json(
    await api(`/api/meshes/${kept.id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'cotan', k: 20 }),
    }),
    202,
  );
  assert.equal((await waitForJob(api, job.url, 30000)).state, 'done');
  const spectrum = await json(await api(`/api/meshes/${kept.id}/spectra/cotan`), 200);
  assert.deepEqual(spectrum.eigenvalues, new Array(20).fill(0));
  assert.equal(spectrum.requested_k, 20);
  await server.stop();
  fs.rmSync(dataDir, { recursive: true });
});
