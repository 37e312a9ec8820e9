// The Edit panel: the handle and anchors picked on the surface (edit-drag.js), each handle's ROI
// (the server's POST .../roi, tinted), the edit requests of a drag, undo/redo (history.js), the
// stretch preset.
import { api, viewer, editChannel, meshPath, postFloat32 } from './services.js';
import { forgetFilter } from './filters-panel.js';
import { showError, note, plain } from './log.js';
import { updateColors } from './colors.js';
import { writeHash } from './url-hash.js';
import { state, freshEdit, onReset } from './state.js';
import { cloneEdit } from './history.js';
import { $, resetControls, showFieldsFor } from './dom.js';

// The ROI radius: the slider is a fraction of the mesh's radius as opened (the same on every
// mesh, whatever its units, and after filters or edits have changed its size).
const roiRadius = () => Number($('roi-slider').value) * (viewer.meshRadius || 1);
export function updateRoiLabel() {
  const percent = Math.round(Number($('roi-slider').value) * 100);
  $('roi-value').textContent = viewer.meshRadius
    ? `${percent} % of the mesh's radius (${roiRadius().toPrecision(3)} in its units)`
    : `${percent} % of the mesh's radius`;
}
$('roi-slider').addEventListener('input', () => {
  updateRoiLabel();
  if (state.edit.handle !== null) {
    state.edit.rois.set(state.edit.handle, roiRadius());
    refreshRoi();
  }
});

// The vertices an edit with {center, radius} moves, as the server finds them (once per ball).
const serverRois = new Map();
async function roiVertices(center, radius) {
  const key = `${state.mesh.id}/${center}/${radius}`;
  if (!serverRois.has(key)) {
    const { body } = await api.request('POST', meshPath('/roi'), { body: { center, radius } });
    serverRois.set(key, body.vertices);
  }
  return serverRois.get(key);
}

// state.roiIds: the union of the handles' ROIs; tints it and has the server factorise for it.
let roiSeq = 0;
export async function refreshRoi() {
  const seq = ++roiSeq;
  const union = new Set();
  try {
    for (const [center, radius] of state.edit.rois)
      for (const v of await roiVertices(center, radius)) union.add(v);
  } catch (error) {
    showError(error.message);
    return;
  }
  if (seq !== roiSeq) return;
  state.roiIds = [...union].sort((a, b) => a - b);
  ++state.roiUpdates;
  updateColors();
  updateEditInfo();
  prepareEdit();
}

// A linear edit's factorisation depends on its ROI, anchors and handle vertices, not on the
// targets: once those are chosen, one edit to the current targets (answer unused) has the server
// factorise, so that a drag's first frame is a solve like the others. The drag's first request
// waits for it rather than factorising the same system beside it.
let prepareTimer = null;
let preparing = Promise.resolve();
let preparesOut = 0;
// Whether a factorisation is asked for or about to be.
export const preparingEdit = () => prepareTimer !== null || preparesOut > 0;
function prepareEdit() {
  clearTimeout(prepareTimer);
  if (state.edit.handle === null || !state.roiIds.length || $('edit-method').value !== 'laplacian')
    return;
  prepareTimer = setTimeout(() => {
    prepareTimer = null;
    const body = { ...editRequest(), answer: 'roi' };
    ++preparesOut;
    preparing = postFloat32(meshPath('/edit'), body)
      .then(
        () => {},
        () => {},
      ) // a failure shows on the drag's own request
      .finally(() => {
        --preparesOut;
      });
  }, 150);
}
// Only the fields the chosen method reads (ARAP's iterations).
const showMethodFields = () => showFieldsFor($('panel-edit'), $('edit-method').value);
$('edit-method').addEventListener('change', () => {
  showMethodFields();
  prepareEdit();
});
showMethodFields();

// Another mesh: no handle, anchors or markers, no ROI or factorisation under way, the controls as
// the page starts with them.
onReset(() => {
  editChannel.cancel();
  ++roiSeq;
  clearTimeout(prepareTimer);
  prepareTimer = null;
  editRows = { base: null, roi: null, positions: null };
  resetControls($('panel-edit'));
  showMethodFields();
  viewer.setMarkers(null, []);
});

export function updateEditInfo() {
  const e = state.edit;
  const roi = new Set(state.roiIds);
  const outside = [...e.anchors].filter((v) => !roi.has(v)).length;
  $('edit-info').textContent =
    e.handle === null
      ? 'No handle yet: click the surface.'
      : `handle ${e.handle} · ROI ${state.roiIds.length} vertices · ${e.anchors.size} anchors · ${e.handles.size} handles`;
  // Anchors outside the ROI hold what holds anyway: say so rather than let them seem to work.
  $('anchor-note').textContent = outside
    ? `${outside === 1 ? '1 anchor is' : `${outside} anchors are`} outside the ROI (orange): everything outside it stays where it is anyway, so ${outside === 1 ? 'it changes' : 'they change'} nothing. Anchors hold vertices inside the ROI.`
    : '';
  $('undo').disabled = !state.history.canUndo;
  $('redo').disabled = !state.history.canRedo;
}

export const currentPositions = () => state.result ?? state.original;
const vertexPosition = (positions, v) => [
  positions[3 * v],
  positions[3 * v + 1],
  positions[3 * v + 2],
];

// A click on the surface: the handle, or with shift an anchor added or removed.
export function pickVertex(event) {
  const hit = viewer.pick(event);
  if (!hit) return;
  const v = hit.vertex;
  const e = state.edit;
  showEditBase();
  if (event.shiftKey) {
    if (e.anchors.has(v)) e.anchors.delete(v);
    else e.anchors.add(v);
  } else {
    e.handle = v;
    if (!e.handles.has(v)) e.handles.set(v, vertexPosition(editBase(), v));
    if (!e.rois.has(v)) e.rois.set(v, roiRadius());
    state.handleTarget = e.handles.get(v);
  }
  viewer.setMarkers(e.handle, [...e.anchors]);
  refreshRoi();
}

// A filter's or the stretch's result on the screen gives way to what edits change before the
// first pick, so that the handle starts where it is shown and the answers fit the surface around.
function showEditBase() {
  if (state.resultKind === 'original' || state.resultKind === 'edit') return;
  const base = editBase();
  const fromOriginal = base === state.original;
  note(
    `Editing ${fromOriginal ? 'the original shape' : 'the last edit'}: the ${state.resultKind} result gives way (${
      state.resultKind === 'stretch'
        ? 'undo brings it back'
        : 'apply the filter again after editing'
    }).`,
  );
  forgetFilter();
  state.result = fromOriginal ? null : new Float32Array(base);
  state.resultKind = fromOriginal ? 'original' : 'edit';
  if (!state.showOriginal) viewer.setPositions(base);
  writeHash();
}
// What an edit changes: the server edits the stored (rest) mesh, so an edit's answer fits the
// original or an earlier edit of it, not a preset's result (the stretch is an edit of its own,
// with every vertex in its ROI): after a preset, edits start from the original shape again.
const editBase = () =>
  state.history.current.preset ? state.original : state.history.current.positions;

// The edit's request body; one handle's ROI goes as the ball the server finds itself.
function editRequest() {
  const e = state.edit;
  const method = $('edit-method').value;
  const body = {
    method,
    anchors: [...e.anchors].sort((a, b) => a - b),
    handles: [...e.handles].map(([vertex, position]) => ({ vertex, position: [...position] })),
  };
  if (e.rois.size === 1) {
    const [[center, radius]] = [...e.rois];
    body.roi = { center, radius };
  } else body.roi = state.roiIds;
  if (method === 'laplacian') body.laplacian = state.laplacian;
  if (method === 'arap') body.iterations = Number($('arap-iterations').value);
  return body;
}

// Sends the edit to the current targets (a drag's frame); the answer is the ROI's rows.
let editRows = { base: null, roi: null, positions: null };
export function submitEdit() {
  const body = editRequest();
  const useRoi = state.roiIds.length > 0;
  if (useRoi) {
    body.answer = 'roi';
    body.drag = state.dragging?.id ?? 'none';
  }
  state.lastEdit = body;
  const base = editBase();
  const roi = state.roiIds;
  const meshId = state.mesh.id;
  // A drag starting before its factorisation was asked for factorises itself.
  if (prepareTimer) {
    clearTimeout(prepareTimer);
    prepareTimer = null;
  }
  editChannel.submit({
    run: async () => {
      await preparing;
      return postFloat32(meshPath('/edit'), body);
    },
    apply: (answer) => {
      if (state.mesh?.id !== meshId) return;
      if (useRoi && answer.length === roi.length * 3) {
        // Outside the ROI the rows are base's: one copy of base per base and ROI, whose ROI rows
        // each answer overwrites (and only those reach the geometry).
        if (editRows.base !== base || editRows.roi !== roi)
          editRows = { base, roi, positions: new Float32Array(base) };
        const positions = editRows.positions;
        for (let j = 0; j < roi.length; ++j) {
          const v = 3 * roi[j];
          positions[v] = answer[3 * j];
          positions[v + 1] = answer[3 * j + 1];
          positions[v + 2] = answer[3 * j + 2];
        }
        const fresh = state.result !== positions;
        state.result = positions;
        state.lastEditAnswer = 'roi';
        if (!state.showOriginal) {
          if (fresh) viewer.setPositions(positions);
          else viewer.setRows(roi, answer);
        }
      } else {
        state.result = answer;
        state.lastEditAnswer = 'full';
        if (!state.showOriginal) viewer.setPositions(answer);
      }
      state.resultKind = 'edit';
      if (!state.dragging) viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
    },
    fail: (error) => showError(`The edit failed: ${plain(error.message)}`),
  });
}

// ---------------------------------------------------------------------------------------------
// Undo/redo, clear, stretch

export function pushHistory(positions, options) {
  state.history.push(positions, state.edit, options);
  updateEditInfo();
}

function restoreHistory(index) {
  const entry = state.history.go(index);
  if (!entry) return;
  editChannel.cancel();
  state.edit = cloneEdit(entry.edit);
  state.result = index === 0 ? null : new Float32Array(entry.positions);
  state.resultKind = index === 0 ? 'original' : entry.preset ? 'stretch' : 'edit';
  viewer.setPositions(entry.positions);
  viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
  state.handleTarget =
    state.edit.handle !== null ? state.edit.handles.get(state.edit.handle) : null;
  refreshRoi();
  updateEditInfo();
}
export const undo = () => restoreHistory(state.history.index - 1);
export const redo = () => restoreHistory(state.history.index + 1);
$('undo').addEventListener('click', undo);
$('redo').addEventListener('click', redo);

$('clear-edit').addEventListener('click', () => {
  state.edit = freshEdit();
  state.roiIds = [];
  state.handleTarget = null;
  viewer.setMarkers(null, []);
  pushHistory(state.original);
  state.result = null;
  viewer.setPositions(state.original);
  updateColors();
  updateEditInfo();
});

$('stretch').addEventListener('click', async () => {
  if (!state.mesh) return;
  const body = {
    method: 'stretch',
    axis: $('stretch-axis').value,
    rate: Number($('stretch-rate').value),
    laplacian: state.laplacian,
  };
  try {
    const positions = await postFloat32(meshPath('/edit'), body);
    state.edit = freshEdit();
    state.roiIds = [];
    viewer.setMarkers(null, []);
    state.result = positions;
    state.resultKind = 'stretch';
    viewer.setPositions(state.result);
    pushHistory(state.result, { preset: true });
    updateColors();
  } catch (error) {
    showError(`The stretch failed: ${plain(error.message)}`);
  }
});
