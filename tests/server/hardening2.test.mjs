// Hostile and careless clients, round 2 (issue 19): answers that are right or refused, slow
// readers served whole, replicas that lose no upload, strict framing, bounded tables and slots.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import net from 'node:net';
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

// GETs `route` on a raw socket, reading at `rate` bytes/s for `slowMs` (8 KiB reads, paused in
// between, so the kernel's receive window stays what a slow reader's is), then as fast as it
// can; resolves with the head, the announced Content-Length and the body bytes received.
function throttledGet(server, route, rate, slowMs) {
  const { hostname, port } = new URL(server.url);
  return new Promise((resolve, reject) => {
    const chunks = [];
    let received = 0;
    const start = Date.now();
    const socket = net.connect({
      port: Number(port),
      host: hostname,
      onread: {
        buffer: Buffer.alloc(8192),
        callback: (length, buffer) => {
          chunks.push(Buffer.from(buffer.subarray(0, length)));
          received += length;
          const elapsed = Date.now() - start;
          const due = (1000 * received) / rate;  // when these bytes were due at the rate
          if (elapsed < slowMs && due > elapsed) {
            socket.pause();
            setTimeout(() => socket.resume(), Math.min(due, slowMs) - elapsed);
          }
        },
      },
    });
    socket.on('connect', () => socket.write(`GET ${route} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n`));
    socket.on('error', reject);
    socket.on('close', () => {
      const all = Buffer.concat(chunks);
      const headerEnd = all.indexOf('\r\n\r\n');
      const head = all.subarray(0, headerEnd).toString();
      const length = Number(/content-length: *(\d+)/i.exec(head)?.[1]);
      resolve({ head, length, body: all.length - headerEnd - 4 });
    });
  });
}

test('a slow but steady reader (64 KB/s) gets the whole of a multi-MB answer', async (t) => {
  const server = await serverFor(t);
  const api = client(server);
  const mesh = await upload(api, 'nefertiti.obj');
  // 14 s at 64 KB/s: past the 5 s write deadline that cut such readers off (a send buffer of MBs
  // drains a third before the socket is writable again), then the rest at full speed.
  const { head, length, body } = await throttledGet(server, `/api/meshes/${mesh.id}/mesh.obj`, 64 * 1024, 14000);
  assert.match(head, /^HTTP\/1.1 200/);
  assert.ok(length > 4e6, `a multi-MB answer: ${length}`);
  assert.equal(body, length, 'every byte the Content-Length announced');
  assert.equal((await json(await api('/api/health'), 200)).status, 'ok');
});
