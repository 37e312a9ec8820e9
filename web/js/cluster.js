// Vertex clustering: a coarser triangle mesh over the same vertices (coarse.js draws it while
// sliders move). No imports, so that a worker (cluster-worker.js) runs it as the page would.

// Open-addressing table slots for `count` keys: a power of two at least twice as many.
const slotsFor = (count) => 2 ** Math.ceil(Math.log2(2 * count + 2));

// (b − a) × (c − a) of corners a, b, c of positions `p`, into `out`.
function cross(p, a, b, c, out) {
  const ux = p[3 * b] - p[3 * a],
    uy = p[3 * b + 1] - p[3 * a + 1],
    uz = p[3 * b + 2] - p[3 * a + 2];
  const wx = p[3 * c] - p[3 * a],
    wy = p[3 * c + 1] - p[3 * a + 1],
    wz = p[3 * c + 2] - p[3 * a + 2];
  out[0] = uy * wz - uz * wy;
  out[1] = uz * wx - ux * wz;
  out[2] = ux * wy - uy * wx;
}
const before = new Float64Array(3),
  after = new Float64Array(3);
// Whether triangle (a, b, c) faces away from triangle (a0, b0, c0).
function turnedOver(p, a0, b0, c0, a, b, c) {
  cross(p, a0, b0, c0, before);
  cross(p, a, b, c, after);
  return before[0] * after[0] + before[1] * after[1] + before[2] * after[2] < 0;
}

// Vertex clustering of a triangle mesh (positions `p`, triangles `index`) on a grid of cubic
// cells sized so that about `wanted` cells hold a vertex: each cell's representative is its
// vertex nearest the cell's centre, each triangle's corners become their cells' representatives,
// and a triangle is kept when those are three distinct vertices, once (the same three in the same
// turning order count once; the winding is kept). Answers the kept triangles' index.
export function clusterIndex(p, index, wanted) {
  const n = p.length / 3;
  let x0 = Infinity,
    y0 = Infinity,
    z0 = Infinity,
    x1 = -Infinity,
    y1 = -Infinity,
    z1 = -Infinity;
  for (let v = 0; v < p.length; v += 3) {
    x0 = Math.min(x0, p[v]);
    x1 = Math.max(x1, p[v]);
    y0 = Math.min(y0, p[v + 1]);
    y1 = Math.max(y1, p[v + 1]);
    z0 = Math.min(z0, p[v + 2]);
    z1 = Math.max(z1, p[v + 2]);
  }
  // The cell's side from the surface's area: a surface of area A crosses about A / h² cells of
  // side h. At least large enough that cell numbers fit in 32 bits.
  let area = 0;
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
    area += Math.sqrt(x * x + y * y + z * z) / 2;
  }
  const extent = Math.max(x1 - x0, y1 - y0, z1 - z0) || 1;
  let h = Math.sqrt(area / Math.max(1, wanted)) || extent;
  const cells = (side) => (Math.floor((x1 - x0) / side) + 1) * (Math.floor((y1 - y0) / side) + 1);
  const count = (side) => cells(side) * (Math.floor((z1 - z0) / side) + 1);
  while (count(h) >= 2 ** 32 - 1) h *= 1.25;
  const nx = Math.floor((x1 - x0) / h) + 1,
    ny = Math.floor((y1 - y0) / h) + 1;
  // Each vertex's cell number, and per cell (a hash table keyed by cell number + 1) the vertex
  // nearest its centre.
  const cellOf = new Uint32Array(n);
  const slots = slotsFor(n);
  const mask = slots - 1;
  const keys = new Uint32Array(slots);
  const best = new Int32Array(slots);
  const bestD = new Float64Array(slots);
  const slotOf = new Uint32Array(n);
  for (let v = 0; v < n; ++v) {
    const fx = (p[3 * v] - x0) / h,
      fy = (p[3 * v + 1] - y0) / h,
      fz = (p[3 * v + 2] - z0) / h;
    const ix = Math.floor(fx),
      iy = Math.floor(fy),
      iz = Math.floor(fz);
    const key = ix + nx * (iy + ny * iz) + 1;
    cellOf[v] = key;
    let s = Math.imul(key, 0x9e3779b1) & mask;
    while (keys[s] !== 0 && keys[s] !== key) s = (s + 1) & mask;
    const dx = fx - ix - 0.5,
      dy = fy - iy - 0.5,
      dz = fz - iz - 0.5;
    const d = dx * dx + dy * dy + dz * dz;
    if (keys[s] === 0) {
      keys[s] = key;
      best[s] = v;
      bestD[s] = d;
    } else if (d < bestD[s]) {
      best[s] = v;
      bestD[s] = d;
    }
    slotOf[v] = s;
  }
  // The triangles on representatives, each kept once (a hash table of kept triangles).
  const out = new Uint32Array(index.length);
  let kept = 0;
  const faceSlots = slotsFor(index.length / 3);
  const faceMask = faceSlots - 1;
  const faces = new Int32Array(faceSlots).fill(-1);
  for (let f = 0; f < index.length; f += 3) {
    let a = best[slotOf[index[f]]],
      b = best[slotOf[index[f + 1]]],
      c = best[slotOf[index[f + 2]]];
    if (a === b || b === c || a === c) continue;
    // A triangle whose corners moved so far that it faces the other way than the one it stands
    // for (a fold) is turned round: drawn from both sides, its back would be shaded dark.
    if (turnedOver(p, index[f], index[f + 1], index[f + 2], a, b, c)) [b, c] = [c, b];
    // Turned so that the smallest comes first: one form per triangle and winding.
    if (b < a && b < c) [a, b, c] = [b, c, a];
    else if (c < a && c < b) [a, b, c] = [c, a, b];
    let s =
      (Math.imul(a, 0x9e3779b1) ^ Math.imul(b, 0x85ebca6b) ^ Math.imul(c, 0xc2b2ae35)) & faceMask;
    for (;;) {
      const t = faces[s];
      if (t < 0) {
        faces[s] = kept;
        out[kept] = a;
        out[kept + 1] = b;
        out[kept + 2] = c;
        kept += 3;
        break;
      }
      if (out[t] === a && out[t + 1] === b && out[t + 2] === c) break;
      s = (s + 1) & faceMask;
    }
  }
  return out.slice(0, kept);
}
