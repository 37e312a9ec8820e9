// Hostile and careless clients, round 2 continued (issue 19): a liveness probe without a token,
// body limits that count everything a body holds, slots and tables no client can fill, listing
// in O(page), and memory charged for what it holds.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import crypto from 'node:crypto';
import fs from 'node:fs';
import net from 'node:net';
import path from 'node:path';
import { startServer, client, json, expectError, meshBytes, sanitized } from './harness.mjs';

// A gauge's value in /metrics' text.
const gauge = (text, name) => Number(text.match(new RegExp(`^${name} (\\S+)$`, 'm'))[1]);

// A server for this test, stopped when it ends, passed or failed.
async function serverFor(t, options) {
  const server = await startServer(options);
  t.after(() => server.stop());
  return server;
}

test('GET /api/health answers without a token under --token, telling only status and version', async (t) => {
  const server = await serverFor(t, { args: ['--token', 's3cret'] });
  const anonymous = client(server);
  const health = await json(await anonymous('/api/health'), 200);
  assert.deepEqual(Object.keys(health).sort(), ['status', 'version']);
  assert.equal(health.status, 'ok');
  assert.equal((await anonymous('/api/health', { method: 'HEAD' })).status, 200);
  // Everything else under /api still needs it, and a body to health is still refused unread.
  await expectError(await anonymous('/api'), 401, 'unauthorized');
  await expectError(await anonymous('/api/meshes'), 401, 'unauthorized');
  await expectError(
    await anonymous('/api/health?x=1', { method: 'POST', body: 'x' }),
    401,
    'unauthorized',
  );
});

// A request body sent chunked (no Content-Length to refuse it by).
const chunked = (bytes) => ({
  body: new ReadableStream({
    start(controller) {
      for (let at = 0; at < bytes.length; at += 1 << 16)
        controller.enqueue(bytes.subarray(at, at + (1 << 16)));
      controller.close();
    },
  }),
  duplex: 'half',
});

test('a multipart body counts whole against --max-upload-mb, and its parts are bounded', async (t) => {
  const server = await serverFor(t, { args: ['--max-upload-mb', '1'] });
  const api = client(server);
  const headers = { 'Content-Type': 'multipart/form-data; boundary=BOUND' };
  const triangle = 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n';
  const file = `--BOUND\r\nContent-Disposition: form-data; name="file"; filename="t.obj"\r\n\r\n${triangle}\r\n--BOUND--\r\n`;
  const empty = '--BOUND\r\nContent-Disposition: form-data; name="a"\r\n\r\n\r\n';
  // 2 MB of empty parts: their contents are nothing, the body twice the limit.
  const flood = Buffer.from(empty.repeat(Math.ceil((2 * 2 ** 20) / empty.length)) + file);
  const refused = await expectError(
    await api('/api/meshes', { method: 'POST', headers, ...chunked(flood) }),
    413,
    'too_large',
  );
  assert.match(refused.message, /--max-upload-mb/);
  // Within the limit but over the parts a form may have.
  const many = Buffer.from(empty.repeat(100) + file);
  const parts = await expectError(
    await api('/api/meshes', { method: 'POST', headers, body: many }),
    413,
    'too_large',
  );
  assert.match(parts.message, /at most 64 parts/);
  // A form of a few parts is stored, its file found among them.
  const stored = await json(
    await api('/api/meshes', { method: 'POST', headers, body: empty.repeat(3) + file }),
    201,
  );
  assert.equal(stored.vertices, 3);
  // A form that does not end is a 400 naming what is wrong.
  const cut = await expectError(
    await api('/api/meshes', { method: 'POST', headers, body: file.slice(0, -12) }),
    400,
    'invalid_request',
  );
  assert.match(cut.message, /multipart form/);
});

// Opens `count` uploads announcing 200 MB and sends each `rate` bytes/s; returns a stop function.
async function trickleUploads(server, count, rate) {
  const { hostname, port } = new URL(server.url);
  const sockets = [];
  for (let i = 0; i < count; ++i) {
    const socket = net.connect({ port: Number(port), host: hostname });
    socket.on('error', () => {});
    await new Promise((resolve) => socket.once('connect', resolve));
    socket.write(
      `POST /api/meshes?name=slow${i}.obj HTTP/1.1\r\nHost: x\r\nContent-Length: 20000000\r\n\r\n`,
    );
    sockets.push(socket);
  }
  const chunk = '#'.repeat(rate / 8);
  const timer = setInterval(() => {
    for (const socket of sockets) if (!socket.destroyed) socket.write(chunk);
  }, 125);
  return () => {
    clearInterval(timer);
    sockets.forEach((socket) => socket.destroy());
  };
}

// Sends a header announcing a body and nothing more; resolves with the answer's head (or '' if
// none came within `ms`).
function headerOnly(server, ms) {
  const { hostname, port } = new URL(server.url);
  return new Promise((resolve) => {
    const socket = net.connect({ port: Number(port), host: hostname });
    let answer = '';
    const done = () => {
      clearTimeout(timer);
      socket.destroy();
      resolve(answer);
    };
    const timer = setTimeout(done, ms);
    socket.on('error', done);
    socket.on('data', (chunk) => {
      answer += chunk;
      if (answer.includes('\r\n\r\n')) done();
    });
    socket.write('POST /api/meshes HTTP/1.1\r\nHost: x\r\nContent-Length: 100000\r\n\r\n');
  });
}

test('large-body slots are held only at 16 KiB/s, and a request waiting for one is a 503 in time', async (t) => {
  const server = await serverFor(t);
  const api = client(server);
  const mesh = meshBytes('spot_low_resolution.obj'); // over 64 KiB: it needs a large-body slot
  // 16 uploads at 12 KB/s each held every slot for as long as their 200 MB would take (20 MB
  // here, so that 16 fit in the memory bodies may reserve together, 512 MB by default).
  const stopSlow = await trickleUploads(server, 16, 12000);
  t.after(stopSlow);
  await new Promise((r) => setTimeout(r, 6500));
  const start = Date.now();
  await json(
    await api('/api/meshes?name=probe.obj', {
      method: 'POST',
      body: mesh,
      signal: AbortSignal.timeout(8000),
    }),
    201,
  );
  assert.ok(Date.now() - start < 8000);
  stopSlow();
  // 16 uploads at 24 KB/s keep their slots; a 17th waits 10 s for one, then is told to come back.
  const stopSteady = await trickleUploads(server, 16, 24000);
  t.after(stopSteady);
  await new Promise((r) => setTimeout(r, 300));
  const waited = Date.now();
  const answer = await headerOnly(server, 15000);
  assert.match(answer, /^HTTP\/1\.1 503 /, answer || 'no answer within 15 s');
  assert.match(answer, /\r\nRetry-After: \d+\r\n/i);
  assert.ok(Date.now() - waited >= 9000, `503 after ${Date.now() - waited} ms`);
  // Small requests never wait for a large-body slot.
  await json(await api('/api/health'), 200);
  stopSteady();
});
// Opens `count` connections that each send one byte of a request line and hold it.
async function partialHeaders(server, count) {
  const { hostname, port } = new URL(server.url);
  const sockets = [];
  for (let i = 0; i < count; ++i) {
    const socket = net.connect({ port: Number(port), host: hostname });
    socket.on('error', () => {});
    await new Promise((resolve) => socket.once('connect', resolve).once('close', resolve));
    socket.write('G');
    sockets.push(socket);
  }
  return sockets;
}

test('connections holding half a request line make room for new clients', async (t) => {
  // 400 open files: the server holds 400 - 128 = 272 connections.
  const server = await serverFor(t, { openFiles: 400 });
  const sockets = await partialHeaders(server, 300);
  t.after(() => sockets.forEach((socket) => socket.destroy()));
  await new Promise((r) => setTimeout(r, 200));
  for (let probe = 0; probe < 3; ++probe)
    assert.equal((await json(await client(server)('/api/health'), 200)).status, 'ok');
  // The oldest half-sent headers were the ones closed.
  assert.ok(
    sockets[0].destroyed || sockets[0].readableEnded,
    'the oldest partial header is closed',
  );
});

test('listing takes O(page) with thousands of meshes, and follows what another server changed', async (t) => {
  const server = await serverFor(t);
  const api = client(server, { keepAlive: true });
  const first = await json(
    await api('/api/meshes?name=first.obj', {
      method: 'POST',
      body: 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n',
    }),
    201,
  );
  const meshes = path.join(server.dataDir, 'meshes');
  const sidecar = JSON.parse(fs.readFileSync(path.join(meshes, `${first.id}.json`), 'utf8'));
  // 6,000 tiny meshes stored by "another server" on the same data dir, as it writes them.
  const count = 6000;
  const ids = [];
  for (let i = 0; i < count; ++i) {
    const bytes = `# ${i}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n`;
    const id = crypto.createHash('sha256').update(bytes).digest('hex').slice(0, 32);
    fs.writeFileSync(
      path.join(meshes, `${id}.json`),
      JSON.stringify({
        ...sidecar,
        name: `m${i}.obj`,
        bytes: bytes.length,
        created: sidecar.created + 1 + i,
      }),
    );
    fs.writeFileSync(path.join(meshes, `${id}.mesh`), bytes);
    ids.push(id);
  }
  // Every mesh, once, in upload order, a page at a time.
  const listed = [];
  for (let cursor = null; ;) {
    const page = await json(
      await api(`/api/meshes?limit=1000${cursor ? `&cursor=${cursor}` : ''}`),
      200,
    );
    listed.push(...page.meshes.map((mesh) => mesh.id));
    cursor = page.next_cursor;
    if (cursor === null) break;
  }
  assert.deepEqual(listed, [first.id, ...ids]);
  // At rest (the folder's time settled), a page costs what the page holds: the folder was rescanned
  // and every file matched against the index linearly (quadratic) on every listing.
  await new Promise((r) => setTimeout(r, 1500));
  await json(await api('/api/meshes?limit=1'), 200);
  const times = [];
  for (let i = 0; i < 5; ++i) {
    const start = performance.now();
    await json(await api('/api/meshes?limit=1'), 200);
    times.push(performance.now() - start);
  }
  times.sort((a, b) => a - b);
  // The sanitizer's build runs this code several times slower (a median of 46 ms was seen there on
  // a loaded 2-core machine); the quadratic listing took 0.80 s at 16k meshes in Release, about
  // 0.1 s at this count if it grows as n², so each build gets its own bound.
  const bound = sanitized(server) ? 150 : 40;
  assert.ok(times[2] < bound, `listing took ${times.map((ms) => ms.toFixed(1)).join(', ')} ms`);
  // The other server deletes one: gone from the next listing.
  fs.rmSync(path.join(meshes, `${ids[0]}.mesh`));
  fs.rmSync(path.join(meshes, `${ids[0]}.json`));
  const after = await json(await api('/api/meshes?limit=2'), 200);
  assert.deepEqual(
    after.meshes.map((mesh) => mesh.id),
    [first.id, ids[1]],
  );
});

test('editing sessions are charged what they hold to the cache budget', async (t) => {
  // Each one-vertex session of nefertiti (50k vertices) holds about 1.8 MB of copies sized by the
  // whole mesh; they were charged 576 bytes per free vertex, so 60 of them kept 100 MB under a
  // 16 MB budget.
  const server = await serverFor(t, { args: ['--cache-mb', '16'] });
  if (sanitized(server)) {
    t.skip('a sanitizer build has its own allocator');
    return;
  }
  const api = client(server, { keepAlive: true });
  const { id } = await json(
    await api('/api/meshes?name=nefertiti.obj', {
      method: 'POST',
      body: meshBytes('nefertiti.obj'),
    }),
    201,
  );
  const edit = (vertex) =>
    api(`/api/meshes/${id}/edit`, {
      method: 'POST',
      headers: { Accept: 'application/octet-stream' },
      body: JSON.stringify({
        method: 'laplacian',
        roi: [vertex],
        handles: [{ vertex, position: [0, 0, 0] }],
        answer: 'roi',
      }),
    });
  const metrics = async () => (await api('/metrics')).text();
  await json(await api('/api/health'), 200);
  const first = await edit(0);
  await first.arrayBuffer();
  assert.equal(first.status, 200);
  const before = gauge(await metrics(), 'lapmesh_process_resident_bytes');
  for (let vertex = 1; vertex <= 60; ++vertex) {
    const response = await edit(vertex * 97);
    const body = Buffer.from(await response.arrayBuffer());
    assert.equal(response.status, 200, body.toString());
  }
  const text = await metrics();
  const cached = gauge(text, 'lapmesh_cache_bytes');
  const grown = gauge(text, 'lapmesh_process_resident_bytes') - before;
  assert.ok(cached <= 16 * 2 ** 20 + 4 * 2 ** 20, `cache holds ${cached} bytes`);
  assert.ok(
    grown < 48 * 2 ** 20,
    `RSS grew ${(grown / 2 ** 20).toFixed(0)} MB over 60 sessions under a 16 MB budget`,
  );
});

// A binary STL of `count` triangles with distinct corners (no two share a vertex).
function binaryStl(count) {
  const bytes = Buffer.alloc(84 + 50 * count);
  bytes.writeUInt32LE(count, 80);
  for (let i = 0; i < count; ++i) {
    const at = 84 + 50 * i + 12;
    const corners = [i, 0, 0, i, 1, 0, i, 0, 1];
    corners.forEach((value, k) => bytes.writeFloatLE(value, at + 4 * k));
  }
  return bytes;
}

test('uploads are bounded before they are parsed, and faces out of proportion are refused', async (t) => {
  const server = await serverFor(t, { args: ['--max-vertices', '1000'] });
  const api = client(server);
  // Declared counts over 2 x --max-vertices faces: refused before parsing, naming the limit.
  const stl = await expectError(
    await api('/api/meshes?name=big.stl', { method: 'POST', body: binaryStl(2001) }),
    413,
    'too_large',
  );
  assert.match(
    stl.message,
    /2001 faces; this server accepts at most 2000 \(2 x --max-vertices 1000\)/,
  );
  const faces = 'v 0 0 0\nv 1 0 0\nv 0 1 0\n' + 'f 1 2 3\n'.repeat(2001);
  const obj = await expectError(
    await api('/api/meshes?name=faces.obj', { method: 'POST', body: faces }),
    413,
    'too_large',
  );
  assert.match(obj.message, /2001 faces/);
  // OFF's and PLY's header counts are read before parsing too: a header over the limit is a 413
  // even when the data after it is cut short (parsed, it would be a 400 for the truncation).
  const off = 'OFF\n3 2001 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n';
  const ply = [
    'ply',
    'format ascii 1.0',
    'element vertex 3',
    'property float x',
    'property float y',
    'property float z',
    'element face 2001',
    'property list uchar int vertex_indices',
    'end_header',
    '0 0 0',
    '1 0 0',
    '0 1 0',
    '3 0 1 2',
    '',
  ].join('\n');
  for (const [name, body] of [
    ['short.off', off],
    ['short.ply', ply],
  ]) {
    const refused = await expectError(
      await api(`/api/meshes?name=${name}`, { method: 'POST', body }),
      413,
      'too_large',
    );
    assert.match(refused.message, /2001 faces/, name);
  }
  // Within the face limit, copies of one triangle are not a surface.
  const copies = 'v 0 0 0\nv 1 0 0\nv 0 1 0\n' + 'f 1 2 3\n'.repeat(1500);
  const repeated = await expectError(
    await api('/api/meshes?name=copies.obj', { method: 'POST', body: copies }),
    400,
    'invalid_mesh',
  );
  assert.match(repeated.message, /1500 faces on 3 vertices: more than 8 per vertex/);
  // glTF instancing: every node naming a mesh adds a copy of it, so a small file can declare a
  // mesh many times its size. The flattened scene's vertex count is read from the JSON and
  // refused before the parse when it is over 6 x --max-vertices (three corners a triangle, the
  // most that can still weld to a mesh within the limit).
  const instanced = (nodes) => {
    const positions = new Float32Array(3 * 3000);
    positions.set([1, 0, 0, 0, 1, 0], 3); // a triangle on vertices 0, 1, 2; the rest unused
    const indices = new Uint16Array([0, 1, 2, 0]); // padded to 4 bytes
    const buffer = Buffer.concat([Buffer.from(positions.buffer), Buffer.from(indices.buffer)]);
    return JSON.stringify({
      asset: { version: '2.0' },
      buffers: [
        {
          byteLength: buffer.length,
          uri: `data:application/octet-stream;base64,${buffer.toString('base64')}`,
        },
      ],
      bufferViews: [
        { buffer: 0, byteOffset: 0, byteLength: positions.byteLength },
        { buffer: 0, byteOffset: positions.byteLength, byteLength: 6 },
      ],
      accessors: [
        {
          bufferView: 0,
          componentType: 5126,
          count: 3000,
          type: 'VEC3',
          min: [0, 0, 0],
          max: [1, 1, 0],
        },
        { bufferView: 1, componentType: 5123, count: 3, type: 'SCALAR' },
      ],
      meshes: [{ primitives: [{ attributes: { POSITION: 0 }, indices: 1 }] }],
      nodes: Array.from({ length: nodes }, (_, i) => ({ mesh: 0, translation: [2 * i, 0, 0] })),
      scenes: [{ nodes: Array.from({ length: nodes }, (_, i) => i) }],
      scene: 0,
    });
  };
  const flattened = await expectError(
    await api('/api/meshes?name=instanced.gltf', { method: 'POST', body: instanced(3) }),
    413,
    'too_large',
  );
  assert.match(flattened.message, /declares 9000 vertices .* at most 6000 before cleaning/);
  // Within it, the same file with fewer nodes is read (its unused vertices cleaned away).
  const within = await json(
    await api('/api/meshes?name=instanced.gltf', { method: 'POST', body: instanced(2) }),
    201,
  );
  assert.equal(within.vertices, 6);
});

test('memory is given back after a large upload is refused', async (t) => {
  // 600k triangles with distinct corners: 1.8M vertices, over --max-vertices once parsed (the
  // face count is within 2 x the limit). Its parse held hundreds of MB resident afterwards.
  const server = await serverFor(t, { args: ['--max-vertices', '1000000', '--cache-mb', '16'] });
  if (sanitized(server)) {
    t.skip('a sanitizer build has its own allocator');
    return;
  }
  const api = client(server, { keepAlive: true });
  const resident = async () =>
    gauge(await (await api('/metrics')).text(), 'lapmesh_process_resident_bytes');
  const before = await resident();
  const refused = await expectError(
    await api('/api/meshes?name=big.stl', { method: 'POST', body: binaryStl(600000) }),
    413,
    'too_large',
  );
  assert.match(refused.message, /1800000 vertices/);
  await new Promise((r) => setTimeout(r, 3000));
  const held = (await resident()) - before;
  assert.ok(
    held < 60 * 2 ** 20,
    `${(held / 2 ** 20).toFixed(0)} MB still resident 3 s after the refusal`,
  );
});
