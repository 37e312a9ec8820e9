// Hostile and careless clients, round 2 (issue 19): answers that are right or refused, slow
// readers served whole, replicas that lose no upload, strict framing, bounded tables and slots.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import net from 'node:net';
import path from 'node:path';
import { startServer, client, json, upload, meshBytes, tempDir, waitForJob } from './harness.mjs';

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
        method: 'POST',
        body: JSON.stringify(body),
        headers: { Accept: accept },
      });
      const text = await response.text();
      assert.equal(response.status, 422, `${what}: ${text.slice(0, 200)}`);
      const { error } = JSON.parse(text);
      assert.equal(error.code, 'invalid_parameter', what);
      assert.match(
        error.message,
        /the result has a coordinate of \d\.\d*e\+\d+, beyond ±1e15/,
        what,
      );
      assert.ok(error.message.length < 200, `${what}: ${error.message}`);
    }
  }
  // The ROI-only answer of a drag follows the same rule.
  const roi = await api(`/api/meshes/${mesh.id}/edit`, {
    method: 'POST',
    body: JSON.stringify({
      method: 'laplacian',
      roi: { center: 0, radius: 0.3 },
      handles: [{ vertex: 0, position: [1e200, 0, 0] }],
      answer: 'roi',
    }),
    headers: { Accept: 'application/octet-stream' },
  });
  assert.equal(roi.status, 422, await roi.text());
  // In range, still answered.
  const fine = await api(`/api/meshes/${mesh.id}/edit`, {
    method: 'POST',
    body: JSON.stringify({ method: 'stretch', axis: 'y', rate: 1e6 }),
    headers: { Accept: 'application/json' },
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
          const due = (1000 * received) / rate; // when these bytes were due at the rate
          if (elapsed < slowMs && due > elapsed) {
            socket.pause();
            setTimeout(() => socket.resume(), Math.min(due, slowMs) - elapsed);
          }
        },
      },
    });
    socket.on('connect', () =>
      socket.write(`GET ${route} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n`),
    );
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
  const { head, length, body } = await throttledGet(
    server,
    `/api/meshes/${mesh.id}/mesh.obj`,
    64 * 1024,
    14000,
  );
  assert.match(head, /^HTTP\/1.1 200/);
  assert.ok(length > 4e6, `a multi-MB answer: ${length}`);
  assert.equal(body, length, 'every byte the Content-Length announced');
  assert.equal((await json(await api('/api/health'), 200)).status, 'ok');
});

test('two servers on one data dir: uploads on A racing deletes on B leave no half state, lose no acknowledged upload', async (t) => {
  const dataDir = tempDir();
  const a = await serverFor(t, { dataDir });
  const b = await serverFor(t, { dataDir });
  const apiA = client(a, { keepAlive: true });
  const apiB = client(b, { keepAlive: true });
  const bytes = Buffer.concat([meshBytes('spot_low_resolution.obj'), Buffer.from('# race\n')]);
  const { id } = await upload(apiA, 'race.obj', bytes);
  const statuses = [];
  let racing;
  const loop = async (request) => {
    while (racing) {
      const response = await request();
      await response.arrayBuffer();
      statuses.push(response.status);
    }
  };
  const up = () => loop(() => apiA('/api/meshes?name=race.obj', { method: 'POST', body: bytes }));
  const rm = () => loop(() => apiB(`/api/meshes/${id}`, { method: 'DELETE' }));
  const rd = (api) => loop(() => api(`/api/meshes/${id}/mesh.obj`));
  // At rest: the mesh exists on disk exactly when its sidecar does, and both servers say so.
  const state = async (first = apiA) => ({
    mesh: fs.existsSync(path.join(dataDir, 'meshes', `${id}.mesh`)),
    sidecar: fs.existsSync(path.join(dataDir, 'meshes', `${id}.json`)),
    a: (await first(`/api/meshes/${id}`)).status,
    b: (await apiB(`/api/meshes/${id}`)).status,
  });
  const consistent = (s) => s.mesh === s.sidecar && s.a === s.b && (s.a === 200) === s.mesh;
  // Rounds of racing, each left at rest: a half state, once made, lasts until the next upload.
  for (let round = 0; round < 8; ++round) {
    racing = true;
    const race = Promise.all([up(), up(), up(), up(), rm(), rm(), rm(), rm(), rd(apiA), rd(apiB)]);
    await new Promise((r) => setTimeout(r, 500));
    racing = false;
    await race;
    const atRest = await state();
    assert.ok(consistent(atRest), `at rest after round ${round}: ${JSON.stringify(atRest)}`);
  }
  assert.ok(
    statuses.every((s) => [200, 201, 204, 404].includes(s)),
    `statuses: ${[...new Set(statuses)]}`,
  );
  const count = (status) => statuses.filter((s) => s === status).length;
  assert.ok(
    count(204) >= 3 && count(201) >= 3,
    `a race: ${count(201)} uploads stored, ${count(204)} deletes`,
  );
  // An upload acknowledged now is kept by both, and by a restarted A.
  assert.ok(
    [200, 201].includes(
      (await apiA('/api/meshes?name=race.obj', { method: 'POST', body: bytes })).status,
    ),
  );
  await a.stop();
  const again = await startServer({ dataDir });
  t.after(() => again.stop());
  assert.deepEqual(await state(client(again)), { mesh: true, sidecar: true, a: 200, b: 200 });
});

test('a spectrum two servers publish at once is never seen half done by a third', async (t) => {
  const dataDir = tempDir();
  const [a, b, c] = await Promise.all([0, 1, 2].map(() => serverFor(t, { dataDir })));
  const [apiA, apiB, apiC] = [a, b, c].map((s) => client(s, { keepAlive: true }));
  const post = (body) => ({
    method: 'POST',
    body: JSON.stringify(body),
    headers: { 'Content-Type': 'application/json' },
  });
  const computed = async (api, id, k) => {
    const response = await api(`/api/meshes/${id}/spectra`, post({ laplacian: 'cotan', k }));
    if (response.status === 200) return json(response, 200);
    const done = await waitForJob(api, (await json(response, 202)).job.url);
    assert.equal(done.state, 'done', done.message);
    return json(await api(done.result_url), 200);
  };
  for (let round = 0; round < 3; ++round) {
    const bytes = Buffer.concat([
      meshBytes('spot_low_resolution.obj'),
      Buffer.from(`# round ${round}\n`),
    ]);
    const { id } = await upload(apiA, 'spot.obj', bytes);
    const seen = [];
    let writing = true;
    const reader = (async () => {
      while (writing) {
        const response = await apiC(`/api/meshes/${id}/spectra/cotan`);
        const body = await response.json();
        seen.push(response.status === 200 ? body : response.status);
      }
    })();
    const small = 20 + 10 * round;
    const answers = await Promise.all([computed(apiA, id, small), computed(apiB, id, 50)]);
    writing = false;
    await reader;
    // Every answer of the third is "not computed" until the first spectrum, then a whole one:
    // its eigenvalues, its k and the seconds its writer measured, and never fewer pairs later.
    const seconds = new Map(answers.map((s) => [s.k, s.computed_seconds]));
    let last = 0;
    for (const s of seen) {
      if (s === 404) {
        assert.equal(last, 0, `round ${round}: a 404 after a spectrum of k = ${last}`);
        continue;
      }
      assert.equal(typeof s, 'object', `round ${round}: answered ${s}`);
      assert.equal(s.eigenvalues.length, s.k);
      assert.ok(s.k >= last, `round ${round}: k = ${s.k} after k = ${last}`);
      if (seconds.has(s.k))
        assert.equal(s.computed_seconds, seconds.get(s.k), `round ${round}: k = ${s.k}'s sidecar`);
      last = s.k;
    }
    // At rest all three serve the larger one, as stored.
    const final = await Promise.all(
      [apiA, apiB, apiC].map(async (api) =>
        json(await api(`/api/meshes/${id}/spectra/cotan`), 200),
      ),
    );
    for (const s of final) {
      assert.equal(s.k, 50, `round ${round}: ${final.map((f) => f.k)}`);
      assert.deepEqual(s.eigenvalues, final[2].eigenvalues);
      assert.equal(s.computed_seconds, final[2].computed_seconds);
    }
  }
});

// Writes `text` on a new connection; resolves with what the server answered before it closed
// the connection (or `waitMs` passed).
function raw(server, text, waitMs = 4000) {
  const { hostname, port } = new URL(server.url);
  return new Promise((resolve, reject) => {
    let answer = '';
    const start = Date.now();
    const socket = net.connect({ host: hostname, port: Number(port) }, () => socket.write(text));
    const timer = setTimeout(() => {
      socket.destroy();
      resolve({ answer, closed: false, ms: Date.now() - start });
    }, waitMs);
    socket.on('data', (chunk) => {
      answer += chunk;
    });
    socket.on('error', reject);
    socket.on('close', () => {
      clearTimeout(timer);
      resolve({ answer, closed: true, ms: Date.now() - start });
    });
  });
}

test('framing RFC 9112 forbids is a 400 at once that closes the connection, and nothing hidden runs', async (t) => {
  const server = await serverFor(t);
  const api = client(server);
  const { id } = await upload(api, 'spot_low_resolution.obj');
  // What a proxy framing the request the other way would take for a second request.
  const hidden = `DELETE /api/meshes/${id} HTTP/1.1\r\nHost: x\r\n\r\n`;
  const roi = `POST /api/meshes/${id}/roi HTTP/1.1\r\nHost: x\r\n`;
  const cases = [
    [
      'two different Content-Lengths',
      `${roi}Content-Length: 2\r\nContent-Length: ${2 + hidden.length}\r\n\r\n{}${hidden}`,
    ],
    ['Content-Length "2, 2"', `${roi}Content-Length: 2, 2\r\n\r\n{}`],
    ['Content-Length: +2', `${roi}Content-Length: +2\r\n\r\n{}${hidden}`],
    ['Content-Length: -1', `POST /api/meshes HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\nabc`],
    [
      'Transfer-Encoding with a space before the colon',
      `${roi}Transfer-Encoding : chunked\r\nContent-Length: 2\r\n\r\n{}`,
    ],
    [
      'Transfer-Encoding "gzip, chunked"',
      `${roi}Transfer-Encoding: gzip, chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n`,
    ],
    ['obs-fold', `GET /api/health HTTP/1.1\r\nHost: x\r\nX-A: a\r\n b\r\n\r\n`],
    ['HTTP/1.1 without Host', 'GET /api/health HTTP/1.1\r\n\r\n'],
    ['two Hosts', 'GET /api/health HTTP/1.1\r\nHost: x\r\nHost: y\r\n\r\n'],
    ['bare-LF lines', 'GET /api/health HTTP/1.1\nHost: x\n\n'],
  ];
  for (const [what, text] of cases) {
    const { answer, closed, ms } = await raw(server, text);
    const statuses = [...answer.matchAll(/HTTP\/1\.1 (\d{3}) /g)].map((m) => Number(m[1]));
    assert.deepEqual(statuses, [400], `${what}: ${answer}`);
    assert.match(answer, /"invalid_request"/, what);
    assert.ok(closed && ms < 2000, `${what}: closed ${closed} after ${ms} ms`);
  }
  assert.equal((await api(`/api/meshes/${id}`)).status, 200, 'no hidden DELETE ran');
  // HTTP/1.0 needs no Host; identical Content-Lengths frame alike for everyone.
  assert.match((await raw(server, 'GET /api/health HTTP/1.0\r\n\r\n')).answer, /^HTTP\/1\.1 200 /);
  const same = await raw(
    server,
    `${roi}Content-Length: 28\r\nContent-Length: 28\r\nConnection: close\r\n\r\n{"center": 0, "radius": 1.0}`,
  );
  assert.match(same.answer, /^HTTP\/1\.1 200 /);
});

// Sends a JSON POST on a connection of its own and leaves it open; close() ends it (and, the
// client gone, the work it started).
function openPost(server, route, body, headers = '') {
  const { hostname, port } = new URL(server.url);
  const text = JSON.stringify(body);
  const socket = net.connect({ host: hostname, port: Number(port) }, () =>
    socket.write(
      `POST ${route} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n${headers}Content-Length: ${text.length}\r\n\r\n${text}`,
    ),
  );
  socket.on('error', () => {});
  socket.resume();
  return { close: () => socket.destroy() };
}

async function timed(request) {
  const start = Date.now();
  const response = await request();
  await response.arrayBuffer();
  return { status: response.status, ms: Date.now() - start };
}

test('health and metrics need no work slot; frames waiting for their drag hold none', async (t) => {
  const server = await serverFor(t, { args: ['--max-request-seconds', '3'] });
  const api = client(server);
  const bunny = await upload(api, 'stanford-bunny.obj');
  const small = await upload(api, 'hand_lowres.obj');
  const quickFilter = () =>
    api(`/api/meshes/${small.id}/filter`, {
      method: 'POST',
      body: JSON.stringify({ type: 'laplacian_explicit', iterations: 1 }),
      headers: { Accept: 'application/octet-stream' },
    });
  // Every one of the 16 work slots computing (each until the 3 s limit): health and metrics
  // are still answered at once.
  const smoothings = Array.from({ length: 16 }, () =>
    openPost(server, `/api/meshes/${bunny.id}/filter`, {
      type: 'laplacian_implicit',
      weights: 'cotan',
      iterations: 10000,
    }),
  );
  await new Promise((r) => setTimeout(r, 500));
  for (const route of ['/api/health', '/metrics']) {
    const { status, ms } = await timed(() => api(route));
    assert.equal(status, 200, route);
    assert.ok(ms < 1500, `${route} answered after ${ms} ms with every work slot busy`);
  }
  for (const s of smoothings) s.close();
  await new Promise((r) => setTimeout(r, 500));
  // 20 frames of one ARAP drag at once: one computes, the others wait for it without a slot,
  // so a request that computes briefly still gets one.
  const frame = {
    method: 'arap',
    roi: { center: 0, radius: 1e9 },
    anchors: [1000],
    handles: [{ vertex: 0, position: [0.3, 0.2, 0.9] }],
    iterations: 1000000,
    drag: 'd',
    answer: 'roi',
  };
  assert.equal(
    (
      await timed(() =>
        api(`/api/meshes/${bunny.id}/edit`, {
          method: 'POST',
          body: JSON.stringify({ ...frame, iterations: 1 }),
          headers: { Accept: 'application/octet-stream' },
        }),
      )
    ).status,
    200,
  );
  const frames = Array.from({ length: 20 }, () =>
    openPost(server, `/api/meshes/${bunny.id}/edit`, frame, 'Accept: application/octet-stream\r\n'),
  );
  await new Promise((r) => setTimeout(r, 500));
  const { status, ms } = await timed(quickFilter);
  assert.equal(status, 200);
  assert.ok(ms < 1500, `a short filter answered after ${ms} ms while a drag's frames waited`);
  for (const f of frames) f.close();
});

test('health and metrics are answered while every worker thread is held', async (t) => {
  const server = await serverFor(t);
  const api = client(server);
  const { hostname, port } = new URL(server.url);
  // 270 small bodies trickling in (a byte each 0.5 s, cut off after 5 s): each holds one of the
  // 256 worker threads, so a request to an ordinary route waits for one to come free.
  const drips = Array.from({ length: 270 }, () => {
    const socket = net.connect({ host: hostname, port: Number(port) }, () => {
      socket.write('POST /api/meshes HTTP/1.1\r\nHost: x\r\nContent-Length: 1000\r\n\r\n');
    });
    const timer = setInterval(() => socket.write('x'), 500);
    socket.on('error', () => {});
    socket.on('close', () => clearInterval(timer));
    socket.resume();
    return () => {
      clearInterval(timer);
      socket.destroy();
    };
  });
  t.after(() => drips.forEach((close) => close()));
  await new Promise((r) => setTimeout(r, 1000));
  for (const route of ['/api/health', '/metrics']) {
    const { status, ms } = await timed(() => api(route));
    assert.equal(status, 200, route);
    assert.ok(ms < 1500, `${route} answered after ${ms} ms with every worker thread held`);
  }
  drips.forEach((close) => close());
  // A request pipelined after a probe is answered too (by an ordinary thread).
  const { answer } = await raw(
    server,
    'GET /api/health HTTP/1.1\r\nHost: x\r\n\r\nGET /api/meshes HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n',
  );
  const statuses = [...answer.matchAll(/HTTP\/1\.1 (\d{3}) /g)].map((m) => Number(m[1]));
  assert.deepEqual(statuses, [200, 200], answer);
  assert.match(answer, /"meshes"/);
});

test('a body sent where no route reads one is refused before it is read, after auth', async (t) => {
  const token = 'round2-token';
  const server = await serverFor(t, { args: ['--token', token, '--max-upload-mb', '1'] });
  const auth = `Authorization: Bearer ${token}\r\n`;
  // Headers announcing a body, and no body: an answer that comes at once was made unread.
  const cases = [
    ['POST /nothing', `POST /nothing HTTP/1.1\r\nHost: x\r\nContent-Length: 900000\r\n\r\n`, 413],
    [
      'PATCH /index.html, chunked',
      `PATCH /index.html HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n`,
      413,
    ],
    [
      'PUT /metrics, gzip',
      `PUT /metrics HTTP/1.1\r\nHost: x\r\nContent-Encoding: gzip\r\nContent-Length: 500000\r\n\r\n`,
      405,
    ],
    [
      'GET /api with a body, no token',
      `GET /api HTTP/1.1\r\nHost: x\r\nContent-Length: 900000\r\n\r\n`,
      401,
    ],
    [
      'GET /api with a body',
      `GET /api HTTP/1.1\r\nHost: x\r\n${auth}Content-Length: 900000\r\n\r\n`,
      413,
    ],
    // The liveness probe needs no token, and takes no body either.
    [
      'GET /api/health with a body, no token',
      `GET /api/health HTTP/1.1\r\nHost: x\r\nContent-Length: 900000\r\n\r\n`,
      413,
    ],
    [
      'DELETE /api/meshes/{id} with a body',
      `DELETE /api/meshes/0123456789abcdef0123456789abcdef HTTP/1.1\r\nHost: x\r\n${auth}Content-Length: 100\r\n\r\n`,
      413,
    ],
  ];
  for (const [what, text, status] of cases) {
    const { answer, closed, ms } = await raw(server, text);
    const statuses = [...answer.matchAll(/HTTP\/1\.1 (\d{3}) /g)].map((m) => Number(m[1]));
    assert.deepEqual(statuses, [status], `${what}: ${answer}`);
    assert.ok(closed && ms < 1500, `${what}: closed ${closed} after ${ms} ms`);
  }
});

test('the Bearer scheme is accepted in any case (RFC 9110, 11.1)', async (t) => {
  const token = 'round2-token';
  const server = await serverFor(t, { args: ['--token', token] });
  for (const scheme of ['Bearer', 'bearer', 'BEARER']) {
    const response = await fetch(`${server.url}/api/meshes`, {
      headers: { Authorization: `${scheme} ${token}` },
    });
    assert.equal(response.status, 200, scheme);
  }
});

test('a job waiting for job memory reports queued, not running', async (t) => {
  // k = 100 on the bunny needs about 150 MB: one fits in 200 MB, two do not.
  const server = await serverFor(t, { args: ['--workers', '2', '--job-memory-mb', '200'] });
  const api = client(server);
  const { id } = await upload(api, 'stanford-bunny.obj');
  const start = async (laplacian) =>
    (
      await json(
        await api(`/api/meshes/${id}/spectra`, {
          method: 'POST',
          body: JSON.stringify({ laplacian, k: 100 }),
          headers: { 'Content-Type': 'application/json' },
        }),
        202,
      )
    ).job;
  const first = await start('cotan');
  const second = await start('graph');
  let seen;
  for (let i = 0; i < 100; ++i) {
    const [a, b] = await Promise.all(
      [first, second].map(async (job) => json(await api(job.url), 200)),
    );
    seen = { first: a.state, second: b.state, message: b.message };
    if (a.state === 'running') break;
    await new Promise((r) => setTimeout(r, 20));
  }
  assert.equal(seen.first, 'running');
  await new Promise((r) => setTimeout(r, 300)); // the second has a worker by now
  const waiting = await json(await api(second.url), 200);
  assert.equal(waiting.state, 'queued', JSON.stringify(waiting));
  assert.match(waiting.message, /waiting for job memory/);
  for (const job of [second, first])
    assert.equal((await api(job.url, { method: 'DELETE' })).status, 200);
});
