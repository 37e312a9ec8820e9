// What the view hands out: the mesh shown (GLB, OBJ, with vertex colours; a textured input in its
// layout, with its UVs, materials and images) and the view as a picture. Methods of Viewer
// (viewer.js mixes them in).
import * as THREE from 'three';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';

// A geometry of the same attributes and index (not copied), `color` replaced by `colors` if given.
function sharing(source, colors) {
  const geometry = new THREE.BufferGeometry();
  for (const [name, attribute] of Object.entries(source.attributes))
    if (name !== 'color' || !colors) geometry.setAttribute(name, attribute);
  if (colors) geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
  geometry.setIndex(source.index);
  return geometry;
}

// Per layout vertex, the colour of its welded vertex (white for one cleaning dropped).
function layoutColors(colors, ids) {
  const out = new Float32Array(3 * ids.length).fill(1);
  ids.forEach((id, v) => id >= 0 && out.set(colors.subarray(3 * id, 3 * id + 3), 3 * v));
  return out;
}

export const viewExport = {
  // The shape shown as meshes to export: the welded mesh, or a textured input's skins (its layout
  // at the current positions, with its UVs, materials and images). `colors` (linear RGB per
  // vertex, or null) become their vertex colours (glTF's COLOR_0); a skin's texture then gives
  // way to them, as in the view (glTF multiplies COLOR_0 by the base colour texture).
  exportMeshes(colors = null) {
    const plain = () =>
      colors
        ? new THREE.MeshStandardMaterial({ vertexColors: true })
        : new THREE.MeshStandardMaterial({ color: 0xdddddd });
    if (this.skins)
      return this.skins.map(({ mesh, ids }) => {
        const copy = new THREE.Mesh(
          sharing(mesh.geometry, colors && layoutColors(colors, ids)),
          colors ? plain() : mesh.material,
        );
        copy.name = mesh.name;
        return copy;
      });
    const geometry = sharing(this.mesh.geometry, colors);
    if (!colors) geometry.deleteAttribute('color'); // the base colour is the material's
    // float32 normals, as glTF's NORMAL is, however compact the view holds them.
    geometry.setAttribute('normal', new THREE.BufferAttribute(this.floatNormals(), 3));
    return [new THREE.Mesh(geometry, plain())];
  },

  async glb(colors = null) {
    const scene = new THREE.Scene();
    scene.add(...this.exportMeshes(colors));
    return new GLTFExporter().parseAsync(scene, { binary: true });
  },

  // OBJ: the welded vertices ("v x y z", with colours "v x y z r g b" in sRGB) and the faces of
  // the welded mesh; a textured input's faces are those of its layout, each corner naming its
  // layout vertex's UV (vt, v up as OBJ has it: glTF's v runs down) and normal (vn: a flat-shaded
  // input stays flat-shaded), its faces that cleaning dropped left out. No .mtl: a material and
  // its image would be files beside the OBJ; the GLB carries them.
  obj(colors = null) {
    const p = this.positions;
    const lines = ['# lapmesh'];
    const color = new THREE.Color();
    for (let v = 0; v < p.length; v += 3) {
      let line = `v ${p[v]} ${p[v + 1]} ${p[v + 2]}`;
      if (colors) {
        color.fromArray(colors, v);
        THREE.ColorManagement.workingToColorSpace(color, THREE.SRGBColorSpace);
        line += ` ${color.r} ${color.g} ${color.b}`;
      }
      lines.push(line);
    }
    const layouts = this.skins ?? [
      { mesh: this.mesh, ids: Array.from({ length: this.vertexCount }, (_, v) => v) },
    ];
    let first = 1; // the OBJ number of a layout's first vt and vn
    for (const { mesh, ids } of layouts) {
      const uv = this.skins && mesh.geometry.getAttribute('uv');
      const normal = this.skins ? mesh.geometry.getAttribute('normal').array : this.floatNormals();
      for (let v = 0; v < ids.length; ++v) {
        if (uv) lines.push(`vt ${uv.getX(v)} ${1 - uv.getY(v)}`);
        lines.push(`vn ${normal[3 * v]} ${normal[3 * v + 1]} ${normal[3 * v + 2]}`);
      }
      const index = mesh.geometry.index.array;
      const corner = (v) => `${ids[v] + 1}/${uv ? first + v : ''}/${first + v}`;
      for (let f = 0; f + 2 < index.length; f += 3) {
        const [a, b, c] = [index[f], index[f + 1], index[f + 2]];
        const [x, y, z] = [ids[a], ids[b], ids[c]];
        if (x < 0 || y < 0 || z < 0 || x === y || y === z || x === z) continue;
        lines.push(`f ${corner(a)} ${corner(b)} ${corner(c)}`);
      }
      first += ids.length;
    }
    return lines.join('\n') + '\n';
  },

  screenshot() {
    this.render({ full: true });
    return this.canvas.toDataURL('image/png');
  },

  // The view as a picture (a 2D canvas of the canvas's size): opaque, the page's background
  // behind the mesh (the WebGL canvas is transparent), the markers only if asked.
  picture({ markers = false } = {}) {
    if (!markers) this.scene.remove(this.markers);
    this.render({ full: true });
    const out = document.createElement('canvas');
    out.width = this.canvas.width;
    out.height = this.canvas.height;
    const g = out.getContext('2d');
    const background = g.createLinearGradient(0, 0, 0, out.height);
    background.addColorStop(0, '#fbfbfa'); // style.css's #viewport
    background.addColorStop(1, '#dcdad5');
    g.fillStyle = background;
    g.fillRect(0, 0, out.width, out.height);
    g.drawImage(this.canvas, 0, 0); // in the task that rendered it, before it is composited
    if (!markers) {
      this.scene.add(this.markers);
      this.requestRender();
    }
    return out;
  },
};
