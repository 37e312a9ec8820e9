// Many clients at once on several meshes: no 5xx, and every answer equal to the one a lone
// client gets.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, client, json, upload } from './harness.mjs';

let server;
let api;
before(async () => {
  server = await startServer({ args: ['--cache-mb', '4'] }); // small: entries get evicted and rebuilt
  api = client(server, { keepAlive: true });
});
after(async () => {
  await server.stop();
});

test('concurrent uploads, reads and filters on several meshes', async () => {
  const names = ['spot_low_resolution.obj', 'hand_lowres.obj', 'fandisk.obj'];
  const meshes = await Promise.all(names.map((name) => upload(api, name)));
  const requests = [];
  for (const mesh of meshes) {
    const filter = (type) => [
      `/api/meshes/${mesh.id}/filter`,
      {
        method: 'POST',
        body: JSON.stringify({ type, iterations: 3 }),
        headers: { Accept: 'application/octet-stream' },
      },
    ];
    requests.push(
      [`/api/meshes/${mesh.id}`],
      [`/api/meshes/${mesh.id}/mesh.obj`],
      [`/api/meshes/${mesh.id}/operators/cotan/laplacian.mtx`],
      [`/api/meshes/${mesh.id}/mesh.glb`],
      [`/api/meshes/${mesh.id}/mesh.glb?draco=1`],
      filter('taubin'),
      filter('laplacian_explicit'),
      [
        `/api/meshes/${mesh.id}/edit`,
        {
          method: 'POST',
          body: JSON.stringify({ method: 'stretch', rate: 0.1 }),
          headers: { Accept: 'application/octet-stream' },
        },
      ],
    );
  }
  const fetchBytes = async ([url, init]) => {
    let response;
    try {
      response = await api(url, init);
    } catch (error) {
      throw new Error(`${init?.method ?? 'GET'} ${url}: ${error} ${error.cause}`, { cause: error });
    }
    let bytes;
    try {
      bytes = Buffer.from(await response.arrayBuffer());
    } catch (error) {
      throw new Error(`reading ${init?.method ?? 'GET'} ${url}: ${error} ${error.cause}`, {
        cause: error,
      });
    }
    assert.ok(response.status < 500, `${url}: ${response.status} ${bytes}`);
    assert.equal(response.status, 200, `${url}: ${bytes}`);
    return bytes;
  };
  const alone = [];
  for (const request of requests) alone.push(await fetchBytes(request));
  // 40 clients, each running every request in its own shuffled order, plus re-uploads.
  const clients = Array.from({ length: 40 }, async (_, c) => {
    const order = requests
      .map((_, i) => i)
      .sort((a, b) => ((a * 7 + c * 13) % 17) - ((b * 7 + c * 13) % 17));
    for (const i of order) {
      const bytes = await fetchBytes(requests[i]);
      assert.ok(bytes.equals(alone[i]), `${requests[i][0]}: a different answer under load`);
    }
    const again = await api('/api/meshes', {
      method: 'POST',
      body: await (await api(`/api/meshes/${meshes[c % 3].id}/mesh.obj`)).text(),
    });
    assert.ok([200, 201].includes(again.status));
  });
  try {
    await Promise.all(clients);
  } catch (error) {
    throw new Error(
      `${error}; server alive: ${server.child.exitCode === null}; stderr: ${server.stderr()}`,
      { cause: error },
    );
  }
  const metrics = await (await api('/metrics')).text();
  assert.doesNotMatch(metrics, /status="5\d\d"/);
  assert.equal((await json(await api('/api/health'), 200)).status, 'ok');
});
