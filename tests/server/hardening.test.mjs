// Hostile and careless clients (issue 11): every request gets a well-formed answer, nothing
// takes the server down or offline.
import { test, beforeEach, afterEach } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import http from 'node:http';
import net from 'node:net';
import zlib from 'node:zlib';
import { startServer, client, json, upload, meshBytes } from './harness.mjs';

// A server of its own for each test, so one that kills the server fails alone.
let server;
let api;
beforeEach(async () => {
  server = await startServer();
  api = client(server);
});
afterEach(async () => {
  await server.stop();
});

async function assertAlive() {
  assert.equal(server.child.exitCode, null, `server exited: ${server.stderr()}`);
  assert.equal((await json(await api('/api/health'), 200)).status, 'ok');
}

// The answer is a 4xx JSON error whose message holds no raw invalid byte.
async function expectClientError(response, what) {
  const bytes = Buffer.from(await response.arrayBuffer());
  assert.ok(
    response.status >= 400 && response.status < 500,
    `${what}: ${response.status} ${bytes}`,
  );
  assert.equal(response.headers.get('content-type'), 'application/json', what);
  // Strict UTF-8 decoding: throws on any invalid sequence.
  const text = new TextDecoder('utf-8', { fatal: true }).decode(bytes);
  const body = JSON.parse(text);
  assert.deepEqual(Object.keys(body), ['error'], what);
  assert.equal(typeof body.error.message, 'string', what);
  // eslint-disable-next-line no-control-regex -- control characters are what it looks for
  assert.doesNotMatch(body.error.message, /[\u0000-\u001f\u007f-\u009f\ufffd]/, what);
  return body.error;
}

test('invalid UTF-8 in a path, query or body is a 4xx with valid JSON', async () => {
  const mesh = await upload(api, 'hand_lowres.obj');
  const cases = [
    ['/%FF'], // no route, no token needed: used to kill the process
    ['/%FF%00%1b[2J'],
    ['/api/meshes/%FF'],
    ['/api/jobs/%FF'],
    ['/api/meshes/%FF%FE/mesh.obj'],
    [`/api/meshes/${mesh.id}/operators/cotan/laplacian.mtx?mass=%FF`],
    [`/api/meshes/${mesh.id}/spectra/cotan?mass=%C0%AF`],
    [`/api/meshes/${mesh.id}/mesh.glb?qp=%FF`],
    [
      `/api/meshes/${mesh.id}/filter`,
      { method: 'POST', body: Buffer.from('{"type":"\xff"}', 'latin1') },
    ],
    [
      `/api/meshes/${mesh.id}/filter`,
      { method: 'POST', body: Buffer.from('{"type":"lowpass\x1b[31m"}', 'latin1') },
    ],
    [
      `/api/meshes/${mesh.id}/edit`,
      { method: 'POST', body: Buffer.from('{"method":"\xed\xa0\x80"}', 'latin1') },
    ],
    [`/api/meshes/${mesh.id}/spectra`, { method: 'POST', body: Buffer.from('\xff\xfe', 'latin1') }],
  ];
  for (const [route, init] of cases) {
    const error = await expectClientError(
      await api(route, init),
      `${init?.method ?? 'GET'} ${route}`,
    );
    if (route.startsWith('/%FF')) assert.match(error.message, /\\xff/);
    await assertAlive();
  }
});

test('an upload whose reader quotes invalid bytes is a 400 with the bytes escaped', async () => {
  const obj = Buffer.concat([
    Buffer.from('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 '),
    Buffer.from([0x8d, 0x8e]),
    Buffer.from('\n'),
  ]);
  const error = await expectClientError(
    await api('/api/meshes?name=bad.obj', { method: 'POST', body: obj }),
    'OBJ upload',
  );
  assert.match(error.message, /\\x8d\\x8e/);
  // A name that is not UTF-8 is stored escaped, never answered raw.
  const named = await api('/api/meshes?name=%FFsmall.obj', {
    method: 'POST',
    body: Buffer.from('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n'),
  });
  const text = new TextDecoder('utf-8', { fatal: true }).decode(
    Buffer.from(await named.arrayBuffer()),
  );
  assert.equal(named.status, 201, text);
  assert.equal(JSON.parse(text).name, '\\xffsmall.obj');
  await json(await api('/api/meshes'), 200);
  await assertAlive();
});

test('a failure to store is a 500 that names no path, logged with the request', async () => {
  // The store cannot write: its meshes folder has become a file.
  fs.rmSync(path.join(server.dataDir, 'meshes'), { recursive: true });
  fs.writeFileSync(path.join(server.dataDir, 'meshes'), '');
  const response = await api('/api/meshes?name=hand.obj', {
    method: 'POST',
    body: meshBytes('hand_lowres.obj'),
  });
  const body = await json(response, 500);
  assert.deepEqual(body, {
    error: { code: 'storage_error', message: 'the server could not read or write its data' },
  });
  assert.equal(response.headers.get('exception_what'), null);
  assert.match(server.stderr(), /POST \/api\/meshes: .*meshes/);
  await assertAlive();
});

test('uploads, deletes and reads of one mesh from many clients at once', async () => {
  // Service::upload used to dereference a lookup that a concurrent delete had emptied (SIGSEGV),
  // and a delete could remove the files a concurrent upload had just written.
  const bytes = meshBytes('hand_lowres.obj');
  const first = await api('/api/meshes?name=hand.obj', { method: 'POST', body: bytes });
  assert.ok([200, 201].includes(first.status));
  const { id } = await first.json();
  const allowed = {
    upload: [200, 201],
    delete: [204, 404],
    info: [200, 404],
    obj: [200, 404],
    filter: [200, 404],
  };
  const request = {
    upload: () => api('/api/meshes?name=hand.obj', { method: 'POST', body: bytes }),
    delete: () => api(`/api/meshes/${id}`, { method: 'DELETE' }),
    info: () => api(`/api/meshes/${id}`),
    obj: () => api(`/api/meshes/${id}/mesh.obj`),
    filter: () =>
      api(`/api/meshes/${id}/filter`, {
        method: 'POST',
        body: JSON.stringify({ type: 'taubin', iterations: 1 }),
        headers: { Accept: 'application/octet-stream' },
      }),
  };
  const kinds = ['upload', 'upload', 'upload', 'delete', 'delete', 'info', 'obj', 'filter'];
  const deadline = Date.now() + 3000;
  const seen = {};
  const clients = Array.from({ length: 16 }, async (_, c) => {
    const kind = kinds[c % kinds.length];
    while (Date.now() < deadline) {
      const response = await request[kind]();
      const text = await response.text();
      assert.ok(allowed[kind].includes(response.status), `${kind}: ${response.status} ${text}`);
      seen[`${kind} ${response.status}`] = (seen[`${kind} ${response.status}`] ?? 0) + 1;
    }
  });
  try {
    await Promise.all(clients);
  } catch (error) {
    throw new Error(
      `${error.message}; server alive: ${server.child.exitCode === null}; stderr: ${server.stderr()}`,
      { cause: error },
    );
  }
  // Both outcomes happened, so the race was exercised.
  assert.ok(seen['delete 204'] > 0 && seen['upload 201'] > 1, JSON.stringify(seen));
  await assertAlive();
  // Whatever the last operation was, the store agrees with itself.
  const info = await api(`/api/meshes/${id}`);
  await info.arrayBuffer();
  const obj = await api(`/api/meshes/${id}/mesh.obj`);
  await obj.arrayBuffer();
  assert.equal(obj.status, info.status);
});

test('a mesh without a usable triangle or with absurd coordinates is refused at upload', async () => {
  const refuse = async (obj, pattern) => {
    const error = await expectClientError(
      await api('/api/meshes?name=m.obj', { method: 'POST', body: obj }),
      obj,
    );
    assert.equal(error.code, 'invalid_mesh');
    assert.match(error.message, pattern);
  };
  // Used to be a 201 with 0 vertices, then 500s and "k must be between 1 and -1".
  await refuse('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 2\n', /no usable triangle: none of its 0 faces/);
  await refuse('v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n', /no usable triangle: none of its 1 faces/);
  // Used to be accepted, then answered NaN positions with status 200.
  await refuse(
    'v 0 0 0\nv 1e200 0 0\nv 0 1 0\nf 1 2 3\n',
    /vertex 1 has a coordinate beyond ±1e15 \(1e\+200\)/,
  );
  await refuse(
    'v 0 0 0\nv 1 0 0\nv 0 -2e15 0\nf 1 2 3\n',
    /vertex 2 has a coordinate beyond ±1e15/,
  );
  assert.deepEqual((await json(await api('/api/meshes'), 200)).meshes, []);
  // Large but sane coordinates stay accepted.
  const big = await api('/api/meshes?name=big.obj', {
    method: 'POST',
    body: 'v 0 0 0\nv 1e12 0 0\nv 0 1e12 0\nf 1 2 3\n',
  });
  assert.equal(big.status, 201, await big.text());
});

test('results that overflow are a 422 in every answer format, never NaN with 200', async () => {
  const mesh = await upload(api, 'hand_lowres.obj');
  const requests = [
    ['edit', { method: 'stretch', axis: 'y', rate: 1e308 }],
    ['filter', { type: 'laplacian_implicit', weights: 'cotan', t: 1e308, iterations: 1 }],
    [
      'edit',
      {
        method: 'laplacian',
        roi: { center: 0, radius: 10 },
        handles: [{ vertex: 0, position: [1e308, 1e308, 1e308] }],
      },
    ],
  ];
  for (const [route, body] of requests) {
    for (const accept of ['application/json', 'application/octet-stream', 'model/gltf-binary']) {
      const response = await api(`/api/meshes/${mesh.id}/${route}`, {
        method: 'POST',
        body: JSON.stringify(body),
        headers: { Accept: accept },
      });
      const what = `${route} ${JSON.stringify(body)} as ${accept}`;
      const error = await expectClientError(response, what);
      assert.equal(response.status, 422, what);
      assert.match(error.message, /not finite/, what);
    }
  }
  await assertAlive();
});

// GET on a keep-alive agent; resolves with the status and whether the socket was reused.
function agentGet(agent, url) {
  return new Promise((resolve, reject) => {
    const request = http.get(url, { agent }, (response) => {
      response.resume();
      response.on('end', () =>
        resolve({ status: response.statusCode, reused: request.reusedSocket }),
      );
    });
    request.on('error', reject);
  });
}

test('small answers over keep-alive are not held back by Nagle and delayed ACKs', async () => {
  // Without TCP_NODELAY every answer waited ~40 ms for the client's delayed ACK.
  const agent = new http.Agent({ keepAlive: true, maxSockets: 1 });
  try {
    await agentGet(agent, `${server.url}/api/health`);
    const start = performance.now();
    for (let i = 0; i < 20; ++i) {
      const { status, reused } = await agentGet(agent, `${server.url}/api/health`);
      assert.equal(status, 200);
      assert.ok(reused, 'the connection was kept');
    }
    const ms = performance.now() - start;
    assert.ok(ms < 400, `20 keep-alive requests took ${ms.toFixed(0)} ms`);
  } finally {
    agent.destroy();
  }
});

// Opens a loopback connection; resolves once connected.
function connect(url) {
  const { hostname, port } = new URL(url);
  return new Promise((resolve, reject) => {
    const socket = net.connect({ host: hostname, port: Number(port) }, () => resolve(socket));
    socket.on('error', reject);
  });
}

// GET /api/health on a new connection; resolves with the time to the answer, in ms.
async function probe(url) {
  const start = performance.now();
  let response;
  try {
    response = await fetch(`${url}/api/health`, {
      headers: { Connection: 'close' },
      signal: AbortSignal.timeout(10000),
    });
  } catch (error) {
    throw new Error(
      `health probe after ${(performance.now() - start).toFixed(0)} ms: ${error} ${error.cause}`,
      { cause: error },
    );
  }
  assert.equal(response.status, 200);
  await response.arrayBuffer();
  return performance.now() - start;
}

test('idle and slowly-sent connections do not take the server offline', async () => {
  // 16 slowloris connections or 160 idle ones used to hold every HTTP thread; later, with a
  // thread per connection up to 256, 256 headers trickling in held them all for 10 s. Headers
  // now arrive in the poller, which holds no thread for them: 300 tricklers and 100 idle
  // connections leave the server answering. Bodies trickling in hold a thread and one of the 16
  // large-body slots each; 40 of them once held every slot requests compute in as well.
  const sockets = [];
  try {
    for (let i = 0; i < 100; ++i) sockets.push(await connect(server.url)); // idle: send nothing
    const slow = [];
    for (let i = 0; i < 340; ++i) {
      const socket = await connect(server.url);
      socket.on('error', () => {});
      socket.write(
        i < 300
          ? 'GET /api/health HTTP/1.1\r\nHost: x\r\n'
          : 'POST /api/meshes HTTP/1.1\r\nHost: x\r\nContent-Length: 100000000\r\n\r\n',
      );
      slow.push(socket);
      sockets.push(socket);
    }
    for (const socket of sockets) socket.on('error', () => {});
    const trickle = setInterval(() => {
      for (const [i, socket] of slow.entries())
        if (!socket.destroyed) socket.write(i < 300 ? 'X-a: b\r\n' : 'a');
    }, 500);
    try {
      const times = [];
      const until = Date.now() + 4000;
      while (Date.now() < until) {
        times.push(await probe(server.url));
        await new Promise((r) => setTimeout(r, 250));
      }
      assert.ok(
        Math.max(...times) < 1000,
        `health probes took ${times.map((t) => t.toFixed(0)).join(', ')} ms`,
      );
    } finally {
      clearInterval(trickle);
    }
  } finally {
    for (const socket of sockets) socket.destroy();
  }
  assert.ok((await probe(server.url)) < 1000);
  await assertAlive();
});

test('bodies sent a byte at a time are cut off, and the server answers again', async () => {
  // More slow uploads than connections are served at once (16): they used to hold them for as
  // long as their Content-Length promised. After 5 s a body must average 8 KiB/s. Each announces
  // 20 MB, so that 16 fit in the memory bodies may reserve together (512 MB by default).
  const slow = [];
  const answers = [];
  try {
    for (let i = 0; i < 20; ++i) {
      const socket = await connect(server.url);
      socket.on('error', () => {});
      let answer = '';
      socket.on('data', (chunk) => {
        answer += chunk;
      });
      answers.push(() => answer);
      socket.write('POST /api/meshes HTTP/1.1\r\nHost: x\r\nContent-Length: 20000000\r\n\r\n');
      slow.push(socket);
    }
    const trickle = setInterval(() => {
      for (const socket of slow) if (!socket.destroyed) socket.write('v');
    }, 500);
    const start = performance.now();
    try {
      await new Promise((r) => setTimeout(r, 1000));
      const ms = (await probe(server.url)) + 1000;
      assert.ok(ms < 9000, `health answered after ${ms.toFixed(0)} ms`);
      await new Promise((r) => setTimeout(r, Math.max(0, 8000 - (performance.now() - start))));
    } finally {
      clearInterval(trickle);
    }
    // The first 16 were cut 5 s after they started; the other 4 began after them.
    const cut = answers.filter((answer) => /^HTTP\/1\.1 408/.test(answer()));
    assert.ok(cut.length >= 16, answers.map((a) => a().split('\r\n')[0]).join('; '));
  } finally {
    for (const socket of slow) socket.destroy();
  }
  await assertAlive();
});

test('keep-alive connections between requests hold no slot: a new client is answered at once', async () => {
  // A connection used to count against the 16 requests served at once from its first request
  // until it closed, so 16 idle keep-alive clients (a page each) made the 17th wait 5 s.
  const sockets = [];
  // One request on a kept-open socket; its answer within 3 s, or the reason there was none.
  const ask = (socket) =>
    new Promise((resolve, reject) => {
      let answer = '';
      const done = (result) => {
        clearTimeout(timer);
        socket.off('data', onData);
        socket.off('close', onClose);
        result instanceof Error ? reject(result) : resolve(result);
      };
      const onData = (chunk) => {
        answer += chunk;
        if (/\r\n\r\n[\s\S]*\}/.test(answer)) done(answer);
      };
      const onClose = () => done(new Error('the server closed the connection'));
      const timer = setTimeout(() => done(new Error('no answer within 3 s')), 3000);
      socket.on('data', onData);
      socket.on('close', onClose);
      socket.on('error', () => {});
      socket.write('GET /api/health HTTP/1.1\r\nHost: x\r\n\r\n');
    });
  try {
    for (let i = 0; i < 24; ++i) {
      const socket = await connect(server.url);
      sockets.push(socket);
      assert.match(await ask(socket), /^HTTP\/1\.1 200 /);
    }
    assert.ok((await probe(server.url)) < 1000);
    // And each is still open for its next request.
    for (const socket of sockets) assert.match(await ask(socket), /^HTTP\/1\.1 200 /);
  } finally {
    for (const socket of sockets) socket.destroy();
  }
});

test('a client that goes away stops the work of its request', async () => {
  // The work used to go on until --max-request-seconds (30 s): 10,000 implicit iterations on a
  // 50k-vertex mesh compute for over a minute. Now the poller sees the connection close and the
  // work stops at its next iteration, recorded as 499 (nginx's "client closed request").
  const { id } = await upload(api, 'nefertiti.obj');
  const controller = new AbortController();
  const answer = api(`/api/meshes/${id}/filter`, {
    method: 'POST',
    signal: controller.signal,
    headers: { Accept: 'application/octet-stream' },
    body: JSON.stringify({ type: 'laplacian_implicit', weights: 'cotan', iterations: 10000 }),
  }).then(
    (r) => r.status,
    (error) => error.name,
  );
  await new Promise((r) => setTimeout(r, 1500));
  controller.abort();
  assert.equal(await answer, 'AbortError');
  const start = Date.now();
  let metrics = '';
  while (Date.now() - start < 5000) {
    metrics = await (await api('/metrics')).text();
    if (/route="\/api\/meshes\/\{id\}\/filter",status="499"/.test(metrics)) break;
    await new Promise((r) => setTimeout(r, 100));
  }
  assert.match(
    metrics,
    /route="\/api\/meshes\/\{id\}\/filter",status="499"/,
    'the work did not stop within 5 s of the client leaving',
  );
  await assertAlive();
});

test('an idle connection is closed after the idle timeout', async () => {
  const socket = await connect(server.url);
  const start = performance.now();
  const closed = new Promise((resolve) => socket.on('close', resolve));
  const timeout = new Promise((resolve) => setTimeout(() => resolve('still open'), 10000));
  const outcome = await Promise.race([closed.then(() => 'closed'), timeout]);
  socket.destroy();
  const seconds = (performance.now() - start) / 1000;
  assert.equal(outcome, 'closed', 'the server keeps idle connections open');
  assert.ok(seconds < 7, `closed after ${seconds.toFixed(1)} s`);
});

test("the listen queue is deeper than httplib's 5", { skip: !hasSs() && 'no ss(8) here' }, () => {
  const port = new URL(server.url).port;
  const line = execFileSync('ss', ['-ltnH', `sport = :${port}`], { encoding: 'utf8' }).trim();
  const backlog = Number(line.split(/\s+/)[2]); // Send-Q of a listening socket: its backlog
  assert.ok(backlog >= 512, line);
});

function hasSs() {
  try {
    execFileSync('ss', ['-V'], { stdio: 'ignore' });
    return true;
  } catch {
    return false;
  }
}

// Sends raw bytes on a new connection; resolves with everything the server answered.
async function rawRequest(url, text) {
  const socket = await connect(url);
  let answer = '';
  socket.on('data', (chunk) => {
    answer += chunk;
  });
  socket.on('error', () => {});
  const closed = new Promise((resolve) => socket.on('close', resolve));
  socket.end(text);
  await Promise.race([closed, new Promise((r) => setTimeout(r, 3000))]);
  socket.destroy();
  return answer;
}

test('/metrics: client-chosen methods cannot forge or grow label sets', async () => {
  await rawRequest(server.url, 'X"} 1\nlapmesh_fake{a="b /x HTTP/1.1\r\nHost: x\r\n\r\n');
  await rawRequest(server.url, 'X"} /x HTTP/1.1\r\nHost: x\r\n\r\n');
  for (let i = 0; i < 50; ++i)
    await rawRequest(server.url, `M${i}ETHOD /api/health HTTP/1.1\r\nHost: x\r\n\r\n`);
  const text = await (await api('/metrics')).text();
  const sample =
    /^[a-z_]+(\{[a-z_]+="(?:[^"\\\n]|\\.)*"(?:,[a-z_]+="(?:[^"\\\n]|\\.)*")*\})? [-+0-9.eInf]+$/;
  for (const line of text.split('\n').filter((l) => l && !l.startsWith('#')))
    assert.match(line, sample);
  assert.doesNotMatch(text, /lapmesh_fake/);
  const methods = new Set([...text.matchAll(/method="([^"]*)"/g)].map((m) => m[1]));
  assert.ok(methods.size <= 4, [...methods].join(' '));
  await assertAlive();
});

test('limits: multi-range requests, chunked and gzip bodies, JSON bodies', async () => {
  const mesh = await upload(api, 'hand_lowres.obj');
  const whole = await (await api(`/api/meshes/${mesh.id}/mesh.obj`)).arrayBuffer();
  // 1,500 ranges used to turn a 1 MB answer into 1.57 GB held in memory: now the whole body.
  const ranges = `bytes=${Array.from({ length: 1500 }, () => '0-0').join(',')}`;
  const multi = await api(`/api/meshes/${mesh.id}/mesh.obj`, { headers: { Range: ranges } });
  assert.equal(multi.status, 200);
  assert.equal((await multi.arrayBuffer()).byteLength, whole.byteLength);
  const one = await api(`/api/meshes/${mesh.id}/mesh.obj`, { headers: { Range: 'bytes=0-99' } });
  assert.equal((await one.arrayBuffer()).byteLength, 100);
  // A JSON body is parameters: 16 MiB at most, refused before it is parsed.
  const gains = `{"type":"transfer","gains":[${'1,'.repeat(9 << 20)}1]}`;
  await expectClientError(
    await api(`/api/meshes/${mesh.id}/filter`, { method: 'POST', body: gains }),
    'huge JSON',
  );

  // --max-upload-mb bounds the body as decoded, however it is sent.
  const small = await startServer({ args: ['--max-upload-mb', '1'] });
  try {
    const smallApi = client(small);
    const bytes = Buffer.alloc(3 << 20, 'v 0 0 0\n');
    let chunks = '';
    for (let i = 0; i < bytes.length; i += 65536)
      chunks += `10000\r\n${bytes.subarray(i, i + 65536)}\r\n`;
    const chunked = await rawRequest(
      small.url,
      `POST /api/meshes?name=c.obj HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n${chunks}0\r\n\r\n`,
    );
    assert.match(chunked, /^HTTP\/1\.1 413 [^]*"too_large"/, chunked.slice(0, 300));
    const gzip = await smallApi('/api/meshes?name=g.obj', {
      method: 'POST',
      body: zlib.gzipSync(bytes),
      headers: { 'Content-Encoding': 'gzip' },
    });
    const error = await expectClientError(gzip, 'gzip body over the limit');
    assert.equal(gzip.status, 413, error.message);
    assert.deepEqual((await json(await smallApi('/api/meshes'), 200)).meshes, []);
  } finally {
    await small.stop();
  }
  await assertAlive();
});

test('synchronous work has a time limit, and shutdown stops work in progress', async () => {
  // 10,000 implicit iterations on a 50k-vertex mesh would compute for over a minute.
  const long = { type: 'laplacian_implicit', weights: 'cotan', iterations: 10000 };
  const post = (target, id) =>
    client(target)(`/api/meshes/${id}/filter`, {
      method: 'POST',
      body: JSON.stringify(long),
      headers: { Accept: 'application/octet-stream' },
    });
  const limited = await startServer({ args: ['--max-request-seconds', '1'] });
  try {
    const { id } = await upload(client(limited), 'nefertiti.obj');
    const start = Date.now();
    const body = await json(await post(limited, id), 503);
    assert.equal(body.error.code, 'over_time_limit');
    assert.match(body.error.message, /1 s .*--max-request-seconds/);
    assert.ok(Date.now() - start < 15000, `answered after ${Date.now() - start} ms`);
    // The server goes on serving; a small mesh's request fits in the second (under ASan too).
    const hand = await upload(client(limited), 'hand_lowres.obj');
    const small = await client(limited)(`/api/meshes/${hand.id}/filter`, {
      method: 'POST',
      body: JSON.stringify({ ...long, iterations: 1 }),
      headers: { Accept: 'application/octet-stream' },
    });
    assert.equal(small.status, 200, await small.text());
  } finally {
    await limited.stop();
  }
  // SIGTERM while such a request computes: it stops at its next iteration and the server exits 0
  // well before the 8 s shutdown deadline (which would make it exit 1).
  const { id } = await upload(api, 'nefertiti.obj');
  const answer = post(server, id).then(
    (r) => r.status,
    () => 'closed',
  );
  await new Promise((r) => setTimeout(r, 1500));
  const start = Date.now();
  await server.stop(); // asserts exit code 0
  assert.ok(Date.now() - start < 6000, `stopped after ${Date.now() - start} ms`);
  assert.ok([503, 'closed'].includes(await answer), String(await answer));
  server = await startServer(); // for afterEach
  api = client(server);
});
