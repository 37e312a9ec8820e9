// The tables outside the cache have a bound in bytes and a gauge (issue 19): the store's index
// (each entry capped where it is decoded, the whole within --max-index-mb) and the jobs' records.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import crypto from 'node:crypto';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, client, json, expectError, upload, tempDir } from './harness.mjs';

// A gauge's value in /metrics' text (NaN when the server has no such gauge).
const gauge = (text, name) => Number(text.match(new RegExp(`^${name} (\\S+)$`, 'm'))?.[1]);
const gauges = async (api) => (await api('/metrics')).text();

async function serverFor(t, options) {
  const server = await startServer(options);
  t.after(() => server.stop());
  return server;
}

const tinyObj = (i) => `# ${i}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n`;
const idOf = (bytes) => crypto.createHash('sha256').update(bytes).digest('hex').slice(0, 32);

test("the store's index: entries capped as decoded, counted, the whole within --max-index-mb", async (t) => {
  const dataDir = tempDir();
  const args = ['--max-index-mb', '1'];
  let server = await serverFor(t, { dataDir, args });
  let api = client(server, { keepAlive: true });
  let metrics = await gauges(api);
  assert.equal(gauge(metrics, 'lapmesh_store_index_limit_bytes'), 1 << 20);
  assert.equal(gauge(metrics, 'lapmesh_store_index_bytes'), 0);
  const first = await upload(api, 'first.obj', tinyObj(-1));
  const one = gauge(await gauges(api), 'lapmesh_store_index_bytes');
  assert.ok(one > 200 && one < 1024, `a tiny mesh's entry holds ${one} bytes`);

  // Sidecars "another server" wrote: a 1 MB one is not read at all, one nested past any report
  // is refused while parsed (both: the mesh is unknown here, and nothing is indexed), and one
  // within the file's bound has each field cut as an upload's would be.
  const meshes = path.join(dataDir, 'meshes');
  const sidecar = JSON.parse(fs.readFileSync(path.join(meshes, `${first.id}.json`), 'utf8'));
  const plant = (i, meta) => {
    const bytes = tinyObj(i);
    const id = idOf(bytes);
    fs.writeFileSync(
      path.join(meshes, `${id}.json`),
      typeof meta === 'string' ? meta : JSON.stringify(meta),
    );
    fs.writeFileSync(path.join(meshes, `${id}.mesh`), bytes);
    return id;
  };
  const huge = plant(1, { ...sidecar, name: 'n'.repeat(1 << 20) });
  const nested = plant(
    2,
    `{"name":"x","format":"obj","bytes":1,"report":${'['.repeat(5000)}${']'.repeat(5000)}}`,
  );
  const long = plant(3, {
    ...sidecar,
    name: 'é'.repeat(1500),
    report: {
      ...sidecar.report,
      warnings: Array(36).fill('w'.repeat(300)),
      junk: Array(300).fill(0),
    },
  });
  for (const id of [huge, nested])
    await expectError(await api(`/api/meshes/${id}`), 404, 'not_found');
  assert.equal(gauge(await gauges(api), 'lapmesh_store_index_bytes'), one);
  const capped = await json(await api(`/api/meshes/${long}`), 200);
  assert.ok(
    Buffer.byteLength(capped.name) <= 200,
    `a name of ${Buffer.byteLength(capped.name)} bytes`,
  );
  assert.match(capped.name, /^(é)+…$/);
  assert.equal(capped.warnings.length, 16);
  assert.ok(capped.warnings.every((w) => Buffer.byteLength(w) <= 256));
  assert.equal(capped.junk, undefined);
  const two = gauge(await gauges(api), 'lapmesh_store_index_bytes');
  assert.ok(two - one < 6 * 1024, `the capped entry holds ${two - one} bytes`);

  // 1,500 meshes another server stored, 1 KB of index each: the index takes what fits in 1 MB
  // when it agrees with the folder again, and those past it are found (their sidecar read on
  // each request) though not listed.
  const planted = [];
  for (let i = 10; i < 1510; ++i)
    planted.push(plant(i, { ...sidecar, name: `${'m'.repeat(196)}.obj` }));
  const listed = new Set();
  for (let cursor = null; ;) {
    const page = await json(
      await api(`/api/meshes?limit=1000${cursor ? `&cursor=${cursor}` : ''}`),
      200,
    );
    for (const mesh of page.meshes) listed.add(mesh.id);
    cursor = page.next_cursor;
    if (cursor === null) break;
  }
  metrics = await gauges(api);
  assert.ok(gauge(metrics, 'lapmesh_store_index_bytes') <= 1 << 20);
  assert.ok(listed.size > 800 && listed.size < 1500, `${listed.size} meshes listed`);
  const unlisted = planted.find((id) => !listed.has(id));
  assert.equal((await json(await api(`/api/meshes/${unlisted}`), 200)).id, unlisted);
  // An upload is then refused: a 507 naming the limit, and nothing stored.
  const bytes = tinyObj(-3);
  const error = await expectError(
    await api('/api/meshes?name=late.obj', { method: 'POST', body: bytes }),
    507,
    'insufficient_storage',
  );
  assert.match(error.message, /index is full.*--max-index-mb/);
  assert.equal(fs.existsSync(path.join(meshes, `${idOf(bytes)}.mesh`)), false);
  // Room made by a delete takes it.
  const listedId = planted.find((id) => listed.has(id));
  assert.equal((await api(`/api/meshes/${listedId}`, { method: 'DELETE' })).status, 204);
  await json(await api('/api/meshes?name=late.obj', { method: 'POST', body: bytes }), 201);

  // Rebuilt from the folder at a restart: within the bound again.
  await server.stop();
  server = await serverFor(t, { dataDir, args });
  api = client(server, { keepAlive: true });
  await json(await api('/api/meshes?limit=1'), 200);
  assert.ok(gauge(await gauges(api), 'lapmesh_store_index_bytes') <= 1 << 20);
});

test("the jobs' records are counted in /metrics", async (t) => {
  const server = await serverFor(t, { args: ['--workers', '1'] });
  const api = client(server, { keepAlive: true });
  assert.equal(gauge(await gauges(api), 'lapmesh_jobs_table_bytes'), 0);
  const { id } = await upload(api, 'spot.obj');
  const cycles = 40;
  for (let k = 20; k < 20 + cycles; ++k) {
    const { job } = await json(
      await api(`/api/meshes/${id}/spectra`, {
        method: 'POST',
        body: JSON.stringify({ laplacian: 'graph', k }),
        headers: { 'Content-Type': 'application/json' },
      }),
      202,
    );
    assert.equal((await api(job.url, { method: 'DELETE' })).status, 200);
  }
  const bytes = gauge(await gauges(api), 'lapmesh_jobs_table_bytes');
  // Each record: the job's fields, its id and key, its result URL and message, and their nodes.
  assert.ok(bytes > cycles * 300 && bytes < cycles * 2048, `${cycles} records hold ${bytes} bytes`);
});
