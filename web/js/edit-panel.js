// The Edit panel: the handle and anchors picked on the surface (edit-drag.js), each handle's ROI
// (the server's POST .../roi, tinted), the edit requests of a drag, undo/redo of the operation
// stack (history.js, steps.js), the stretch preset. An edit starts from the shape shown when its
// first handle is picked (state.editBase) and becomes a step on it when a drag ends.
import { api, viewer, editChannel, filterChannel, meshPath } from './services.js';
import {
  stepPositions,
  addStep,
  changeStep,
  goToState,
  recomputing,
  writeStatus,
} from './steps.js';
import { showError, plain } from './log.js';
import { updateColors } from './colors.js';
import { writeHash } from './url-hash.js';
import { signals } from './signals.js';
import { state, freshEdit, onReset } from './state.js';
import { cloneEdit, makeStep } from './history.js';
import {
  $,
  resetControls,
  showFieldsFor,
  showValue,
  readField,
  userChanges,
  changedSince,
  answering,
} from './dom.js';

// The ROI radius and the handle region's: each slider is a fraction of the mesh's radius as
// opened (the same on every mesh, whatever its units, and after filters or edits have changed its
// size). The handle region is the disc (along edges) around each handle that moves with it, as
// one piece: a drag of one vertex alone pulls a spike. It never reaches past the handle's ROI.
const roiRadius = () => Number($('roi-slider').value) * (viewer.meshRadius || 1);
const regionRadius = () =>
  Math.min(Number($('region-slider').value), Number($('roi-slider').value)) *
  (viewer.meshRadius || 1);
const percentOf = (id) => Math.round(Number($(id).value) * 100);
export function updateRoiLabel() {
  const percent = percentOf('roi-slider');
  $('roi-value').textContent = viewer.meshRadius
    ? `${percent} % of the mesh's radius (${roiRadius().toPrecision(3)} in its units)`
    : `${percent} % of the mesh's radius`;
  const region = percentOf('region-slider');
  const count = state.edit.handle !== null ? state.regionIds.length : 0;
  $('region-value').textContent = !region
    ? 'one vertex'
    : `${region} % of the mesh's radius${viewer.meshRadius ? ` (${regionRadius().toPrecision(3)})` : ''}${count ? `, ${count} vertices` : ''}`;
}
// The sliders show the current handle's ROI and region radii (state.edit's, as the fractions of
// the mesh's radius they are), so that they say what the tint shows and what a move of them
// changes; with no handle (or no mesh drawn yet) they stay. A slider within half a step of its
// radius shows it already, as does a region slider past the ROI slider (regionRadius clamps it):
// those stay too. A value the user set while the answer being applied was on its way stays
// (dom.js's showValue) and becomes the handle's, as that move made it before the answer brought
// the step's handles back.
function showHandleRadii() {
  const e = state.edit;
  const h = e.handle;
  if (h === null || !e.rois.has(h) || !viewer.meshRadius) return;
  const roi = e.rois.get(h) / viewer.meshRadius;
  const region = (e.regions.get(h) ?? 0) / viewer.meshRadius;
  const differs = (a, b) => Math.abs(a - b) > 0.005;
  const [roiSlider, regionSlider] = [$('roi-slider'), $('region-slider')];
  const keptRoi = differs(Number(roiSlider.value), roi) && !showValue(roiSlider, roi);
  const keptRegion =
    differs(Math.min(Number(regionSlider.value), Number(roiSlider.value)), region) &&
    !showValue(regionSlider, region);
  // As the sliders' input handlers (below) set them.
  if (keptRoi) e.rois.set(h, roiRadius());
  if (keptRoi || keptRegion) e.regions.set(h, regionRadius());
  updateRoiLabel();
}
$('roi-slider').addEventListener('input', () => {
  updateRoiLabel();
  if (state.edit.handle !== null) {
    state.edit.rois.set(state.edit.handle, roiRadius());
    state.edit.regions.set(state.edit.handle, regionRadius());
    refreshRoi();
  }
});
$('region-slider').addEventListener('input', () => {
  updateRoiLabel();
  if (state.edit.handle !== null) {
    state.edit.regions.set(state.edit.handle, regionRadius());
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

// state.roiIds: the union of the handles' ROIs; state.regions: each handle's region (the ball of
// its region radius, without anchors and other handles; a radius of 0 is the handle alone), and
// state.regionIds their union. Tints both and has the server factorise for them.
let roiSeq = 0;
export async function refreshRoi() {
  const seq = ++roiSeq;
  const union = new Set();
  let regions;
  try {
    for (const [center, radius] of state.edit.rois)
      for (const v of await roiVertices(center, radius)) union.add(v);
    regions = await handleRegions(state.edit);
  } catch (error) {
    showError(error.message);
    return;
  }
  if (seq !== roiSeq) return;
  state.roiIds = [...union].sort((a, b) => a - b);
  state.regions = regions;
  state.regionIds = [...new Set([...regions.values()].flat())].sort((a, b) => a - b);
  ++state.roiUpdates;
  updateColors();
  updateEditInfo();
  updateRoiLabel();
  prepareEdit();
}

// Each handle's region: handle → the vertices that move with it (the handle first). A vertex in
// two regions goes with the handle picked first; anchors and other handles stay themselves.
async function handleRegions(edit) {
  const regions = new Map();
  const taken = new Set([...edit.anchors, ...edit.handles.keys()]);
  for (const h of edit.handles.keys()) {
    const radius = edit.regions.get(h) ?? 0;
    const ball = radius > 0 ? await roiVertices(h, radius) : [];
    const region = [h];
    for (const v of ball)
      if (!taken.has(v)) {
        taken.add(v);
        region.push(v);
      }
    regions.set(h, region);
  }
  return regions;
}

// A linear edit's factorisation depends on its ROI, anchors and handle vertices, not on the
// targets: once those are chosen, one edit to the current targets (answer unused) has the server
// factorise, so that a drag's first frame is a solve like the others. The drag's first request
// waits for it rather than factorising the same system beside it.
// A step shown again, or another step on the same shape, asks for nothing new: the systems asked
// for are remembered per rest shape (the base step's positions, which a step keeps) by what they
// depend on.
let prepareTimer = null;
let preparing = Promise.resolve();
let preparesOut = 0;
let prepared = new WeakMap(); // rest positions → Set of factorisationKey()s asked for
// Whether a factorisation is asked for or about to be.
export const preparingEdit = () => prepareTimer !== null || preparesOut > 0;
const factorisationKey = (body) =>
  JSON.stringify([
    body.laplacian,
    body.roi,
    body.anchors,
    body.handles.map((h) => [h.vertex, h.region ?? 0]),
  ]);
function prepareEdit() {
  clearTimeout(prepareTimer);
  prepareTimer = null;
  if (state.edit.handle === null || !state.roiIds.length || $('edit-method').value !== 'laplacian')
    return;
  prepareTimer = setTimeout(() => {
    prepareTimer = null;
    if (state.edit.handle === null) return; // cleared meanwhile
    // While later steps are recomputed, an edit step among them factorises the system itself.
    if (recomputing) return;
    const body = { ...editRequest(), answer: 'roi' };
    const rest = editBase().positions;
    const key = factorisationKey(body);
    if (!prepared.has(rest)) prepared.set(rest, new Set());
    if (prepared.get(rest).has(key)) return;
    prepared.get(rest).add(key);
    const seq = ++prepareSeq;
    ++preparesOut;
    preparing = stepPositions('/edit', body, editBase(), { keep: false })
      .then(
        () => {},
        // The shape shown cannot be edited (say, a low-pass that collapsed it): said now, not
        // only when a drag that may never come (the shape may not be pickable) fails.
        (error) => {
          if (seq === prepareSeq) showError(cannotEdit(error));
        },
      )
      .finally(() => {
        --preparesOut;
      });
  }, 150);
}
let prepareSeq = 0;
const cannotEdit = (error) =>
  `The shape shown cannot be edited with these handles: ${plain(error.message).replace(/\s*\(laplacian "robust"\)/, ' (Laplacian: robust, in the Spectrum panel)')}. Or undo the last step (Ctrl+Z) and edit the shape before it, or clear the handles and pick others.`;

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
  ++prepareSeq;
  clearTimeout(prepareTimer);
  prepareTimer = null;
  prepared = new WeakMap();
  pickedAt = pickedOn = null;
  editRows = { base: null, roi: null, positions: null };
  resetControls($('panel-edit'));
  followUp = false;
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
      : `handle ${e.handle} · ROI ${state.roiIds.length} vertices · ${e.anchors.size} anchors · ${e.handles.size} handles (${state.regionIds.length} vertices moving with them)`;
  // Anchors outside the ROI hold what holds anyway: say so rather than let them seem to work.
  $('anchor-note').textContent = outside
    ? `${outside === 1 ? '1 anchor is' : `${outside} anchors are`} outside the ROI (orange): everything outside it stays where it is anyway, so ${outside === 1 ? 'it changes' : 'they change'} nothing. Anchors hold vertices inside the ROI.`
    : '';
}

export const currentPositions = () => state.result ?? state.original;
const vertexPosition = (positions, v) => [
  positions[3 * v],
  positions[3 * v + 1],
  positions[3 * v + 2],
];

// A click on the surface: the handle, or with shift an anchor added or removed. The first pick
// of an edit makes the shape shown its base.
export function pickVertex(event) {
  const hit = viewer.pick(event);
  if (!hit) return;
  const v = hit.vertex;
  const e = state.edit;
  if (e.handle === null && !e.anchors.size) state.editBase = state.history.current;
  pickedAt = state.history.shown;
  pickedOn = state.history.current;
  if (event.shiftKey) {
    if (e.anchors.has(v)) e.anchors.delete(v);
    else e.anchors.add(v);
  } else {
    e.handle = v;
    if (!e.handles.has(v)) e.handles.set(v, vertexPosition(currentPositions(), v));
    if (!e.rois.has(v)) e.rois.set(v, roiRadius());
    if (!e.regions.has(v)) e.regions.set(v, regionRadius());
    state.handleTarget = e.handles.get(v);
    showHandleRadii(); // another handle of the edit picked: its own
  }
  viewer.setMarkers(e.handle, [...e.anchors]);
  refreshRoi();
}

// The step the edit under way starts from.
const editBase = () => state.editBase ?? state.history.current;

// Handles or anchors picked and not yet dragged (no step holds them): the index of the step they
// were picked on, or null. They show on that step and the later ones.
let pickedAt = null;
let pickedOn = null; // and that step

// The handles of step `shown` of the stack (not an edit): those picked on it or below it and not
// yet dragged, else the last edit step's below it, else none: an edit's markers and ROI tint show
// only with that edit step or a later one (a step below it, which the edit has not touched yet,
// shows none).
function handlesBelow(shown) {
  if (pickedAt !== null && pickedAt <= shown) return state.edit;
  pickedAt = pickedOn = null;
  const edit = state.history.stack.slice(1, shown).findLast((step) => step.kind === 'edit');
  return edit ? edit.edit : freshEdit();
}

// The step shown changed: an edit step brings its handles, anchors and ROIs back (the next drag
// continues it, from its base); any other step the handles of the edit below it (handlesBelow),
// their markers on its surface and their targets where they now are, for an edit that starts
// from it. Either way the sliders show the current handle's radii.
signals.stepShown.add((step) => {
  editChannel.cancel();
  const shown = state.history.shown;
  if (step.kind === 'stretch') {
    showValue($('stretch-axis'), step.request.axis);
    showValue($('stretch-rate'), step.request.rate);
  }
  if (step.kind === 'edit') {
    // Handles picked on it since it was shown stay (the next drag changes the edit with them).
    if (pickedOn !== step) {
      state.edit = cloneEdit(step.edit);
      pickedAt = pickedOn = null;
    }
    state.editBase = step.base;
    showValue($('edit-method'), step.request.method);
    if (step.request.iterations) showValue($('arap-iterations'), step.request.iterations);
    showMethodFields();
  } else {
    const e = handlesBelow(shown);
    state.edit = {
      handle: e.handle,
      anchors: new Set(e.anchors),
      // A step still being recomputed leaves the targets where they are.
      handles: new Map(
        [...e.handles].map(([v, p]) => [v, step.positions ? vertexPosition(step.positions, v) : p]),
      ),
      rois: new Map(e.rois),
      regions: new Map(e.regions),
    };
    state.editBase = step;
  }
  state.handleTarget =
    state.edit.handle !== null ? state.edit.handles.get(state.edit.handle) : null;
  showHandleRadii();
  viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
  refreshRoi();
  updateEditInfo();
});

// The edit's request body; one handle's ROI goes as the ball the server finds itself.
function editRequest() {
  const method = $('edit-method').value;
  return editBody(state.edit, {
    method,
    laplacian: state.laplacian,
    iterations: method === 'arap' ? Number(readField($('arap-iterations'))) : null,
    roiIds: state.roiIds,
  });
}
// Each handle's region goes as its radius ("region"): the server finds the same vertices as the
// tint (state.regions, from the same balls) and moves each by the handle's displacement from the
// edit's base shape, so that the region moves as one piece, without a handle per vertex sent.
function editBody(e, { method, laplacian, iterations, roiIds }) {
  const handles = [];
  for (const [h, target] of e.handles) {
    const region = e.regions.get(h) ?? 0;
    handles.push({ vertex: h, position: [...target], ...(region > 0 ? { region } : {}) });
  }
  const body = { method, anchors: [...e.anchors].sort((a, b) => a - b), handles };
  if (e.rois.size === 1) {
    const [[center, radius]] = [...e.rois];
    body.roi = { center, radius };
  } else body.roi = roiIds;
  if (method === 'laplacian') body.laplacian = laplacian;
  if (method === 'arap') body.iterations = iterations;
  return body;
}

// An edit step of a link (url-hash.js's stepToText, read back): its edit and request, the union
// of several handles' ROIs found as the page finds them.
export async function editFromLink(fields) {
  const edit = freshEdit();
  const h = fields.handles ?? [];
  for (let j = 0; j + 3 < h.length; j += 4) edit.handles.set(h[j], [h[j + 1], h[j + 2], h[j + 3]]);
  const r = fields.rois ?? [];
  for (let j = 0; j + 1 < r.length; j += 2) edit.rois.set(r[j], r[j + 1]);
  const g = fields.regions ?? [];
  for (let j = 0; j + 1 < g.length; j += 2) edit.regions.set(g[j], g[j + 1]);
  for (const v of fields.anchors ?? []) edit.anchors.add(v);
  edit.handle = edit.handles.has(fields.handle)
    ? fields.handle
    : ([...edit.handles.keys()].at(-1) ?? null);
  const union = new Set();
  if (edit.rois.size > 1)
    for (const [center, radius] of edit.rois)
      for (const v of await roiVertices(center, radius)) union.add(v);
  const request = editBody(edit, {
    method: fields.method === 'arap' ? 'arap' : 'laplacian',
    laplacian: fields.laplacian ?? state.laplacian,
    iterations: fields.iterations ?? Number($('arap-iterations').value),
    roiIds: [...union].sort((a, b) => a - b),
  });
  return { edit, request };
}

// A drag has started moving the surface: the status names the edit being made on its base, not
// the step shown before it (until the drag's step is made, addEditStep).
export const showDragStatus = () =>
  writeStatus({ base: editBase(), method: $('edit-method').value, edit: state.edit });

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
  const baseStep = editBase();
  const base = baseStep.positions;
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
      // A frame names the base the server holds (no positions sent) and asks it to keep nothing.
      return (await stepPositions('/edit', body, baseStep, { keep: false })).positions;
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

// A drag has ended: the edit to its last targets, asked for once more as a step the server keeps
// (every vertex; ARAP from rest, as the link and a recomputation make it, so that a step's shape
// is its request's answer whatever the drag's frames were), is a step on the edit's base: in the
// place of the edit step shown when the drag continued it (with every handle so far), else
// after the step shown.
export function addEditStep() {
  const { answer: _answer, drag: _drag, ...request } = state.lastEdit;
  const base = editBase();
  const edit = cloneEdit(state.edit);
  const meshId = state.mesh.id;
  const at = userChanges();
  editChannel.submit({
    run: () => stepPositions('/edit', request, base),
    apply: ({ positions, resultId }) => {
      if (state.mesh?.id !== meshId) return;
      const shown = state.history.current;
      const step = makeStep({ kind: 'edit', request, edit, positions, resultId });
      const changes = shown.kind === 'edit' && shown.base === base;
      if (!changes && shown !== base) return writeStatus(); // another step shown meanwhile
      pickedAt = pickedOn = null; // the handles are the step's now
      // The method or iterations changed since the drag ended stay (dom.js's showValue).
      answering(at, () => (changes ? changeStep(step) : addStep(step)));
      writeHash();
    },
    fail: (error) => {
      writeStatus();
      showError(`The edit failed: ${plain(error.message)}`);
    },
  });
}

export const undo = () => goToState(state.history.index - 1);
export const redo = () => goToState(state.history.index + 1);
$('undo').addEventListener('click', undo);
$('redo').addEventListener('click', redo);

// Forgets the handles and anchors; the shape shown stays, and the next edit starts from it.
$('clear-edit').addEventListener('click', () => {
  editChannel.cancel();
  // A factorisation asked for the handles forgotten is not waited for, nor its failure shown.
  clearTimeout(prepareTimer);
  prepareTimer = null;
  ++prepareSeq;
  // None on this step and the later ones (until some are picked), even below an edit step.
  pickedAt = state.history.shown;
  pickedOn = state.history.current;
  state.edit = freshEdit();
  state.editBase = state.history.current;
  state.roiIds = [];
  state.regions = new Map();
  state.regionIds = [];
  state.handleTarget = null;
  viewer.setMarkers(null, []);
  updateColors();
  updateEditInfo();
});

// The stretch: a step after the one shown (the button), or, with a stretch step shown, a change
// of its axis or rate that step with the new values in its place, from the same base (the later
// steps recomputed on it), as a filter's control changes the filter step shown.
// What the user types wins over an answer that arrives meanwhile (dom.js's showValue); a value
// committed (Enter, Tab) while no stretch step was shown yet, only the request for one out,
// changes that step once its answer has made it (followUp), in the same undo step: the user made
// one change, a stretch with these values.
const STRETCH_FIELDS = ['stretch-axis', 'stretch-rate'];
let stretchSeq = 0; // requests submitted
let followUp = false;
function submitStretch({ change = false, key = 'stretch' } = {}) {
  if (!state.mesh) return;
  const request = {
    method: 'stretch',
    axis: $('stretch-axis').value,
    rate: Number(readField($('stretch-rate'))),
    laplacian: state.laplacian,
  };
  const shown = state.history.current;
  const replaces = change && shown.kind === 'stretch' ? shown : null;
  if (change && !replaces) {
    // The fields set for the next Stretch; or, with one's answer on its way, for that one.
    followUp = true;
    return;
  }
  const base = replaces ? replaces.base : shown;
  const meshId = state.mesh.id;
  const seq = ++stretchSeq;
  const at = userChanges();
  followUp = false; // this request carries the fields' values
  // On the filters' channel, as the other controls that make a step: an earlier answer's step
  // shown (which cancels the edit channel's frames) leaves the newest value waiting.
  editChannel.cancel();
  filterChannel.submit({
    run: () => stepPositions('/edit', request, base),
    apply: ({ positions, resultId }) => {
      if (state.mesh?.id !== meshId) return;
      // The step shown is the base, or the stretch on it this changes (or an earlier answer of
      // this made meanwhile); anything else no longer fits what is shown.
      const current = state.history.current;
      const same = replaces && current.kind === 'stretch' && current.base === base;
      if (!same && current !== base) return;
      const step = makeStep({ kind: 'stretch', request, positions, resultId });
      // A new stretch's undo step is its own (its key), which the follow-up joins.
      const made = same ? key : `stretch ${seq}`;
      answering(at, () => (same ? changeStep(step, { key: made }) : addStep(step, { key: made })));
      writeHash();
      if (followUp && seq === stretchSeq) {
        followUp = false;
        if (STRETCH_FIELDS.some((id) => changedSince($(id), at)))
          submitStretch({ change: true, key: made });
      }
    },
    fail: (error) => {
      followUp = false;
      showError(`The stretch failed: ${plain(error.message)}`);
    },
  });
}
$('stretch').addEventListener('click', () => submitStretch());
for (const id of STRETCH_FIELDS)
  $(id).addEventListener('change', () => submitStretch({ change: true }));
