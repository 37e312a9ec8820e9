// GLB answers pass glTF-Validator; Draco answers decode back (lapmesh convert) to the same
// positions within the quantisation error.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { validateGlb } from '../tools/validate_gltf.mjs';
import { binary, startServer, client, json, upload, tempDir } from './harness.mjs';

let server;
let api;
let mesh;
const scratch = tempDir();
before(async () => {
  server = await startServer();
  api = client(server);
  mesh = await upload(api, 'spot_low_resolution.obj');
});
after(async () => {
  await server.stop();
  fs.rmSync(scratch, { recursive: true });
});

function gltfJson(bytes) {
  assert.equal(bytes.readUInt32LE(0), 0x46546c67, 'GLB magic');
  const length = bytes.readUInt32LE(12);
  assert.equal(bytes.readUInt32LE(16), 0x4e4f534a, 'first chunk is JSON');
  return JSON.parse(bytes.subarray(20, 20 + length).toString('utf8'));
}

async function fetchGlb(url, init) {
  const response = await api(url, init);
  assert.equal(response.status, 200, await response.clone().text());
  assert.equal(response.headers.get('content-type'), 'model/gltf-binary');
  return Buffer.from(await response.arrayBuffer());
}

export async function expectValid(bytes, { colours = false } = {}) {
  const report = await validateGlb(bytes);
  assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages));
  const gltf = gltfJson(bytes);
  const primitive = gltf.meshes[0].primitives[0];
  assert.ok('POSITION' in primitive.attributes);
  assert.ok('NORMAL' in primitive.attributes);
  assert.equal('COLOR_0' in primitive.attributes, colours);
  assert.ok(primitive.indices !== undefined);
  return gltf;
}

// Positions of a GLB, read back through the C++ reader (which decodes Draco).
function decodedPositions(bytes, name) {
  const glb = path.join(scratch, `${name}.glb`);
  const obj = path.join(scratch, `${name}.obj`);
  fs.writeFileSync(glb, bytes);
  execFileSync(binary, ['convert', glb, obj]);
  return fs
    .readFileSync(obj, 'utf8')
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(1, 4).map(Number));
}

function maxDifference(a, b) {
  assert.equal(a.length, b.length);
  let worst = 0;
  a.forEach((p, i) =>
    p.forEach((x, c) => {
      worst = Math.max(worst, Math.abs(x - b[i][c]));
    }),
  );
  return worst;
}

// Draco quantises each coordinate to `bits` over the largest bounding-box extent.
const quantum = (positions, bits) => {
  const extent = Math.max(
    ...[0, 1, 2].map((c) => {
      const values = positions.map((p) => p[c]);
      return Math.max(...values) - Math.min(...values);
    }),
  );
  return extent / ((1 << bits) - 1);
};

test('mesh.glb passes glTF-Validator and carries the cleaned positions', async () => {
  const bytes = await fetchGlb(`/api/meshes/${mesh.id}/mesh.glb`);
  const gltf = await expectValid(bytes);
  const position = gltf.accessors[gltf.meshes[0].primitives[0].attributes.POSITION];
  assert.equal(position.count, mesh.vertices);
  const obj = await (await api(`/api/meshes/${mesh.id}/mesh.obj`)).text();
  const exact = obj
    .split('\n')
    .filter((l) => l.startsWith('v '))
    .map((l) => l.split(' ').slice(1).map(Number));
  // GLB stores float32.
  assert.ok(maxDifference(decodedPositions(bytes, 'plain'), exact) < 1e-6);
});

test('Draco answers decode to the positions within the quantisation error', async () => {
  const exact = decodedPositions(await fetchGlb(`/api/meshes/${mesh.id}/mesh.glb`), 'reference');
  for (const bits of [14, 11, 20]) {
    const query = bits === 14 ? 'draco=1' : `draco=1&qp=${bits}`;
    const bytes = await fetchGlb(`/api/meshes/${mesh.id}/mesh.glb?${query}`);
    const gltf = gltfJson(bytes);
    assert.ok(gltf.extensionsUsed.includes('KHR_draco_mesh_compression'));
    const report = await validateGlb(bytes);
    assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages));
    const error = maxDifference(decodedPositions(bytes, `draco${bits}`), exact);
    const q = quantum(exact, bits);
    assert.ok(error <= q * 1.01 + 1e-7, `qp=${bits}: error ${error} > quantum ${q}`);
    if (bits === 14) assert.ok(error > 0, 'Draco answers are quantised');
  }
});

test('filter answers as GLB and Draco GLB', async () => {
  const body = JSON.stringify({ type: 'taubin', iterations: 4 });
  const expected = (
    await json(
      await api(`/api/meshes/${mesh.id}/filter`, {
        method: 'POST',
        body,
        headers: { Accept: 'application/json' },
      }),
      200,
    )
  ).positions;
  const plain = await fetchGlb(`/api/meshes/${mesh.id}/filter`, { method: 'POST', body });
  await expectValid(plain);
  assert.ok(maxDifference(decodedPositions(plain, 'filter'), expected) < 1e-6);
  const draco = await fetchGlb(`/api/meshes/${mesh.id}/filter?draco=1`, {
    method: 'POST',
    body,
    headers: { Accept: 'model/gltf-binary' },
  });
  assert.ok(
    maxDifference(decodedPositions(draco, 'filter-draco'), expected) <=
      quantum(expected, 14) * 1.01 + 1e-7,
  );
  assert.ok(draco.length < plain.length);
});

// The float values of a (tightly packed, float) accessor of a GLB.
function accessorFloats(bytes, gltf, index) {
  const accessor = gltf.accessors[index];
  const view = gltf.bufferViews[accessor.bufferView];
  const bin = 20 + bytes.readUInt32LE(12) + 8;
  const width = { SCALAR: 1, VEC2: 2, VEC3: 3 }[accessor.type];
  const start = bin + (view.byteOffset ?? 0) + (accessor.byteOffset ?? 0);
  return Array.from({ length: accessor.count * width }, (_, i) => bytes.readFloatLE(start + 4 * i));
}

// _WELDED_ID's ids: VEC2 of UNSIGNED_SHORT, each id's low 16 bits then its high 16 bits.
function weldedIdsOf(bytes, gltf, index) {
  const accessor = gltf.accessors[index];
  assert.deepEqual([accessor.componentType, accessor.type], [5123, 'VEC2']);
  const view = gltf.bufferViews[accessor.bufferView];
  const start =
    20 + bytes.readUInt32LE(12) + 8 + (view.byteOffset ?? 0) + (accessor.byteOffset ?? 0);
  return Array.from(
    { length: accessor.count },
    (_, v) => bytes.readUInt16LE(start + 4 * v) + 65536 * bytes.readUInt16LE(start + 4 * v + 2),
  );
}

test('a textured GLB keeps its layout, UVs, material and image: mesh.glb and filter answers', async () => {
  const input = fs.readFileSync(
    new URL('../data/textured/icosphere_textured.glb', import.meta.url),
  );
  const textured = await upload(api, 'icosphere_textured.glb', input);
  assert.equal(textured.vertices, 42); // welded: 240 split corners
  const source = gltfJson(input);
  const sourceUv = accessorFloats(
    input,
    source,
    source.meshes[0].primitives[0].attributes.TEXCOORD_0,
  );
  const body = JSON.stringify({ type: 'taubin', iterations: 4 });
  const expected = (
    await json(
      await api(`/api/meshes/${textured.id}/filter`, {
        method: 'POST',
        body,
        headers: { Accept: 'application/json' },
      }),
      200,
    )
  ).positions;
  for (const [url, init] of [
    [`/api/meshes/${textured.id}/mesh.glb`, undefined],
    [`/api/meshes/${textured.id}/filter`, { method: 'POST', body }],
  ]) {
    const bytes = await fetchGlb(url, init);
    const report = await validateGlb(bytes);
    assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages));
    assert.equal(report.issues.numWarnings, 0, JSON.stringify(report.issues.messages));
    const gltf = gltfJson(bytes);
    const primitive = gltf.meshes[0].primitives[0];
    assert.equal(primitive.material, 0);
    assert.equal(gltf.materials[0].pbrMetallicRoughness.baseColorTexture.index, 0);
    assert.equal(gltf.images[0].mimeType, 'image/png');
    const image = gltf.bufferViews[gltf.images[0].bufferView];
    const sourceImage = source.bufferViews[source.images[0].bufferView];
    const bin = (b) => 20 + b.readUInt32LE(12) + 8;
    const viewBytes = (b, view) =>
      b.subarray(
        bin(b) + (view.byteOffset ?? 0),
        bin(b) + (view.byteOffset ?? 0) + view.byteLength,
      );
    assert.ok(viewBytes(input, sourceImage).length > 0);
    assert.deepEqual(viewBytes(bytes, image), viewBytes(input, sourceImage));
    assert.deepEqual(accessorFloats(bytes, gltf, primitive.attributes.TEXCOORD_0), sourceUv);
    // Every split copy of a welded vertex has that vertex's position (the filter's, at float32).
    const positions = accessorFloats(bytes, gltf, primitive.attributes.POSITION);
    const welded = weldedIdsOf(bytes, gltf, primitive.attributes._WELDED_ID);
    assert.equal(welded.length, 240);
    assert.equal(new Set(welded).size, 42);
    if (url.endsWith('filter'))
      welded.forEach((id, v) =>
        [0, 1, 2].forEach((c) =>
          assert.ok(Math.abs(positions[3 * v + c] - expected[id][c]) < 1e-6, `vertex ${v}`),
        ),
      );
  }

  // Draco: the same layout compressed, _WELDED_ID beside it uncompressed. Decoded by the C++
  // reader and written as OBJ (lapmesh convert), vt per layout vertex in order with v flipped,
  // each UV lies within half of Draco's 12-bit step over the UVs' extent.
  const drc = await fetchGlb(`/api/meshes/${textured.id}/mesh.glb?draco=1`);
  const report = await validateGlb(drc);
  assert.equal(report.issues.numErrors, 0, JSON.stringify(report.issues.messages));
  assert.equal(report.issues.numWarnings, 0, JSON.stringify(report.issues.messages));
  const gltf = gltfJson(drc);
  const primitive = gltf.meshes[0].primitives[0];
  assert.equal(primitive.material, 0);
  assert.ok('TEXCOORD_0' in primitive.extensions.KHR_draco_mesh_compression.attributes);
  assert.equal(weldedIdsOf(drc, gltf, primitive.attributes._WELDED_ID).length, 240);
  const glb = path.join(scratch, 'textured-draco.glb');
  const obj = path.join(scratch, 'textured-draco.obj');
  fs.writeFileSync(glb, drc);
  execFileSync(binary, ['convert', glb, obj]);
  const vt = fs
    .readFileSync(obj, 'utf8')
    .split('\n')
    .filter((l) => l.startsWith('vt '))
    .map((l) => l.split(' ').slice(1).map(Number));
  assert.equal(vt.length, 240);
  const extent = Math.max(
    ...[0, 1].map((k) => {
      const values = sourceUv.filter((_, i) => i % 2 === k);
      return Math.max(...values) - Math.min(...values);
    }),
  );
  const bound = (0.5 * extent) / 4095 + 1e-6;
  vt.forEach(([u, v], i) => {
    assert.ok(Math.abs(u - sourceUv[2 * i]) <= bound, `u of vertex ${i}`);
    assert.ok(Math.abs(1 - v - sourceUv[2 * i + 1]) <= bound, `v of vertex ${i}`);
  });
});

test('an OBJ with vt keeps its vt indices in mesh.obj; a textured GLB with a dangling texture is a 400', async () => {
  const obj =
    'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 0 0\nv 1 1 0\nv 0 1 0\n' +
    'vt 0 0\nvt 1 0\nvt 1 1\nvt 0.5 0.5\nvt 0.25 0.75\nvt 0 1\n' +
    'f 1/1 2/2 3/3\nf 4/4 5/5 6/6\n';
  const square = await upload(api, 'square.obj', obj);
  assert.equal(square.vertices, 4);
  const back = await (await api(`/api/meshes/${square.id}/mesh.obj`)).text();
  assert.match(back, /vt 0\.25 0\.75\n/);
  assert.match(back, /f 1\/1 2\/2 3\/3\nf 1\/4 3\/5 4\/6\n/);

  const input = fs.readFileSync(
    new URL('../data/textured/icosphere_textured.glb', import.meta.url),
  );
  const length = input.readUInt32LE(12);
  const text = input.subarray(20, 20 + length).toString('utf8');
  const hostile = Buffer.from(input);
  // Same length: the texture's image index 0 becomes 9.
  hostile.write(text.replace('"textures":[{"source":0', '"textures":[{"source":9'), 20, 'utf8');
  const answer = await api('/api/meshes?name=hostile.glb', { method: 'POST', body: hostile });
  assert.equal(answer.status, 400);
  assert.match((await answer.json()).error.message, /image 9 out of range/);
});
