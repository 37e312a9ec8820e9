// HTTP protocol details (issue 11, item 19 and the header deadline of item 4): timing headers on
// every answer, 405 with Allow, pipelining, ambiguous framing, pagination, k per mesh.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import net from 'node:net';
import { startServer, client, json, expectError, meshBytes } from './harness.mjs';

const token = 'protocol-test-token';
let server;
let api;
before(async () => {
  server = await startServer({ args: ['--token', token, '--max-k', '5000'] });
  api = client(server, { token });
});
after(async () => {
  await server.stop();
});

// The server is shared by the tests: an upload may find its bytes stored already.
const upload = async (api, name, bytes = meshBytes(name)) => {
  const response = await api(`/api/meshes?name=${name}`, { method: 'POST', body: bytes });
  return json(response, response.status === 200 ? 200 : 201);
};
const triangle = (i) => Buffer.from(`# mesh ${i}\nv 0 0 0\nv 1 0 0\nv 0 1 ${i}\nf 1 2 3\n`);

// Writes `text` on one new connection at once; resolves with all the server answered before it
// closed the connection (or `waitMs` passed).
function raw(text, waitMs = 5000) {
  const { hostname, port } = new URL(server.url);
  return new Promise((resolve, reject) => {
    let answer = '';
    const socket = net.connect({ host: hostname, port: Number(port) }, () => socket.write(text));
    const timer = setTimeout(() => {
      socket.destroy();
      resolve({ answer, closed: false });
    }, waitMs);
    socket.on('data', (chunk) => {
      answer += chunk;
    });
    socket.on('error', reject);
    socket.on('close', () => {
      clearTimeout(timer);
      resolve({ answer, closed: true });
    });
  });
}
const statuses = (answer) => [...answer.matchAll(/HTTP\/1\.1 (\d{3}) /g)].map((m) => Number(m[1]));
const auth = `Authorization: Bearer ${token}\r\n`;

test('401, 404 and 405 answers carry Server-Timing', async () => {
  const unauthorized = await client(server)('/api/meshes');
  await expectError(unauthorized, 401, 'unauthorized');
  assert.match(unauthorized.headers.get('server-timing') ?? '', /^handler;dur=[0-9.]+$/);
  for (const route of ['/api/nothing', '/api/meshes/0123456789abcdef0123456789abcdef']) {
    const missing = await api(route);
    await expectError(missing, 404);
    assert.match(missing.headers.get('server-timing') ?? '', /^handler;dur=[0-9.]+$/, route);
  }
  const wrong = await api('/api/health', { method: 'DELETE' });
  await expectError(wrong, 405);
  assert.match(wrong.headers.get('server-timing') ?? '', /^handler;dur=[0-9.]+$/);
});

test('a wrong method on a known route is a 405 with Allow', async () => {
  const { id } = await upload(api, 'hand_lowres.obj');
  const cases = [
    ['PUT', '/api/meshes', 'POST, GET, HEAD'],
    ['POST', `/api/meshes/${id}`, 'GET, HEAD, DELETE'],
    ['DELETE', '/api/health', 'GET, HEAD'],
    ['PATCH', `/api/meshes/${id}/spectra`, 'POST'],
    ['GET', `/api/meshes/${id}/edit`, 'POST'],
  ];
  for (const [method, route, allow] of cases) {
    const response = await api(route, { method, ...(method === 'GET' ? {} : { body: '{}' }) });
    const error = await expectError(response, 405, 'method_not_allowed');
    assert.equal(response.headers.get('allow'), allow, `${method} ${route}`);
    assert.match(error.message, new RegExp(`^${method} `));
  }
  await expectError(await api('/api/meshes/x/y/z'), 404, 'not_found');
  // A POST without Content-Length or Transfer-Encoding has no body (it used to be read until the
  // 3 s read timeout).
  const start = Date.now();
  const { answer } = await raw(
    `POST /api/meshes HTTP/1.1\r\nHost: x\r\n${auth}Connection: close\r\n\r\n`,
  );
  assert.deepEqual(statuses(answer), [400], answer);
  assert.match(answer, /the upload is empty/);
  assert.ok(Date.now() - start < 2000, `answered after ${Date.now() - start} ms`);
});

test('pipelined requests on one connection all get answers, in order', async () => {
  const { id } = await upload(api, 'hand_lowres.obj');
  const roi = JSON.stringify({ center: 5, radius: 0.01 });
  const requests = [
    `GET /api/health HTTP/1.1\r\nHost: x\r\n${auth}\r\n`,
    `POST /api/meshes/${id}/roi HTTP/1.1\r\nHost: x\r\n${auth}Content-Length: ${roi.length}\r\n\r\n${roi}`,
    `GET /api/nothing HTTP/1.1\r\nHost: x\r\n${auth}\r\n`,
    `GET /api/meshes/${id} HTTP/1.1\r\nHost: x\r\n${auth}Connection: close\r\n\r\n`,
  ];
  const { answer, closed } = await raw(requests.join(''));
  assert.ok(closed, 'the server closed the connection after the last request');
  assert.deepEqual(statuses(answer), [200, 200, 404, 200], answer.slice(0, 2000));
  assert.match(answer, /"count":/);
  assert.match(answer, new RegExp(`"id":"${id}"`));
});

test('a request with both Content-Length and Transfer-Encoding is a 400 and ends the connection', async () => {
  // The classic smuggling shape: whatever follows must not be answered as a second request.
  const { answer, closed } = await raw(
    `POST /api/meshes HTTP/1.1\r\nHost: x\r\n${auth}Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n` +
      '0\r\n\r\nGET /api/health HTTP/1.1\r\nHost: x\r\n\r\n',
  );
  assert.ok(closed);
  assert.deepEqual(statuses(answer), [400], answer);
  assert.match(answer, /"invalid_request"/);
  assert.match(answer, /Content-Length and Transfer-Encoding/);
});

test('GET /api/meshes pages with limit and an opaque cursor', async () => {
  const ids = [];
  for (let i = 0; i < 5; ++i) ids.push((await upload(api, `t${i}.obj`, triangle(i))).id);
  const all = await json(await api('/api/meshes'), 200);
  assert.equal(all.next_cursor, null);
  const order = all.meshes.map((m) => m.id);
  for (const id of ids) assert.ok(order.includes(id));
  // Pages of two, followed to the end, give the whole listing once, in order.
  const seen = [];
  let cursor = null;
  for (let page = 0; page < 10; ++page) {
    const query = `/api/meshes?limit=2${cursor ? `&cursor=${encodeURIComponent(cursor)}` : ''}`;
    const body = await json(await api(query), 200);
    assert.ok(body.meshes.length <= 2);
    seen.push(...body.meshes.map((m) => m.id));
    cursor = body.next_cursor;
    if (cursor === null) break;
    assert.equal(typeof cursor, 'string');
    // A mesh deleted between pages does not shift the next one.
    if (page === 0) await api(`/api/meshes/${body.meshes[1].id}`, { method: 'DELETE' });
  }
  assert.equal(cursor, null);
  assert.deepEqual(seen, order);
  for (const bad of ['limit=0', 'limit=1001', 'limit=x', 'cursor=abc', `cursor=${'z'.repeat(48)}`])
    await expectError(await api(`/api/meshes?${bad}`), 422, 'invalid_parameter');
  assert.equal(
    (await json(await api('/api/meshes?limit=1000'), 200)).meshes.length,
    order.length - 1,
  );
});

test('a k the mesh cannot have is refused when posted, naming its limit', async () => {
  // With --max-k 5000 a k over half the vertices used to be accepted and fail in the job.
  const mesh = await upload(api, 'fandisk.obj');
  const limit = Math.floor(mesh.vertices / 2);
  const error = await expectError(
    await api(`/api/meshes/${mesh.id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ laplacian: 'graph', k: limit + 1 }),
    }),
    422,
    'invalid_parameter',
  );
  assert.match(error.message, new RegExp(`at most ${limit} eigenpairs`));
  assert.match(error.message, /--max-k 5000/);
  const small = await upload(api, 'hand_lowres.obj'); // solved densely: up to vertices - 1
  const dense = await expectError(
    await api(`/api/meshes/${small.id}/spectra`, {
      method: 'POST',
      body: JSON.stringify({ k: small.vertices }),
    }),
    422,
    'invalid_parameter',
  );
  assert.match(dense.message, new RegExp(`at most ${small.vertices - 1} eigenpairs`));
  const jobs = (await (await api('/metrics')).text()).match(/^lapmesh_jobs\{.*\} [1-9]/m);
  assert.equal(jobs, null, 'no job was started');
});

test('a request header must be complete within 10 s, however slowly it trickles', async () => {
  // httplib bounds each read (3 s) but not the header: a line every 2 s held a thread for ever.
  // The header now arrives in the poller, which holds no thread for it and answers 408.
  const { hostname, port } = new URL(server.url);
  const socket = net.connect({ host: hostname, port: Number(port) });
  socket.on('error', () => {});
  let answer = '';
  socket.on('data', (chunk) => {
    answer += chunk;
  });
  const closed = new Promise((resolve) => socket.on('close', resolve));
  socket.write('GET /api/health HTTP/1.1\r\nHost: x\r\n');
  const start = Date.now();
  const trickle = setInterval(() => {
    if (!socket.destroyed) socket.write('X-Slow: 1\r\n');
  }, 1000);
  try {
    const outcome = await Promise.race([
      closed.then(() => 'closed'),
      new Promise((r) => setTimeout(() => r('open'), 16000)),
    ]);
    assert.equal(outcome, 'closed', 'the trickling connection is still open');
  } finally {
    clearInterval(trickle);
    socket.destroy();
  }
  const seconds = (Date.now() - start) / 1000;
  assert.ok(seconds >= 9 && seconds < 13, `closed after ${seconds.toFixed(1)} s`);
  assert.match(answer, /^HTTP\/1\.1 408 /);
  assert.match(answer, /"request_timeout"/);
  assert.equal((await json(await api('/api/health'), 200)).status, 'ok');
});

test('a 401 to a request with a body closes the connection instead of reading the body as a request', async () => {
  // The unread body used to be parsed as the next request: a 400 followed the 401.
  const body = '{"type": "lowpass", "k": 3}';
  const { answer, closed } = await raw(
    `POST /api/meshes/0123456789abcdef0123456789abcdef/filter HTTP/1.1\r\nHost: x\r\n` +
      `Authorization: Bearer wrong\r\nContent-Length: ${body.length}\r\n\r\n${body}`,
  );
  assert.ok(closed);
  assert.deepEqual(statuses(answer), [401], answer);
  assert.match(answer, /\r\nConnection: close\r\n/i);
  // Without a body the connection stays open for the next request.
  const { answer: two } = await raw(
    'GET /api/meshes HTTP/1.1\r\nHost: x\r\n\r\n' +
      `GET /api/health HTTP/1.1\r\nHost: x\r\n${auth}Connection: close\r\n\r\n`,
  );
  assert.deepEqual(statuses(two), [401, 200], two);
});

test('a request header over 64 KiB is a 431, and the connection closes', async () => {
  // The poller buffers a header until it is whole: the buffer, not the client, sets the bound.
  const { answer, closed } = await raw(
    `GET /api/health HTTP/1.1\r\nHost: x\r\nX-Big: ${'a'.repeat(70000)}\r\n\r\n`,
  );
  assert.ok(closed);
  assert.deepEqual(statuses(answer), [431], answer);
  assert.match(answer, /"header_too_large"/);
  assert.match(answer, /\r\nServer-Timing: handler;dur=0\r\n/);
  // The same rule for a request pipelined behind another one.
  const { answer: two } = await raw(
    `GET /api/health HTTP/1.1\r\nHost: x\r\n${auth}\r\n` +
      `GET /api/health HTTP/1.1\r\nHost: x\r\nX-Big: ${'a'.repeat(70000)}\r\n\r\n`,
  );
  assert.deepEqual(statuses(two), [200, 431], two);
  assert.equal((await json(await api('/api/health'), 200)).status, 'ok');
});

test('a body announced over --max-upload-mb is refused before it is read', async () => {
  // httplib read and dropped all of it first, at the client's pace, holding a connection slot.
  const start = Date.now();
  const { answer, closed } = await raw(
    `POST /api/meshes HTTP/1.1\r\nHost: x\r\n${auth}Content-Length: ${300 << 20}\r\n\r\nv 0 0 0\n`,
  );
  assert.ok(closed);
  assert.deepEqual(statuses(answer), [413], answer);
  assert.match(answer, /"too_large"/);
  assert.ok(Date.now() - start < 3000, `answered after ${Date.now() - start} ms`);
});
