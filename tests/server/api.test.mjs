// Every route's success and error answers against the real server binary.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import {
  binary,
  sourceDir,
  testDataDir,
  startServer,
  client,
  json,
  expectError,
  upload,
  meshBytes,
  tempDir,
  waitForJob,
} from './harness.mjs';

let server;
let api;
let spot; // spot_low_resolution.obj's report
let bunny; // stanford-bunny.obj's report (has unreferenced vertices)

before(async () => {
  server = await startServer({ args: ['--max-k', '300', '--max-vertices', '40000'] });
  api = client(server);
  spot = await upload(api, 'spot_low_resolution.obj');
  bunny = await upload(api, 'stanford-bunny.obj');
});
after(async () => {
  await server.stop();
});

const cliReport = (name) =>
  JSON.parse(execFileSync(binary, ['info', path.join(testDataDir, 'meshes', name), '--json']));

test('health, route index, spec and static page', async () => {
  const health = await json(await api('/api/health'), 200);
  assert.equal(health.status, 'ok');
  assert.match(health.version, /^\d+\.\d+\.\d+$/);
  // One version: CMake's project(VERSION), which the CLI prints too.
  const cmake = fs.readFileSync(path.join(sourceDir, 'CMakeLists.txt'), 'utf8');
  assert.equal(health.version, cmake.match(/project\(lapmesh VERSION (\S+)/)[1]);
  assert.equal(
    execFileSync(binary, ['--version'], { encoding: 'utf8' }),
    `lapmesh ${health.version}\n`,
  );
  const index = await json(await api('/api'), 200);
  assert.ok(index.routes.some((r) => r.method === 'POST' && r.path === '/api/meshes'));
  const spec = await api('/api/openapi.yaml');
  assert.equal(spec.status, 200);
  assert.match(await spec.text(), /^openapi: 3\.1/);
  const page = await api('/');
  assert.equal(page.status, 200);
  const html = await page.text();
  assert.match(html, /href="\/api\/openapi\.yaml"/);
  assert.doesNotMatch(html, /https?:\/\//, 'the page must not load anything from the internet');
});

test('upload report equals the CLI report, with id and name', async () => {
  for (const [name, report] of [
    ['spot_low_resolution.obj', spot],
    ['stanford-bunny.obj', bunny],
  ]) {
    const { id, name: stored, format, bytes, url, weld, ...rest } = report;
    assert.match(id, /^[0-9a-f]{32}$/);
    assert.equal(weld, 'exact');
    assert.equal(stored, name);
    assert.equal(format, 'obj');
    assert.equal(bytes, meshBytes(name).length);
    assert.equal(url, `/api/meshes/${id}`);
    assert.deepEqual(rest, cliReport(name));
  }
  assert.equal(bunny.vertices, 34834);
  assert.equal(bunny.removed_unreferenced_vertices, 1113);
});

test('same bytes give the same id: 200 the second time, raw or multipart', async () => {
  const again = await json(
    await api('/api/meshes', { method: 'POST', body: meshBytes('spot_low_resolution.obj') }),
    200,
  );
  assert.equal(again.id, spot.id);
  const form = new FormData();
  form.append('file', new Blob([meshBytes('spot_low_resolution.obj')]), 'spot.obj');
  const multipart = await json(await api('/api/meshes', { method: 'POST', body: form }), 200);
  assert.equal(multipart.id, spot.id);
  const list = await json(await api('/api/meshes'), 200);
  assert.equal(list.meshes.filter((m) => m.id === spot.id).length, 1);
});

test('multipart upload of a new mesh is 201 with the file name', async () => {
  const form = new FormData();
  form.append('file', new Blob([meshBytes('hand_lowres.obj')]), 'hand.obj');
  const created = await json(await api('/api/meshes', { method: 'POST', body: form }), 201);
  assert.equal(created.name, 'hand.obj');
  assert.equal(created.vertices, 810);
  assert.equal(created.boundary_loops, 1);
  const fetched = await json(await api(`/api/meshes/${created.id}`), 200);
  assert.deepEqual(fetched, created);
});

test('bad uploads: 400 for malformed bytes, 413 for too many vertices', async () => {
  await expectError(
    await api('/api/meshes', { method: 'POST', body: 'this is not a mesh' }),
    400,
    'invalid_mesh',
  );
  await expectError(await api('/api/meshes', { method: 'POST', body: '' }), 400, 'invalid_mesh');
  await expectError(
    await api('/api/meshes', { method: 'POST', body: 'v 0 0 0\nv 1 0 0\nf 1 2 7\n' }),
    400,
    'invalid_mesh',
  );
  const form = new FormData();
  form.append('other', 'x');
  await expectError(await api('/api/meshes', { method: 'POST', body: form }), 400);
  const tooBig = await expectError(
    await api('/api/meshes', { method: 'POST', body: meshBytes('nefertiti.obj') }),
    413,
    'too_large',
  );
  assert.match(tooBig.message, /40000/);
});

test('upload bytes over --max-upload-mb are 413', async () => {
  const small = await startServer({ args: ['--max-upload-mb', '1'] });
  try {
    const response = await client(small)('/api/meshes', {
      method: 'POST',
      body: meshBytes('stanford-bunny.obj'),
    });
    await expectError(response, 413, 'too_large');
    assert.equal((await json(await client(small)('/api/meshes'), 200)).meshes.length, 0);
  } finally {
    await small.stop();
  }
});

test('unknown and malformed ids are 404, never a path', async () => {
  await expectError(await api(`/api/meshes/${'0'.repeat(32)}`), 404, 'not_found');
  for (const bad of ['ABCDEF', '..', '%2e%2e%2fmeshes', 'x'.repeat(32), '0'.repeat(31)]) {
    const response = await api(`/api/meshes/${bad}`);
    assert.equal(response.status, 404, bad);
    await expectError(response, 404);
  }
  await expectError(await api(`/api/meshes/${'0'.repeat(32)}/mesh.obj`), 404, 'not_found');
  await expectError(await api(`/api/meshes/../../etc/passwd/mesh.obj`), 404);
  await expectError(await api('/api/no/such/route'), 404, 'not_found');
  await expectError(await api(`/api/jobs/${'0'.repeat(32)}`), 404, 'not_found');
  await expectError(
    await api(`/api/jobs/${'0'.repeat(32)}`, { method: 'DELETE' }),
    404,
    'not_found',
  );
});

test('mesh.obj is the cleaned mesh', async () => {
  const response = await api(`/api/meshes/${bunny.id}/mesh.obj`);
  assert.equal(response.status, 200);
  const text = await response.text();
  assert.equal((text.match(/^v /gm) ?? []).length, 34834);
  assert.equal((text.match(/^f /gm) ?? []).length, bunny.faces);
  const reupload = await json(
    await api('/api/meshes?name=clean.obj', { method: 'POST', body: text }),
    201,
  );
  assert.equal(reupload.removed_unreferenced_vertices, 0);
  assert.equal(reupload.vertices, 34834);
});

test('operators are the CLI operators, byte for byte', async () => {
  const dir = tempDir();
  for (const [laplacian, mass] of [
    ['cotan', 'voronoi'],
    ['cotan', 'barycentric'],
    ['graph', 'voronoi'],
  ]) {
    execFileSync(binary, [
      'operators',
      path.join(testDataDir, 'meshes', 'spot_low_resolution.obj'),
      '--laplacian',
      laplacian,
      '--mass',
      mass,
      '--out',
      dir,
    ]);
    const L = await api(`/api/meshes/${spot.id}/operators/${laplacian}/laplacian.mtx?mass=${mass}`);
    assert.equal(L.status, 200);
    assert.equal(await L.text(), fs.readFileSync(path.join(dir, 'laplacian.mtx'), 'utf8'));
    const M = await (
      await api(`/api/meshes/${spot.id}/operators/${laplacian}/mass.mtx?mass=${mass}`)
    ).text();
    if (laplacian === 'cotan') {
      assert.equal(M, fs.readFileSync(path.join(dir, 'mass.mtx'), 'utf8'));
    } else {
      // The graph Laplacian's eigenproblem uses M = I.
      const lines = M.trim().split('\n');
      assert.equal(lines[1], `${spot.vertices} ${spot.vertices} ${spot.vertices}`);
      assert.ok(
        lines.slice(2).every((l) => {
          const [i, j, v] = l.split(' ');
          return i === j && Number(v) === 1;
        }),
      );
    }
  }
  fs.rmSync(dir, { recursive: true });
  await expectError(
    await api(`/api/meshes/${spot.id}/operators/umbrella/laplacian.mtx`),
    422,
    'invalid_parameter',
  );
  await expectError(
    await api(`/api/meshes/${spot.id}/operators/cotan/mass.mtx?mass=lumpy`),
    422,
    'invalid_parameter',
  );
});

test('spectra requests: parameter errors', async () => {
  const post = (body) =>
    api(`/api/meshes/${spot.id}/spectra`, {
      method: 'POST',
      body: typeof body === 'string' ? body : JSON.stringify(body),
    });
  await expectError(await post('{"k": '), 400, 'invalid_json');
  await expectError(await post('[1, 2]'), 400, 'invalid_json');
  await expectError(await post({ k: 0 }), 422, 'invalid_parameter');
  await expectError(await post({ k: 2.5 }), 422, 'invalid_parameter');
  await expectError(await post({ k: '10' }), 422, 'invalid_parameter');
  await expectError(await post({ k: 301 }), 422, 'invalid_parameter'); // over --max-k
  await expectError(await post({ laplacian: 'umbrella', k: 10 }), 422, 'invalid_parameter');
  await expectError(await post({ mass: 'lumpy', k: 10 }), 422, 'invalid_parameter');
  await expectError(
    await api(`/api/meshes/${'f'.repeat(32)}/spectra`, { method: 'POST', body: '{"k": 5}' }),
    404,
  );
  const small = await upload(
    api,
    'tetra.obj',
    'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n',
  );
  const tooMany = await expectError(
    await api(`/api/meshes/${small.id}/spectra`, { method: 'POST', body: '{"k": 4}' }),
    422,
  );
  assert.match(tooMany.message, /between 1 and 3/);
  await expectError(await api(`/api/meshes/${spot.id}/spectra/graph`), 404, 'not_computed');
  await expectError(
    await api(`/api/meshes/${spot.id}/spectra/cotan/eigenvectors/0`),
    404,
    'not_computed',
  );
  await expectError(await api(`/api/meshes/${spot.id}/spectra/umbrella`), 422, 'invalid_parameter');
});

test('classical smoothing filters answer JSON and float32', async () => {
  const filter = (body, accept) =>
    api(`/api/meshes/${spot.id}/filter`, {
      method: 'POST',
      body: JSON.stringify(body),
      headers: { Accept: accept },
    });
  for (const type of ['laplacian_explicit', 'laplacian_implicit', 'taubin']) {
    for (const weights of ['uniform', 'cotan']) {
      const body = {
        type,
        weights,
        iterations: 3,
        ...(type === 'laplacian_implicit' ? { t: 1e-3 } : { lambda: 0.5 }),
      };
      const { positions } = await json(await filter(body, 'application/json'), 200);
      assert.equal(positions.length, spot.vertices);
      assert.ok(positions.every((p) => p.length === 3 && p.every(Number.isFinite)));
      const raw = await filter(body, 'application/octet-stream');
      assert.equal(raw.status, 200);
      assert.equal(raw.headers.get('content-type'), 'application/octet-stream');
      const floats = new Float32Array(await raw.arrayBuffer());
      assert.equal(floats.length, 3 * spot.vertices);
      for (let i = 0; i < floats.length; i += 97) {
        assert.ok(Math.abs(floats[i] - positions[Math.floor(i / 3)][i % 3]) < 1e-6);
      }
    }
  }
  // Smoothing moves vertices: the answer is not the input.
  const moved = (
    await json(await filter({ type: 'laplacian_explicit', iterations: 5 }, 'application/json'), 200)
  ).positions;
  const original = (await (await api(`/api/meshes/${spot.id}/mesh.obj`)).text())
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(1).map(Number));
  const shift = moved.reduce(
    (s, p, i) => s + Math.hypot(...p.map((x, c) => x - original[i][c])),
    0,
  );
  assert.ok(shift / moved.length > 1e-4);
});

test('implicit smoothing takes the CLI options (t, weights, mass) and gives the CLI result', async () => {
  const filter = (body) =>
    api(`/api/meshes/${spot.id}/filter`, {
      method: 'POST',
      body: JSON.stringify(body),
      headers: { Accept: 'application/json' },
    });
  const dir = tempDir();
  const cli = (options) => {
    const out = path.join(dir, 'smoothed.obj');
    execFileSync(binary, [
      'filter',
      path.join(testDataDir, 'meshes', 'spot_low_resolution.obj'),
      '--type',
      'laplacian_implicit',
      ...options,
      '--out',
      out,
    ]);
    return fs
      .readFileSync(out, 'utf8')
      .split('\n')
      .filter((l) => l.startsWith('v '))
      .map((l) => l.split(' ').slice(1, 4).map(Number));
  };
  for (const [body, options] of [
    [
      { type: 'laplacian_implicit', weights: 'cotan', t: 2e-4, mass: 'barycentric', iterations: 2 },
      ['--weights', 'cotan', '--t', '2e-4', '--mass', 'barycentric', '--iterations', '2'],
    ],
    // The defaults are the CLI's: uniform weights with t = 1, cotan with t = 0.001 x area.
    [{ type: 'laplacian_implicit', iterations: 3 }, ['--iterations', '3']],
    [
      { type: 'laplacian_implicit', weights: 'cotan', iterations: 3 },
      ['--weights', 'cotan', '--iterations', '3'],
    ],
  ]) {
    const { positions } = await json(await filter(body), 200);
    const expected = cli(options);
    assert.equal(positions.length, expected.length);
    const worst = Math.max(
      ...positions.map((p, i) => Math.max(...p.map((x, c) => Math.abs(x - expected[i][c])))),
    );
    assert.ok(worst < 1e-12, `${JSON.stringify(body)}: differs from the CLI by ${worst}`);
  }
  fs.rmSync(dir, { recursive: true, force: true });

  // The old names are errors that point to the new ones, not silently ignored.
  const oldStep = await expectError(
    await filter({ type: 'laplacian_implicit', lambda: 1e-3 }),
    422,
    'invalid_parameter',
  );
  assert.match(
    oldStep.message,
    /unknown field "lambda" for a laplacian_implicit filter \(it takes .*"t"/,
  );
  const oldWeights = await expectError(
    await filter({ type: 'laplacian_implicit', laplacian: 'cotan' }),
    422,
    'invalid_parameter',
  );
  assert.match(oldWeights.message, /unknown field "laplacian".*"weights"/);
  for (const [body, message] of [
    [{ t: -1 }, /"t" must be a finite number >= 0, got -1/],
    [{ t: 'long' }, /"t" must be a finite number/],
    [{ weights: 'umbrella' }, /"weights": .*expected uniform, cotan or robust/],
    [{ mass: 'lumpy' }, /lumpy/],
    [{ iterations: 0 }, /"iterations" must be between 1 and 10000, got 0/],
    [{ mu: -0.6 }, /unknown field "mu"/],
  ]) {
    const error = await expectError(
      await filter({ type: 'laplacian_implicit', ...body }),
      422,
      'invalid_parameter',
    );
    assert.match(error.message, message, JSON.stringify(body));
  }
});

test('filter errors: 400 malformed, 409 without a spectrum, 422 invalid', async () => {
  const filter = (body) =>
    api(`/api/meshes/${spot.id}/filter`, {
      method: 'POST',
      body: typeof body === 'string' ? body : JSON.stringify(body),
    });
  await expectError(await filter('nope'), 400, 'invalid_json');
  for (const body of [
    { type: 'lowpass', k: 10 },
    { type: 'bandreject', frequencies: [3] },
    { type: 'transfer', gains: [1, 0.5] },
    { type: 'heat', t: 0.01 },
  ]) {
    const error = await expectError(await filter(body), 409, 'spectrum_required');
    assert.match(error.message, new RegExp(`/api/meshes/${spot.id}/spectra`));
  }
  await expectError(await filter({ type: 'sharpen' }), 422, 'invalid_parameter');
  await expectError(await filter({}), 422, 'invalid_parameter');
  await expectError(await filter({ type: 'taubin', lamda: 0.5 }), 422, 'invalid_parameter');
  await expectError(await filter({ type: 'taubin', lambda: -3 }), 422, 'invalid_parameter');
  await expectError(await filter({ type: 'taubin', iterations: 'many' }), 422, 'invalid_parameter');
  await expectError(
    await filter({ type: 'laplacian_explicit', iterations: 0 }),
    422,
    'invalid_parameter',
  );
  await expectError(
    await filter({ type: 'taubin', weights: 'umbrella' }),
    422,
    'invalid_parameter',
  );
  await expectError(
    await filter({ type: 'lowpass', k: 3, laplacian: 'umbrella' }),
    422,
    'invalid_parameter',
  );
  await expectError(
    await filter({ type: 'lowpass', k: 3, iterations: 2 }),
    422,
    'invalid_parameter',
  );
  await expectError(
    await api(`/api/meshes/${'a'.repeat(32)}/filter`, {
      method: 'POST',
      body: '{"type":"taubin"}',
    }),
    404,
  );
});

test('query parameters out of range are 422', async () => {
  await expectError(await api(`/api/meshes/${spot.id}/mesh.glb?draco=2`), 422, 'invalid_parameter');
  await expectError(
    await api(`/api/meshes/${spot.id}/mesh.glb?draco=1&qp=3`),
    422,
    'invalid_parameter',
  );
});

test('delete removes the mesh and its data', async () => {
  const hand = await json(
    await api('/api/meshes', { method: 'POST', body: meshBytes('fandisk.obj') }),
    201,
  );
  const response = await api(`/api/meshes/${hand.id}`, { method: 'DELETE' });
  assert.equal(response.status, 204);
  await expectError(await api(`/api/meshes/${hand.id}`), 404);
  await expectError(await api(`/api/meshes/${hand.id}/operators/cotan/laplacian.mtx`), 404);
  await expectError(await api(`/api/meshes/${hand.id}`, { method: 'DELETE' }), 404);
  const list = await json(await api('/api/meshes'), 200);
  assert.ok(!list.meshes.some((m) => m.id === hand.id));
  assert.ok(
    !fs.readdirSync(path.join(server.dataDir, 'meshes')).some((f) => f.startsWith(hand.id)),
  );
  // Uploading it again creates it again.
  await json(await api('/api/meshes', { method: 'POST', body: meshBytes('fandisk.obj') }), 201);
});

test('metrics: requests by route and status, cache and jobs', async () => {
  await api(`/api/meshes/${spot.id}`);
  const response = await api('/metrics');
  assert.equal(response.status, 200);
  assert.match(response.headers.get('content-type'), /^text\/plain/);
  const text = await response.text();
  assert.match(
    text,
    /lapmesh_http_requests_total\{method="GET",route="\/api\/meshes\/\{id\}",status="200"\} \d+/,
  );
  assert.match(
    text,
    /lapmesh_http_requests_total\{method="POST",route="\/api\/meshes",status="201"\} \d+/,
  );
  assert.match(
    text,
    /lapmesh_http_request_duration_seconds_bucket\{method="GET",route="\/api\/meshes\/\{id\}",le="\+Inf"\} \d+/,
  );
  assert.match(text, /^lapmesh_cache_bytes \d+$/m);
  assert.match(text, /^lapmesh_cache_hit_ratio [\d.e-]+$/m);
  assert.match(text, /^lapmesh_jobs\{state="running"\} \d+$/m);
  // No raw paths in labels: a flood of unknown ids must not grow the label set.
  assert.doesNotMatch(text, new RegExp(spot.id));
});

test('the cache stays within its byte budget (plus at most one entry)', async () => {
  const small = await startServer({ args: ['--cache-mb', '1'] });
  try {
    const smallApi = client(small);
    const ids = [];
    for (const name of ['spot_low_resolution.obj', 'hand_lowres.obj', 'fandisk.obj', 'spot.obj']) {
      ids.push((await upload(smallApi, name)).id);
    }
    for (const id of ids) {
      for (const laplacian of ['cotan', 'graph']) {
        assert.equal(
          (await smallApi(`/api/meshes/${id}/operators/${laplacian}/laplacian.mtx`)).status,
          200,
        );
      }
    }
    const text = await (await smallApi('/metrics')).text();
    const bytes = Number(text.match(/^lapmesh_cache_bytes (\d+)$/m)[1]);
    const budget = Number(text.match(/^lapmesh_cache_budget_bytes (\d+)$/m)[1]);
    assert.equal(budget, 1 << 20);
    // The largest single entry here is spot.obj's cotan operators, well under 1 MiB... or the
    // mesh itself; either way one entry at most over the budget.
    assert.ok(bytes <= 2 * budget, `${bytes} bytes cached`);
    assert.ok(Number(text.match(/^lapmesh_cache_evictions_total (\d+)$/m)[1]) > 0);
  } finally {
    await small.stop();
  }
});

test('auth: with --token every /api request needs the bearer token', async () => {
  const locked = await startServer({ args: ['--token', 's3cret'] });
  try {
    const anonymous = client(locked);
    await expectError(await anonymous('/api'), 401, 'unauthorized');
    await expectError(
      await anonymous('/api/meshes', { method: 'POST', body: meshBytes('hand_lowres.obj') }),
      401,
    );
    await expectError(
      await anonymous('/api/meshes', { headers: { Authorization: 'Bearer s3cre' } }),
      401,
    );
    await expectError(
      await anonymous('/api/meshes', { headers: { Authorization: 's3cret' } }),
      401,
    );
    const authed = client(locked, { token: 's3cret' });
    await json(await authed('/api/health'), 200);
    await upload(authed, 'hand_lowres.obj');
    assert.equal((await json(await authed('/api/meshes'), 200)).meshes.length, 1);
    assert.equal((await anonymous('/')).status, 200); // the static page itself is public
  } finally {
    await locked.stop();
  }
});

test('job routes: a spectrum request returns a job that can be polled and cancelled', async () => {
  const response = await api(`/api/meshes/${bunny.id}/spectra`, {
    method: 'POST',
    body: JSON.stringify({ laplacian: 'graph', k: 250 }),
  });
  if (response.status === 200) return; // computed by an earlier request
  const { job } = await json(response, 202);
  assert.match(job.id, /^[0-9a-f]{32}$/);
  assert.equal(response.headers.get('location'), `/api/jobs/${job.id}`);
  assert.equal(job.url, `/api/jobs/${job.id}`);
  assert.equal(job.result_url, `/api/meshes/${bunny.id}/spectra/graph`);
  assert.ok(['queued', 'running'].includes(job.state));
  const cancelled = await json(await api(job.url, { method: 'DELETE' }), 200);
  assert.equal(cancelled.id, job.id);
  const final = await waitForJob(api, job.url);
  assert.ok(['cancelled', 'failed', 'done'].includes(final.state), final.state);
});
