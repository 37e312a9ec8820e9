// The surface's normals and bounds, kept up to date as positions change: area-weighted vertex
// normals (whole mesh, or only around the vertices a drag moved), the bounding sphere, and the
// vertex-face incidence they use. Methods of Viewer (viewer.js mixes them in).
import * as THREE from 'three';

// Adds each face's cross product (b − a) × (c − a) of its corners (its normal times twice its
// area) to the sums of its three corners: every face of `index`, or the faces listed (ascending).
// A vertex whose faces are all added gets the same sum, bit for bit, either way.
function sumFaceNormals(p, index, sum, faces = null) {
  const count = faces ? faces.length : index.length / 3;
  for (let j = 0; j < count; ++j) {
    const f = 3 * (faces ? faces[j] : j);
    const a = 3 * index[f],
      b = 3 * index[f + 1],
      c = 3 * index[f + 2];
    const ux = p[b] - p[a],
      uy = p[b + 1] - p[a + 1],
      uz = p[b + 2] - p[a + 2];
    const wx = p[c] - p[a],
      wy = p[c + 1] - p[a + 1],
      wz = p[c + 2] - p[a + 2];
    const x = uy * wz - uz * wy,
      y = uz * wx - ux * wz,
      z = ux * wy - uy * wx;
    sum[a] += x;
    sum[a + 1] += y;
    sum[a + 2] += z;
    sum[b] += x;
    sum[b + 1] += y;
    sum[b + 2] += z;
    sum[c] += x;
    sum[c + 1] += y;
    sum[c + 2] += z;
  }
}

// The view's normals attribute of `n` vertices: float32 rows of three, or on a mesh of
// `compactFrom` vertices or more (services.js's `answers`, as the compact answers) four
// normalised int8 per vertex (the fourth unused: a row of four keeps each vertex's bytes aligned
// for the GPU), a third of the positions' and normals' bytes that every whole-mesh step uploads.
export function normalAttribute(n, compact) {
  return compact
    ? new THREE.BufferAttribute(new Int8Array(4 * n), 4, true)
    : new THREE.BufferAttribute(new Float32Array(3 * n), 3);
}

// Vertex v of `normals` (float32 rows of three) as the unit vector of row v of `sum` (zero stays
// zero).
function normalise(sum, normals, v) {
  const x = sum[3 * v],
    y = sum[3 * v + 1],
    z = sum[3 * v + 2];
  const length = Math.sqrt(x * x + y * y + z * z) || 1;
  normals[3 * v] = x / length;
  normals[3 * v + 1] = y / length;
  normals[3 * v + 2] = z / length;
}

// The same into int8 rows of four: 127 times the unit vector, rounded (half up: V8's Math.round
// is several times slower than floor).
function normalisePacked(sum, normals, v) {
  const x = sum[3 * v],
    y = sum[3 * v + 1],
    z = sum[3 * v + 2];
  const scale = 127 / (Math.sqrt(x * x + y * y + z * z) || 1);
  normals[4 * v] = Math.floor(x * scale + 0.5);
  normals[4 * v + 1] = Math.floor(y * scale + 0.5);
  normals[4 * v + 2] = Math.floor(z * scale + 0.5);
}

// The writer of a normalAttribute's array.
const normaliser = (normals) => (normals instanceof Int8Array ? normalisePacked : normalise);

// Area-weighted vertex normals of a whole mesh into `normals` (a normalAttribute's array); `sum`
// is a Float64Array scratch of the positions' length.
export function wholeMeshNormals(p, index, normals, sum) {
  sum.fill(0);
  sumFaceNormals(p, index, sum);
  const write = normaliser(normals);
  const n = p.length / 3;
  for (let v = 0; v < n; ++v) write(sum, normals, v);
}

export const surface = {
  // Area-weighted vertex normals from the position and index arrays (typed-array loops, written
  // out: three's computeVertexNormals is several times slower). With `ids`, only the vertices of
  // the faces around them, from the faces around those (each face's cross product once, added in
  // face order as the whole-mesh pass adds it, so both give the same normals).
  computeNormals(ids) {
    const geometry = this.mesh.geometry;
    const p = this.positions;
    const index = geometry.index.array;
    const normals = geometry.getAttribute('normal').array;
    const sum = (this.normalSums ??= new Float64Array(p.length));
    if (!ids) {
      wholeMeshNormals(p, index, normals, sum);
      return;
    }
    const { vertices, faces, corners } = this.around(ids);
    for (const v of corners) sum[v] = sum[v + 1] = sum[v + 2] = 0;
    sumFaceNormals(p, index, sum, faces);
    const write = normaliser(normals);
    for (const v of vertices) write(sum, normals, v);
  },

  // The bounding sphere three would compute (centre of the box, radius to the farthest vertex),
  // in two plain passes.
  computeBoundingSphere() {
    const geometry = this.mesh.geometry;
    const p = this.positions;
    let x0 = Infinity,
      y0 = Infinity,
      z0 = Infinity,
      x1 = -Infinity,
      y1 = -Infinity,
      z1 = -Infinity;
    for (let v = 0; v < p.length; v += 3) {
      const x = p[v],
        y = p[v + 1],
        z = p[v + 2];
      if (x < x0) x0 = x;
      if (x > x1) x1 = x;
      if (y < y0) y0 = y;
      if (y > y1) y1 = y;
      if (z < z0) z0 = z;
      if (z > z1) z1 = z;
    }
    const cx = (x0 + x1) / 2,
      cy = (y0 + y1) / 2,
      cz = (z0 + z1) / 2;
    let r2 = 0;
    for (let v = 0; v < p.length; v += 3) {
      const dx = p[v] - cx,
        dy = p[v + 1] - cy,
        dz = p[v + 2] - cz;
      const d2 = dx * dx + dy * dy + dz * dz;
      if (d2 > r2) r2 = d2;
    }
    geometry.boundingSphere ??= new THREE.Sphere();
    geometry.boundingSphere.center.set(cx, cy, cz);
    geometry.boundingSphere.radius = Math.sqrt(r2);
  },

  // For the tests: the largest difference between the normals held and a whole-mesh pass (which
  // then replaces them), in the attribute's units (1/127 for int8 normals).
  normalsDeviation() {
    const attribute = this.mesh.geometry.getAttribute('normal');
    const held = attribute.array.slice();
    this.computeNormals(null);
    let worst = 0;
    for (let j = 0; j < held.length; ++j)
      worst = Math.max(worst, Math.abs(held[j] - attribute.array[j]));
    return attribute.normalized ? worst / 127 : worst;
  },

  // Unit float32 normals (three per vertex) of the positions shown, as a whole-mesh pass makes
  // them: what an export writes, whatever the view holds.
  floatNormals() {
    const p = this.positions;
    const normals = new Float32Array(p.length);
    wholeMeshNormals(p, this.mesh.geometry.index.array, normals, new Float64Array(p.length));
    return normals;
  },

  // Each vertex's faces in ascending order (CSR), built once per mesh.
  vertexFaces() {
    if (this.incidence) return this.incidence;
    const index = this.mesh.geometry.index.array;
    const first = new Uint32Array(this.vertexCount + 1);
    for (let j = 0; j < index.length; ++j) ++first[index[j] + 1];
    for (let v = 0; v < this.vertexCount; ++v) first[v + 1] += first[v];
    const fill = first.slice(0, this.vertexCount);
    const faces = new Uint32Array(index.length);
    for (let j = 0; j < index.length; ++j) faces[fill[index[j]]++] = (j / 3) | 0;
    this.incidence = { first, faces };
    return this.incidence;
  },

  // What a normals update around `ids` (a drag's ROI) touches: `vertices`, those whose normals
  // depend on ids' positions (the corners of the faces around ids); `faces`, the faces around
  // those (ascending), whose cross products their normals sum; `corners`, those faces' corners
  // (3 × vertex), whose sums start at zero. Kept for the last `ids` array (a drag's frames share
  // their ROI).
  around(ids) {
    if (this.nearby?.ids === ids) return this.nearby;
    const index = this.mesh.geometry.index.array;
    const { first, faces } = this.vertexFaces();
    const n = this.vertexCount;
    const listed = (marked, scale = 1) => {
      const list = [];
      for (let v = 0; v < marked.length; ++v) if (marked[v]) list.push(scale * v);
      return Uint32Array.from(list);
    };
    // The faces around the vertices `marked`, ascending; their corners marked in `corners`.
    const facesAround = (marked, corners) => {
      const face = new Uint8Array(index.length / 3);
      for (let v = 0; v < n; ++v)
        if (marked[v]) for (let j = first[v]; j < first[v + 1]; ++j) face[faces[j]] = 1;
      for (let f = 0; f < face.length; ++f)
        if (face[f])
          corners[index[3 * f]] = corners[index[3 * f + 1]] = corners[index[3 * f + 2]] = 1;
      return listed(face);
    };
    const moved = new Uint8Array(n);
    for (const v of ids) moved[v] = 1;
    const changed = new Uint8Array(n);
    facesAround(moved, changed);
    const summed = new Uint8Array(n);
    this.nearby = {
      ids,
      vertices: listed(changed),
      faces: facesAround(changed, summed),
      corners: listed(summed, 3),
    };
    return this.nearby;
  },
};
