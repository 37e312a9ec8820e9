// The surface's normals and bounds, kept up to date as positions change: area-weighted vertex
// normals (whole mesh, or only around the vertices a drag moved), the bounding sphere, and the
// vertex-face incidence they use. Methods of Viewer (viewer.js mixes them in).
import * as THREE from 'three';

// Area-weighted vertex normals of a whole mesh into `normals`; `sum` is a Float64Array scratch of
// the positions' length.
export function wholeMeshNormals(p, index, normals, sum) {
  sum.fill(0);
  for (let f = 0; f < index.length; f += 3) {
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
  for (let v = 0; v < p.length; v += 3) {
    const x = sum[v],
      y = sum[v + 1],
      z = sum[v + 2];
    const length = Math.sqrt(x * x + y * y + z * z) || 1;
    normals[v] = x / length;
    normals[v + 1] = y / length;
    normals[v + 2] = z / length;
  }
}

export const surface = {
  // Area-weighted vertex normals from the position and index arrays (typed-array loops, written
  // out: three's computeVertexNormals, or a helper per face, is several times slower). With
  // `ids`, only the vertices of the faces around them, each summing its faces in face order with
  // the same arithmetic as the whole-mesh pass, so both give the same normals.
  computeNormals(ids) {
    const geometry = this.mesh.geometry;
    const p = this.positions;
    const index = geometry.index.array;
    const normals = geometry.getAttribute('normal').array;
    if (!ids) {
      wholeMeshNormals(p, index, normals, (this.normalSums ??= new Float64Array(p.length)));
      return;
    }
    const { first, faces } = this.vertexFaces();
    for (const vertex of this.aroundVertices(ids)) {
      let x = 0,
        y = 0,
        z = 0;
      for (let j = first[vertex]; j < first[vertex + 1]; ++j) {
        const f = 3 * faces[j];
        const a = 3 * index[f],
          b = 3 * index[f + 1],
          c = 3 * index[f + 2];
        const ux = p[b] - p[a],
          uy = p[b + 1] - p[a + 1],
          uz = p[b + 2] - p[a + 2];
        const wx = p[c] - p[a],
          wy = p[c + 1] - p[a + 1],
          wz = p[c + 2] - p[a + 2];
        x += uy * wz - uz * wy;
        y += uz * wx - ux * wz;
        z += ux * wy - uy * wx;
      }
      const v = 3 * vertex;
      const length = Math.sqrt(x * x + y * y + z * z) || 1;
      normals[v] = x / length;
      normals[v + 1] = y / length;
      normals[v + 2] = z / length;
    }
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
  // then replaces them).
  normalsDeviation() {
    const held = new Float32Array(this.mesh.geometry.getAttribute('normal').array);
    this.computeNormals(null);
    const fresh = this.mesh.geometry.getAttribute('normal').array;
    let worst = 0;
    for (let j = 0; j < held.length; ++j) worst = Math.max(worst, Math.abs(held[j] - fresh[j]));
    return worst;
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

  // The vertices whose normals depend on `ids`' positions: those of the faces around them. Kept
  // for the last `ids` array (a drag's frames share their ROI).
  aroundVertices(ids) {
    if (this.around?.ids === ids) return this.around.vertices;
    const index = this.mesh.geometry.index.array;
    const { first, faces } = this.vertexFaces();
    const mark = new Uint8Array(this.vertexCount);
    for (const v of ids) {
      for (let j = first[v]; j < first[v + 1]; ++j) {
        const f = 3 * faces[j];
        mark[index[f]] = mark[index[f + 1]] = mark[index[f + 2]] = 1;
      }
    }
    const vertices = [];
    for (let v = 0; v < this.vertexCount; ++v) if (mark[v]) vertices.push(v);
    this.around = { ids, vertices: Uint32Array.from(vertices) };
    return this.around.vertices;
  },
};
