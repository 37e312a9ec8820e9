// Several `lapmesh serve` processes over one data dir (replicas behind a proxy on one volume):
// an upload acknowledged by one is readable from the other, a spectrum computed by one is found
// on disk by the other instead of recomputed, a DELETE on one is a 404 on the other, two
// processes computing the same spectrum at once leave one valid basis file, a job whose mesh the
// other deleted fails and stores nothing, and kill -9 of one during a job loses nothing.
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

const post = (body) => ({
  method: 'POST',
  body: JSON.stringify(body),
  headers: { 'Content-Type': 'application/json' },
});
const spectraFiles = (dataDir) => fs.readdirSync(path.join(dataDir, 'spectra')).sort();
const tmpFiles = (dataDir) =>
  ['meshes', 'spectra']
    .flatMap((d) => fs.readdirSync(path.join(dataDir, d)))
    .filter((f) => f.endsWith('.tmp'));

// A server that is killed when its test ends, whether or not the test got as far as stop(): a
// failed assertion must not leave processes running on the data dir.
async function serve(t, options) {
  const server = await startServer(options);
  t.after(() => server.kill9());
  return server;
}

async function pair(t) {
  const dataDir = tempDir();
  const a = await serve(t, { dataDir });
  const b = await serve(t, { dataDir });
  return { dataDir, a, b, apiA: client(a), apiB: client(b) };
}

// Requests a spectrum and waits for it: the finished job's answer or the stored spectrum's.
async function computed(api, id, body) {
  const response = await api(`/api/meshes/${id}/spectra`, post(body));
  if (response.status === 200) return json(response, 200);
  const { job } = await json(response, 202);
  const done = await waitForJob(api, job.url);
  assert.equal(done.state, 'done', done.message);
  return json(await api(done.result_url), 200);
}

test('an upload on one process is found, listed and deduplicated on the other', async (t) => {
  const { a, b, apiA, apiB } = await pair(t);
  const first = await upload(apiA, 'spot_low_resolution.obj');
  assert.deepEqual(await json(await apiB(`/api/meshes/${first.id}`), 200), first);
  const second = await upload(apiB, 'hand_lowres.obj');
  assert.deepEqual(await json(await apiA(`/api/meshes/${second.id}`), 200), second);
  const listA = await json(await apiA('/api/meshes'), 200);
  const listB = await json(await apiB('/api/meshes'), 200);
  assert.deepEqual(listA, listB);
  assert.deepEqual(
    listA.meshes.map((m) => m.id),
    [first.id, second.id],
  );
  // The same bytes on the other process: the stored mesh, 200 and not a second copy.
  const again = await json(
    await apiB('/api/meshes', { method: 'POST', body: meshBytes('spot_low_resolution.obj') }),
    200,
  );
  assert.equal(again.id, first.id);
  assert.equal((await apiB(`/api/meshes/${first.id}/mesh.glb`)).status, 200);
  await a.stop();
  await b.stop();
});

test('a spectrum computed by one process is served by the other from disk; a larger one replaces it', async (t) => {
  const { dataDir, a, b, apiA, apiB } = await pair(t);
  const { id } = await upload(apiA, 'spot_low_resolution.obj');
  const small = await computed(apiA, id, { laplacian: 'cotan', k: 10 });
  // Stored: the other process answers at once (200, no job) with the same values.
  const found = await json(
    await apiB(`/api/meshes/${id}/spectra`, post({ laplacian: 'cotan', k: 8 })),
    200,
  );
  assert.deepEqual(found.eigenvalues, small.eigenvalues);
  const filterA = await apiA(`/api/meshes/${id}/filter`, {
    ...post({ type: 'lowpass', k: 5 }),
    headers: { Accept: 'application/octet-stream' },
  });
  const filterB = await apiB(`/api/meshes/${id}/filter`, {
    ...post({ type: 'lowpass', k: 5 }),
    headers: { Accept: 'application/octet-stream' },
  });
  assert.equal(filterA.status, 200);
  assert.deepEqual(
    Buffer.from(await filterB.arrayBuffer()),
    Buffer.from(await filterA.arrayBuffer()),
  );
  // B has k = 10 cached; A replaces the file with k = 20: B serves the new one.
  const large = await computed(apiA, id, { laplacian: 'cotan', k: 20 });
  const seenByB = await json(await apiB(`/api/meshes/${id}/spectra/cotan`), 200);
  assert.equal(seenByB.k, 20);
  assert.deepEqual(seenByB.eigenvalues, large.eigenvalues);
  assert.deepEqual(spectraFiles(dataDir), [
    `${id}.cotan.voronoi.basis`,
    `${id}.cotan.voronoi.json`,
  ]);
  await a.stop();
  await b.stop();
});

test('a DELETE on one process is a 404 on the other, cached data included', async (t) => {
  const { dataDir, a, b, apiA, apiB } = await pair(t);
  const kept = await upload(apiB, 'hand_lowres.obj');
  const { id } = await upload(apiA, 'spot_low_resolution.obj');
  await computed(apiA, id, { laplacian: 'graph', k: 6 });
  // Both have the mesh and its spectrum in memory now.
  for (const api of [apiA, apiB]) {
    await json(await api(`/api/meshes/${id}/spectra/graph`), 200);
    assert.equal(
      (await api(`/api/meshes/${id}/filter`, post({ type: 'lowpass', k: 3, laplacian: 'graph' })))
        .status,
      200,
    );
  }
  assert.equal((await apiB(`/api/meshes/${id}`, { method: 'DELETE' })).status, 204);
  for (const api of [apiA, apiB]) {
    await expectError(await api(`/api/meshes/${id}`), 404, 'not_found');
    await expectError(await api(`/api/meshes/${id}/mesh.obj`), 404, 'not_found');
    await expectError(await api(`/api/meshes/${id}/spectra/graph`), 404);
    await expectError(
      await api(`/api/meshes/${id}/filter`, post({ type: 'lowpass', k: 3, laplacian: 'graph' })),
      404,
      'not_found',
    );
    assert.deepEqual(
      (await json(await api('/api/meshes'), 200)).meshes.map((m) => m.id),
      [kept.id],
    );
  }
  await expectError(await apiA(`/api/meshes/${id}`, { method: 'DELETE' }), 404, 'not_found');
  assert.deepEqual(spectraFiles(dataDir), []);
  // Uploaded again on the deleting process: both see it again, without the old spectrum.
  await upload(apiB, 'spot_low_resolution.obj');
  await json(await apiA(`/api/meshes/${id}`), 200);
  await expectError(await apiA(`/api/meshes/${id}/spectra/graph`), 404, 'not_computed');
  await a.stop();
  await b.stop();
});

test('a job whose mesh the other process deleted fails saying so, and stores nothing', async (t) => {
  const { dataDir, a, b, apiA, apiB } = await pair(t);
  const { id } = await upload(apiA, 'stanford-bunny.obj');
  const { job } = await json(
    await apiA(`/api/meshes/${id}/spectra`, post({ laplacian: 'cotan', k: 100 })),
    202,
  );
  for (let i = 0; i < 200; ++i) {
    if ((await json(await apiA(job.url), 200)).state === 'running') break;
    await new Promise((r) => setTimeout(r, 20));
  }
  // B cannot cancel A's job: A finds the mesh gone when it comes to store the spectrum.
  assert.equal((await apiB(`/api/meshes/${id}`, { method: 'DELETE' })).status, 204);
  const ended = await waitForJob(apiA, job.url);
  assert.equal(ended.state, 'failed', JSON.stringify(ended));
  assert.match(ended.message, /deleted/);
  assert.equal(ended.pairs, 0);
  await expectError(await apiA(job.result_url), 404);
  assert.deepEqual(spectraFiles(dataDir), []);
  assert.deepEqual(tmpFiles(dataDir), []);
  await a.stop();
  await b.stop();
});

test('the same spectrum on both processes at once: one valid basis file, the same answers', async (t) => {
  const { dataDir, a, b, apiA, apiB } = await pair(t);
  const { id } = await upload(apiA, 'fandisk.obj');
  await json(await apiB(`/api/meshes/${id}`), 200);
  const request = { laplacian: 'cotan', k: 60 };
  const [fromA, fromB] = await Promise.all([
    computed(apiA, id, request),
    computed(apiB, id, request),
  ]);
  assert.deepEqual(fromA.eigenvalues.length, 60);
  for (let i = 0; i < 60; ++i)
    assert.ok(
      Math.abs(fromA.eigenvalues[i] - fromB.eigenvalues[i]) <=
        1e-9 * Math.max(1, fromA.eigenvalues[i]),
    );
  assert.deepEqual(spectraFiles(dataDir), [
    `${id}.cotan.voronoi.basis`,
    `${id}.cotan.voronoi.json`,
  ]);
  assert.deepEqual(tmpFiles(dataDir), []);
  await a.stop();
  await b.stop();
  // A fresh process reads the file (it is valid and complete) and serves both answers' values.
  const c = await serve(t, { dataDir });
  const stored = await json(await client(c)(`/api/meshes/${id}/spectra/cotan`), 200);
  assert.equal(stored.k, 60);
  assert.ok(
    [fromA.eigenvalues, fromB.eigenvalues].some(
      (e) => JSON.stringify(e) === JSON.stringify(stored.eigenvalues),
    ),
  );
  await c.stop();
});

test('driven concurrently, with kill -9 of one during a job: no 5xx, nothing lost, the same answers', async (t) => {
  const { dataDir, a, b, apiA, apiB } = await pair(t);
  const names = ['spot_low_resolution.obj', 'hand_lowres.obj', 'fandisk.obj'];
  const statuses = [];
  const track = async (promise) => {
    const r = await promise;
    statuses.push(r.status);
    return r;
  };
  // Every mesh uploaded on both at once: each acknowledged, one stored copy.
  const uploads = await Promise.all(
    names.flatMap((name) =>
      [apiA, apiB].map((api) =>
        track(api(`/api/meshes?name=${name}`, { method: 'POST', body: meshBytes(name) })),
      ),
    ),
  );
  const ids = [...new Set(await Promise.all(uploads.map(async (r) => (await r.json()).id)))];
  assert.equal(ids.length, names.length);
  assert.deepEqual(
    await json(await apiA('/api/meshes'), 200),
    await json(await apiB('/api/meshes'), 200),
  );
  // A long job on A, killed in the middle; B goes on serving and computing meanwhile.
  const big = await upload(apiA, 'nefertiti.obj');
  const { job } = await json(
    await apiA(`/api/meshes/${big.id}/spectra`, post({ laplacian: 'cotan', k: 300 })),
    202,
  );
  const small = await computed(apiB, ids[0], { laplacian: 'cotan', k: 12 });
  for (let i = 0; i < 400; ++i) {
    if ((await json(await apiA(job.url), 200)).state === 'running') break;
    await new Promise((r) => setTimeout(r, 10));
  }
  await a.kill9();
  await Promise.all(
    ids.map(async (id) => {
      await track(apiB(`/api/meshes/${id}`));
      await track(apiB(`/api/meshes/${id}/mesh.glb`));
    }),
  );
  await track(apiB(`/api/meshes/${ids[2]}`, { method: 'DELETE' }));
  const restarted = await serve(t, { dataDir });
  const apiC = client(restarted);
  await expectError(await apiC(`/api/meshes/${ids[2]}`), 404, 'not_found');
  await expectError(await apiC(`/api/meshes/${big.id}/spectra/cotan`), 404, 'not_computed'); // never finished
  assert.deepEqual(
    (await json(await apiC(`/api/meshes/${ids[0]}/spectra/cotan`), 200)).eigenvalues,
    small.eigenvalues,
  );
  for (const id of [ids[0], ids[1], big.id]) {
    const [fromB, fromC] = await Promise.all(
      [apiB, apiC].map(async (api) => (await track(api(`/api/meshes/${id}/mesh.obj`))).text()),
    );
    assert.ok(fromB.length > 0);
    assert.equal(fromB, fromC);
  }
  assert.deepEqual(
    await json(await apiB('/api/meshes'), 200),
    await json(await apiC('/api/meshes'), 200),
  );
  assert.ok(
    statuses.every((s) => s < 500),
    `statuses: ${statuses}`,
  );
  assert.deepEqual(
    statuses.filter((s) => s >= 400),
    [],
  );
  await b.stop();
  await restarted.stop();
});
