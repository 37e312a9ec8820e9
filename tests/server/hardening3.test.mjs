// Hostile and careless clients, round 2 continued (issue 19): a liveness probe without a token,
// body limits that count everything a body holds, slots and tables no client can fill, listing
// in O(page), and memory charged for what it holds.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, client, json, expectError } from './harness.mjs';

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
  await expectError(await anonymous('/api/health?x=1', { method: 'POST', body: 'x' }), 401, 'unauthorized');
});

// A request body sent chunked (no Content-Length to refuse it by).
const chunked = (bytes) => ({
  body: new ReadableStream({
    start(controller) {
      for (let at = 0; at < bytes.length; at += 1 << 16) controller.enqueue(bytes.subarray(at, at + (1 << 16)));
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
  const flood = Buffer.from(empty.repeat(Math.ceil(2 * 2 ** 20 / empty.length)) + file);
  const refused = await expectError(await api('/api/meshes', { method: 'POST', headers, ...chunked(flood) }), 413, 'too_large');
  assert.match(refused.message, /--max-upload-mb/);
  // Within the limit but over the parts a form may have.
  const many = Buffer.from(empty.repeat(100) + file);
  const parts = await expectError(await api('/api/meshes', { method: 'POST', headers, body: many }), 413, 'too_large');
  assert.match(parts.message, /at most 64 parts/);
  // A form of a few parts is stored, its file found among them.
  const stored = await json(await api('/api/meshes', { method: 'POST', headers, body: empty.repeat(3) + file }), 201);
  assert.equal(stored.vertices, 3);
  // A form that does not end is a 400 naming what is wrong.
  const cut = await expectError(await api('/api/meshes', { method: 'POST', headers, body: file.slice(0, -12) }), 400, 'invalid_request');
  assert.match(cut.message, /multipart form/);
});

