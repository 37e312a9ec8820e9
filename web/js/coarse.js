// Drawing less while a slider moves: on a large mesh a software rasteriser (SwiftShader, the
// headless browser's) takes most of a step's time to the picture drawing every triangle, so while
// sliders move, and until their answers have stopped coming, the view draws a coarser surface;
// once input has stopped it draws the whole mesh again. The coarse surface is an index buffer over
// the same vertices (vertex clustering: cluster.js, built once per mesh in a worker), so the
// positions, normals and colours every step updates apply to it as they are. Picking, the BVH,
// exports and the markers only ever see the whole mesh. Methods of Viewer (viewer.js mixes them
// in).
import * as THREE from 'three';

// From how many vertices a mesh draws coarse while sliders move (a test sets it lower), how many
// vertices the coarse surface aims at, the fraction of the page's pixel ratio it is drawn at (a
// software rasteriser's time goes to the pixels too), and how long after the last input or change
// the whole mesh is drawn again.
export const coarseDrawing = { from: 250000, vertices: 25000, pixelRatio: 0.5, settleMs: 400 };

export const coarse = {
  // Starts building the coarse surface of the mesh shown, once per mesh (on a mesh of
  // coarseDrawing.from vertices or more), in a worker (cluster-worker.js): on a large mesh the
  // clustering takes longer than a frame. Until its answer is in, the whole mesh is drawn.
  buildCoarse() {
    if (this.coarseMesh || this.coarseBuilding || !this.mesh) return;
    if (this.vertexCount < coarseDrawing.from) return;
    this.coarseWorker ??= new Worker(new URL('./cluster-worker.js', import.meta.url), {
      type: 'module',
    });
    const t0 = performance.now();
    const id = (this.coarseBuilding = (this.coarseBuilds ?? 0) + 1);
    this.coarseBuilds = id;
    this.coarseWorker.onmessage = ({ data }) => {
      // An answer for a mesh since replaced (its build dropped) is not this one's.
      if (data.id !== this.coarseBuilding) return;
      this.coarseBuilding = null;
      this.coarseBuildMs = performance.now() - t0;
      this.setCoarse(data.index);
      if (this.coarseNow) this.requestRender();
    };
    const positions = this.positions.slice();
    const index = this.mesh.geometry.index.array.slice();
    this.coarseWorker.postMessage({ id, positions, index, wanted: coarseDrawing.vertices }, [
      positions.buffer,
      index.buffer,
    ]);
  },

  // The coarse surface from its index (clusterIndex's): a mesh and its wireframe on a geometry
  // sharing the whole mesh's attribute objects (their buffers are uploaded once for both) and
  // bounding sphere.
  setCoarse(index) {
    this.dropCoarse({ settle: false });
    const source = this.mesh.geometry;
    const geometry = new THREE.BufferGeometry();
    for (const name of ['position', 'normal', 'color'])
      geometry.setAttribute(name, source.getAttribute(name));
    geometry.setIndex(new THREE.BufferAttribute(index, 1));
    geometry.boundingSphere = source.boundingSphere;
    this.coarseMesh = new THREE.Mesh(geometry, this.material);
    this.coarseWire = new THREE.Mesh(geometry, this.wireMaterial);
    this.coarseMesh.raycast = this.coarseWire.raycast = () => {};
    this.coarseMesh.visible = this.coarseWire.visible = false;
    this.scene.add(this.coarseMesh, this.coarseWire);
  },

  // Before the whole mesh's geometry goes: the coarse one's, which shares its attributes (their
  // buffers go with either).
  dropCoarse({ settle = true } = {}) {
    if (settle) {
      clearTimeout(this.settleTimer);
      this.coarseNow = false;
      this.coarseBuilding = null;
    }
    if (!this.coarseMesh) return;
    this.scene.remove(this.coarseMesh, this.coarseWire);
    this.coarseMesh.geometry.dispose();
    this.coarseMesh = this.coarseWire = null;
  },

  // A slider moved (main.js: every range input): on a large mesh, draw coarse from now until
  // input, its answers and the changes they make have stopped for coarseDrawing.settleMs.
  interacting() {
    if (!this.mesh || this.vertexCount < coarseDrawing.from) return;
    this.buildCoarse();
    this.coarseNow = true;
    this.settleLater();
  },

  // The whole mesh again once nothing has changed for a while, no positions are on their way
  // (positionsComing, services.js) and no frame waits to be drawn (counted from the last coarse
  // frame: on a busy machine a frame can wait longer than settleMs, and the whole mesh drawn in
  // its place would hold the next step's frame); then the BVH refit that waited for it
  // (viewer.js's refitLater: a refit between two steps would hold the next one's input).
  settleLater() {
    clearTimeout(this.settleTimer);
    this.settleTimer = setTimeout(() => {
      if (this.positionsComing?.() || this.renderPending) return this.settleLater();
      this.coarseNow = false;
      this.requestRender();
      if (this.bvhStale) this.refitLater();
    }, coarseDrawing.settleMs);
  },

  // Renders the scene, the coarse surface in place of the whole mesh while it is drawn coarse, at
  // a lower pixel ratio (unless `full`: a picture taken of the view is always the whole mesh).
  renderSingle({ full = false } = {}) {
    const coarse = Boolean(!full && this.coarseNow && this.coarseMesh && this.mesh.visible);
    const ratio = coarse ? this.pixelRatio * coarseDrawing.pixelRatio : this.pixelRatio;
    if (this.renderer.getPixelRatio() !== ratio) this.renderer.setPixelRatio(ratio);
    if (coarse) {
      this.coarseMesh.material = this.mesh.material;
      this.coarseMesh.visible = true;
      this.coarseWire.visible = this.wire.visible;
      this.mesh.visible = this.wire.visible = false;
    }
    this.renderer.render(this.scene, this.camera);
    if (coarse) {
      this.mesh.visible = true;
      this.wire.visible = this.coarseWire.visible;
      this.coarseMesh.visible = this.coarseWire.visible = false;
    }
    this.lastDrawn = coarse ? 'coarse' : 'full';
    // For bench/bench_page.mjs: how many frames drew which.
    this.drawnFrames ??= { coarse: 0, full: 0 };
    ++this.drawnFrames[this.lastDrawn];
    if (coarse) this.settleLater();
  },
};
