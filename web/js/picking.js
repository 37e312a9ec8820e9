// The pointer on the surface: picking through three-mesh-bvh (built and refitted lazily), screen and view
// plane coordinates, the handle and anchor markers. Methods of Viewer (viewer.js mixes them in).
import * as THREE from 'three';
import { computeBoundsTree, disposeBoundsTree, acceleratedRaycast } from 'three-mesh-bvh';

THREE.BufferGeometry.prototype.computeBoundsTree = computeBoundsTree;
THREE.BufferGeometry.prototype.disposeBoundsTree = disposeBoundsTree;
THREE.Mesh.prototype.raycast = acceleratedRaycast;

export const picking = {
  // The BVH is built once the first frame is drawn, in idle time (or by the first pick that
  // needs it): at 800k vertices the build is a second, which the first view need not wait for.
  // Afterwards it is refitted to the positions shown.
  refitBvh() {
    if (!this.mesh) return;
    const geometry = this.mesh.geometry;
    if (!geometry.boundsTree) {
      const t0 = performance.now();
      geometry.computeBoundsTree();
      this.bvhStale = false;
      this.lastBvhBuildMs = performance.now() - t0;
      return;
    }
    if (!this.bvhStale) return;
    const t0 = performance.now();
    this.mesh.geometry.boundsTree.refit();
    this.bvhStale = false;
    this.lastRefitMs = performance.now() - t0;
    this.refits = (this.refits ?? 0) + 1;
  },

  // The part of the canvas (CSS pixels, page coordinates) showing the current positions: the right
  // half when side by side.
  resultRect() {
    const rect = this.canvas.getBoundingClientRect();
    if (!this.comparing) return rect;
    const half = rect.width / 2;
    return { left: rect.left + half, top: rect.top, width: rect.width - half, height: rect.height };
  },

  // Normalised device coordinates of a pointer event.
  ndc(event) {
    const rect = this.resultRect();
    return new THREE.Vector2(
      ((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1,
    );
  },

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
  },

  // Screen position (CSS pixels, relative to the canvas) of a world point.
  toScreen(point) {
    const v = point.clone().project(this.camera);
    const rect = this.resultRect();
    const offset = rect.left - this.canvas.getBoundingClientRect().left;
    return { x: offset + ((v.x + 1) / 2) * rect.width, y: ((1 - v.y) / 2) * rect.height };
  },

  // Where the pointer's ray meets the camera-facing plane through `point`.
  onViewPlane(event, point) {
    const normal = new THREE.Vector3();
    this.camera.getWorldDirection(normal);
    const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(normal, point);
    this.raycaster.setFromCamera(this.ndc(event), this.camera);
    const target = new THREE.Vector3();
    return this.raycaster.ray.intersectPlane(plane, target) ? target : null;
  },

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
  },

  moveHandleMarker(position) {
    if (this.handleMarker) {
      this.handleMarker.position.copy(position);
      this.requestRender();
    }
  },
};
