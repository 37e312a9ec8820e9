// What a deployment relies on: configuration from LAPMESH_* variables (a flag on the command line
// wins), the token from a file, graceful shutdown (requests in flight finish, jobs are cancelled
// and leave no file, a second signal exits at once, a deadline), SIGTERM obeyed from the first
// instant, and a taken port refused.
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import path from 'node:path';
import { Worker } from 'node:worker_threads';
import {
  binary,
  serverEnv,
  testDataDir,
  tempDir,
  meshBytes,
  json,
  expectError,
  waitForJob,
} from './harness.mjs';

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Servers a failed test left running are killed at the end.
const children = new Set();
after(() => {
  for (const child of children) child.kill('SIGKILL');
});

// `lapmesh serve ARGS` with exactly these LAPMESH_* variables. `url` resolves when it listens
// (null if it exits first); `exited` resolves with {code, signal, ms} (ms since the stop signal).
function serve(args = [], env = {}) {
  const child = spawn(binary, ['serve', ...args], {
    stdio: ['ignore', 'pipe', 'pipe'],
    env: { ...serverEnv, ...env },
  });
  children.add(child);
  child.on('exit', () => children.delete(child));
  let stderr = '';
  let stdout = '';
  let signalledAt = null;
  child.stderr.on('data', (chunk) => {
    stderr += chunk;
  });
  const exited = new Promise((resolve) =>
    child.on('exit', (code, signal) =>
      resolve({
        code,
        signal,
        ms: signalledAt === null ? null : Date.now() - signalledAt,
      }),
    ),
  );
  const url = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no "listening" line: ${stderr}`)), 30000);
    child.stdout.on('data', (chunk) => {
      stdout += chunk;
      const match = stdout.match(/listening on (http:\/\/\S+?)\/?\n/);
      if (match) {
        clearTimeout(timer);
        resolve(match[1]);
      }
    });
    exited.then(() => {
      clearTimeout(timer);
      resolve(null);
    });
  });
  return {
    child,
    url,
    exited,
    stderr: () => stderr,
    signal(name = 'SIGTERM') {
      if (signalledAt === null) signalledAt = Date.now();
      child.kill(name);
    },
  };
}

async function started(args, env) {
  const server = serve(args, env);
  const url = await server.url;
  assert.ok(url, `server did not start: ${server.stderr()}`);
  server.api = (route, init = {}) =>
    fetch(url + route, {
      ...init,
      headers: { Connection: 'close', ...(init.headers ?? {}) },
    });
  server.port = Number(new URL(url).port);
  return server;
}

async function stopped(server, { code = 0, withinMs = 8000 } = {}) {
  server.signal('SIGTERM');
  const result = await server.exited;
  assert.equal(result.code, code, `exit ${result.code} ${result.signal}: ${server.stderr()}`);
  assert.ok(result.ms < withinMs, `took ${result.ms} ms to stop`);
  return result;
}

// Starting must fail with status 2 and a message matching `message`.
async function refused(args, env, message) {
  const server = serve(args, env);
  const result = await Promise.race([server.exited, sleep(10000).then(() => null)]);
  if (!result) server.child.kill('SIGKILL');
  assert.ok(result, `still running after 10 s instead of refusing: ${server.stderr()}`);
  assert.equal(result.code, 2, `expected exit 2: ${server.stderr()}`);
  assert.match(server.stderr(), message);
}

const bearer = (token) => ({ headers: { Authorization: `Bearer ${token}` } });
const spectrumRequest = (body, token) => ({
  method: 'POST',
  body: JSON.stringify(body),
  headers: {
    'Content-Type': 'application/json',
    ...(token ? { Authorization: `Bearer ${token}` } : {}),
  },
});

test('every serve option can come from a LAPMESH_* variable', async () => {
  const dataDir = tempDir();
  const webDir = tempDir();
  fs.writeFileSync(path.join(webDir, 'index.html'), '<p>from LAPMESH_WEB_DIR</p>');
  const token = 'env-token';
  const server = await started([], {
    LAPMESH_HOST: '127.0.0.1',
    LAPMESH_PORT: '0',
    LAPMESH_DATA_DIR: dataDir,
    LAPMESH_TOKEN: token,
    LAPMESH_CACHE_MB: '3',
    LAPMESH_MAX_UPLOAD_MB: '1',
    LAPMESH_MAX_VERTICES: '3000',
    LAPMESH_MAX_K: '7',
    LAPMESH_WEB_DIR: webDir,
    LAPMESH_PRELOAD: path.join(testDataDir, 'meshes', 'spot_low_resolution.obj'),
  });
  const auth = bearer(token);
  await expectError(await server.api('/api/meshes'), 401, 'unauthorized');
  const { meshes } = await json(await server.api('/api/meshes', auth), 200);
  assert.equal(meshes.length, 1, 'LAPMESH_PRELOAD');
  const [mesh] = meshes;
  assert.ok(fs.existsSync(path.join(dataDir, 'meshes', `${mesh.id}.mesh`)), 'LAPMESH_DATA_DIR');
  assert.match(await (await server.api('/')).text(), /from LAPMESH_WEB_DIR/);
  const metrics = await (await server.api('/metrics')).text();
  assert.match(metrics, new RegExp(`lapmesh_cache_budget_bytes ${3 << 20}\\b`), 'LAPMESH_CACHE_MB');
  await expectError(
    await server.api('/api/meshes', { ...auth, method: 'POST', body: meshBytes('spot.obj') }),
    413,
  );
  const upload = await server.api('/api/meshes', {
    ...auth,
    method: 'POST',
    body: meshBytes('hand_lowres.obj'),
  });
  assert.equal(upload.status, 201, 'hand_lowres (810 vertices) is under LAPMESH_MAX_VERTICES');
  const over = await server.api('/api/meshes', {
    ...auth,
    method: 'POST',
    body: meshBytes('fandisk.obj'),
  });
  // fandisk's 12,946 faces are over 2 x 3000: refused by its face count before it is parsed.
  assert.match((await expectError(over, 413)).message, /(at most 3000 \(|--max-vertices 3000\))/);
  const k8 = await server.api(
    `/api/meshes/${mesh.id}/spectra`,
    spectrumRequest({ laplacian: 'graph', k: 8 }, token),
  );
  assert.match((await expectError(k8, 422)).message, /--max-k 7/);
  await stopped(server);
});

test('LAPMESH_WORKERS and LAPMESH_MAX_QUEUED_JOBS; --workers on the command line wins', async () => {
  const env = { LAPMESH_WORKERS: '1', LAPMESH_MAX_QUEUED_JOBS: '1', LAPMESH_PORT: '0' };
  for (const [args, thirdStatus] of [
    [[], 503],
    [['--workers', '3'], 202],
  ]) {
    const server = await started(args, { ...env, LAPMESH_DATA_DIR: tempDir() });
    const id = (
      await json(
        await server.api('/api/meshes', { method: 'POST', body: meshBytes('spot.obj') }),
        201,
      )
    ).id;
    const submit = (body) =>
      server.api(`/api/meshes/${id}/spectra`, spectrumRequest({ k: 300, ...body }));
    const running = async (job) => {
      for (let i = 0; i < 2000; ++i) {
        const now = await json(await server.api(job.url), 200);
        if (now.state !== 'queued') return now.state;
        await sleep(5);
      }
      return 'queued';
    };
    const { job: first } = await json(await submit({ laplacian: 'cotan' }), 202);
    assert.equal(await running(first), 'running');
    const { job: second } = await json(
      await submit({ laplacian: 'cotan', mass: 'barycentric' }),
      202,
    );
    // With one worker the second job waits, filling the queue of one; with three it starts.
    if (thirdStatus === 202) assert.equal(await running(second), 'running');
    const third = await submit({ laplacian: 'graph' });
    assert.equal(third.status, thirdStatus, await third.text());
    await stopped(server);
  }
});

test('a flag on the command line wins over its variable', async () => {
  const server = await started(
    ['--port', '0', '--max-k', '9', '--token', 'flag-token', '--data-dir', tempDir()],
    {
      LAPMESH_PORT: 'not-a-port',
      LAPMESH_MAX_K: '7',
      LAPMESH_TOKEN: 'env-token',
      LAPMESH_DATA_DIR: '/nonexistent/lapmesh-data',
    },
  );
  await expectError(await server.api('/api/meshes', bearer('env-token')), 401);
  const auth = bearer('flag-token');
  const id = (
    await json(
      await server.api('/api/meshes', {
        ...auth,
        method: 'POST',
        body: meshBytes('spot_low_resolution.obj'),
      }),
      201,
    )
  ).id;
  const k10 = await server.api(
    `/api/meshes/${id}/spectra`,
    spectrumRequest({ laplacian: 'graph', k: 10 }, 'flag-token'),
  );
  assert.match((await expectError(k10, 422)).message, /--max-k 9/);
  const { job } = await json(
    await server.api(
      `/api/meshes/${id}/spectra`,
      spectrumRequest({ laplacian: 'graph', k: 9 }, 'flag-token'),
    ),
    202,
  );
  // The 829-vertex mesh takes the dense solve, which cannot stop midway: a stop signal would
  // wait for it (seconds in the sanitizer build), so the test lets it finish first.
  assert.equal((await waitForJob((route) => server.api(route, auth), job.url)).state, 'done');
  await stopped(server);
});

test('the token from --token-file or LAPMESH_TOKEN_FILE; a command-line token beats both variables', async () => {
  const dir = tempDir();
  const file = path.join(dir, 'token');
  fs.writeFileSync(file, 'file-token\n');
  for (const [args, env] of [
    [['--token-file', file], {}],
    [[], { LAPMESH_TOKEN_FILE: file }],
    [['--token-file', file], { LAPMESH_TOKEN: 'env-token' }],
  ]) {
    const server = await started(['--port', '0', '--data-dir', tempDir(), ...args], env);
    await expectError(await server.api('/api/meshes'), 401);
    await expectError(await server.api('/api/meshes', bearer('env-token')), 401);
    await json(await server.api('/api/meshes', bearer('file-token')), 200);
    await stopped(server);
  }
  const server = await started(['--port', '0', '--data-dir', tempDir(), '--token', 'flag-token'], {
    LAPMESH_TOKEN_FILE: file,
  });
  await json(await server.api('/api/meshes', bearer('flag-token')), 200);
  await stopped(server);
});

test('bad or empty settings are refused with status 2, naming where they came from', async () => {
  const dir = tempDir();
  const empty = path.join(dir, 'empty');
  fs.writeFileSync(empty, '\n');
  const base = ['--port', '0', '--data-dir', tempDir()];
  await refused(
    ['--data-dir', dir],
    { LAPMESH_PORT: 'eighty' },
    /LAPMESH_PORT: expected an integer/,
  );
  await refused(base, { LAPMESH_CACHE_MB: '0' }, /LAPMESH_CACHE_MB must be at least 1/);
  await refused(base, { LAPMESH_WORKERS: '' }, /LAPMESH_WORKERS: expected an integer/);
  await refused(base, { LAPMESH_TOKEN: '' }, /LAPMESH_TOKEN is empty/);
  await refused([...base, '--token', ''], {}, /--token is empty/);
  await refused([...base, '--token-file', empty], {}, /--token-file is empty/);
  await refused(
    base,
    { LAPMESH_TOKEN_FILE: path.join(dir, 'missing') },
    /LAPMESH_TOKEN_FILE: cannot open/,
  );
  await refused([...base, '--token', 'a', '--token-file', empty], {}, /not both/);
  await refused(base, { LAPMESH_TOKEN: 'a', LAPMESH_TOKEN_FILE: empty }, /not both/);
  await refused([...base, '--token', 'two words'], {}, /printable ASCII/);
  await refused(
    base,
    { LAPMESH_SHUTDOWN_SECONDS: '0' },
    /LAPMESH_SHUTDOWN_SECONDS must be at least 1/,
  );
});

test('a taken port is refused (no second server sharing it through SO_REUSEPORT)', async () => {
  const first = await started(['--port', '0', '--data-dir', tempDir()]);
  await refused(
    ['--port', String(first.port), '--data-dir', tempDir()],
    {},
    /cannot listen on 127\.0\.0\.1:\d+: the address is in use/,
  );
  await refused(
    ['--data-dir', tempDir()],
    { LAPMESH_PORT: String(first.port) },
    /the address is in use/,
  );
  await json(await first.api('/api/health'), 200);
  await stopped(first);
});

test('SIGTERM during a job: the job is cancelled, nothing is written, exit 0', async () => {
  const dataDir = tempDir();
  let server = await started(['--port', '0', '--data-dir', dataDir]);
  const id = (
    await json(
      await server.api('/api/meshes', { method: 'POST', body: meshBytes('nefertiti.obj') }),
      201,
    )
  ).id;
  const { job } = await json(
    await server.api(`/api/meshes/${id}/spectra`, spectrumRequest({ laplacian: 'cotan', k: 500 })),
    202,
  );
  for (let i = 0; i < 2000; ++i) {
    const now = await json(await server.api(job.url), 200);
    if (now.state === 'running') break;
    assert.ok(['queued', 'running'].includes(now.state), `job ${now.state}: ${now.message}`);
    await sleep(10);
  }
  await stopped(server);
  assert.match(server.stderr(), /jobs cancelled/);
  assert.deepEqual(
    fs.readdirSync(path.join(dataDir, 'spectra')),
    [],
    'no spectrum file, not even a temporary one',
  );
  assert.deepEqual(
    fs.readdirSync(path.join(dataDir, 'meshes')).filter((f) => f.endsWith('.tmp')),
    [],
  );
  server = await started(['--port', '0', '--data-dir', dataDir]);
  await json(await server.api(`/api/meshes/${id}`), 200);
  await expectError(await server.api(`/api/meshes/${id}/spectra/cotan`), 404);
  await stopped(server);
});

// Sends the headers and half of an upload's body; `finish()` sends the rest and resolves with the
// status line of the answer ('' if the connection closed without one).
async function halfUpload(port, bytes) {
  const socket = net.connect(port, '127.0.0.1');
  await new Promise((resolve, reject) => {
    socket.once('connect', resolve);
    socket.once('error', reject);
  });
  let answer = '';
  socket.on('data', (chunk) => {
    answer += chunk;
  });
  socket.on('error', () => {});
  const closed = new Promise((resolve) => socket.on('close', resolve));
  const half = bytes.length >> 1;
  socket.write(
    `POST /api/meshes?name=slow.obj HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n` +
      `Content-Length: ${bytes.length}\r\n\r\n`,
  );
  socket.write(bytes.subarray(0, half));
  return {
    async finish() {
      socket.write(bytes.subarray(half)); // no FIN: httplib drops the answer to a half-closed socket
      await closed;
      return answer.split('\r\n')[0];
    },
    destroy() {
      socket.destroy();
    },
  };
}

const connectable = (port) =>
  new Promise((resolve) => {
    const socket = net.connect(port, '127.0.0.1');
    socket.once('connect', () => {
      socket.destroy();
      resolve(true);
    });
    socket.once('error', () => resolve(false));
  });

test('SIGTERM during a slow request: no new connections, the request finishes, exit 0', async () => {
  const dataDir = tempDir();
  const server = await started(['--port', '0', '--data-dir', dataDir]);
  const bytes = meshBytes('spot_low_resolution.obj');
  const upload = await halfUpload(server.port, bytes);
  await sleep(100);
  server.signal('SIGTERM');
  await sleep(300);
  assert.equal(server.child.exitCode, null, 'the server waits for the request in flight');
  assert.equal(await connectable(server.port), false, 'the listening socket is closed');
  assert.equal(await upload.finish(), 'HTTP/1.1 201 Created');
  const { code, ms } = await server.exited;
  assert.equal(code, 0, server.stderr());
  assert.ok(ms < 8000, `${ms} ms`);
  assert.equal(
    fs.readdirSync(path.join(dataDir, 'meshes')).filter((f) => f.endsWith('.mesh')).length,
    1,
  );
});

test('a second signal exits at once; --shutdown-seconds bounds the wait', async () => {
  let server = await started(['--port', '0', '--data-dir', tempDir()]);
  let upload = await halfUpload(server.port, meshBytes('spot_low_resolution.obj'));
  await sleep(100);
  server.signal('SIGTERM');
  await sleep(200);
  assert.equal(server.child.exitCode, null);
  server.child.kill('SIGINT');
  let result = await server.exited;
  assert.equal(result.code, 128 + 2, server.stderr());
  assert.ok(result.ms < 1500, `${result.ms} ms`);
  upload.destroy();

  server = await started(['--port', '0', '--data-dir', tempDir()], {
    LAPMESH_SHUTDOWN_SECONDS: '1',
  });
  upload = await halfUpload(server.port, meshBytes('spot_low_resolution.obj'));
  await sleep(100);
  server.signal('SIGTERM');
  result = await server.exited;
  assert.equal(result.code, 1, server.stderr());
  assert.match(server.stderr(), /still busy after 1 s/);
  assert.ok(result.ms >= 900 && result.ms < 3000, `${result.ms} ms`);
  upload.destroy();
});

test('SIGTERM right after "listening" (and during startup) is obeyed, under CPU load', async () => {
  // Busy threads beside the server widen the startup races, as on a loaded machine.
  const busyUntil = Date.now() + 60000;
  const busy = [0, 1].map(
    () => new Worker(`const end = ${busyUntil}; while (Date.now() < end) {}`, { eval: true }),
  );
  try {
    const dataDir = tempDir();
    for (let i = 0; i < 20; ++i) {
      const server = serve(['--port', '0', '--data-dir', dataDir]);
      assert.ok(await server.url, server.stderr());
      if (i % 2) await new Promise((r) => setImmediate(r));
      server.signal('SIGTERM');
      const result = await Promise.race([server.exited, sleep(5000).then(() => null)]);
      if (!result) server.child.kill('SIGKILL');
      assert.ok(result, `round ${i}: SIGTERM right after "listening" was ignored`);
      assert.equal(result.code, 0, `round ${i}: ${server.stderr()}`);
    }
    for (let i = 0; i < 10; ++i) {
      const server = serve([
        '--port',
        '0',
        '--data-dir',
        dataDir,
        '--preload',
        path.join(testDataDir, 'meshes', 'spot_low_resolution.obj'),
      ]);
      await sleep(i * 3);
      server.signal('SIGTERM');
      const result = await Promise.race([server.exited, sleep(5000).then(() => null)]);
      if (!result) server.child.kill('SIGKILL');
      assert.ok(result, `round ${i}: SIGTERM ${i * 3} ms after the start was ignored`);
      // Before the handler exists (while the loader runs) the default action ends the process.
      assert.ok(
        result.code === 0 || result.signal === 'SIGTERM',
        `round ${i}: ${JSON.stringify(result)} ${server.stderr()}`,
      );
    }
  } finally {
    await Promise.all(busy.map((worker) => worker.terminate()));
  }
});
