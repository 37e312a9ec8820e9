// What the view hands out: the mesh shown (GLB, OBJ, with vertex colours) and the view as a
// picture. Methods of Viewer (viewer.js mixes them in).
import * as THREE from 'three';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';
import { OBJExporter } from 'three/addons/exporters/OBJExporter.js';

export const viewExport = {
  // The shape shown as a mesh to export; `colors` (linear RGB per vertex, or null) become its
  // vertex colours (glTF's COLOR_0, OBJ's "v x y z r g b" in sRGB).
  exportMesh(colors = null) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', this.mesh.geometry.getAttribute('position').clone());
    geometry.setAttribute('normal', this.mesh.geometry.getAttribute('normal').clone());
    if (colors) geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
    geometry.setIndex(this.mesh.geometry.index.clone());
    return new THREE.Mesh(
      geometry,
      colors
        ? new THREE.MeshStandardMaterial({ vertexColors: true })
        : new THREE.MeshStandardMaterial({ color: 0xdddddd }),
    );
  },

  async glb(colors = null) {
    return new GLTFExporter().parseAsync(this.exportMesh(colors), { binary: true });
  },

  obj(colors = null) {
    return new OBJExporter().parse(this.exportMesh(colors));
  },

  screenshot() {
    this.render();
    return this.canvas.toDataURL('image/png');
  },

  // The view as a picture (a 2D canvas of the canvas's size): opaque, the page's background
  // behind the mesh (the WebGL canvas is transparent), the markers only if asked.
  picture({ markers = false } = {}) {
    if (!markers) this.scene.remove(this.markers);
    this.render();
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
