// Textured "skins": a GLB written in its input's layout (split vertices, UVs, materials; see
// docs/formats.md) is shown through its own meshes, their positions put from the welded mesh's.
// Methods of Viewer (viewer.js mixes them in).

// The welded mesh of a GLB written in its input's layout: every layout vertex of `meshes` names
// its welded vertex in _WELDED_ID (float); answers that mesh's positions and index.
export function weldedFromLayout(meshes) {
  let count = 0;
  for (const { geometry } of meshes)
    for (const id of geometry.getAttribute('_welded_id').array) count = Math.max(count, id + 1);
  const positions = new Float32Array(3 * count);
  const index = [];
  for (const { geometry } of meshes) {
    const ids = geometry.getAttribute('_welded_id').array;
    const p = geometry.getAttribute('position').array;
    ids.forEach((id, v) => id >= 0 && positions.set(p.subarray(3 * v, 3 * v + 3), 3 * id));
    const corners = geometry.index ? geometry.index.array : ids.map((_, v) => v);
    for (let f = 0; f + 2 < corners.length; f += 3) {
      const a = ids[corners[f]],
        b = ids[corners[f + 1]],
        c = ids[corners[f + 2]];
      if (a >= 0 && b >= 0 && c >= 0 && a !== b && b !== c && a !== c) index.push(a, b, c);
    }
  }
  return { positions, index: Uint32Array.from(index) };
}

export const skins = {
  // A textured input arrives in its own layout (split vertices, UVs, materials; see
  // docs/formats.md): the view keeps one vertex per welded vertex for everything else (results,
  // picking, colours) and draws these skins in its place, their positions put from the welded
  // ones through each layout vertex's _WELDED_ID.
  setSkins(meshes) {
    this.skins = meshes.map((skin) => {
      const ids = Int32Array.from(skin.geometry.getAttribute('_welded_id').array);
      skin.geometry.deleteAttribute('_welded_id');
      skin.matrixAutoUpdate = false;
      skin.matrix.identity(); // the layout is in scene coordinates already
      skin.raycast = () => {};
      this.scene.add(skin);
      return { mesh: skin, ids };
    });
    this.mesh.visible = false; // still picked: the raycaster ignores visibility
    this.updateSkins();
  },

  clearSkins() {
    for (const { mesh } of this.skins ?? []) {
      this.scene.remove(mesh);
      mesh.geometry.dispose();
    }
    this.skins = null;
  },

  // The skins' positions and normals from the welded positions.
  updateSkins() {
    if (!this.skins) return;
    const p = this.positions;
    for (const { mesh, ids } of this.skins) {
      const position = mesh.geometry.getAttribute('position');
      const q = position.array;
      for (let v = 0; v < ids.length; ++v) {
        if (ids[v] < 0) continue; // a vertex cleaning dropped keeps its place
        const w = 3 * ids[v];
        q[3 * v] = p[w];
        q[3 * v + 1] = p[w + 1];
        q[3 * v + 2] = p[w + 2];
      }
      position.needsUpdate = true;
      mesh.geometry.computeVertexNormals();
      mesh.geometry.computeBoundingSphere();
    }
  },

  // Colours of results show on the welded mesh; the base colour shows the skins' own materials.
  showSkins(visible) {
    if (!this.skins) return;
    for (const { mesh } of this.skins) mesh.visible = visible;
    this.mesh.visible = !visible;
  },
};
