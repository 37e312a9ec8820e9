// Filters and edits that start from given positions ("positions", JSON or a form's float32 part),
// so that operations build on each other: each answer checked against an independent computation
// (the projection onto the API's eigenvectors in the API's mass, the CLI on a mesh file with those
// positions).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import {
  startServer,
  client,
  json,
  expectError,
  upload,
  waitForJob,
  binary,
  tempDir,
} from './harness.mjs';

let server, api, mesh, rest, faces, base, dir;
const K = 12;
before(async () => {
  server = await startServer();
  api = client(server);
  mesh = await upload(api, 'spot_low_resolution.obj');
  const obj = (await (await api(`/api/meshes/${mesh.id}/mesh.obj`)).text()).split('\n');
  rest = obj.filter((l) => l.startsWith('v ')).map((l) => l.split(' ').slice(1, 4).map(Number));
  faces = obj.filter((l) => l.startsWith('f ')).map((l) => l.slice(2));
  // A shape other than the stored one: a smooth bulge along y (what an edit could have made).
  base = rest.map(([x, y, z]) => [x * (1 + 0.3 * Math.sin(3 * y)), y + 0.05 * Math.cos(5 * x), z]);
  const started = await api(`/api/meshes/${mesh.id}/spectra`, {
    method: 'POST',
    body: JSON.stringify({ laplacian: 'cotan', k: K }),
  });
  if (started.status === 202) await waitForJob(api, (await started.json()).job.url);
  dir = tempDir();
});
after(async () => {
  await server.stop();
  fs.rmSync(dir, { recursive: true, force: true });
});

const flat = (rows) => rows.flat();
const post = (route, body, extra = {}) =>
  api(`/api/meshes/${mesh.id}/${route}`, {
    method: 'POST',
    body: JSON.stringify(body),
    headers: { Accept: 'application/json' },
    ...extra,
  });
// A multipart form: the JSON fields as "request", the positions as float32 "positions".
const form = (route, body, positions, parts = {}) => {
  const data = new FormData();
  data.append('request', new Blob([JSON.stringify(body)], { type: 'application/json' }));
  if (positions) data.append('positions', new Blob([new Float32Array(flat(positions))]));
  for (const [name, value] of Object.entries(parts)) data.append(name, new Blob([value]));
  return api(`/api/meshes/${mesh.id}/${route}`, {
    method: 'POST',
    body: data,
    headers: { Accept: 'application/json' },
  });
};
const worst = (a, b) =>
  Math.max(...a.map((p, i) => Math.max(...p.map((x, c) => Math.abs(x - b[i][c])))));

// The eigenvectors (n x k) and the lumped mass (its diagonal), as the API gives them.
async function basisAndMass() {
  const phi = [];
  for (let i = 0; i < K; ++i)
    phi.push(
      (await json(await api(`/api/meshes/${mesh.id}/spectra/cotan/eigenvectors/${i}`), 200)).values,
    );
  const mtx = (await (await api(`/api/meshes/${mesh.id}/operators/cotan/mass.mtx`)).text())
    .split('\n')
    .filter((l) => l && !l.startsWith('%'));
  const mass = new Array(rest.length).fill(0);
  for (const line of mtx.slice(1)) {
    const [i, j, v] = line.split(/\s+/).map(Number);
    if (i === j) mass[i - 1] = v;
  }
  return { phi, mass };
}

// X with the coefficients c_i = φ_iᵀ M X of the frequencies `gain(i)` scales: X + Σ (g_i − 1) φ_i c_i.
function spectral(phi, mass, X, gain) {
  const out = X.map((p) => [...p]);
  phi.forEach((f, i) => {
    const g = gain(i) - 1;
    if (!g) return;
    const c = [0, 1, 2].map((d) => X.reduce((s, p, v) => s + f[v] * mass[v] * p[d], 0));
    out.forEach((p, v) => [0, 1, 2].forEach((d) => (p[d] += g * f[v] * c[d])));
  });
  return out;
}

const writeObj = (file, positions) =>
  fs.writeFileSync(
    file,
    positions.map((p) => `v ${p.join(' ')}`).join('\n') +
      '\n' +
      faces.map((f) => `f ${f}`).join('\n') +
      '\n',
  );
const readObj = (file) =>
  fs
    .readFileSync(file, 'utf8')
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(1, 4).map(Number));

test('a spectral filter of given positions is their projection onto the mesh basis', async () => {
  const { phi, mass } = await basisAndMass();
  const lowpass = (
    await json(await post('filter', { type: 'lowpass', k: 6, positions: flat(base) }), 200)
  ).positions;
  // The low-pass keeps only the first 6 frequencies: Φ_6 Φ_6ᵀ M base (not X + ..., which keeps
  // what lies beyond the basis).
  const kept = base.map(() => [0, 0, 0]);
  phi.slice(0, 6).forEach((f) => {
    const c = [0, 1, 2].map((d) => base.reduce((s, p, v) => s + f[v] * mass[v] * p[d], 0));
    kept.forEach((p, v) => [0, 1, 2].forEach((d) => (p[d] += f[v] * c[d])));
  });
  assert.ok(worst(lowpass, kept) < 1e-9, `low-pass of base: ${worst(lowpass, kept)}`);
  // Not the stored mesh's low-pass: the start positions were used.
  const stored = (await json(await post('filter', { type: 'lowpass', k: 6 }), 200)).positions;
  assert.ok(worst(stored, kept) > 1e-3);

  const reject = (
    await json(
      await post('filter', { type: 'bandreject', frequencies: [2, 5], positions: flat(base) }),
      200,
    )
  ).positions;
  const expected = spectral(phi, mass, base, (i) => (i === 2 || i === 5 ? 0 : 1));
  assert.ok(worst(reject, expected) < 1e-9, `band-reject of base: ${worst(reject, expected)}`);

  // The same as float32 in a form: the projection of the float32 values.
  const base32 = base.map((p) => p.map(Math.fround));
  const viaForm = (
    await json(await form('filter', { type: 'bandreject', frequencies: [2, 5] }, base), 200)
  ).positions;
  const expected32 = spectral(phi, mass, base32, (i) => (i === 2 || i === 5 ? 0 : 1));
  assert.ok(worst(viaForm, expected32) < 1e-9, `float32 form: ${worst(viaForm, expected32)}`);
});

test('smoothing and edits of given positions are the CLI on a mesh with those positions', async () => {
  const file = path.join(dir, 'base.obj');
  const out = path.join(dir, 'out.obj');
  writeObj(file, base);
  const smooth = (
    await json(
      await post('filter', {
        type: 'taubin',
        iterations: 4,
        weights: 'cotan',
        positions: flat(base),
      }),
      200,
    )
  ).positions;
  execFileSync(binary, [
    'filter',
    file,
    '--type',
    'taubin',
    '--iterations',
    '4',
    '--weights',
    'cotan',
    '--out',
    out,
  ]);
  assert.ok(worst(smooth, readObj(out)) < 1e-12, `taubin: ${worst(smooth, readObj(out))}`);

  // A Laplacian edit whose rest shape is base: ROI, anchors and handle as ids.
  const roi = Array.from({ length: 60 }, (_, i) => 100 + i);
  const target = base[130].map((x, c) => x + (c === 1 ? 0.05 : 0));
  const body = {
    method: 'laplacian',
    roi,
    anchors: [100, 101],
    handles: [{ vertex: 130, position: target }],
  };
  const first = await post('edit', { ...body, positions: flat(base) });
  assert.equal(first.headers.get('x-factorization'), 'computed');
  const edited = (await json(first, 200)).positions;
  execFileSync(binary, [
    'edit',
    file,
    '--method',
    'laplacian',
    '--roi',
    roi.join(','),
    '--anchors',
    '100,101',
    '--handle',
    `130:${target.join(',')}`,
    '--out',
    out,
  ]);
  assert.ok(worst(edited, readObj(out)) < 1e-9, `edit of base: ${worst(edited, readObj(out))}`);
  // Outside the ROI the answer is base, not the stored mesh.
  assert.deepEqual(edited[0], base[0]);
  // The same edit of the stored mesh is another session, and another answer.
  const plain = await post('edit', body);
  assert.equal(plain.headers.get('x-factorization'), 'computed');
  assert.deepEqual((await json(plain, 200)).positions[0], rest[0]);
  // The same base again (now as float32) is a third rest shape; as float32 twice, reused.
  assert.equal((await form('edit', body, base)).headers.get('x-factorization'), 'computed');
  const again = await form('edit', body, base);
  assert.equal(again.headers.get('x-factorization'), 'reused');
  await json(again, 200);
});

test('start positions that do not fit the mesh are a 4xx naming them', async () => {
  const n = rest.length;
  const cases = [
    [
      { positions: flat(base).slice(3) },
      new RegExp(
        `"positions" must hold 3 numbers .* ${n} vertices, ${3 * n} in all; got ${3 * n - 3}`,
      ),
    ],
    [
      { positions: [...flat(base), 1, 2, 3] },
      new RegExp(`"positions" has ${3 * n + 3} items, more than the ${3 * n}`),
    ],
    [
      { positions: [1e300, ...flat(base).slice(1)] },
      /"positions": coordinate 0 of vertex 0 is 1e\+300/,
    ],
    [
      { positions: flat(base).map((x, i) => (i === 7 ? 'x' : x)) },
      /"positions" must be an array of finite numbers/,
    ],
    [{ positions: 'here' }, /"positions" must be an array of numbers/],
  ];
  for (const [extra, message] of cases) {
    const error = await expectError(
      await post('filter', { type: 'lowpass', k: 3, ...extra }),
      422,
      'invalid_parameter',
    );
    assert.match(error.message, message);
    const edit = await expectError(
      await post('edit', { method: 'stretch', ...extra }),
      422,
      'invalid_parameter',
    );
    assert.match(edit.message, message);
  }
  // float32 forms: a NaN, a short part, bytes that are not float32, positions given twice, parts
  // that do not belong.
  const nan = base.map((p) => [...p]);
  nan[5][2] = NaN;
  assert.match(
    (
      await expectError(
        await form('filter', { type: 'heat', t: 0.1 }, nan),
        422,
        'invalid_parameter',
      )
    ).message,
    /the form's "positions" part: coordinate 2 of vertex 5 is nan/i,
  );
  assert.match(
    (await expectError(await form('filter', { type: 'heat', t: 0.1 }, base.slice(1)), 422)).message,
    /the form's "positions" part must hold 3 numbers/,
  );
  const data = new FormData();
  data.append('request', new Blob(['{"type": "heat", "t": 0.1}']));
  data.append('positions', new Blob([new Uint8Array(12 * n + 2)]));
  assert.match(
    (
      await expectError(
        await api(`/api/meshes/${mesh.id}/filter`, { method: 'POST', body: data }),
        422,
      )
    ).message,
    /must be float32 values \(4 bytes each\), got \d+ bytes/,
  );
  assert.match(
    (
      await expectError(
        await form('filter', { type: 'heat', t: 0.1, positions: flat(base) }, base),
        422,
      )
    ).message,
    /given twice/,
  );
  assert.match(
    (await expectError(await form('filter', { type: 'heat', t: 0.1 }, base, { weld: 'off' }), 400))
      .message,
    /a part "weld": it takes one "request"/,
  );
  const noRequest = new FormData();
  noRequest.append('positions', new Blob([new Float32Array(flat(base))]));
  assert.match(
    (
      await expectError(
        await api(`/api/meshes/${mesh.id}/edit`, { method: 'POST', body: noRequest }),
        400,
      )
    ).message,
    /no "request" part/,
  );
});
