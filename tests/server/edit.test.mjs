// POST /api/meshes/{id}/edit: Laplacian editing and the stretch preset, cached factorisations.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { validateGlb } from '../tools/validate_gltf.mjs';
import { startServer, client, json, expectError, upload } from './harness.mjs';

let server;
let api;
let mesh;
let rest; // cleaned positions
before(async () => {
  server = await startServer();
  api = client(server);
  mesh = await upload(api, 'hand_lowres.obj');
  rest = (await (await api(`/api/meshes/${mesh.id}/mesh.obj`)).text())
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(1).map(Number));
});
after(async () => {
  await server.stop();
});

const edit = (body, accept = 'application/json', query = '') =>
  api(`/api/meshes/${mesh.id}/edit${query}`, {
    method: 'POST',
    body: JSON.stringify(body),
    headers: { Accept: accept },
  });

test('stretch preset moves the highest vertex by rate times the extent and keeps the lowest', async () => {
  const ys = rest.map((p) => p[1]);
  const low = ys.indexOf(Math.min(...ys));
  const high = ys.indexOf(Math.max(...ys));
  const extent = ys[high] - ys[low];
  const first = await edit({ method: 'stretch', axis: 'y', rate: 0.25, laplacian: 'graph' });
  assert.equal(first.headers.get('x-factorization'), 'computed');
  const { positions } = await json(first, 200);
  assert.equal(positions.length, mesh.vertices);
  assert.ok(Math.abs(positions[high][1] - (ys[high] + 0.25 * extent)) < 1e-9);
  assert.deepEqual(positions[low], rest[low]);
  // Same vertex roles, another rate: the factorisation is reused.
  const second = await edit({ method: 'stretch', axis: 'y', rate: 0.5, laplacian: 'graph' });
  assert.equal(second.headers.get('x-factorization'), 'reused');
  const moved = (await json(second, 200)).positions;
  assert.ok(Math.abs(moved[high][1] - (ys[high] + 0.5 * extent)) < 1e-9);
});

test('laplacian edit: handles reach their targets, vertices outside the ROI stay', async () => {
  const roi = { center: 100, radius: 0.05 };
  const handle = 100;
  const target = rest[handle].map((x, c) => x + (c === 2 ? 0.01 : 0));
  let reuse = null;
  for (const shift of [0.01, 0.02]) {
    const position = rest[handle].map((x, c) => x + (c === 2 ? shift : 0));
    const response = await edit({
      method: 'laplacian',
      roi,
      handles: [{ vertex: handle, position }],
    });
    reuse = response.headers.get('x-factorization');
    const { positions } = await json(response, 200);
    positions[handle].forEach((x, c) => assert.ok(Math.abs(x - position[c]) < 1e-9));
    let moved = 0;
    let outsideMoved = 0;
    positions.forEach((p, i) => {
      const d = Math.hypot(...p.map((x, c) => x - rest[i][c]));
      if (d > 0) moved++;
      const distance = Math.hypot(...rest[i].map((x, c) => x - rest[handle][c]));
      if (distance > 0.2 && d > 0) outsideMoved++; // far beyond the edge-distance ROI
    });
    assert.ok(moved > 1, 'free ROI vertices follow the handle');
    assert.equal(outsideMoved, 0);
  }
  assert.equal(reuse, 'reused');
  // Explicit ROI list and anchors, GLB answer.
  const ring = [100, ...Array.from({ length: 20 }, (_, i) => i + 101)];
  const glb = await edit(
    {
      method: 'laplacian',
      roi: ring,
      anchors: [101],
      handles: [{ vertex: 100, position: target }],
    },
    'model/gltf-binary',
  );
  assert.equal(glb.status, 200, await glb.clone().text());
  const report = await validateGlb(Buffer.from(await glb.arrayBuffer()));
  assert.equal(report.issues.numErrors, 0);
});

test('ARAP edit: handles reach their targets, the factorisation is reused, rigid motion is exact', async () => {
  const roi = { center: 200, radius: 0.08 };
  const handle = 200;
  const responses = [];
  for (const shift of [0.01, 0.015]) {
    const position = rest[handle].map((x, c) => x + (c === 0 ? shift : 0));
    const response = await edit({
      method: 'arap',
      roi,
      handles: [{ vertex: handle, position }],
      iterations: 5,
    });
    responses.push(response.headers.get('x-factorization'));
    const { positions } = await json(response, 200);
    positions[handle].forEach((x, c) => assert.ok(Math.abs(x - position[c]) < 1e-9));
    assert.ok(positions.every((p) => p.every(Number.isFinite)));
  }
  assert.deepEqual(responses, ['computed', 'reused']);
  // A new session (identity rotations) with its handle at rest: nothing moves.
  const still = { center: 300, radius: 0.08 };
  const { positions } = await json(
    await edit({ method: 'arap', roi: still, handles: [{ vertex: 300, position: rest[300] }] }),
    200,
  );
  positions.forEach((p, i) => p.forEach((x, c) => assert.ok(Math.abs(x - rest[i][c]) < 1e-9)));
  await expectError(
    await edit({
      method: 'arap',
      roi,
      handles: [{ vertex: handle, position: rest[handle] }],
      iterations: 0,
    }),
    422,
  );
});

test('edit errors are 422', async () => {
  const position = [0, 0, 0];
  await expectError(await edit({ method: 'twist' }), 422, 'invalid_parameter');
  await expectError(await edit({ method: 'laplacian', roi: [1, 2, 3] }), 422, 'invalid_parameter');
  await expectError(
    await edit({ method: 'laplacian', roi: [1, 2, 3], handles: [{ vertex: 9, position }] }),
    422,
  );
  await expectError(
    await edit({ method: 'laplacian', roi: [1, 2], handles: [{ vertex: 1e6, position }] }),
    422,
  );
  await expectError(
    await edit({ method: 'laplacian', roi: [1, 2], handles: [{ vertex: 1, position: [0, 0] }] }),
    422,
  );
  await expectError(
    await edit({ method: 'laplacian', roi: { center: 1 }, handles: [{ vertex: 1, position }] }),
    422,
  );
  await expectError(
    await edit({ method: 'laplacian', roi: 'all', handles: [{ vertex: 1, position }] }),
    422,
  );
  await expectError(await edit({ method: 'stretch', axis: 'w' }), 422, 'invalid_parameter');
  await expectError(await edit({ method: 'stretch', rate: 'lots' }), 422, 'invalid_parameter');
  await expectError(await edit({ method: 'stretch', handels: [] }), 422, 'invalid_parameter');
  await expectError(
    await api(`/api/meshes/${mesh.id}/edit`, { method: 'POST', body: '{' }),
    400,
    'invalid_json',
  );
  await expectError(
    await api(`/api/meshes/${'b'.repeat(32)}/edit`, { method: 'POST', body: '{}' }),
    404,
  );
});

test('each edit method takes its own fields only, and lists are capped at the vertex count', async () => {
  const position = [0, 0, 0];
  const handles = [{ vertex: 1, position }];
  for (const [body, message] of [
    [
      { method: 'laplacian', roi: [1, 2], handles, iterations: 3 },
      /unknown field "iterations" for a laplacian edit/,
    ],
    [
      { method: 'stretch', roi: [1, 2] },
      /unknown field "roi" for a stretch edit \(it takes .*"axis"/,
    ],
    [{ method: 'arap', roi: [1, 2], handles, axis: 'x' }, /unknown field "axis" for an arap edit/],
    [{ method: 'arap', roi: [1, 2], handles, laplacian: 'graph' }, /ARAP uses cotangent weights/],
    [
      { method: 'arap', roi: [1, 2], handles, iterations: 0 },
      /"iterations" must be at least 1, got 0/,
    ],
    [
      { roi: [1, 2], handles, anchors: [mesh.vertices] },
      new RegExp(`"anchors": vertex ${mesh.vertices} does not exist`),
    ],
    [
      { roi: new Array(mesh.vertices + 1).fill(1), handles },
      new RegExp(`"roi" has ${mesh.vertices + 1} items, more than the ${mesh.vertices}`),
    ],
    [
      { roi: { center: mesh.vertices, radius: 0.1 }, handles },
      new RegExp(`"roi.center" must be a vertex id in \\[0, ${mesh.vertices}\\)`),
    ],
  ]) {
    const error = await expectError(await edit(body), 422, 'invalid_parameter');
    assert.match(error.message, message, JSON.stringify(body).slice(0, 80));
  }
  // The web page's bodies: method defaulting to laplacian, drag and answer with any method.
  const { positions } = await json(await edit({ roi: [1, 2, 3], handles, drag: 'd1' }), 200);
  assert.equal(positions.length, mesh.vertices);
});

test('filter lists are capped before they are built: gains and frequencies at most the largest k', async () => {
  const filter = (body) =>
    api(`/api/meshes/${mesh.id}/filter`, { method: 'POST', body: JSON.stringify(body) });
  const over = Math.min(mesh.vertices - 1, 500) + 1; // past the largest k a spectrum may have (--max-k 500)
  for (const [body, message] of [
    [
      { type: 'transfer', gains: new Array(over).fill(1) },
      new RegExp(`"gains" has ${over} items, more than the ${over - 1}`),
    ],
    [
      { type: 'bandreject', frequencies: new Array(over).fill(0) },
      new RegExp(`"frequencies" has ${over} items`),
    ],
  ]) {
    const error = await expectError(await filter(body), 422, 'invalid_parameter');
    assert.match(error.message, message);
  }
});

test("a handle's region named by its radius moves the same vertices to the same places as those listed", async () => {
  // Two handles whose regions overlap, an anchor inside the first one's: the page's rules (the
  // region's vertices less anchors and handles, a vertex in both with the handle given first,
  // each moved by its handle's displacement from the start shape), listed as the page sent them
  // before, against the compact form the server resolves.
  const roi = { center: 100, radius: 0.2 };
  const ball = async (center, radius) =>
    (
      await json(
        await api(`/api/meshes/${mesh.id}/roi`, {
          method: 'POST',
          body: JSON.stringify({ center, radius }),
        }),
        200,
      )
    ).vertices;
  const [h1, r1] = [100, 0.07];
  const near = (await ball(h1, r1)).filter((v) => v !== h1);
  const h2 = near.at(-1); // inside the first region: both regions overlap
  const r2 = 0.06;
  const anchor = near[0];
  // A start shape of its own (float32, as the page sends a step's base), so that both forms read
  // the same rest positions to the bit.
  const start = new Float32Array(rest.flat().map((x, j) => x * (1 + 0.01 * ((j % 7) - 3))));
  const targets = new Map([
    [h1, [start[3 * h1], start[3 * h1 + 1] + 0.01, start[3 * h1 + 2] - 0.004]],
    [h2, [start[3 * h2] - 0.006, start[3 * h2 + 1], start[3 * h2 + 2] + 0.008]],
  ]);
  const taken = new Set([anchor, h1, h2]);
  const listed = [];
  for (const [h, radius] of [
    [h1, r1],
    [h2, r2],
  ]) {
    const target = targets.get(h);
    const d = [0, 1, 2].map((k) => target[k] - start[3 * h + k]);
    listed.push({ vertex: h, position: target });
    for (const v of await ball(h, radius))
      if (!taken.has(v)) {
        taken.add(v);
        listed.push({ vertex: v, position: [0, 1, 2].map((k) => start[3 * v + k] + d[k]) });
      }
  }
  assert.ok(listed.length >= 8, `${listed.length} handles listed`);
  const compact = [
    { vertex: h1, position: targets.get(h1), region: r1 },
    { vertex: h2, position: targets.get(h2), region: r2 },
  ];
  const solve = async (handles, positions) => {
    const request = { method: 'laplacian', roi, anchors: [anchor], handles };
    let body = JSON.stringify(request);
    if (positions) {
      body = new FormData();
      body.append('request', new Blob([JSON.stringify(request)], { type: 'application/json' }));
      body.append('positions', new Blob([positions]));
    }
    const answer = await api(`/api/meshes/${mesh.id}/edit`, {
      method: 'POST',
      body,
      headers: { Accept: 'application/octet-stream' },
    });
    assert.equal(answer.status, 200, await answer.clone().text());
    return {
      positions: new Float32Array(await answer.arrayBuffer()),
      factorization: answer.headers.get('x-factorization'),
    };
  };
  const fromListed = await solve(listed, start);
  const fromCompact = await solve(compact, start);
  // The session's key holds the handle vertices in order: the same system, factorised once.
  assert.equal(fromListed.factorization, 'computed');
  assert.equal(fromCompact.factorization, 'reused', 'the same handle vertices, in the same order');
  assert.deepEqual(fromCompact.positions, fromListed.positions, 'the same answer to the bit');
  assert.ok(
    fromListed.positions.some((x, j) => x !== start[j]),
    'the edit moves the start shape',
  );
  // On the stored shape (no start sent): the same vertices, from the stored positions (the
  // listed ones here from the OBJ's text of them, to its digits).
  const onStored = compact.map((h) => ({ ...h, position: h.position.map((x) => x + 0.001) }));
  const relisted = listed.map(({ vertex }) => {
    const h = onStored.find((c) => c.vertex === vertex) ?? null;
    return { vertex, h };
  });
  let owner = null;
  const listedOnStored = relisted.map(({ vertex, h }) => {
    if (h) owner = h;
    const d = [0, 1, 2].map((k) => owner.position[k] - rest[owner.vertex][k]);
    return { vertex, position: h ? h.position : [0, 1, 2].map((k) => rest[vertex][k] + d[k]) };
  });
  const a = await solve(onStored, null);
  const b = await solve(listedOnStored, null);
  assert.equal(a.factorization, 'computed');
  assert.equal(b.factorization, 'reused', 'the same handle vertices on the stored shape');
  let worst = 0;
  for (let j = 0; j < a.positions.length; ++j)
    worst = Math.max(worst, Math.abs(a.positions[j] - b.positions[j]));
  assert.ok(worst < 1e-6, `largest difference on the stored shape ${worst}`);

  // Malformed regions are refused in words.
  const bad = async (handle) =>
    (
      await expectError(
        await edit({ method: 'laplacian', roi, handles: [handle] }),
        422,
        'invalid_parameter',
      )
    ).message;
  assert.match(
    await bad({ vertex: h1, position: [0, 0, 0], region: -1 }),
    /"handles\[\]\.region" must be a radius >= 0/,
  );
  assert.match(
    await bad({ vertex: 1e6, position: [0, 0, 0], region: 0.01 }),
    /vertex 1000000 does not exist/,
  );
  assert.match(await bad({ vertex: h1, position: [0, 0, 0], region: 'wide' }), /region/);
});
