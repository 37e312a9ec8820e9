// The pointer on the 3D view in the Edit panel: a click picks the handle or an anchor, a drag of
// the handle (yellow) sends an edit per move and adds a step to the operation stack when it ends.
import { viewer, editChannel } from './services.js';
import {
  pickVertex,
  submitEdit,
  addEditStep,
  currentPositions,
  showDragStatus,
} from './edit-panel.js';
import { state } from './state.js';
import { $ } from './dom.js';

const canvas = viewer.canvas;
let down = null; // where a press that may be a click started
let dragCount = 0;
// Capture listeners on the canvas run before OrbitControls' own (which are not capturing), so a
// press on the handle turns orbiting off before the controls see it.
const capture = { capture: true };

canvas.addEventListener(
  'pointerdown',
  (event) => {
    if (event.button !== 0 || !state.mesh || !$('panel-edit').open) return;
    const e = state.edit;
    if (e.handle !== null && viewer.handleMarker) {
      const screen = viewer.toScreen(viewer.handleMarker.position);
      const rect = canvas.getBoundingClientRect();
      const distance = Math.hypot(
        event.clientX - rect.left - screen.x,
        event.clientY - rect.top - screen.y,
      );
      if (distance < 14 && !event.shiftKey) {
        viewer.controls.enabled = false;
        canvas.setPointerCapture(event.pointerId);
        state.dragging = {
          id: `${Date.now().toString(36)}-${++dragCount}`,
          pointerId: event.pointerId,
          point: viewer.handleMarker.position.clone(),
          moved: false,
        };
        return;
      }
    }
    down = { x: event.clientX, y: event.clientY };
  },
  capture,
);

canvas.addEventListener(
  'pointermove',
  (event) => {
    const drag = state.dragging;
    if (!drag || event.pointerId !== drag.pointerId) return;
    const target = viewer.onViewPlane(event, drag.point);
    if (!target) return;
    viewer.moveHandleMarker(target);
    const first = !drag.moved;
    drag.moved = true;
    state.handleTarget = target.toArray();
    state.edit.handles.set(state.edit.handle, state.handleTarget);
    submitEdit();
    if (first) showDragStatus();
  },
  capture,
);

async function end(event) {
  const drag = state.dragging;
  if (drag && event.pointerId === drag.pointerId) {
    state.dragging = null;
    viewer.controls.enabled = true;
    if (canvas.hasPointerCapture(event.pointerId)) canvas.releasePointerCapture(event.pointerId);
    if (!drag.moved) return;
    await editChannel.idle();
    addEditStep(currentPositions());
    viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
    return;
  }
  if (
    down &&
    event.type === 'pointerup' &&
    Math.hypot(event.clientX - down.x, event.clientY - down.y) < 5
  )
    pickVertex(event);
  down = null;
}
canvas.addEventListener('pointerup', end, capture);
canvas.addEventListener('pointercancel', end, capture);
