// The 3D view: one mesh whose BufferGeometry attributes are updated in place, a wireframe overlay
// sharing that geometry, handle/anchor markers, picking through three-mesh-bvh.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';
import { OBJExporter } from 'three/addons/exporters/OBJExporter.js';
import { computeBoundsTree, disposeBoundsTree, acceleratedRaycast } from 'three-mesh-bvh';

THREE.BufferGeometry.prototype.computeBoundsTree = computeBoundsTree;
THREE.BufferGeometry.prototype.disposeBoundsTree = disposeBoundsTree;
THREE.Mesh.prototype.raycast = acceleratedRaycast;

// The surface's own colour (sRGB), for vertices not coloured by a map.
export const BASE_COLOR = new THREE.Color().setRGB(0.86, 0.84, 0.8, THREE.SRGBColorSpace);

// The welded mesh of a GLB written in its input's layout: every layout vertex of `meshes` names
// its welded vertex in _WELDED_ID (float); answers that mesh's positions and index.
function weldedFromLayout(meshes) {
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

// Area-weighted vertex normals of a whole mesh into `normals`; `sum` is a Float64Array scratch of
// the positions' length.
function wholeMeshNormals(p, index, normals, sum) {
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

// Whether WebGL is rendered on the CPU, from the renderer's name (a throwaway context).
function softwareRenderer() {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return false;
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return /SwiftShader|llvmpipe|softpipe|Software Rasterizer|Basic Render/i.test(name);
}

export class Viewer {
  constructor(canvas) {
    this.canvas = canvas;
    // Multisampling on a software rasteriser (SwiftShader, llvmpipe: no GPU, or a blocked one)
    // makes every frame several times slower, and the CPU it takes slows everything else.
    this.software = softwareRenderer();
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !this.software, alpha: true });
    this.renderer.setClearColor(0x000000, 0);
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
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
    if (this.renderPending) return;
    this.renderPending = true;
    requestAnimationFrame(() => {
      this.renderPending = false;
      const t0 = performance.now();
      this.render();
      this.onFrame?.(performance.now() - t0);
    });
  }

  render() {
    if (!this.comparing) {
      this.renderer.render(this.scene, this.camera);
      ++this.frames;
      return;
    }
    // Side by side, one camera: the original in the left half, the current positions (and the
    // markers) in the right one.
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
      this.compareMesh.visible = original;
      this.compareWire.visible = original && this.wire.visible;
      this.mesh.visible = this.markers.visible = !original;
      const wire = this.wire.visible;
      if (original) this.wire.visible = false;
      this.renderer.render(this.scene, this.camera);
      this.wire.visible = wire;
    }
    this.renderer.setScissorTest(false);
    this.renderer.setViewport(0, 0, size.x, size.y);
    this.compareMesh.visible = this.compareWire.visible = false;
    ++this.frames;
  }

  // Side by side with `original` (positions of every vertex, fixed per mesh), or back to one view
  // (null). The left mesh, built once per mesh, shares the index and the colours; its normals are
  // its own.
  setCompare(original) {
    const was = this.comparing;
    this.comparing = Boolean(original && this.mesh);
    if (this.comparing && !this.compareMesh) {
      const source = this.mesh.geometry;
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(original), 3));
      geometry.setAttribute(
        'normal',
        new THREE.BufferAttribute(new Float32Array(original.length), 3),
      );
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
    const gltf = await this.gltfLoader.parseAsync(arrayBuffer, '');
    const meshes = [];
    gltf.scene.traverse((object) => {
      if (object.isMesh) meshes.push(object);
    });
    if (!meshes.length) throw new Error('the GLB holds no mesh');
    if (meshes[0].geometry.getAttribute('_welded_id')) {
      const welded = weldedFromLayout(meshes);
      this.setGeometry(welded.positions, welded.index);
      this.setSkins(meshes);
      return this.vertexCount;
    }
    const source = meshes[0].geometry;
    this.setGeometry(
      new Float32Array(source.getAttribute('position').array),
      source.index ? source.index.array : null,
    );
    return this.vertexCount;
  }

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
  }

  clearSkins() {
    for (const { mesh } of this.skins ?? []) {
      this.scene.remove(mesh);
      mesh.geometry.dispose();
    }
    this.skins = null;
  }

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
  }

  // Colours of results show on the welded mesh; the base colour shows the skins' own materials.
  showSkins(visible) {
    if (!this.skins) return;
    for (const { mesh } of this.skins) mesh.visible = visible;
    this.mesh.visible = !visible;
  }

  setGeometry(positions, index) {
    this.clearSkins();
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
    geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(n * 3), 3));
    geometry.computeBoundingBox();
    geometry.computeBoundingSphere();
    geometry.computeBoundsTree();
    this.vertexCount = n;
    this.mesh = new THREE.Mesh(geometry, this.material);
    this.incidence = null;
    this.around = null;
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
  // refit walks the whole mesh, more than a drag frame's own update.
  positionsChanged(timings) {
    const geometry = this.mesh.geometry;
    geometry.getAttribute('position').needsUpdate = true;
    geometry.getAttribute('normal').needsUpdate = true;
    this.bvhStale = true;
    clearTimeout(this.refitTimer);
    this.refitTimer = setTimeout(
      () => requestIdleCallback(() => this.refitBvh(), { timeout: 1000 }),
      250,
    );
    this.updateSkins();
    // For bench/bench_page.mjs: where a positions update spends its time.
    this.updateTimings.push(timings);
    if (this.updateTimings.length > 1000) this.updateTimings.shift();
    this.requestRender();
  }

  refitBvh() {
    if (!this.bvhStale || !this.mesh) return;
    const t0 = performance.now();
    this.mesh.geometry.boundsTree.refit();
    this.bvhStale = false;
    this.lastRefitMs = performance.now() - t0;
  }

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
  }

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
  }

  // For the tests: the largest difference between the normals held and a whole-mesh pass (which
  // then replaces them).
  normalsDeviation() {
    const held = new Float32Array(this.mesh.geometry.getAttribute('normal').array);
    this.computeNormals(null);
    const fresh = this.mesh.geometry.getAttribute('normal').array;
    let worst = 0;
    for (let j = 0; j < held.length; ++j) worst = Math.max(worst, Math.abs(held[j] - fresh[j]));
    return worst;
  }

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
  }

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
  }

  fillColor(color) {
    this.showSkins(color === BASE_COLOR);
    const colors = this.mesh.geometry.getAttribute('color');
    for (let i = 0; i < colors.count; ++i) colors.setXYZ(i, color.r, color.g, color.b);
    colors.needsUpdate = true;
    this.requestRender();
  }

  // colors: Float32Array of linear RGB per vertex.
  setColors(colors) {
    this.showSkins(false);
    const attribute = this.mesh.geometry.getAttribute('color');
    attribute.array.set(colors);
    attribute.needsUpdate = true;
    this.requestRender();
  }

  // The camera distance at which the mesh's bounding sphere fits the view both ways.
  fitDistance() {
    const vertical = THREE.MathUtils.degToRad(this.camera.fov / 2);
    const horizontal = Math.atan(Math.tan(vertical) * this.camera.aspect);
    return (this.radius / Math.sin(Math.min(vertical, horizontal))) * 1.05;
  }

  resetView() {
    if (!this.mesh) return;
    const sphere = this.mesh.geometry.boundingSphere;
    this.center = sphere.center.clone();
    this.radius = sphere.radius || 1;
    const distance = this.fitDistance();
    this.camera.near = distance / 100;
    this.camera.far = distance * 10;
    this.camera.updateProjectionMatrix();
    this.viewFrom('home');
  }

  // ---------------------------------------------------------------------------------------------
  // Orientation and navigation: the up axis, the view presets, the camera as a link keeps it,
  // focus on a point.

  // The up axis: '+x', '-x', '+y', ..., or 'auto' (the file's convention, Y up, unless the mesh
  // is clearly tallest along Z, as scans and CAD models stored Z up are). The front axis is the
  // one the up axis' convention faces (Z for Y up, Y for Z up), on the side of it where the
  // vertices lie thickest: a face, a snout, a front side carries more of them than the back.
  // Answers the axis chosen.
  setUpAxis(choice = 'auto') {
    if (!this.mesh) return null;
    const box = this.mesh.geometry.boundingBox;
    const size = box.getSize(new THREE.Vector3());
    let axis = choice;
    if (axis === 'auto') axis = size.z > 1.2 * Math.max(size.x, size.y) ? '+z' : '+y';
    const u = 'xyz'.indexOf(axis[1]);
    const k = u === 2 ? 1 : 2; // the front axis
    const up = new THREE.Vector3().setComponent(u, axis[0] === '-' ? -1 : 1);
    const front = new THREE.Vector3().setComponent(k, 1);
    const centre = box.getCenter(new THREE.Vector3()).getComponent(k);
    const p = this.positions;
    let mean = 0;
    for (let v = k; v < p.length; v += 3) mean += p[v];
    mean /= p.length / 3;
    if (mean < centre) front.negate();
    this.up = up;
    this.front = front;
    this.upAxis = axis;
    // OrbitControls takes the camera's up when it is made: tell it of the new one.
    this.camera.up.copy(up);
    this.controls._quat.setFromUnitVectors(up, new THREE.Vector3(0, 1, 0));
    this.controls._quatInverse = this.controls._quat.clone().invert();
    return axis;
  }

  // Looks at the whole mesh from a preset direction: 'home' (the first view, three quarters
  // from the front), 'front', 'back', 'left', 'right', 'top', 'bottom'.
  viewFrom(name) {
    if (!this.mesh) return;
    if (!this.up) this.setUpAxis('auto');
    const up = this.up,
      front = this.front;
    const right = new THREE.Vector3().crossVectors(up, front); // the mesh's own right
    const directions = {
      home: front.clone().add(right.clone().multiplyScalar(0.55)).addScaledVector(up, 0.35),
      front: front.clone(),
      back: front.clone().negate(),
      left: right.clone(),
      right: right.clone().negate(),
      top: up.clone().addScaledVector(front, 1e-3),
      bottom: up.clone().negate().addScaledVector(front, 1e-3),
    };
    const direction = (directions[name] ?? directions.home).normalize();
    this.camera.position.copy(this.center).addScaledVector(direction, this.fitDistance());
    this.controls.target.copy(this.center);
    this.controls.update();
    this.requestRender();
  }

  // The camera as a link keeps it: position and target.
  cameraPose() {
    return { position: this.camera.position.toArray(), target: this.controls.target.toArray() };
  }

  setCameraPose({ position, target }) {
    if (!this.mesh) return;
    this.camera.position.fromArray(position);
    this.controls.target.fromArray(target);
    this.controls.update();
    this.requestRender();
  }

  // Double-click: the point under the pointer becomes the centre of the view and the pivot of
  // orbit and zoom, the camera a little closer. Answers the point, or null off the surface.
  focusAt(event) {
    const hit = this.pick(event);
    if (!hit) return null;
    const offset = this.camera.position.clone().sub(this.controls.target).multiplyScalar(0.6);
    this.controls.target.copy(hit.point);
    this.camera.position.copy(hit.point).add(offset);
    this.controls.update();
    this.requestRender();
    return hit.point;
  }

  setWireframe(on) {
    this.wireVisible = on;
    if (this.wire) this.wire.visible = on;
    this.requestRender();
  }

  setFlat(on) {
    this.material.flatShading = on;
    this.material.needsUpdate = true;
    this.requestRender();
  }

  // The part of the canvas (CSS pixels, page coordinates) showing the current positions: the right
  // half when side by side.
  resultRect() {
    const rect = this.canvas.getBoundingClientRect();
    if (!this.comparing) return rect;
    const half = rect.width / 2;
    return { left: rect.left + half, top: rect.top, width: rect.width - half, height: rect.height };
  }

  // Normalised device coordinates of a pointer event.
  ndc(event) {
    const rect = this.resultRect();
    return new THREE.Vector2(
      ((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1,
    );
  }

  // The vertex nearest to the first surface hit under the pointer, or null.
  pick(event) {
    if (!this.mesh) return null;
    this.refitBvh();
    this.raycaster.setFromCamera(this.ndc(event), this.camera);
    const hits = this.raycaster.intersectObject(this.mesh, false);
    if (!hits.length) return null;
    const hit = hits[0];
    const p = this.positions;
    let best = -1;
    let bestDistance = Infinity;
    for (const v of [hit.face.a, hit.face.b, hit.face.c]) {
      const d = hit.point.distanceToSquared(
        new THREE.Vector3(p[3 * v], p[3 * v + 1], p[3 * v + 2]),
      );
      if (d < bestDistance) {
        bestDistance = d;
        best = v;
      }
    }
    return { vertex: best, point: hit.point.clone() };
  }

  // Screen position (CSS pixels, relative to the canvas) of a world point.
  toScreen(point) {
    const v = point.clone().project(this.camera);
    const rect = this.resultRect();
    const offset = rect.left - this.canvas.getBoundingClientRect().left;
    return { x: offset + ((v.x + 1) / 2) * rect.width, y: ((1 - v.y) / 2) * rect.height };
  }

  // Where the pointer's ray meets the camera-facing plane through `point`.
  onViewPlane(event, point) {
    const normal = new THREE.Vector3();
    this.camera.getWorldDirection(normal);
    const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(normal, point);
    this.raycaster.setFromCamera(this.ndc(event), this.camera);
    const target = new THREE.Vector3();
    return this.raycaster.ray.intersectPlane(plane, target) ? target : null;
  }

  // Markers: the handle (yellow) and the anchors (blue), sized from the mesh.
  setMarkers(handle, anchors) {
    this.markers.clear();
    if (!this.mesh) return;
    const size = this.radius * 0.025;
    const sphere = new THREE.SphereGeometry(size, 16, 12);
    const p = this.positions;
    const at = (v) => new THREE.Vector3(p[3 * v], p[3 * v + 1], p[3 * v + 2]);
    for (const v of anchors) {
      const marker = new THREE.Mesh(sphere, new THREE.MeshStandardMaterial({ color: 0x2f6db5 }));
      marker.position.copy(at(v));
      this.markers.add(marker);
    }
    this.handleMarker = null;
    if (handle !== null) {
      this.handleMarker = new THREE.Mesh(
        new THREE.SphereGeometry(size * 1.4, 20, 14),
        new THREE.MeshStandardMaterial({ color: 0xffc400, emissive: 0x553300 }),
      );
      this.handleMarker.position.copy(at(handle));
      this.markers.add(this.handleMarker);
    }
    this.requestRender();
  }

  moveHandleMarker(position) {
    if (this.handleMarker) {
      this.handleMarker.position.copy(position);
      this.requestRender();
    }
  }

  screenshot() {
    this.render();
    return this.canvas.toDataURL('image/png');
  }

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
  }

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
  }

  async glb(colors = null) {
    return new GLTFExporter().parseAsync(this.exportMesh(colors), { binary: true });
  }

  obj(colors = null) {
    return new OBJExporter().parse(this.exportMesh(colors));
  }

  // Camera state for the test hook.
  cameraState() {
    this.camera.updateMatrixWorld();
    const rect = this.resultRect();
    return {
      projectionMatrix: [...this.camera.projectionMatrix.elements],
      projectionMatrixInverse: [...this.camera.projectionMatrixInverse.elements],
      matrixWorld: [...this.camera.matrixWorld.elements],
      matrixWorldInverse: [...this.camera.matrixWorldInverse.elements],
      position: this.camera.position.toArray(),
      rect: { left: rect.left, top: rect.top, width: rect.width, height: rect.height },
    };
  }
}
