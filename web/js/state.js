// What the page shows and works on, in one object that every panel reads and writes. Each field
// is declared here, set back by resetState() when a mesh opens (mesh-panel.js) and changed by
// the panel named.
import { History } from './history.js';

// An edit under way: the handle picked last, the anchors, each handle's target position, each
// handle's ROI radius (the ROI is the union of the balls) and its handle region's radius.
export const freshEdit = () => ({
  handle: null, // vertex id, or null before the first pick
  anchors: new Set(), // vertex ids held in place
  handles: new Map(), // vertex id → [x, y, z] target
  rois: new Map(), // vertex id → radius along edges
  regions: new Map(), // vertex id → its handle region's radius along edges (0: the handle alone)
});

// What belongs to the open mesh: every field as a fresh start has it.
const freshMeshState = () => ({
  // Mesh panel
  mesh: null, // the server's report of the open mesh, or null
  original: null, // Float32Array, the mesh's own positions
  openTimings: null, // {uploadMs, reportMs, glbMs, glbBytes, parseMs, firstRenderMs, reportShownMs}, for bench/bench_page.mjs
  framesAtOpen: 0, // the viewer's frame count when the mesh opened
  // What the view shows
  result: null, // Float32Array, the shown step's shape (null: the original)
  resultKind: 'original', // the shown step's kind: 'original', 'filter', 'edit' or 'stretch'
  showOriginal: false, // the Original toggle: the original shape shown instead of the result
  upAxis: 'auto', // the Up menu: 'auto', '+y', '-z', ...
  // Spectrum panel
  laplacian: 'cotan',
  mass: 'voronoi',
  requestedK: 50, // k of the job under way
  spectrum: null, // {eigenvalues, k, complete, requested}
  partialSeen: 0, // the most pairs seen of a spectrum still computing
  job: null, // {id, url, state, progress, pairs}: the spectrum job followed
  progressMax: 0, // the highest progress shown for that job
  // Eigenvectors panel: φ_i on, its values and their range
  // (min, max: the values'; range: the colour bar's ends; histogram: counts along the bar)
  eig: { on: false, i: 0, min: null, max: null, values: null, range: null, histogram: null },
  eigApplied: null, // the index whose colours are on the surface
  colorMap: 'diverging', // the colour map (plot.js's COLOR_MAPS)
  colorRange: { mode: 'auto', lo: null, hi: null }, // the colours' range (colors.js's colorRange)
  // Filters panel
  filter: null, // the last filter request body
  appliedFilter: null, // the filter of the step shown (null when it is no filter)
  rejected: new Set(), // band-reject frequencies
  // Edit panel
  edit: freshEdit(),
  history: new History(), // the operation stack and its states, which undo/redo walk
  editBase: null, // the step whose shape the edit under way starts from
  lastEdit: null, // the last edit request body
  lastEditAnswer: null, // 'roi' (the ROI's rows) or 'full'
  roiIds: [], // the ROI's vertices, ascending (the server's POST .../roi)
  regions: new Map(), // handle → the vertices moving with it (edit-panel.js's handleRegions)
  regionIds: [], // the union of the handles' regions, ascending
  handleTarget: null, // [x, y, z] where the handle is asked to go
  dragging: null, // {id, pointerId, point, moved}: the handle drag under way
});

export const state = {
  ...freshMeshState(),
  // The page's own, kept from mesh to mesh
  panel: 'mesh', // the panel opened last (data-panel of index.html's <details>)
  restoring: false, // applying a URL hash: the hash is not rewritten meanwhile
  roiUpdates: 0, // ROIs applied, for bench/bench_page.mjs
  lighting: 'lit', // the Light menu: 'lit', 'matcap' or 'unlit' (viewer.setLighting)
};

// The panels' own resets (their controls back to the page's defaults), run by resetState().
const resets = [];
export const onReset = (reset) => resets.push(reset);

// A fresh start for the next mesh: nothing of the previous one's state or controls survives.
export function resetState() {
  Object.assign(state, freshMeshState());
  for (const reset of resets) reset();
}
