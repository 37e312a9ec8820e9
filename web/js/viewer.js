// The 3D view: one mesh whose BufferGeometry attributes are updated in place, a wireframe overlay
// sharing that geometry, the side-by-side comparison, colours. Its other concerns live beside it
// and are mixed into Viewer (one object the panels talk to): surface.js (normals, bounds),
// skins.js (textured inputs), navigation.js (up axis, presets, camera, focus), picking.js (BVH
// picking, screen mapping, markers), view-export.js (GLB/OBJ, picture), coarse.js (a coarser
// surface drawn while sliders move).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { coarse, coarseDrawing } from './coarse.js';
import { navigation } from './navigation.js';
import { picking } from './picking.js';
import { skins, weldedFromLayout } from './skins.js';
import { surface, normalAttribute, wholeMeshNormals } from './surface.js';
import { viewExport } from './view-export.js';

// The surface's own colour (sRGB), for vertices not coloured by a map.
export const BASE_COLOR = new THREE.Color().setRGB(0.86, 0.84, 0.8, THREE.SRGBColorSpace);

// Whether WebGL is rendered on the CPU, from the renderer's name (a throwaway context).
function softwareRenderer() {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return false;
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return /SwiftShader|llvmpipe|softpipe|Software Rasterizer|Basic Render/i.test(name);
}

// A matcap: a lit sphere drawn once (a soft key light from the upper left, a rim, a darker
// bottom), which MeshMatcapMaterial looks up by the view-space normal.
function studioMatcap() {
  const size = 256;
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = size;
  const g = canvas.getContext('2d');
  g.fillStyle = '#3a3a3a';
  g.fillRect(0, 0, size, size);
  const body = g.createRadialGradient(
    size * 0.36,
    size * 0.32,
    size * 0.02,
    size / 2,
    size / 2,
    size / 2,
  );
  body.addColorStop(0, '#ffffff');
  body.addColorStop(0.45, '#c8c8c8');
  body.addColorStop(0.85, '#6e6e6e');
  body.addColorStop(1, '#9a9a9a');
  g.fillStyle = body;
  g.beginPath();
  g.arc(size / 2, size / 2, size / 2, 0, 2 * Math.PI);
  g.fill();
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  return texture;
}

export class Viewer {
  // `answers.compactFrom`: from how many vertices the normals are held compact (surface.js's
  // normalAttribute), read when a mesh opens.
  constructor(canvas, answers) {
    this.canvas = canvas;
    this.answers = answers;
    // Multisampling on a software rasteriser (SwiftShader, llvmpipe: no GPU, or a blocked one)
    // makes every frame several times slower, and the CPU it takes slows everything else.
    this.software = softwareRenderer();
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !this.software, alpha: true });
    this.renderer.setClearColor(0x000000, 0);
    this.pixelRatio = Math.min(window.devicePixelRatio, 2);
    this.renderer.setPixelRatio(this.pixelRatio);
    this.renderer.outputColorSpace = THREE.SRGBColorSpace;
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
    // Key light from the viewer's upper left (it follows the camera), a sky/ground fill.
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8d8a80, 1.3));
    const key = new THREE.DirectionalLight(0xffffff, 1.8);
    key.position.set(-1, 1.5, 2);
    this.camera.add(key);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.controls.addEventListener('change', () => this.requestRender());
    this.material = new THREE.MeshStandardMaterial({
      vertexColors: true,
      roughness: 0.65,
      metalness: 0.0,
      polygonOffset: true,
      polygonOffsetFactor: 1,
      polygonOffsetUnits: 1,
      side: THREE.DoubleSide,
    });
    // The Light menu's materials (setLighting): lit, matcap, unlit; this.material is the one
    // shown. All draw the vertex colours, offset behind the wireframe.
    this.materials = {
      lit: this.material,
      matcap: new THREE.MeshMatcapMaterial({
        vertexColors: true,
        matcap: studioMatcap(),
        polygonOffset: true,
        polygonOffsetFactor: 1,
        polygonOffsetUnits: 1,
        side: THREE.DoubleSide,
      }),
      unlit: new THREE.MeshBasicMaterial({
        vertexColors: true,
        polygonOffset: true,
        polygonOffsetFactor: 1,
        polygonOffsetUnits: 1,
        side: THREE.DoubleSide,
      }),
    };
    this.wireMaterial = new THREE.MeshBasicMaterial({
      color: 0x202020,
      wireframe: true,
      transparent: true,
      opacity: 0.25,
    });
    this.markers = new THREE.Group();
    this.scene.add(this.markers);
    this.mesh = null;
    this.raycaster = new THREE.Raycaster();
    this.raycaster.firstHitOnly = true;
    this.frames = 0;
    this.comparing = false;
    this.updateTimings = [];
    this.renderPending = false;
    this.gltfLoader = new GLTFLoader();
    const draco = new DRACOLoader();
    draco.setDecoderPath('/vendor/three/examples/jsm/libs/draco/');
    this.gltfLoader.setDRACOLoader(draco);
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    const width = this.canvas.clientWidth || 1;
    const height = this.canvas.clientHeight || 1;
    this.renderer.setSize(width, height, false);
    this.camera.aspect = (this.comparing ? width / 2 : width) / height;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  requestRender() {
    if (this.coarseNow) this.settleLater();
    if (this.renderPending) return;
    this.renderPending = true;
    requestAnimationFrame(() => {
      this.renderPending = false;
      const t0 = performance.now();
      this.render();
      this.onFrame?.(performance.now() - t0);
    });
  }

  // `full`: the whole mesh even while sliders move (coarse.js).
  render({ full = false } = {}) {
    if (!this.comparing) {
      this.renderSingle({ full });
      ++this.frames;
      return;
    }
    // Side by side, one camera: the original in the left half, the current positions (and the
    // markers) in the right one; the whole meshes, at the page's pixel ratio.
    if (this.renderer.getPixelRatio() !== this.pixelRatio)
      this.renderer.setPixelRatio(this.pixelRatio);
    const size = this.renderer.getSize(new THREE.Vector2());
    const half = Math.floor(size.x / 2);
    const halves = [
      [0, half, true],
      [half, size.x - half, false],
    ];
    this.renderer.setScissorTest(true);
    for (const [x, width, original] of halves) {
      this.renderer.setViewport(x, 0, width, size.y);
      this.renderer.setScissor(x, 0, width, size.y);
      this.showMeshes({ original });
      this.compareWire.visible = original && this.wire.visible;
      this.markers.visible = !original;
      const wire = this.wire.visible;
      if (original) this.wire.visible = false;
      this.renderer.render(this.scene, this.camera);
      this.wire.visible = wire;
    }
    this.renderer.setScissorTest(false);
    this.renderer.setViewport(0, 0, size.x, size.y);
    this.showMeshes();
    this.compareWire.visible = false;
    ++this.frames;
  }

  // Side by side with `original` (positions of every vertex, fixed per mesh), or back to one view
  // (null). The left mesh, built once per mesh, shares the index and the colours; its normals are
  // its own. A textured input's skins get their left-half copies too (setSkinsCompare).
  setCompare(original) {
    const was = this.comparing;
    this.comparing = Boolean(original && this.mesh);
    if (this.comparing && !this.compareMesh) {
      const source = this.mesh.geometry;
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(original), 3));
      const normal = source.getAttribute('normal');
      geometry.setAttribute('normal', normalAttribute(normal.count, normal.normalized));
      geometry.setAttribute('color', source.getAttribute('color'));
      geometry.setIndex(source.index);
      wholeMeshNormals(
        original,
        source.index.array,
        geometry.getAttribute('normal').array,
        new Float64Array(original.length),
      );
      geometry.boundingSphere = source.boundingSphere.clone();
      this.compareMesh = new THREE.Mesh(geometry, this.material);
      this.compareWire = new THREE.Mesh(geometry, this.wireMaterial);
      this.compareWire.raycast = this.compareMesh.raycast = () => {};
      this.compareMesh.visible = this.compareWire.visible = false;
      this.scene.add(this.compareMesh, this.compareWire);
    }
    if (this.comparing) this.setSkinsCompare(original);
    if (was === this.comparing) return;
    // Half the width each: move the camera along its line of sight so that what fitted still fits.
    const before = this.fitDistance();
    this.resize();
    const offset = this.camera.position
      .clone()
      .sub(this.controls.target)
      .multiplyScalar(this.fitDistance() / before);
    this.camera.position.copy(this.controls.target).add(offset);
    this.controls.update();
  }

  // Parses a GLB (the server's mesh.glb) into the view; answers the vertex count.
  async loadGlb(arrayBuffer) {
    const t0 = performance.now();
    const gltf = await this.gltfLoader.parseAsync(arrayBuffer, '');
    // For bench/bench_page.mjs: the glTF parse, then the geometry's setup (normals, bounds).
    this.loadTimings = { gltfMs: performance.now() - t0 };
    const meshes = [];
    gltf.scene.traverse((object) => {
      if (object.isMesh) meshes.push(object);
    });
    if (!meshes.length) throw new Error('the GLB holds no mesh');
    if (meshes[0].geometry.getAttribute('_welded_id')) {
      const welded = weldedFromLayout(meshes);
      this.setGeometry(welded.positions, welded.index);
      this.setSkins(meshes, welded.ids);
      return this.vertexCount;
    }
    const source = meshes[0].geometry;
    const t1 = performance.now();
    this.setGeometry(
      new Float32Array(source.getAttribute('position').array),
      source.index ? source.index.array : null,
    );
    this.loadTimings.setGeometryMs = performance.now() - t1;
    return this.vertexCount;
  }

  setGeometry(positions, index) {
    this.clearSkins();
    this.dropCoarse();
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.scene.remove(this.wire);
      this.mesh.geometry.disposeBoundsTree();
      this.mesh.geometry.dispose();
    }
    if (this.compareMesh) {
      // After the mesh it shares the index and colours with: their buffers go with either.
      this.scene.remove(this.compareMesh, this.compareWire);
      this.compareMesh.geometry.dispose();
      this.compareMesh = this.compareWire = null;
    }
    if (this.comparing) {
      this.comparing = false;
      this.resize();
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    const n = positions.length / 3;
    const colors = new Float32Array(n * 3);
    geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
    if (index) geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(index), 1));
    geometry.setAttribute('normal', normalAttribute(n, n >= this.answers.compactFrom));
    geometry.computeBoundingBox();
    this.vertexCount = n;
    this.mesh = new THREE.Mesh(geometry, this.material);
    this.computeBoundingSphere(); // surface.js's two plain passes, as three's but faster
    this.incidence = null;
    this.nearby = null;
    this.normalSums = null;
    this.bvhStale = false;
    this.computeNormals(null);
    this.wire = new THREE.Mesh(geometry, this.wireMaterial);
    this.wire.visible = this.wireVisible ?? false;
    this.wire.raycast = () => {};
    this.scene.add(this.mesh);
    this.scene.add(this.wire);
    this.fillColor(BASE_COLOR);
    this.up = null;
    // The mesh's size as opened (its bounding sphere's radius), which edits and filters leave be.
    this.meshRadius = geometry.boundingSphere.radius || 1;
    this.resetView();
    // The BVH after the first frame (picking.js's refitBvh builds it).
    requestIdleCallback(() => this.mesh?.geometry === geometry && this.refitBvh(), {
      timeout: 2000,
    });
    // The coarse surface too, on a large mesh (else the first slider move builds it).
    if (n >= coarseDrawing.from)
      requestIdleCallback(() => this.mesh?.geometry === geometry && this.buildCoarse(), {
        timeout: 4000,
      });
  }

  get positions() {
    return this.mesh.geometry.getAttribute('position').array;
  }

  // Writes new positions (every vertex) into the existing attribute (no re-creation).
  setPositions(positions) {
    const t0 = performance.now();
    this.mesh.geometry.getAttribute('position').array.set(positions);
    const t1 = performance.now();
    this.computeNormals(null);
    const t2 = performance.now();
    this.computeBoundingSphere();
    this.positionsChanged({ copy: t1 - t0, normals: t2 - t1, bounds: performance.now() - t2 });
  }

  // Writes the rows of some vertices (ids ascending, rows: 3 floats per id), as a drag's ROI-only
  // answer: normals change only around them, and the bounding sphere only grows.
  setRows(ids, rows) {
    const t0 = performance.now();
    const p = this.positions;
    for (let j = 0; j < ids.length; ++j) {
      const v = 3 * ids[j];
      p[v] = rows[3 * j];
      p[v + 1] = rows[3 * j + 1];
      p[v + 2] = rows[3 * j + 2];
    }
    const t1 = performance.now();
    this.computeNormals(ids);
    const t2 = performance.now();
    const sphere = this.mesh.geometry.boundingSphere;
    const point = new THREE.Vector3();
    for (const v of ids) sphere.expandByPoint(point.fromArray(p, 3 * v));
    this.positionsChanged({ copy: t1 - t0, normals: t2 - t1, bounds: performance.now() - t2 });
  }

  // The BVH is refitted when a pick needs it, or once the positions have stopped changing: a
  // refit walks the whole mesh, more than a drag frame's own update. Not while new positions are
  // on their way (`positionsComing`, services.js: a filter or edit request in flight, whose answer
  // comes here again): their answer would wait for it, and the server for the core it takes.
  positionsChanged(timings) {
    const geometry = this.mesh.geometry;
    geometry.getAttribute('position').needsUpdate = true;
    geometry.getAttribute('normal').needsUpdate = true;
    this.bvhStale = true;
    this.refitLater();
    this.updateSkins();
    // For bench/bench_page.mjs: where a positions update spends its time.
    this.updateTimings.push(timings);
    if (this.updateTimings.length > 1000) this.updateTimings.shift();
    this.requestRender();
  }

  // The refit, 250 ms after the last change when the page is idle; not while a large mesh is drawn
  // coarse (sliders moving: coarse.js refits once they stop).
  refitLater() {
    clearTimeout(this.refitTimer);
    this.refitTimer = setTimeout(
      () =>
        requestIdleCallback(() => this.positionsComing?.() || this.coarseNow || this.refitBvh(), {
          timeout: 1000,
        }),
      250,
    );
  }

  // Every vertex in `color`. Colours the surface already has are not written or uploaded again
  // (every step shown asks for the colours of the moment: on a large mesh they would be a third
  // of its frame's upload).
  fillColor(color) {
    this.showSkins(color === BASE_COLOR);
    const colors = this.mesh.geometry.getAttribute('color');
    const a = colors.array;
    const [r, g, b] = [color.r, color.g, color.b].map(Math.fround);
    let j = 0;
    while (j < a.length && a[j] === r && a[j + 1] === g && a[j + 2] === b) j += 3;
    if (j < a.length) {
      for (let i = 0; i < colors.count; ++i) colors.setXYZ(i, color.r, color.g, color.b);
      colors.needsUpdate = true;
    }
    this.requestRender();
  }

  // colors: Float32Array of linear RGB per vertex (uploaded only if they differ from those held).
  setColors(colors) {
    this.showSkins(false);
    const attribute = this.mesh.geometry.getAttribute('color');
    const a = attribute.array;
    let j = 0;
    while (j < a.length && a[j] === colors[j]) ++j;
    if (j < a.length) {
      a.set(colors);
      attribute.needsUpdate = true;
    }
    this.requestRender();
  }

  setWireframe(on) {
    this.wireVisible = on;
    if (this.wire) this.wire.visible = on;
    this.requestRender();
  }

  setFlat(on) {
    for (const material of Object.values(this.materials)) {
      material.flatShading = on;
      material.needsUpdate = true;
    }
    this.requestRender();
  }

  // 'lit' (the key light and the sky fill), 'matcap' (a studio sphere's shading, fixed to the
  // view) or 'unlit' (the vertex colours as they are).
  setLighting(mode) {
    this.material = this.materials[mode] ?? this.materials.lit;
    if (this.mesh) this.mesh.material = this.material;
    if (this.compareMesh) this.compareMesh.material = this.material;
    this.requestRender();
  }
}

Object.assign(Viewer.prototype, surface, skins, navigation, picking, viewExport, coarse);
