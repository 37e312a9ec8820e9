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

