// Orientation and navigation: the fit to the mesh, the up axis, the view presets, the camera as a
// link keeps it, focus on a point. Methods of Viewer (viewer.js mixes them in).
import * as THREE from 'three';

export const navigation = {
  // The camera distance at which the mesh's bounding sphere fits the view both ways.
  fitDistance() {
    const vertical = THREE.MathUtils.degToRad(this.camera.fov / 2);
    const horizontal = Math.atan(Math.tan(vertical) * this.camera.aspect);
    return (this.radius / Math.sin(Math.min(vertical, horizontal))) * 1.05;
  },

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
  },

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
  },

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
  },

  // The camera as a link keeps it: position and target.
  cameraPose() {
    return { position: this.camera.position.toArray(), target: this.controls.target.toArray() };
  },

  setCameraPose({ position, target }) {
    if (!this.mesh) return;
    this.camera.position.fromArray(position);
    this.controls.target.fromArray(target);
    this.controls.update();
    this.requestRender();
  },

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
  },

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
  },
};
