// The lapmesh page: loading, report, spectrum, eigenvector colouring, filters, editing, URL
// state, log. Everything the browser tests read goes through window.lapmesh.state().
import * as THREE from 'three';
import { Api, ApiError, Channel } from './api.js';
import { Viewer, BASE_COLOR } from './viewer.js';
import { SpectrumPlot, diverging, colorPosition, srgbToLinear } from './plot.js';

const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------------------------------------
// Log, banner, token prompt

const logList = $('log');
let logCount = 0;
const serverMs = { filter: [], edit: [], eig: [] };
function log({ method, path, status, serverMs: server, totalMs, bytes, error }) {
  const kind = path.includes('/filter') ? 'filter' : path.includes('/edit') ? 'edit' : path.includes('/eigenvectors/') ? 'eig' : null;
  if (kind && server !== undefined && serverMs[kind].length < 1000) serverMs[kind].push(server);
  const li = document.createElement('li');
  const parts = [`${method} ${path.replace(/[0-9a-f]{32}/, (id) => id.slice(0, 6) + '…')}`, String(status)];
  if (server !== undefined) parts.push(`server ${server.toFixed(1)} ms`);
  if (totalMs !== undefined) parts.push(`total ${totalMs.toFixed(1)} ms`);
  if (bytes) parts.push(bytes > 10240 ? `${(bytes / 1024).toFixed(0)} kB` : `${bytes} B`);
  if (error) { parts.push(error); li.className = 'error'; }
  li.textContent = parts.join(' · ');
  logList.prepend(li);
  while (logList.children.length > 200) logList.lastChild.remove();
  ++logCount;
}
function note(text, isError = false) {
  const li = document.createElement('li');
  li.textContent = text;
  if (isError) li.className = 'error';
  logList.prepend(li);
}

function showError(message) {
  $('banner-text').textContent = message;
  $('banner').hidden = false;
  note(message, true);
}
function clearError() { $('banner').hidden = true; }
$('banner-close').addEventListener('click', clearError);

let tokenPromise = null;
let tokenPrompts = 0;
function askToken(reason) {
  if (tokenPromise) return tokenPromise;
  ++tokenPrompts;
  const dialog = $('token-dialog');
  $('token-reason').textContent = reason;
  $('token-input').value = '';
  tokenPromise = new Promise((resolve) => {
    $('token-form').onsubmit = () => {
      const token = $('token-input').value.trim();
      tokenPromise = null;
      resolve(token);
    };
  });
  dialog.showModal();
  return tokenPromise;
}

const api = new Api({ log, askToken });

// ---------------------------------------------------------------------------------------------
// State

const state = {
  features: { roi: false },   // what this server offers beyond the base API (GET /api)
  mesh: null,                 // the mesh report
  original: null,             // Float32Array, the mesh's own positions
  result: null,               // Float32Array, the last filter/edit answer (null: the original)
  resultKind: 'original',
  showOriginal: false,
  laplacian: 'cotan',
  mass: 'voronoi',
  requestedK: 50,
  spectrum: null,             // {eigenvalues, k, complete}
  job: null,                  // {id, state, progress}
  progressMax: 0,
  eig: { on: false, i: 0, min: null, max: null },
  filter: null,               // the last filter request body
  rejected: new Set(),
  panel: 'mesh',
  edit: freshEdit(),
  history: [],
  historyIndex: -1,
  lastEdit: null,             // the last edit request body
  lastEditAnswer: null,       // 'roi' or 'full'
  roiIds: [],
  roiUpdates: 0,              // ROIs applied, for bench/bench_page.mjs
  handleTarget: null,
  dragging: null,
  restoring: false,
};

function freshEdit() { return { handle: null, anchors: new Set(), handles: new Map(), rois: new Map() }; }
function cloneEdit(edit) {
  return { handle: edit.handle, anchors: new Set(edit.anchors), handles: new Map([...edit.handles].map(([v, p]) => [v, [...p]])),
    rois: new Map(edit.rois) };
}

const positionsGate = { applied: 0, next: 0 };
const filterChannel = new Channel(positionsGate);
const editChannel = new Channel(positionsGate);
const eigChannel = new Channel();

const viewer = new Viewer($('view'), { beforeControls: installPointerHandlers });
const plot = new SpectrumPlot($('plot'), { onClick: toggleReject });

const meshPath = (suffix = '') => `/api/meshes/${state.mesh.id}${suffix}`;
// Filter and edit answers: positions as float32 (the whole mesh, or an ROI's rows).
async function postFloat32(path, body) {
  const { body: buffer } = await api.request('POST', path, { body, accept: 'application/octet-stream', as: 'arraybuffer' });
  return new Float32Array(buffer);
}
const spectrumPath = (suffix = '') => `${meshPath(`/spectra/${state.laplacian}`)}${suffix}?mass=${state.mass}`;

// ---------------------------------------------------------------------------------------------
// Loading

async function detectFeatures() {
  try {
    const { body } = await api.request('GET', '/api');
    const paths = new Set(body.routes.map((r) => r.path));
    state.features.roi = paths.has('/api/meshes/{id}/roi');
  } catch (error) { showError(error.message); }
}

async function refreshStored(selectId) {
  try {
    const { body } = await api.request('GET', '/api/meshes?limit=1000');  // the largest page
    const select = $('stored-select');
    select.replaceChildren(new Option('—', ''));
    for (const mesh of body.meshes) select.add(new Option(`${mesh.name} (${mesh.vertices.toLocaleString('en')} v)`, mesh.id));
    if (selectId) select.value = selectId;
  } catch (error) { showError(error.message); }
}

async function uploadFile(file, name = file.name) {
  clearError();
  const progress = $('upload-progress');
  progress.hidden = false;
  progress.value = 0;
  try {
    const report = await api.upload(file, name, (fraction) => { progress.value = fraction; });
    progress.value = 1;
    note(`uploaded ${name}: ${report.vertices} vertices`);
    await openMesh(report.id);
    refreshStored(report.id);
  } catch (error) {
    showError(error instanceof ApiError ? `${name}: ${error.message}` : `${name}: ${error.message}`);
  } finally {
    progress.hidden = true;
  }
}

let openSeq = 0;
async function openMesh(id, restore = null) {
  const seq = ++openSeq;
  clearError();
  filterChannel.cancel();
  editChannel.cancel();
  eigChannel.cancel();
  stopJob();
  try {
    const t0 = performance.now();
    const { body: report } = await api.request('GET', `/api/meshes/${id}`);
    const t1 = performance.now();
    const { body: glb } = await api.request('GET', `/api/meshes/${id}/mesh.glb`, { as: 'arraybuffer' });
    const t2 = performance.now();
    if (seq !== openSeq) return;
    state.mesh = report;
    const count = await viewer.loadGlb(glb);
    const t3 = performance.now();
    viewer.render(); // the first frame uploads the geometry to the GPU
    state.openTimings = { reportMs: t1 - t0, glbMs: t2 - t1, glbBytes: glb.byteLength, parseAndBvhMs: t3 - t2,
      firstRenderMs: performance.now() - t3 };
    state.framesAtOpen = viewer.frames;
    if (count !== report.vertices) note(`warning: the GLB has ${count} vertices, the report ${report.vertices}`, true);
    state.original = new Float32Array(viewer.positions);
    updateCompare();
    state.result = null;
    state.resultKind = 'original';
    state.filter = null;
    state.appliedFilter = null;
    state.rejected = new Set();
    $('filter-info').textContent = '';
    $('reject-text').value = '';
    state.spectrum = null;
    state.eig = { on: false, i: 0, min: null, max: null };
    state.edit = freshEdit();
    state.roiIds = [];
    state.handleTarget = null;
    state.history = [{ positions: state.original, edit: freshEdit() }];
    state.historyIndex = 0;
    state.adjacency = null;
    eigCache.clear();
    $('drop-hint').hidden = true;
    $('show-original').checked = false;
    state.showOriginal = false;
    renderReport(report);
    updateRoiLabel();
    writeHash();
    $('k').max = Math.min(500, report.vertices - 1);
    if (restore) {
      state.laplacian = restore.laplacian ?? state.laplacian;
      state.mass = restore.mass ?? state.mass;
      $('laplacian').value = state.laplacian;
      $('mass').value = state.mass;
    }
    if (![...$('stored-select').options].some((o) => o.value === id)) await refreshStored(id);
    $('stored-select').value = id;
    viewer.setMarkers(null, []);
    updateColors();
    updateEditInfo();
    await loadStoredSpectrum();
    if (restore) await applyRestore(restore);
    writeHash();
  } catch (error) {
    showError(error.message);
  }
}

function renderReport(report) {
  const rows = [
    ['name', report.name], ['format', report.format], ['vertices', report.vertices], ['faces', report.faces],
    ['components', report.components], ['boundary loops', report.boundary_loops],
    ['non-manifold edges', report.non_manifold_edges], ['non-manifold vertices', report.non_manifold_vertices],
    ['degenerate faces', report.degenerate_faces], ['welded vertices', report.welded_vertices],
    ['unreferenced vertices removed', report.removed_unreferenced_vertices],
    ['area', report.area.toPrecision(5)],
    ['bbox', `${report.bbox.min.map((x) => x.toFixed(3)).join(', ')} → ${report.bbox.max.map((x) => x.toFixed(3)).join(', ')}`],
  ];
  const table = document.createElement('table');
  for (const [label, value] of rows) {
    const tr = table.insertRow();
    tr.insertCell().textContent = label;
    const cell = tr.insertCell();
    cell.textContent = typeof value === 'number' ? value.toLocaleString('en') : value;
    cell.dataset.field = label;
  }
  const box = $('report');
  box.replaceChildren(table);
  for (const warning of report.warnings) {
    const p = document.createElement('p');
    p.className = 'warning small';
    p.textContent = `⚠ ${warning}`;
    box.append(p);
  }
}

$('file-input').addEventListener('change', (event) => {
  const file = event.target.files[0];
  if (file) uploadFile(file);
  event.target.value = '';
});
$('sample-select').addEventListener('change', async (event) => {
  const name = event.target.value;
  if (!name) return;
  event.target.value = '';
  try {
    const response = await fetch(`/samples/${name}`);
    if (!response.ok) throw new Error(`the sample ${name} is not served (${response.status})`);
    await uploadFile(await response.blob(), name);
  } catch (error) { showError(error.message); }
});
$('stored-select').addEventListener('focus', () => refreshStored(state.mesh?.id));
$('stored-select').addEventListener('change', (event) => { if (event.target.value) openMesh(event.target.value); });
const viewport = $('viewport');
viewport.addEventListener('dragover', (event) => { event.preventDefault(); viewport.classList.add('drop'); });
viewport.addEventListener('dragleave', () => viewport.classList.remove('drop'));
viewport.addEventListener('drop', (event) => {
  event.preventDefault();
  viewport.classList.remove('drop');
  const file = event.dataTransfer.files[0];
  if (file) uploadFile(file);
});

// ---------------------------------------------------------------------------------------------
// Spectrum

async function loadStoredSpectrum() {
  state.spectrum = null;
  updateSpectrumUi();
  try {
    const { response, body } = await api.request('GET', spectrumPath(), { allowStatus: [404] });
    if (response.status === 404) return;
    setSpectrum(body);
    // A job is still computing it (progressive spectra): join that job to follow its progress.
    if (body.complete === false && !state.job) {
      $('k').value = body.requested_k ?? body.k;
      await computeSpectrum();
    }
  } catch (error) { showError(error.message); }
}

function setSpectrum(body) {
  state.spectrum = { eigenvalues: body.eigenvalues, k: body.eigenvalues.length, complete: body.complete !== false,
    requested: body.requested_k ?? body.k };
  if (!state.spectrum.complete) state.partialSeen = Math.max(state.partialSeen ?? 0, body.eigenvalues.length);
  updateSpectrumUi();
}

function updateSpectrumUi() {
  const count = state.spectrum ? state.spectrum.eigenvalues.length : 0;
  const requested = state.job ? state.requestedK : count;
  for (const [slider, number] of [['eig-slider', 'eig-number'], ['lowpass-slider', 'lowpass-number']]) {
    const min = slider === 'eig-slider' ? 0 : 1;
    const max = Math.max(min, slider === 'eig-slider' ? count - 1 : count);
    $(slider).max = max; $(number).max = max;
    $(slider).disabled = $(number).disabled = count === 0;
  }
  if (count && !state.filter) { $('lowpass-slider').value = count; $('lowpass-number').value = count; }
  $('eig-info').textContent = count ? `λ_${state.eig.i} = ${state.spectrum.eigenvalues[state.eig.i]?.toPrecision(6) ?? '…'}`
    + ` (${count}${state.spectrum.complete ? '' : ` of ${state.spectrum.requested}, computing`} pairs)` : 'Compute the spectrum first.';
  buildGains(count);
  drawPlot(requested);
}

function drawPlot(requested) {
  const lowpass = state.filter?.type === 'lowpass' ? state.filter.k : null;
  plot.set({ eigenvalues: state.spectrum ? state.spectrum.eigenvalues : [], rejected: state.rejected,
    lowpass, current: state.eig.on ? state.eig.i : null, requested: requested ?? (state.job ? state.requestedK : 0) });
}

let jobTimer = null;
function stopJob() {
  if (jobTimer) clearTimeout(jobTimer);
  jobTimer = null;
  state.job = null;
  $('cancel').disabled = true;
}

async function computeSpectrum() {
  if (!state.mesh) return;
  clearError();
  const k = Number($('k').value);
  state.requestedK = k;
  try {
    const { response, body } = await api.request('POST', meshPath('/spectra'),
      { body: { laplacian: state.laplacian, mass: state.mass, k } });
    if (response.status === 200) {
      setJobProgress(1, 'stored');
      setSpectrum(body);
      return;
    }
    state.job = { id: body.job.id, url: body.job.url, state: body.job.state, progress: body.job.progress, pairs: 0 };
    state.progressMax = 0;
    $('cancel').disabled = false;
    setJobProgress(body.job.progress, body.job.state);
    updateSpectrumUi();
    pollJob(state.job, state.mesh.id);
  } catch (error) { showError(error.message); }
}

function setJobProgress(progress, text) {
  state.progressMax = Math.max(state.progressMax, progress);
  $('job-progress').value = progress;
  $('job-text').textContent = `${Math.round(progress * 100)} % ${text ?? ''}`;
}

async function pollJob(job, meshId) {
  if (state.job !== job || state.mesh?.id !== meshId) return;
  try {
    const { body } = await api.request('GET', job.url ?? `/api/jobs/${job.id}`);
    if (state.job !== job) return;
    job.state = body.state;
    job.progress = body.progress;
    if (body.state === 'done') {
      stopJob();
      setJobProgress(1, 'done');
      await loadStoredSpectrum();
      return;
    }
    if (body.state === 'failed' || body.state === 'cancelled') {
      stopJob();
      setJobProgress(body.progress, body.state);
      if (body.state === 'failed') showError(`spectrum: ${body.message}`);
      // The pairs shown while it ran are gone with the job: show what the server has now.
      await loadStoredSpectrum();
      return;
    }
    setJobProgress(body.progress, `${body.state}${body.message ? ` — ${body.message}` : ''}`);
    // Progressive spectra: the pairs locked so far are readable while the job runs.
    if (typeof body.pairs === 'number' && body.pairs > job.pairs) {
      job.pairs = body.pairs;
      const { response, body: partial } = await api.request('GET', spectrumPath(), { allowStatus: [404] });
      if (response.status === 200 && state.job === job) setSpectrum(partial);
    }
  } catch (error) {
    showError(error.message);
    stopJob();
    return;
  }
  jobTimer = setTimeout(() => pollJob(job, meshId), 200);
}

$('compute').addEventListener('click', computeSpectrum);
$('cancel').addEventListener('click', async () => {
  if (!state.job) return;
  try { await api.request('DELETE', `/api/jobs/${state.job.id}`); } catch (error) { showError(error.message); }
});
$('laplacian').addEventListener('change', () => { state.laplacian = $('laplacian').value; afterOperatorChange(); });
$('mass').addEventListener('change', () => { state.mass = $('mass').value; afterOperatorChange(); });
async function afterOperatorChange() {
  stopJob();
  eigCache.clear();
  state.eig.on = false;
  $('eig-on').checked = false;
  updateColors();
  writeHash();
  if (state.mesh) await loadStoredSpectrum();
}

// ---------------------------------------------------------------------------------------------
// Eigenvector colouring (client-side map from float32 values)

const eigCache = new Map();
async function fetchEigenvector(i) {
  const key = `${state.laplacian}/${state.mass}/${i}`;
  if (eigCache.has(key)) return eigCache.get(key);
  const { body } = await api.request('GET', spectrumPath(`/eigenvectors/${i}`), { accept: 'application/octet-stream', as: 'arraybuffer' });
  const values = new Float32Array(body);
  eigCache.set(key, values);
  if (eigCache.size > 32) eigCache.delete(eigCache.keys().next().value);
  return values;
}

function setEigen(i, { on = true } = {}) {
  if (!state.spectrum) return;
  i = Math.max(0, Math.min(state.spectrum.eigenvalues.length - 1, Math.round(i)));
  state.eig.i = i;
  state.eig.on = on;
  $('eig-on').checked = on;
  $('eig-slider').value = i;
  $('eig-number').value = i;
  updateSpectrumUi();
  writeHash();
  if (!on) { updateColors(); return; }
  const meshId = state.mesh.id;
  eigChannel.submit({
    run: () => fetchEigenvector(i),
    apply: (values) => {
      if (state.mesh?.id !== meshId || state.eig.i !== i) return;
      state.eig.values = values;
      updateColors();
      state.eigApplied = i;
    },
    fail: (error) => showError(`eigenvector ${i}: ${error.message}`),
  });
}

function colorsForEigen(values) {
  let min = Infinity, max = -Infinity;
  for (const v of values) { if (v < min) min = v; if (v > max) max = v; }
  state.eig.min = min;
  state.eig.max = max;
  const colors = new Float32Array(values.length * 3);
  for (let j = 0; j < values.length; ++j) {
    const c = diverging(colorPosition(values[j], min, max));
    // The map is defined in sRGB; vertex colours are in three.js's linear working space.
    colors[3 * j] = srgbToLinear(c[0]);
    colors[3 * j + 1] = srgbToLinear(c[1]);
    colors[3 * j + 2] = srgbToLinear(c[2]);
  }
  return colors;
}

function drawColorbar(min, max) {
  const canvas = $('colorbar-canvas');
  const g = canvas.getContext('2d');
  for (let x = 0; x < canvas.width; ++x) {
    const c = diverging(x / (canvas.width - 1));
    g.fillStyle = `rgb(${c.map((v) => Math.round(v * 255)).join(',')})`;
    g.fillRect(x, 0, 1, canvas.height);
  }
  $('colorbar-min').textContent = formatValue(min);
  $('colorbar-max').textContent = formatValue(max);
  $('colorbar-label').textContent = `φ${state.eig.i}`;
  $('colorbar').hidden = false;
}
const formatValue = (v) => (Math.abs(v) >= 0.01 && Math.abs(v) < 1000 ? v.toFixed(3) : v.toExponential(2));

// The surface's colours: the ROI tint while editing, else φ_i, else the base colour.
function updateColors() {
  if (!state.mesh) return;
  const n = viewer.vertexCount;
  if (state.panel === 'edit' && state.roiIds.length) {
    const colors = new Float32Array(n * 3);
    const tint = new THREE.Color().setRGB(1.0, 0.62, 0.25, THREE.SRGBColorSpace);
    for (let j = 0; j < n; ++j) colors.set([BASE_COLOR.r, BASE_COLOR.g, BASE_COLOR.b], 3 * j);
    for (const v of state.roiIds) colors.set([tint.r, tint.g, tint.b], 3 * v);
    viewer.setColors(colors);
    $('colorbar').hidden = true;
    return;
  }
  if (state.eig.on && state.eig.values && state.eig.values.length === n) {
    viewer.setColors(colorsForEigen(state.eig.values));
    drawColorbar(state.eig.min, state.eig.max);
    return;
  }
  viewer.fillColor(BASE_COLOR);
  $('colorbar').hidden = true;
}

$('eig-slider').addEventListener('input', () => setEigen(Number($('eig-slider').value)));
$('eig-number').addEventListener('change', () => setEigen(Number($('eig-number').value)));
$('eig-on').addEventListener('change', () => setEigen(state.eig.i, { on: $('eig-on').checked }));

// ---------------------------------------------------------------------------------------------
// Filters

function submitFilter(filter) {
  if (!state.mesh) return;
  const spectral = ['lowpass', 'bandreject', 'transfer', 'heat'].includes(filter.type);
  const body = spectral ? { ...filter, laplacian: state.laplacian, mass: state.mass } : filter;
  state.filter = body;
  writeHash();
  drawPlot();
  const meshId = state.mesh.id;
  filterChannel.submit({
    run: () => postFloat32(meshPath('/filter'), body),
    apply: (positions) => {
      if (state.mesh?.id !== meshId) return;
      state.appliedFilter = body;
      showResult(positions, 'filter');
      $('filter-info').textContent = `shown: ${describeFilter(body)}`;
    },
    fail: (error) => showError(`${filter.type}: ${error.message}`),
  });
}

function describeFilter(f) {
  switch (f.type) {
    case 'lowpass': return `low-pass, first ${f.k} frequencies`;
    case 'bandreject': return `band-reject ${f.frequencies.join(', ')}`;
    case 'heat': return `heat kernel t = ${f.t.toExponential(2)}`;
    case 'transfer': return 'band gains';
    default: return `${f.type}, ${f.iterations} iterations`;
  }
}

function showResult(positions, kind) {
  state.result = positions;
  state.resultKind = kind;
  if (!state.showOriginal) viewer.setPositions(positions);
  if (state.edit.handle !== null || state.edit.anchors.size) viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
}

function resetToOriginal() {
  filterChannel.cancel();
  editChannel.cancel();
  state.filter = null;
  state.appliedFilter = null;
  state.rejected = new Set();
  $('reject-text').value = '';
  state.result = null;
  state.resultKind = 'original';
  viewer.setPositions(state.original);
  $('filter-info').textContent = '';
  updateSpectrumUi();
  writeHash();
}

const lowpass = (k) => { $('lowpass-slider').value = k; $('lowpass-number').value = k; submitFilter({ type: 'lowpass', k: Number(k) }); };
$('lowpass-slider').addEventListener('input', () => lowpass($('lowpass-slider').value));
$('lowpass-number').addEventListener('change', () => lowpass($('lowpass-number').value));

function toggleReject(i) {
  if (!state.spectrum) return;
  if (state.rejected.has(i)) state.rejected.delete(i); else state.rejected.add(i);
  applyReject();
}
function applyReject() {
  const frequencies = [...state.rejected].sort((a, b) => a - b);
  $('reject-text').value = frequencies.join(', ');
  if (!frequencies.length) { resetToOriginal(); return; }
  submitFilter({ type: 'bandreject', frequencies });
}
function rejectFromText() {
  const count = state.spectrum ? state.spectrum.eigenvalues.length : 0;
  const ids = $('reject-text').value.split(/[\s,;]+/).filter(Boolean).map(Number);
  const bad = ids.filter((i) => !Number.isInteger(i) || i < 0 || i >= count);
  if (bad.length) { showError(`frequencies must be integers in [0, ${count - 1}]: ${bad.join(', ')}`); return; }
  state.rejected = new Set(ids);
  applyReject();
}
$('reject-apply').addEventListener('click', rejectFromText);
$('reject-text').addEventListener('keydown', (event) => { if (event.key === 'Enter') rejectFromText(); });
$('reject-clear').addEventListener('click', () => { state.rejected = new Set(); applyReject(); });

const heatT = () => Math.pow(10, Number($('heat-slider').value));
$('heat-slider').addEventListener('input', () => {
  $('heat-value').textContent = heatT().toExponential(1);
  submitFilter({ type: 'heat', t: heatT() });
});
$('heat-value').textContent = heatT().toExponential(1);

const BANDS = 4;
let gainsBuiltFor = -1;
function buildGains(count) {
  if (count === gainsBuiltFor) return;
  gainsBuiltFor = count;
  const box = $('gains');
  box.replaceChildren();
  if (!count) return;
  for (let b = 0; b < BANDS; ++b) {
    const from = Math.floor((b * count) / BANDS), to = Math.floor(((b + 1) * count) / BANDS) - 1;
    const label = document.createElement('label');
    label.textContent = `${from}–${to}`;
    label.htmlFor = `gain-${b}`;
    const input = Object.assign(document.createElement('input'), { type: 'range', id: `gain-${b}`, min: 0, max: 3, step: 0.05, value: 1 });
    const out = document.createElement('output');
    out.textContent = '1.00';
    input.addEventListener('input', () => { out.textContent = Number(input.value).toFixed(2); submitGains(count); });
    box.append(label, input, out);
  }
}
function submitGains(count) {
  const gains = [];
  for (let b = 0; b < BANDS; ++b) {
    const from = Math.floor((b * count) / BANDS), to = Math.floor(((b + 1) * count) / BANDS);
    for (let i = from; i < to; ++i) gains[i] = Number($(`gain-${b}`).value);
  }
  submitFilter({ type: 'transfer', gains });
}

// Sets the controls to a filter request's values (a restored link): what the page shows is what
// it asks for.
function showFilterControls(filter) {
  const set = (id, value) => { if (value !== undefined) $(id).value = value; };
  switch (filter.type) {
    case 'lowpass': set('lowpass-slider', filter.k); set('lowpass-number', filter.k); break;
    case 'bandreject':
      state.rejected = new Set(filter.frequencies);
      $('reject-text').value = [...state.rejected].sort((a, b) => a - b).join(', ');
      break;
    case 'heat':
      set('heat-slider', Math.log10(filter.t));
      $('heat-value').textContent = Number(filter.t).toExponential(1);
      break;
    case 'transfer': {
      const count = state.spectrum ? state.spectrum.eigenvalues.length : 0;
      buildGains(count);
      for (let b = 0; b < BANDS && count; ++b) {
        const gain = filter.gains?.[Math.floor((b * count) / BANDS)];
        if (gain === undefined || !$(`gain-${b}`)) continue;
        $(`gain-${b}`).value = gain;
        $(`gain-${b}`).nextElementSibling.textContent = Number(gain).toFixed(2);
      }
      break;
    }
    default:
      set('smooth-type', filter.type);
      set('smooth-weights', filter.weights);
      set('smooth-iterations', filter.iterations);
      set('smooth-lambda', filter.lambda);
      set('smooth-mu', filter.mu);
      $('smooth-t').value = filter.t ?? '';
  }
}

function smoothingRequest() {
  const type = $('smooth-type').value;
  const body = { type, weights: $('smooth-weights').value, iterations: Number($('smooth-iterations').value) };
  if (type !== 'laplacian_implicit') body.lambda = Number($('smooth-lambda').value);
  if (type === 'taubin') body.mu = Number($('smooth-mu').value);
  if (type === 'laplacian_implicit' && $('smooth-t').value !== '') body.t = Number($('smooth-t').value);
  return body;
}
$('smooth-apply').addEventListener('click', () => submitFilter(smoothingRequest()));
$('reset-original').addEventListener('click', resetToOriginal);

// ---------------------------------------------------------------------------------------------
// Editing: pick a handle, ROI, anchors, drag, undo/redo

const roiRadius = () => Number($('roi-slider').value) * (viewer.radius || 1);
function updateRoiLabel() { $('roi-value').textContent = viewer.radius ? roiRadius().toPrecision(3) : ''; }
$('roi-slider').addEventListener('input', () => {
  updateRoiLabel();
  if (state.edit.handle !== null) { state.edit.rois.set(state.edit.handle, roiRadius()); refreshRoi(); }
});

function adjacency() {
  if (state.adjacency) return state.adjacency;
  const index = viewer.mesh.geometry.index.array;
  const n = viewer.vertexCount;
  const lists = Array.from({ length: n }, () => new Set());
  for (let f = 0; f < index.length; f += 3) {
    const [a, b, c] = [index[f], index[f + 1], index[f + 2]];
    lists[a].add(b); lists[a].add(c); lists[b].add(a); lists[b].add(c); lists[c].add(a); lists[c].add(b);
  }
  state.adjacency = lists.map((s) => [...s]);
  return state.adjacency;
}

// Vertices within `radius` along edges of `center` (the server's ROI definition), on the
// original positions; a binary-heap Dijkstra.
function roiAround(center, radius) {
  const p = state.original;
  const adj = adjacency();
  const dist = new Map([[center, 0]]);
  const heap = [[0, center]];
  const push = (item) => { heap.push(item); let i = heap.length - 1; while (i > 0) { const up = (i - 1) >> 1; if (heap[up][0] <= heap[i][0]) break; [heap[up], heap[i]] = [heap[i], heap[up]]; i = up; } };
  const pop = () => { const top = heap[0]; const last = heap.pop(); if (heap.length) { heap[0] = last; let i = 0; for (;;) { const l = 2 * i + 1, r = l + 1; let m = i; if (l < heap.length && heap[l][0] < heap[m][0]) m = l; if (r < heap.length && heap[r][0] < heap[m][0]) m = r; if (m === i) break; [heap[m], heap[i]] = [heap[i], heap[m]]; i = m; } } return top; };
  const done = new Set();
  while (heap.length) {
    const [d, v] = pop();
    if (done.has(v)) continue;
    done.add(v);
    for (const w of adj[v]) {
      const dx = p[3 * w] - p[3 * v], dy = p[3 * w + 1] - p[3 * v + 1], dz = p[3 * w + 2] - p[3 * v + 2];
      const nd = d + Math.hypot(dx, dy, dz);
      if (nd <= radius && nd < (dist.get(w) ?? Infinity)) { dist.set(w, nd); push([nd, w]); }
    }
  }
  return [...done];
}

const serverRois = new Map();
async function roiIds(center, radius) {
  if (!state.features.roi) return roiAround(center, radius);
  const key = `${center}/${radius}`;
  if (!serverRois.has(key)) {
    const { body } = await api.request('POST', meshPath('/roi'), { body: { center, radius } });
    serverRois.set(key, body.vertices);
  }
  return serverRois.get(key);
}

let roiSeq = 0;
async function refreshRoi() {
  const seq = ++roiSeq;
  const union = new Set();
  try {
    for (const [center, radius] of state.edit.rois) for (const v of await roiIds(center, radius)) union.add(v);
  } catch (error) { showError(error.message); return; }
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
function prepareEdit() {
  clearTimeout(prepareTimer);
  if (state.edit.handle === null || !state.features.roi || !state.roiIds.length || $('edit-method').value !== 'laplacian') return;
  prepareTimer = setTimeout(() => {
    prepareTimer = null;
    const body = { ...editRequest(), answer: 'roi' };
    ++preparesOut;
    preparing = postFloat32(meshPath('/edit'), body)
      .then(() => {}, () => {}) // a failure shows on the drag's own request
      .finally(() => { --preparesOut; });
  }, 150);
}
$('edit-method').addEventListener('change', prepareEdit);

function updateEditInfo() {
  const e = state.edit;
  $('edit-info').textContent = e.handle === null ? 'No handle yet: click the surface.'
    : `handle ${e.handle} · ROI ${state.roiIds.length} vertices · ${e.anchors.size} anchors · ${e.handles.size} handles`;
  $('undo').disabled = state.historyIndex <= 0;
  $('redo').disabled = state.historyIndex >= state.history.length - 1;
}

function currentPositions() { return state.result ?? state.original; }
const vertexPosition = (positions, v) => [positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]];

function pickVertex(event) {
  const hit = viewer.pick(event);
  if (!hit) return;
  const v = hit.vertex;
  const e = state.edit;
  showEditBase();
  if (event.shiftKey) {
    if (e.anchors.has(v)) e.anchors.delete(v); else e.anchors.add(v);
  } else {
    e.handle = v;
    if (!e.handles.has(v)) e.handles.set(v, vertexPosition(editBase(), v));
    if (!e.rois.has(v)) e.rois.set(v, roiRadius());
    state.handleTarget = e.handles.get(v);
  }
  viewer.setMarkers(e.handle, [...e.anchors]);
  refreshRoi();
}

const currentEntry = () => state.history[state.historyIndex];
// A filter's or the stretch's result on the screen gives way to what edits change before the
// first pick, so that the handle starts where it is shown and the answers fit the surface around.
function showEditBase() {
  if (state.resultKind === 'original' || state.resultKind === 'edit') return;
  const base = editBase();
  const fromOriginal = base === state.original;
  note(`Editing ${fromOriginal ? 'the original shape' : 'the last edit'}: the ${state.resultKind} result gives way (${
    state.resultKind === 'stretch' ? 'undo brings it back' : 'apply the filter again after editing'}).`);
  filterChannel.cancel();
  state.filter = null;
  state.appliedFilter = null;
  $('filter-info').textContent = '';
  state.result = fromOriginal ? null : new Float32Array(base);
  state.resultKind = fromOriginal ? 'original' : 'edit';
  if (!state.showOriginal) viewer.setPositions(base);
  writeHash();
}
// What an edit changes: the server edits the stored (rest) mesh, so an edit's answer fits the
// original or an earlier edit of it, not a preset's result (the stretch is an edit of its own,
// with every vertex in its ROI): after a preset, edits start from the original shape again.
const editBase = () => (currentEntry().preset ? state.original : currentEntry().positions);

function editRequest() {
  const e = state.edit;
  const method = $('edit-method').value;
  const body = { method, anchors: [...e.anchors].sort((a, b) => a - b),
    handles: [...e.handles].map(([vertex, position]) => ({ vertex, position: [...position] })) };
  if (e.rois.size === 1) { const [[center, radius]] = [...e.rois]; body.roi = { center, radius }; } else body.roi = state.roiIds;
  if (method === 'laplacian') body.laplacian = state.laplacian;
  if (method === 'arap') body.iterations = Number($('arap-iterations').value);
  return body;
}

let dragCount = 0;
let editRows = { base: null, roi: null, positions: null };
function submitEdit() {
  const body = editRequest();
  const useRoi = state.features.roi && state.roiIds.length > 0;
  if (useRoi) { body.answer = 'roi'; body.drag = state.dragging?.id ?? 'none'; }
  state.lastEdit = body;
  const base = editBase();
  const roi = state.roiIds;
  const meshId = state.mesh.id;
  // A drag starting before its factorisation was asked for factorises itself.
  if (prepareTimer) { clearTimeout(prepareTimer); prepareTimer = null; }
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
        if (editRows.base !== base || editRows.roi !== roi) editRows = { base, roi, positions: new Float32Array(base) };
        const positions = editRows.positions;
        for (let j = 0; j < roi.length; ++j) {
          const v = 3 * roi[j];
          positions[v] = answer[3 * j]; positions[v + 1] = answer[3 * j + 1]; positions[v + 2] = answer[3 * j + 2];
        }
        const fresh = state.result !== positions;
        state.result = positions;
        state.lastEditAnswer = 'roi';
        if (!state.showOriginal) { if (fresh) viewer.setPositions(positions); else viewer.setRows(roi, answer); }
      } else {
        state.result = answer;
        state.lastEditAnswer = 'full';
        if (!state.showOriginal) viewer.setPositions(answer);
      }
      state.resultKind = 'edit';
      if (!state.dragging) viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
    },
    fail: (error) => showError(`edit: ${error.message}`),
  });
}

function pushHistory(positions, { preset = false } = {}) {
  state.history.splice(state.historyIndex + 1);
  state.history.push({ positions: new Float32Array(positions), edit: cloneEdit(state.edit), preset });
  if (state.history.length > 50) state.history.shift();
  state.historyIndex = state.history.length - 1;
  updateEditInfo();
}

function restoreHistory(index) {
  if (index < 0 || index >= state.history.length) return;
  editChannel.cancel();
  state.historyIndex = index;
  const entry = state.history[index];
  state.edit = cloneEdit(entry.edit);
  state.result = index === 0 ? null : new Float32Array(entry.positions);
  state.resultKind = index === 0 ? 'original' : entry.preset ? 'stretch' : 'edit';
  viewer.setPositions(entry.positions);
  viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
  state.handleTarget = state.edit.handle !== null ? state.edit.handles.get(state.edit.handle) : null;
  refreshRoi();
  updateEditInfo();
}
const undo = () => restoreHistory(state.historyIndex - 1);
const redo = () => restoreHistory(state.historyIndex + 1);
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
  const body = { method: 'stretch', axis: $('stretch-axis').value, rate: Number($('stretch-rate').value), laplacian: state.laplacian };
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
  } catch (error) { showError(`stretch: ${error.message}`); }
});

// Registered before OrbitControls' own listeners, so a press on the handle turns orbiting off
// before the controls see it.
function installPointerHandlers(canvas) {
  let down = null;
  canvas.addEventListener('pointerdown', (event) => {
    if (event.button !== 0 || !state.mesh || state.panel !== 'edit') return;
    const e = state.edit;
    if (e.handle !== null && viewer.handleMarker) {
      const screen = viewer.toScreen(viewer.handleMarker.position);
      const rect = canvas.getBoundingClientRect();
      if (Math.hypot(event.clientX - rect.left - screen.x, event.clientY - rect.top - screen.y) < 14 && !event.shiftKey) {
        viewer.controls.enabled = false;
        canvas.setPointerCapture(event.pointerId);
        state.dragging = { id: `${Date.now().toString(36)}-${++dragCount}`, pointerId: event.pointerId,
          point: viewer.handleMarker.position.clone() };
        return;
      }
    }
    down = { x: event.clientX, y: event.clientY };
  });
  canvas.addEventListener('pointermove', (event) => {
    const drag = state.dragging;
    if (!drag || event.pointerId !== drag.pointerId) return;
    const target = viewer.onViewPlane(event, drag.point);
    if (!target) return;
    viewer.moveHandleMarker(target);
    drag.moved = true;
    state.handleTarget = target.toArray();
    state.edit.handles.set(state.edit.handle, state.handleTarget);
    submitEdit();
  });
  const end = async (event) => {
    const drag = state.dragging;
    if (drag && event.pointerId === drag.pointerId) {
      state.dragging = null;
      viewer.controls.enabled = true;
      if (canvas.hasPointerCapture(event.pointerId)) canvas.releasePointerCapture(event.pointerId);
      if (!drag.moved) return;
      await editChannel.idle();
      pushHistory(currentPositions());
      viewer.setMarkers(state.edit.handle, [...state.edit.anchors]);
      return;
    }
    if (down && event.type === 'pointerup' && Math.hypot(event.clientX - down.x, event.clientY - down.y) < 5) pickVertex(event);
    down = null;
  };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
}

// ---------------------------------------------------------------------------------------------
// View controls, panels, keyboard

const toggle = (id, value) => { $(id).checked = value ?? !$(id).checked; $(id).dispatchEvent(new Event('change')); };
$('wireframe').addEventListener('change', () => viewer.setWireframe($('wireframe').checked));
$('flat').addEventListener('change', () => viewer.setFlat($('flat').checked));
$('show-original').addEventListener('change', () => {
  state.showOriginal = $('show-original').checked;
  if (!state.mesh) return;
  viewer.setPositions(state.showOriginal ? state.original : currentPositions());
});
$('reset-view').addEventListener('click', () => viewer.resetView());
function updateCompare() {
  const on = $('compare').checked && state.mesh !== null;
  viewer.setCompare(on ? state.original : null);
  $('compare-labels').hidden = !on;
}
$('compare').addEventListener('change', updateCompare);

function download(name, blob) {
  const a = Object.assign(document.createElement('a'), { href: URL.createObjectURL(blob), download: name });
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
const baseName = () => (state.mesh ? state.mesh.name.replace(/\.[^.]+$/, '') : 'mesh') + (state.resultKind === 'original' ? '' : `-${state.resultKind}`);
$('screenshot').addEventListener('click', async () => download(`${baseName()}.png`, await (await fetch(viewer.screenshot())).blob()));
$('download-glb').addEventListener('click', async () => { if (state.mesh) download(`${baseName()}.glb`, new Blob([await viewer.glb()], { type: 'model/gltf-binary' })); });
$('download-obj').addEventListener('click', () => { if (state.mesh) download(`${baseName()}.obj`, new Blob([viewer.obj()], { type: 'text/plain' })); });

for (const details of document.querySelectorAll('#panels details')) {
  details.addEventListener('toggle', () => {
    if (details.open) { state.panel = details.dataset.panel; writeHash(); updateColors(); }
  });
}
function openPanel(name) {
  const details = document.querySelector(`#panels details[data-panel="${name}"]`);
  if (details) { details.open = true; state.panel = name; }
}

$('help-button').addEventListener('click', () => $('help-dialog').showModal());
document.addEventListener('keydown', (event) => {
  const target = event.target;
  if (target instanceof HTMLInputElement && !['checkbox', 'range'].includes(target.type)) return;
  if (target instanceof HTMLSelectElement || document.querySelector('dialog[open]#token-dialog')) return;
  const key = event.key;
  if ((event.ctrlKey || event.metaKey) && key.toLowerCase() === 'z') { event.preventDefault(); if (event.shiftKey) redo(); else undo(); return; }
  if ((event.ctrlKey || event.metaKey) && key.toLowerCase() === 'y') { event.preventDefault(); redo(); return; }
  if (event.ctrlKey || event.metaKey || event.altKey) return;
  if (key === '?') $('help-dialog').showModal();
  else if (key === 'w') toggle('wireframe');
  else if (key === 'f') toggle('flat');
  else if (key === 'o') toggle('show-original');
  else if (key === 'c') toggle('compare');
  else if (key === 'r') viewer.resetView();
  else if (key === '[') setEigen(state.eig.i - 1);
  else if (key === ']') setEigen(state.eig.i + 1);
});

// ---------------------------------------------------------------------------------------------
// URL hash: mesh, operator, panel, eigenvector, filter

function writeHash() {
  if (state.restoring) return;
  const params = new URLSearchParams();
  if (state.mesh) params.set('mesh', state.mesh.id);
  params.set('L', state.laplacian);
  if (state.mass !== 'voronoi') params.set('mass', state.mass);
  params.set('panel', state.panel);
  if (state.eig.on) params.set('eig', state.eig.i);
  if (state.filter) params.set('filter', JSON.stringify(state.filter));
  const hash = `#${params}`;
  if (location.hash !== hash) window.history.replaceState(null, '', hash);
}

function readHash() {
  const params = new URLSearchParams(location.hash.slice(1));
  const restore = { mesh: params.get('mesh'), laplacian: params.get('L') ?? 'cotan', mass: params.get('mass') ?? 'voronoi',
    panel: params.get('panel'), eig: params.has('eig') ? Number(params.get('eig')) : null, filter: null };
  try { if (params.get('filter')) restore.filter = JSON.parse(params.get('filter')); } catch { /* ignore */ }
  return restore;
}

async function applyRestore(restore) {
  state.restoring = true;
  try {
    if (restore.panel) openPanel(restore.panel);
    if (restore.eig !== null && state.spectrum) setEigen(restore.eig);
    if (restore.filter?.type) {
      showFilterControls(restore.filter);
      const { laplacian, mass, ...filter } = restore.filter;
      state.restoring = false;
      submitFilter(filter);
    }
  } finally { state.restoring = false; }
}

// A pasted or edited link on an open page (replaceState above fires no hashchange).
window.addEventListener('hashchange', () => {
  const restore = readHash();
  if (restore.mesh && restore.mesh !== state.mesh?.id) openMesh(restore.mesh, restore);
  else if (state.mesh) {
    if (restore.laplacian !== state.laplacian || restore.mass !== state.mass) {
      state.laplacian = restore.laplacian; state.mass = restore.mass;
      $('laplacian').value = state.laplacian; $('mass').value = state.mass;
      afterOperatorChange().then(() => applyRestore(restore));
    } else if (!state.spectrum && !state.job) {
      // Opened before its spectrum existed (say, the only stored mesh opened on the first visit
      // while a script computed it): look again before restoring spectrum-based settings.
      loadStoredSpectrum().then(() => applyRestore(restore));
    } else applyRestore(restore);
  }
});

// ---------------------------------------------------------------------------------------------
// Test hook

// The log's last entries (newest first) and the line each wrote, for the tests.
const logEntries = [];
const writeLog = api.log;
api.log = (entry) => { writeLog(entry); logEntries.unshift({ ...entry, line: logList.firstChild.textContent }); logEntries.splice(50); };

const busy = () => filterChannel.busy || editChannel.busy || eigChannel.busy || state.job !== null
  || prepareTimer !== null || preparesOut > 0;
window.lapmesh = {
  // What bench/bench_page.mjs polls: no positions copy.
  light() {
    return {
      meshId: state.mesh?.id ?? null,
      vertexCount: state.mesh ? viewer.vertexCount : 0,
      framesSinceOpen: state.mesh ? viewer.frames - (state.framesAtOpen ?? 0) : 0,
      openTimings: state.openTimings ?? null,
      spectrumCount: state.spectrum ? state.spectrum.eigenvalues.length : 0,
      appliedFilter: state.appliedFilter ?? null,
      eigApplied: state.eigApplied ?? null,
      roiCount: state.roiIds.length,
      roiUpdates: state.roiUpdates,
      handle: state.edit.handle,
      camera: viewer.cameraState(),
      handleScreen: viewer.handleMarker ? viewer.toScreen(viewer.handleMarker.position) : null,
      busy: busy(),
      serverMs,
      latency: { filter: filterChannel.latencies, edit: editChannel.latencies, eig: eigChannel.latencies },
      phases: { filter: filterChannel.phases, edit: editChannel.phases, eig: eigChannel.phases },
      updates: viewer.updateTimings,
      lastRefitMs: viewer.lastRefitMs ?? null,
      software: viewer.software,
    };
  },
  normalsDeviation: () => viewer.normalsDeviation(),
  // The view's own pixels (no overlays) as a PNG data URL.
  canvasPng: () => viewer.screenshot(),
  // Times n picks at points spread over the view (the raycast alone).
  benchPick(n) {
    const rect = viewer.canvas.getBoundingClientRect();
    const times = [];
    for (let j = 0; j < n; ++j) {
      const event = { clientX: rect.left + rect.width * (0.3 + 0.4 * ((j * 0.618) % 1)), clientY: rect.top + rect.height * (0.3 + 0.4 * ((j * 0.382) % 1)) };
      const t0 = performance.now();
      viewer.pick(event);
      times.push(performance.now() - t0);
    }
    return times;
  },
  state() {
    const plotRect = $('plot').getBoundingClientRect();
    return {
      features: { ...state.features },
      meshId: state.mesh?.id ?? null,
      report: state.mesh,
      vertexCount: state.mesh ? viewer.vertexCount : 0,
      laplacian: state.laplacian,
      mass: state.mass,
      panel: state.panel,
      spectrum: state.spectrum ? { count: state.spectrum.eigenvalues.length, complete: state.spectrum.complete,
        eigenvalues: [...state.spectrum.eigenvalues] } : null,
      job: state.job ? { ...state.job } : null,
      progress: Number($('job-progress').value),
      progressMax: state.progressMax,
      partialSeen: state.partialSeen ?? 0,
      plotBars: plot.bars.map((b) => ({ i: b.i, x: plotRect.left + b.x + b.w / 2, y: plotRect.top + b.y + b.h / 2 })),
      eig: { on: state.eig.on, i: state.eig.i, min: state.eig.min, max: state.eig.max },
      colorbar: $('colorbar').hidden ? null : { min: state.eig.min, max: state.eig.max,
        minText: $('colorbar-min').textContent, maxText: $('colorbar-max').textContent },
      filter: state.filter,
      appliedFilter: state.appliedFilter ?? null,
      rejected: [...state.rejected].sort((a, b) => a - b),
      resultKind: state.resultKind,
      positions: state.mesh ? Array.from(viewer.positions) : [],
      handle: state.edit.handle,
      anchors: [...state.edit.anchors],
      handleTarget: state.handleTarget,
      roiCount: state.roiIds.length,
      lastEdit: state.lastEdit,
      lastEditAnswer: state.lastEditAnswer,
      history: { index: state.historyIndex, length: state.history.length },
      banner: $('banner').hidden ? null : $('banner-text').textContent,
      tokenPrompts,
      logCount,
      log: logEntries.map((entry) => ({ ...entry })),
      busy: busy() || filterChannel.busy,
      frames: viewer.frames,
      comparing: viewer.comparing,
      camera: viewer.cameraState(),
      handleScreen: viewer.handleMarker ? viewer.toScreen(viewer.handleMarker.position) : null,
    };
  },
};

// ---------------------------------------------------------------------------------------------
// Start

updateRoiLabel();
updateSpectrumUi();
updateEditInfo();
(async () => {
  await detectFeatures();
  const restore = readHash();
  state.laplacian = restore.laplacian;
  state.mass = restore.mass;
  $('laplacian').value = state.laplacian;
  $('mass').value = state.mass;
  if (restore.panel) openPanel(restore.panel);
  await refreshStored(restore.mesh);
  // A newcomer's first visit (scripts/run.sh stores one mesh): open it.
  const stored = [...$('stored-select').options].filter((o) => o.value);
  if (!restore.mesh && stored.length === 1) restore.mesh = stored[0].value;
  if (restore.mesh) await openMesh(restore.mesh, restore);
  updateRoiLabel();
  window.lapmesh.ready = true;
})();
