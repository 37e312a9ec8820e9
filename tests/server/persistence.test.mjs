// The data dir across restarts and kill -9: acknowledged uploads survive, interrupted ones leave
// nothing behind, and the server starts cleanly on what remains.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import {
  startServer,
  client,
  json,
  expectError,
  upload,
  meshBytes,
  tempDir,
  waitForJob,
} from './harness.mjs';

const leftovers = (dataDir) =>
  ['meshes', 'spectra']
    .flatMap((d) => fs.readdirSync(path.join(dataDir, d)))
    .filter((f) => f.endsWith('.tmp'));

test('meshes survive a clean restart; the same upload is then a 200', async () => {
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  const first = await upload(client(server), 'spot_low_resolution.obj');
  const second = await upload(client(server), 'hand_lowres.obj');
  await server.stop();
  server = await startServer({ dataDir });
  const api = client(server);
  const { meshes } = await json(await api('/api/meshes'), 200);
  assert.deepEqual(
    meshes.map((m) => m.id),
    [first.id, second.id],
  );
  assert.deepEqual(await json(await api(`/api/meshes/${first.id}`), 200), first);
  const again = await json(
    await api('/api/meshes', { method: 'POST', body: meshBytes('hand_lowres.obj') }),
    200,
  );
  assert.equal(again.id, second.id);
  assert.equal((await api(`/api/meshes/${first.id}/mesh.obj`)).status, 200);
  await server.stop();
  fs.rmSync(dataDir, { recursive: true });
});

test('an upload acknowledged just before kill -9 is there after the restart', async () => {
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  const stored = await upload(client(server), 'fandisk.obj');
  await server.kill9();
  server = await startServer({ dataDir });
  const api = client(server);
  assert.deepEqual(await json(await api(`/api/meshes/${stored.id}`), 200), stored);
  assert.equal((await api(`/api/meshes/${stored.id}/operators/cotan/laplacian.mtx`)).status, 200);
  await server.stop();
  fs.rmSync(dataDir, { recursive: true });
});

test('kill -9 in the middle of an upload leaves no trace', async () => {
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  const kept = await upload(client(server), 'spot_low_resolution.obj');
  const bytes = meshBytes('stanford-bunny.obj');
  const half = bytes.subarray(0, bytes.length >> 1);
  const body = new ReadableStream({
    start(controller) {
      controller.enqueue(half);
    }, // and never the rest
  });
  const pending = fetch(`${server.url}/api/meshes`, {
    method: 'POST',
    body,
    duplex: 'half',
    headers: { 'Content-Length': String(bytes.length) },
  }).then(
    () => 'answered',
    () => 'failed',
  );
  await new Promise((r) => setTimeout(r, 500));
  await server.kill9();
  assert.equal(await pending, 'failed');
  server = await startServer({ dataDir });
  const api = client(server);
  const { meshes } = await json(await api('/api/meshes'), 200);
  assert.deepEqual(
    meshes.map((m) => m.id),
    [kept.id],
  );
  assert.deepEqual(leftovers(dataDir), []);
  // The interrupted mesh uploads normally now.
  await upload(api, 'stanford-bunny.obj');
  await server.stop();
  fs.rmSync(dataDir, { recursive: true });
});

test('temporary and orphaned files from a crash are cleaned at start', async () => {
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  const kept = await upload(client(server), 'hand_lowres.obj');
  await server.stop();
  // What a crash between the steps of a write leaves: a temp file, and a sidecar whose mesh
  // file never got renamed into place.
  // Both from a crash an hour ago: younger ones may be another server's writes in progress
  // (several processes can share a data dir) and are left alone.
  const anHourAgo = new Date(Date.now() - 3600e3);
  for (const name of [`${'a'.repeat(32)}.mesh.123-1.tmp`, `${'b'.repeat(32)}.json`]) {
    fs.writeFileSync(
      path.join(dataDir, 'meshes', name),
      name.endsWith('.tmp') ? 'partial' : '{"name": "x"}',
    );
    fs.utimesSync(path.join(dataDir, 'meshes', name), anHourAgo, anHourAgo);
  }
  server = await startServer({ dataDir });
  const api = client(server);
  assert.deepEqual(
    (await json(await api('/api/meshes'), 200)).meshes.map((m) => m.id),
    [kept.id],
  );
  assert.deepEqual(fs.readdirSync(path.join(dataDir, 'meshes')).sort(), [
    `${kept.id}.json`,
    `${kept.id}.mesh`,
  ]);
  await server.stop();
  fs.rmSync(dataDir, { recursive: true });
});

test('every upload reads back after a restart the way it was read at upload', async () => {
  // Only the ".obj" name tells these bytes from other text (an OBJ whose first statement is "l").
  const obj = 'l 1 2\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n';
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  const stored = await json(
    await client(server)('/api/meshes?name=line-first.obj', { method: 'POST', body: obj }),
    201,
  );
  assert.equal(stored.format, 'obj');
  await server.stop();
  server = await startServer({ dataDir }); // nothing cached: the bytes are read again
  const answer = await client(server)(`/api/meshes/${stored.id}/mesh.obj`);
  assert.equal(answer.status, 200, await answer.text());
  await server.stop();
  fs.rmSync(dataDir, { recursive: true });
});

test('a damaged store is a server error, the damaged mesh is quarantined, a garbled sidecar keeps its basis', async () => {
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  let api = client(server);
  const truncated = await upload(api, 'spot_low_resolution.obj');
  const swapped = await upload(api, 'hand_lowres.obj');
  const kept = await upload(api, 'fandisk.obj');
  const started = await json(
    await api(`/api/meshes/${kept.id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'graph', k: 8 }),
    }),
    202,
  );
  assert.equal((await waitForJob(api, started.job.url)).state, 'done');
  const computed = await json(await api(`/api/meshes/${kept.id}/spectra/graph`), 200);
  await server.stop();

  const meshFile = (id) => path.join(dataDir, 'meshes', `${id}.mesh`);
  fs.truncateSync(meshFile(truncated.id), 100);
  fs.copyFileSync(meshFile(kept.id), meshFile(swapped.id)); // valid, but another mesh's bytes
  for (const f of fs.readdirSync(path.join(dataDir, 'spectra')))
    if (f.endsWith('.json')) fs.writeFileSync(path.join(dataDir, 'spectra', f), '{garbled');

  server = await startServer({ dataDir });
  api = client(server);
  for (const damaged of [truncated, swapped]) {
    await expectError(await api(`/api/meshes/${damaged.id}/mesh.obj`), 500, 'storage_error');
    await expectError(await api(`/api/meshes/${damaged.id}`), 404, 'not_found');
    assert.ok(fs.existsSync(path.join(dataDir, 'meshes', `${damaged.id}.corrupt`)));
  }
  assert.match(server.stderr(), /is damaged/);
  const { meshes } = await json(await api('/api/meshes'), 200);
  assert.deepEqual(
    meshes.map((m) => m.id),
    [kept.id],
  );
  const reloaded = await json(await api(`/api/meshes/${kept.id}/spectra/graph`), 200);
  assert.deepEqual(reloaded.eigenvalues, computed.eigenvalues);
  assert.equal(reloaded.computed_seconds, 0); // the time was in the garbled sidecar
  await server.stop();
  fs.rmSync(dataDir, { recursive: true });
});
