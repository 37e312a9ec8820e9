// Spectra as background jobs: progress to completion, shared identical requests, the shared
// reference eigenvalues, eigenvectors, spectral filters, cancellation, the queue limit, and
// persistence of computed bases across restarts and kill -9.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { validateGlb } from '../tools/validate_gltf.mjs';
import {
  testDataDir,
  startServer,
  client,
  json,
  expectError,
  upload,
  waitForJob,
  tempDir,
} from './harness.mjs';

const reference = JSON.parse(
  fs.readFileSync(path.join(testDataDir, 'reference', 'reference.json'), 'utf8'),
);
const post = (body) => ({ method: 'POST', body: JSON.stringify(body) });
const leftovers = (dataDir) =>
  fs.readdirSync(path.join(dataDir, 'spectra')).filter((f) => f.endsWith('.tmp'));

// Starts a job and follows it to the end, checking the progress it reports on the way.
async function computeSpectrum(api, id, body) {
  const response = await api(`/api/meshes/${id}/spectra`, post(body));
  if (response.status === 200) return json(response, 200);
  const { job } = await json(response, 202);
  let last = 0;
  for (;;) {
    const state = await json(await api(job.url), 200);
    assert.ok(state.progress >= 0 && state.progress <= 1);
    assert.ok(state.progress >= last - 1e-12, 'progress never goes back');
    last = state.progress;
    if (state.state === 'done') {
      assert.equal(state.progress, 1);
      return json(await api(state.result_url), 200);
    }
    assert.ok(['queued', 'running'].includes(state.state), `${state.state}: ${state.message}`);
    await new Promise((r) => setTimeout(r, 30));
  }
}

const rest = async (api, id) =>
  (await (await api(`/api/meshes/${id}/mesh.obj`)).text())
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(1).map(Number));

test('spectra match the reference; cached k serves smaller requests; filters use them', async () => {
  const server = await startServer();
  const api = client(server);
  try {
    const mesh = await upload(api, 'spot_low_resolution.obj');
    for (const [laplacian, mass, key] of [
      ['cotan', 'voronoi', 'cotan.voronoi'],
      ['cotan', 'barycentric', 'cotan.barycentric'],
      ['graph', 'voronoi', 'graph.identity'],
    ]) {
      const spectrum = await computeSpectrum(api, mesh.id, { laplacian, mass, k: 30 });
      assert.equal(spectrum.k, 30);
      assert.equal(spectrum.laplacian, laplacian);
      assert.equal(spectrum.mass, laplacian === 'graph' ? 'none' : mass);
      assert.ok(spectrum.computed_seconds > 0);
      const expected = reference['spot_low_resolution.obj'][`eigenvalues.${key}`];
      spectrum.eigenvalues.forEach((value, i) =>
        assert.ok(
          Math.abs(value - expected[i]) <= 1e-8 * Math.max(1, expected[29]),
          `${key} λ${i}: ${value} vs ${expected[i]}`,
        ),
      );
    }
    // A smaller k is served by the stored 30; the answer says what is stored.
    const smaller = await json(await api(`/api/meshes/${mesh.id}/spectra`, post({ k: 10 })), 200);
    assert.equal(smaller.k, 30);
    assert.deepEqual(await json(await api(`/api/meshes/${mesh.id}/spectra/cotan`), 200), smaller);

    // Eigenvectors: M-orthonormal, JSON and float32 agree, GLB coloured.
    const massText = await (await api(`/api/meshes/${mesh.id}/operators/cotan/mass.mtx`)).text();
    const masses = massText
      .trim()
      .split('\n')
      .slice(2)
      .map((l) => Number(l.split(' ')[2]));
    const phi = (await json(await api(`/api/meshes/${mesh.id}/spectra/cotan/eigenvectors/3`), 200))
      .values;
    assert.equal(phi.length, mesh.vertices);
    assert.ok(Math.abs(phi.reduce((s, v, i) => s + masses[i] * v * v, 0) - 1) < 1e-9);
    const raw = new Float32Array(
      await (
        await api(`/api/meshes/${mesh.id}/spectra/cotan/eigenvectors/3`, {
          headers: { Accept: 'application/octet-stream' },
        })
      ).arrayBuffer(),
    );
    assert.equal(raw.length, phi.length);
    raw.forEach((v, i) => assert.ok(Math.abs(v - phi[i]) <= 1e-6 * Math.abs(phi[i]) + 1e-30));
    const coloured = Buffer.from(
      await (await api(`/api/meshes/${mesh.id}/spectra/cotan/eigenvectors/3.glb`)).arrayBuffer(),
    );
    const report = await validateGlb(coloured);
    assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages));
    assert.match(coloured.toString('latin1', 20, 20 + coloured.readUInt32LE(12)), /"COLOR_0"/);
    await expectError(
      await api(`/api/meshes/${mesh.id}/spectra/cotan/eigenvectors/30`),
      404,
      'not_found',
    );

    // Spectral filters.
    const filter = async (body) =>
      (
        await json(
          await api(`/api/meshes/${mesh.id}/filter`, {
            ...post(body),
            headers: { Accept: 'application/json' },
          }),
          200,
        )
      ).positions;
    const original = await rest(api, mesh.id);
    const distance = (a, b) =>
      Math.max(...a.map((p, i) => Math.hypot(...p.map((x, c) => x - b[i][c]))));
    assert.ok(distance(await filter({ type: 'transfer', gains: [1, 1, 1] }), original) < 1e-12);
    assert.ok(distance(await filter({ type: 'heat', t: 0 }), original) < 1e-12);
    const low = await filter({ type: 'lowpass', k: 10 });
    const lower = await filter({ type: 'lowpass', k: 3 });
    assert.ok(
      distance(low, original) > 1e-3 && distance(lower, original) > distance(low, original),
    );
    const banded = await filter({ type: 'bandreject', frequencies: [3, 4] });
    assert.ok(distance(banded, original) > 0);
    assert.deepEqual(await filter({ type: 'transfer', gains: [1, 1, 1, 0, 0] }), banded);
    for (const query of ['', '?draco=1']) {
      const glb = await api(
        `/api/meshes/${mesh.id}/filter${query}`,
        post({ type: 'lowpass', k: 10 }),
      );
      assert.equal(glb.status, 200);
      const bytes = Buffer.from(await glb.arrayBuffer());
      assert.equal((await validateGlb(bytes)).issues.numErrors, 0);
    }
    // Every spectral filter that reads past the 30 pairs computed is told to compute more (409),
    // whichever field asks for them.
    for (const [body, needed] of [
      [{ type: 'lowpass', k: 31 }, 31],
      [{ type: 'transfer', gains: Array(31).fill(1) }, 31],
      [{ type: 'bandreject', frequencies: [2, 30] }, 31],
    ]) {
      const error = await expectError(
        await api(`/api/meshes/${mesh.id}/filter`, post(body)),
        409,
        'spectrum_required',
      );
      assert.match(
        error.message,
        new RegExp(`needs ${needed} eigenpairs but 30 are computed: POST /api/meshes/${mesh.id}/`),
      );
    }
    await expectError(
      await api(`/api/meshes/${mesh.id}/filter`, post({ type: 'lowpass', k: 0 })),
      422,
    );
    await expectError(
      await api(`/api/meshes/${mesh.id}/filter`, post({ type: 'heat', t: -1 })),
      422,
    );
    await expectError(await api(`/api/meshes/${mesh.id}/filter`, post({ type: 'heat' })), 422);
  } finally {
    await server.stop();
  }
});

test('identical concurrent requests share one job; cancel; queue limit is 503', async () => {
  const server = await startServer({ args: ['--workers', '1', '--max-queued-jobs', '1'] });
  const api = client(server);
  try {
    const big = await upload(api, 'nefertiti.obj');
    const small = await upload(api, 'hand_lowres.obj');
    // A misspelt field is refused, not ignored (it would start a job with the defaults).
    const misspelt = await expectError(
      await api(`/api/meshes/${big.id}/spectra`, post({ k: 20, laplacain: 'graph' })),
      422,
      'invalid_parameter',
    );
    assert.match(misspelt.message, /unknown field "laplacain"/);
    const [a, b] = await Promise.all(
      [0, 1].map(() => api(`/api/meshes/${big.id}/spectra`, post({ k: 200 }))),
    );
    const jobA = (await json(a, 202)).job;
    const jobB = (await json(b, 202)).job;
    assert.equal(jobA.id, jobB.id);
    // Wait until the worker runs it, so the next job waits in the queue.
    while ((await json(await api(jobA.url), 200)).state === 'queued')
      await new Promise((r) => setTimeout(r, 20));
    const queued = (await json(await api(`/api/meshes/${small.id}/spectra`, post({ k: 20 })), 202))
      .job;
    assert.equal(queued.state, 'queued');
    await expectError(
      await api(`/api/meshes/${small.id}/spectra`, post({ k: 21 })),
      503,
      'overloaded',
    );
    // Filters on another mesh are answered while the eigensolve runs.
    const started = Date.now();
    const smooth = await api(`/api/meshes/${small.id}/filter`, {
      ...post({ type: 'taubin' }),
      headers: { Accept: 'application/json' },
    });
    assert.equal(smooth.status, 200);
    assert.ok(Date.now() - started < 5000);
    // Cancel the queued job at once, the running one at its next check.
    assert.equal((await json(await api(queued.url, { method: 'DELETE' }), 200)).state, 'cancelled');
    await json(await api(jobA.url, { method: 'DELETE' }), 200);
    const final = await waitForJob(api, jobA.url);
    assert.equal(final.state, 'cancelled');
    await expectError(await api(`/api/meshes/${big.id}/spectra/cotan`), 404, 'not_computed');
    // The queue works again afterwards.
    const after = await computeSpectrum(api, small.id, { k: 20 });
    assert.equal(after.k, 20);
    const metrics = await (await api('/metrics')).text();
    assert.match(metrics, /^lapmesh_jobs\{state="cancelled"\} 2$/m);
    assert.match(metrics, /^lapmesh_jobs\{state="done"\} 1$/m);
  } finally {
    await server.stop();
  }
});

test('computed spectra persist across a restart; kill -9 during a job leaves the store consistent', async () => {
  const dataDir = tempDir();
  let server = await startServer({ dataDir });
  let api = client(server);
  const mesh = await upload(api, 'fandisk.obj');
  const spectrum = await computeSpectrum(api, mesh.id, { laplacian: 'graph', k: 20 });
  const big = await upload(api, 'nefertiti.obj');
  const { job } = await json(await api(`/api/meshes/${big.id}/spectra`, post({ k: 200 })), 202);
  while ((await json(await api(job.url), 200)).state === 'queued')
    await new Promise((r) => setTimeout(r, 20));
  await new Promise((r) => setTimeout(r, 300));
  await server.kill9();

  server = await startServer({ dataDir });
  api = client(server);
  try {
    // Reloaded, not recomputed: a 200 with the same numbers straight away.
    assert.deepEqual(
      await json(
        await api(`/api/meshes/${mesh.id}/spectra`, post({ laplacian: 'graph', k: 20 })),
        200,
      ),
      spectrum,
    );
    assert.deepEqual(await json(await api(`/api/meshes/${mesh.id}/spectra/graph`), 200), spectrum);
    await expectError(await api(`/api/meshes/${big.id}/spectra/cotan`), 404, 'not_computed');
    assert.deepEqual(leftovers(dataDir), []);
    assert.equal((await json(await api('/api/meshes'), 200)).meshes.length, 2);
    // Deleting a mesh removes its stored spectra.
    assert.equal((await api(`/api/meshes/${mesh.id}`, { method: 'DELETE' })).status, 204);
    assert.ok(!fs.readdirSync(path.join(dataDir, 'spectra')).some((f) => f.startsWith(mesh.id)));
  } finally {
    await server.stop();
    fs.rmSync(dataDir, { recursive: true });
  }
});

test('laplacian "robust": the spectrum and operators match geometry-central; either mass names one spectrum', async () => {
  const robust = JSON.parse(
    fs.readFileSync(path.join(testDataDir, 'reference', 'robust', 'robust.json'), 'utf8'),
  );
  const server = await startServer();
  const api = client(server);
  try {
    const mesh = await upload(
      api,
      'fins.obj',
      fs.readFileSync(path.join(testDataDir, 'reference', 'robust', 'fins.obj')),
    );
    assert.equal(mesh.non_manifold_edges, 1);
    assert.ok(mesh.negative_cotan_weights >= 0);
    const spectrum = await computeSpectrum(api, mesh.id, {
      laplacian: 'robust',
      mass: 'voronoi',
      k: 6,
    });
    assert.equal(spectrum.laplacian, 'robust');
    assert.equal(spectrum.mass, 'barycentric', 'robust has one mass, named barycentric');
    const expected = robust.fins.eigenvalues;
    spectrum.eigenvalues.forEach((value, i) =>
      assert.ok(
        Math.abs(value - expected[i]) <= 1e-6 * Math.max(Math.abs(expected[i]), expected[1]),
        `λ${i}: ${value} vs ${expected[i]}`,
      ),
    );
    // Both mass names find it; the cotan spectrum is another one.
    for (const query of ['', '?mass=voronoi', '?mass=barycentric'])
      assert.deepEqual(
        (await json(await api(`/api/meshes/${mesh.id}/spectra/robust${query}`), 200)).eigenvalues,
        spectrum.eigenvalues,
      );
    await expectError(await api(`/api/meshes/${mesh.id}/spectra/cotan`), 404, 'not_computed');
    // The operators are the reference's (L entries within 1e-6 of max(1, |entry|), M to 1e-12).
    const entries = (text) =>
      new Map(
        text
          .trim()
          .split('\n')
          .filter((l) => !l.startsWith('%'))
          .slice(1)
          .map((l) => l.split(' '))
          .map(([i, j, v]) => [`${i},${j}`, Number(v)]),
      );
    for (const [file, tolerance] of [
      ['laplacian', 1e-6],
      ['mass', 1e-12],
    ]) {
      const ours = entries(
        await (await api(`/api/meshes/${mesh.id}/operators/robust/${file}.mtx`)).text(),
      );
      const theirs = entries(
        fs.readFileSync(
          path.join(testDataDir, 'reference', 'robust', `fins.robust.${file}.mtx`),
          'utf8',
        ),
      );
      for (const key of new Set([...ours.keys(), ...theirs.keys()])) {
        const [a, b] = [ours.get(key) ?? 0, theirs.get(key) ?? 0];
        assert.ok(
          Math.abs(a - b) <= tolerance * Math.max(1, Math.abs(b)),
          `${file} ${key}: ${a} vs ${b}`,
        );
      }
    }
    // A spectral filter on the robust spectrum.
    const response = await api(`/api/meshes/${mesh.id}/filter`, {
      ...post({ type: 'lowpass', k: 3, laplacian: 'robust' }),
      headers: { Accept: 'application/json' },
    });
    assert.equal((await json(response, 200)).positions.length, mesh.vertices);
  } finally {
    await server.stop();
  }
});
