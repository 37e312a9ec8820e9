// basis_precision: a float32 spectrum is another spectrum (its own job, cache entry and basis
// file), charged to the cache at about half the float64 one, and its filters and eigenvectors
// are within the rounding docs/eigenbasis.md states of the float64 ones, and its job reserves
// less memory (its partial spectra are float32); an unknown precision is refused with a message
// naming the field.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, client, json, expectError, upload, tempDir } from './harness.mjs';

const post = (body, headers = {}) => ({ method: 'POST', body: JSON.stringify(body), headers });
const accept = { Accept: 'application/json' };

const gauge = async (api, name) => {
  const text = await (await api('/metrics')).text();
  return Number(text.match(new RegExp(`^${name} (\\d+)$`, 'm'))[1]);
};

async function computeSpectrum(api, id, body) {
  const response = await api(`/api/meshes/${id}/spectra`, post(body));
  if (response.status === 200) return json(response, 200);
  const { job } = await json(response, 202);
  for (;;) {
    const state = await json(await api(job.url), 200);
    if (state.state === 'done') return json(await api(state.result_url), 200);
    assert.ok(['queued', 'running'].includes(state.state), `${state.state}: ${state.message}`);
    await new Promise((r) => setTimeout(r, 30));
  }
}

test('a float32 spectrum is cached apart at about half the bytes, its low-pass within 1e-6 of the diagonal', async () => {
  const dataDir = tempDir();
  const server = await startServer({ dataDir });
  const api = client(server);
  try {
    const mesh = await upload(api, 'spot_low_resolution.obj');
    const id = mesh.id;
    const n = mesh.vertices;
    const k = 30;
    // The mesh and its operators cached first, so that each spectrum's charge is its own.
    assert.equal((await api(`/api/meshes/${id}/operators/cotan/laplacian.mtx`)).status, 200);
    const bytes0 = await gauge(api, 'lapmesh_cache_bytes');
    const entries0 = await gauge(api, 'lapmesh_cache_entries');

    const single = await computeSpectrum(api, id, { k, basis_precision: 'float32' });
    assert.equal(single.basis_precision, 'float32');
    assert.equal(single.k, k);
    const bytes1 = await gauge(api, 'lapmesh_cache_bytes');
    assert.equal(await gauge(api, 'lapmesh_cache_entries'), entries0 + 1);

    // The float64 request is not answered by the float32 spectrum: a job of its own.
    const response = await api(`/api/meshes/${id}/spectra`, post({ k }));
    assert.equal(response.status, 202, 'the float32 spectrum does not serve a float64 request');
    await response.body?.cancel();
    const double = await computeSpectrum(api, id, { k });
    assert.equal(double.basis_precision, 'float64');
    const bytes2 = await gauge(api, 'lapmesh_cache_bytes');
    assert.equal(await gauge(api, 'lapmesh_cache_entries'), entries0 + 2);

    // Phi is n x k floats instead of doubles; eigenvalues, mass and coefficients stay doubles.
    const charged32 = bytes1 - bytes0;
    const charged64 = bytes2 - bytes1;
    assert.equal(charged64, 8 * (n * k + n + k + 3 * k));
    assert.equal(charged32, 4 * n * k + 8 * (n + k + 3 * k));
    assert.ok(charged32 / charged64 < 0.55, `${charged32} / ${charged64}`);
    // The eigenvalues are the same doubles: the solve is the same.
    assert.deepEqual(single.eigenvalues, double.eigenvalues);

    // Each read names its precision; both stay served.
    const again = await json(
      await api(`/api/meshes/${id}/spectra/cotan?basis_precision=float32`),
      200,
    );
    assert.equal(again.basis_precision, 'float32');
    assert.equal(
      (await json(await api(`/api/meshes/${id}/spectra/cotan`), 200)).basis_precision,
      'float64',
    );

    // The low-pass through either basis (JSON: the doubles) within 1e-6 of the bounding-box
    // diagonal (docs/eigenbasis.md), and not equal: the float32 basis is what was read.
    const lowpass = async (extra) =>
      (
        await json(
          await api(`/api/meshes/${id}/filter`, post({ type: 'lowpass', k: 20, ...extra }, accept)),
          200,
        )
      ).positions;
    const exact = await lowpass({});
    const rounded = await lowpass({ basis_precision: 'float32' });
    const lo = [Infinity, Infinity, Infinity];
    const hi = [-Infinity, -Infinity, -Infinity];
    for (const p of exact)
      for (let c = 0; c < 3; ++c)
        ((lo[c] = Math.min(lo[c], p[c])), (hi[c] = Math.max(hi[c], p[c])));
    const diagonal = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
    let worst = 0;
    exact.forEach((p, v) => {
      for (let c = 0; c < 3; ++c) worst = Math.max(worst, Math.abs(p[c] - rounded[v][c]));
    });
    assert.ok(worst < 1e-6 * diagonal, `low-pass differs by ${worst / diagonal} of the diagonal`);
    assert.ok(worst > 0, 'the float32 filter read the float32 basis');

    // An eigenvector of the float32 basis: each entry within 2^-24 relative of the float64 one.
    const phi = async (query) =>
      (await json(await api(`/api/meshes/${id}/spectra/cotan/eigenvectors/7${query}`), 200)).values;
    const phi64 = await phi('');
    const phi32 = await phi('?basis_precision=float32');
    phi64.forEach((x, v) => assert.ok(Math.abs(x - phi32[v]) <= 2 ** -24 * Math.abs(x), `${v}`));
    assert.notDeepEqual(phi64, phi32);

    // Stored apart, as a float32 (version 2) basis file of about half the size.
    const spectra = path.join(dataDir, 'spectra');
    const file64 = fs.readFileSync(path.join(spectra, `${id}.cotan.voronoi.basis`));
    const file32 = fs.readFileSync(path.join(spectra, `${id}.float32.cotan.voronoi.basis`));
    assert.equal(file32.readUInt32LE(8), 2);
    assert.equal(file32.readUInt32LE(20), 1);
    assert.equal(file64.length - file32.length, 4 * n * k);
  } finally {
    await server.stop();
  }
});

// spectrum_job_bytes (docs/http-api.md#memory) worked by hand for fandisk (6,475 vertices), k = 100:
// 2 MiB + 8 bytes x n x 478 columns (m = 124, b = 4) = 25.61 MiB, in float32 as in float64: a float32 job's
// partial spectra are made in doubles and cast, beside the float32 copy published before, and its
// measured peaks were those of float64 jobs or higher.
test('a float32 job reserves as much as a float64 one: both are refused where one does not fit', async () => {
  const server = await startServer({ args: ['--job-memory-mb', '25'] });
  const api = client(server);
  try {
    const { id } = await upload(api, 'fandisk.obj');
    for (const basis_precision of ['float64', 'float32']) {
      const error = await expectError(
        await api(`/api/meshes/${id}/spectra`, post({ k: 100, basis_precision })),
        422,
        'invalid_parameter',
      );
      assert.match(
        error.message,
        /^k = 100 on 6475 vertices needs about 26 MB of working memory; a job may have 25 MB/,
        basis_precision,
      );
    }
    const spectrum = await computeSpectrum(api, id, { k: 90, basis_precision: 'float32' });
    assert.equal(spectrum.k, 90);
    assert.equal(spectrum.basis_precision, 'float32');
  } finally {
    await server.stop();
  }
});

test('an unknown basis_precision is refused with a message naming the field', async () => {
  const server = await startServer();
  const api = client(server);
  try {
    const { id } = await upload(api, 'spot_low_resolution.obj');
    const message = async (response) =>
      (await expectError(response, 422, 'invalid_parameter')).message;
    assert.match(
      await message(
        await api(`/api/meshes/${id}/spectra`, post({ k: 10, basis_precision: 'float16' })),
      ),
      /^"basis_precision" must be "float64" or "float32", got 'float16'$/,
    );
    assert.match(
      await message(
        await api(
          `/api/meshes/${id}/filter`,
          post({ type: 'lowpass', k: 5, basis_precision: 'half' }),
        ),
      ),
      /"basis_precision" must be "float64" or "float32", got 'half'/,
    );
    assert.match(
      await message(await api(`/api/meshes/${id}/spectra/cotan?basis_precision=double`)),
      /basis_precision must be "float64" or "float32", got 'double'/,
    );
    // A filter on a float32 basis not computed yet says which one to compute.
    const missing = await expectError(
      await api(
        `/api/meshes/${id}/filter`,
        post({ type: 'lowpass', k: 5, basis_precision: 'float32' }),
      ),
      409,
      'spectrum_required',
    );
    assert.match(missing.message, /cotan\.voronoi spectrum \(basis_precision float32\)/);
  } finally {
    await server.stop();
  }
});
