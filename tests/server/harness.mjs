// Starts the real `lapmesh serve` binary on an ephemeral loopback port with a temporary data dir.
// Environment (set by tests/CMakeLists.txt): LAPMESH_BINARY, LAPMESH_SOURCE_DIR, LAPMESH_TEST_DATA_DIR.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import assert from 'node:assert/strict';

export const binary = process.env.LAPMESH_BINARY;
export const sourceDir = process.env.LAPMESH_SOURCE_DIR;
export const testDataDir = process.env.LAPMESH_TEST_DATA_DIR;
if (!binary || !sourceDir || !testDataDir) {
  throw new Error('set LAPMESH_BINARY, LAPMESH_SOURCE_DIR and LAPMESH_TEST_DATA_DIR');
}

export const meshBytes = (name) => fs.readFileSync(path.join(testDataDir, 'meshes', name));
export const tempDir = () => fs.mkdtempSync(path.join(os.tmpdir(), 'lapmesh-server-test-'));

// `lapmesh serve` also reads its options from LAPMESH_* variables: a test's server gets only the
// options the test gives, whatever the developer's shell has set.
export const serverEnv = Object.fromEntries(
  Object.entries(process.env).filter(([name]) => !name.startsWith('LAPMESH_')),
);

// Starts a server; resolves once it prints the URL it listens on. `openFiles`: its open-file
// limit (soft and hard), which bounds the connections it holds.
export async function startServer({ dataDir = tempDir(), args = [], openFiles } = {}) {
  const command = [binary, 'serve', '--port', '0', '--data-dir', dataDir, ...args];
  const child = openFiles
    ? spawn('/bin/sh', ['-c', `ulimit -n ${openFiles} && exec "$@"`, 'sh', ...command], {
        stdio: ['ignore', 'pipe', 'pipe'],
        env: serverEnv,
      })
    : spawn(command[0], command.slice(1), { stdio: ['ignore', 'pipe', 'pipe'], env: serverEnv });
  let stderr = '';
  child.stderr.on('data', (chunk) => {
    stderr += chunk;
  });
  const url = await new Promise((resolve, reject) => {
    let stdout = '';
    const timer = setTimeout(() => reject(new Error(`server did not start: ${stderr}`)), 30000);
    child.stdout.on('data', (chunk) => {
      stdout += chunk;
      const match = stdout.match(/listening on (http:\/\/\S+?)\/?\n/);
      if (match) {
        clearTimeout(timer);
        resolve(match[1]);
      }
    });
    child.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`server exited ${code}: ${stderr}`));
    });
  });
  const exited = new Promise((resolve) =>
    child.on('exit', (code, signal) => resolve({ code, signal })),
  );
  return {
    url,
    dataDir,
    child,
    stderr: () => stderr,
    // Whether it is still running, else how it ended and the end of what it printed (for a
    // failure's message: a server that died mid-test fails every later request).
    status: () =>
      child.exitCode === null && child.signalCode === null
        ? 'the server is running'
        : `the server has exited (code ${child.exitCode}, signal ${child.signalCode}): ${stderr.slice(-2000)}`,
    // Clean stop: SIGTERM, and the server must exit 0 (under ASan that also checks for leaks).
    async stop() {
      child.kill('SIGTERM');
      const { code, signal } = await exited;
      assert.equal(code, 0, `server exit ${code} ${signal}: ${stderr}`);
    },
    async kill9() {
      child.kill('SIGKILL');
      await exited;
    },
  };
}

// fetch with the server's URL prefix; returns the Response. Connections close after each answer
// unless keepAlive (the server closes idle keep-alive connections when it stops).
// True when the server runs under AddressSanitizer/UBSan, whose allocator (quarantine, shadow
// memory) makes resident-memory figures meaningless: memory tests skip there.
export function sanitized(server) {
  return /lib[at]san/.test(fs.readFileSync(`/proc/${server.child.pid}/maps`, 'utf8'));
}

export function client(server, { token, keepAlive = false } = {}) {
  return (route, init = {}) => {
    const headers = { ...(keepAlive ? {} : { Connection: 'close' }), ...(init.headers ?? {}) };
    if (token) headers.Authorization = `Bearer ${token}`;
    return fetch(server.url + route, { ...init, headers });
  };
}

export async function json(response, status) {
  const text = await response.text();
  assert.equal(response.status, status, `expected ${status}, got ${response.status}: ${text}`);
  return JSON.parse(text);
}

// Asserts the response is an error with this status, in the {"error": {"code", "message"}} shape.
export async function expectError(response, status, code) {
  const body = await json(response, status);
  assert.deepEqual(Object.keys(body), ['error']);
  assert.equal(typeof body.error.message, 'string');
  assert.ok(body.error.message.length > 0);
  if (code) assert.equal(body.error.code, code, body.error.message);
  return body.error;
}

export async function upload(api, name, bytes = meshBytes(name)) {
  return json(
    await api(`/api/meshes?name=${encodeURIComponent(name)}`, { method: 'POST', body: bytes }),
    201,
  );
}

export async function waitForJob(api, jobUrl, timeoutMs = 120000) {
  const start = Date.now();
  for (;;) {
    const job = await json(await api(jobUrl), 200);
    if (!['queued', 'running'].includes(job.state)) return job;
    if (Date.now() - start > timeoutMs)
      throw new Error(`job still ${job.state} after ${timeoutMs} ms`);
    await new Promise((r) => setTimeout(r, 50));
  }
}
