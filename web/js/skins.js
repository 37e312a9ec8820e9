// Textured "skins": a GLB written in its input's layout (split vertices, UVs, materials; see
// docs/formats.md) is shown through its own meshes, their positions put from the welded mesh's.
// Methods of Viewer (viewer.js mixes them in).

// The welded ids of a layout's vertices from _WELDED_ID's values: VEC2 of UNSIGNED_SHORT, an id's
// low 16 bits then its high 16 bits (exact for every id up to 2^32 − 2, where a float32 stops at
// 2^24), all ones for a vertex with no welded vertex (−1 here).
export function weldedIds(halves) {
  const ids = new Float64Array(halves.length / 2);
  for (let v = 0; v < ids.length; ++v) {
    const id = halves[2 * v] + 65536 * halves[2 * v + 1];
    ids[v] = id === 0xffffffff ? -1 : id;
  }
  return ids;
}

// The welded mesh of a GLB written in its input's layout: every layout vertex of `meshes` names
// its welded vertex in _WELDED_ID; answers that mesh's positions and index, and each mesh's
// welded ids.
export function weldedFromLayout(meshes) {
  const ids = meshes.map(({ geometry }) => weldedIds(geometry.getAttribute('_welded_id').array));
  let count = 0;
  for (const list of ids) for (const id of list) count = Math.max(count, id + 1);
  const positions = new Float32Array(3 * count);
  const index = [];
  meshes.forEach(({ geometry }, m) => {
    const p = geometry.getAttribute('position').array;
    ids[m].forEach((id, v) => id >= 0 && positions.set(p.subarray(3 * v, 3 * v + 3), 3 * id));
    const corners = geometry.index ? geometry.index.array : ids[m].map((_, v) => v);
    for (let f = 0; f + 2 < corners.length; f += 3) {
      const a = ids[m][corners[f]],
        b = ids[m][corners[f + 1]],
        c = ids[m][corners[f + 2]];
      if (a >= 0 && b >= 0 && c >= 0 && a !== b && b !== c && a !== c) index.push(a, b, c);
    }
  });
  return { positions, index: Uint32Array.from(index), ids };
}

// Layout positions from welded ones: row v of `out` is row ids[v] of `welded` (a vertex cleaning
// dropped, id −1, keeps its place).
function putWelded(welded, ids, out) {
  for (let v = 0; v < ids.length; ++v) {
    if (ids[v] < 0) continue;
    const w = 3 * ids[v];
    out[3 * v] = welded[w];
    out[3 * v + 1] = welded[w + 1];
    out[3 * v + 2] = welded[w + 2];
  }
}

export const skins = {
  // A textured input arrives in its own layout (split vertices, UVs, materials; see
  // docs/formats.md): the view keeps one vertex per welded vertex for everything else (results,
  // picking, colours) and draws these skins in its place, their positions put from the welded
  // ones through each layout vertex's welded id (`ids`, from weldedFromLayout).
  setSkins(meshes, ids) {
    this.skins = meshes.map((skin, m) => {
      skin.geometry.deleteAttribute('_welded_id');
      skin.matrixAutoUpdate = false;
      skin.matrix.identity(); // the layout is in scene coordinates already
      skin.raycast = () => {};
      this.scene.add(skin);
      return { mesh: skin, ids: ids[m] };
    });
    this.skinsShown = true;
    this.mesh.visible = false; // still picked: the raycaster ignores visibility
    this.updateSkins();
  },

  clearSkins() {
    for (const { mesh } of [...(this.skins ?? []), ...(this.skinsCompare ?? [])]) {
      this.scene.remove(mesh);
      mesh.geometry.dispose();
    }
    this.skins = this.skinsCompare = null;
  },

  // The skins' positions and normals from the welded positions.
  updateSkins() {
    if (!this.skins) return;
    for (const { mesh, ids } of this.skins) {
      const position = mesh.geometry.getAttribute('position');
      putWelded(this.positions, ids, position.array);
      position.needsUpdate = true;
      mesh.geometry.computeVertexNormals();
      mesh.geometry.computeBoundingSphere();
    }
  },

  // The skins of side by side's left half: `original` (welded positions) in each skin's layout,
  // with its own normals; the UVs, index and material shared (their buffers go with the skins:
  // clearSkins disposes both). Built once per mesh.
  setSkinsCompare(original) {
    if (!this.skins || this.skinsCompare) return;
    this.skinsCompare = this.skins.map(({ mesh, ids }) => {
      const source = mesh.geometry;
      const geometry = new source.constructor();
      for (const [name, attribute] of Object.entries(source.attributes))
        geometry.setAttribute(
          name,
          /^(position|normal)$/.test(name) ? attribute.clone() : attribute,
        );
      geometry.setIndex(source.index);
      putWelded(original, ids, geometry.getAttribute('position').array);
      geometry.computeVertexNormals();
      geometry.computeBoundingSphere();
      const copy = new mesh.constructor(geometry, mesh.material);
      copy.matrixAutoUpdate = false;
      copy.raycast = () => {};
      copy.visible = false;
      this.scene.add(copy);
      return copy;
    });
  },

  // Which of the view's meshes draw: the skins (`skinned`) or the welded mesh, in the left half
  // of side by side (`original`: the original's) or elsewhere (the current positions).
  showMeshes({ original = false, skinned = this.skinsShown && Boolean(this.skins) } = {}) {
    for (const { mesh } of this.skins ?? []) mesh.visible = skinned && !original;
    for (const mesh of this.skinsCompare ?? []) mesh.visible = skinned && original;
    this.mesh.visible = !skinned && !original;
    if (this.compareMesh) this.compareMesh.visible = !skinned && original;
  },

  // Colours of results show on the welded mesh; the base colour shows the skins' own materials.
  showSkins(visible) {
    if (!this.skins) return;
    this.skinsShown = visible;
    this.showMeshes();
  },
};
