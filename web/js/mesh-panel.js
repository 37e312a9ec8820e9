// The Mesh panel and the header: upload (file picker, drop, samples; welded as the panel's "Join
// vertices" says), the stored meshes, opening a mesh (its report, GLB and stored spectrum) with
// every panel reset for it (resetState).
import { api, viewer, filterChannel, editChannel, eigChannel } from './services.js';
import { loadStoredSpectrum, stopJob } from './spectrum-panel.js';
import { updateRoiLabel, updateEditInfo } from './edit-panel.js';
import { updateCompare } from './view-controls.js';
import { note, showError, clearError } from './log.js';
import { updateColors } from './colors.js';
import { writeHash } from './url-hash.js';
import { state, resetState } from './state.js';
import { $, enable, readField } from './dom.js';

// The actions that need an open mesh, disabled (the reason in their tooltip) until there is one.
const MESH_ACTIONS = [
  'compute',
  'smooth-apply',
  'reset-original',
  'clear-edit',
  'stretch',
  'screenshot',
  'download-glb',
  'download-obj',
];
const updateMeshActions = () => {
  for (const id of MESH_ACTIONS)
    enable($(id), state.mesh !== null, 'open a mesh first (Open mesh…, Sample or Stored, above)');
};
updateMeshActions();

// Lists the stored meshes in the Stored menu, `selectId` selected.
export async function refreshStored(selectId) {
  try {
    const { body } = await api.request('GET', '/api/meshes?limit=1000'); // the largest page
    const select = $('stored-select');
    select.replaceChildren(new Option('—', ''));
    for (const mesh of body.meshes)
      select.add(new Option(`${mesh.name} (${mesh.vertices.toLocaleString('en')} v)`, mesh.id));
    if (selectId) select.value = selectId;
  } catch (error) {
    showError(error.message);
  }
}

// The weld of the next upload (the Mesh panel's "Join vertices"): 'exact', 'off' or the
// tolerance typed. A setting for uploads, not of the mesh shown: a fresh start keeps it.
const weldChoice = () =>
  $('weld').value === 'tolerance' ? readField($('weld-tolerance')).trim() : $('weld').value;
$('weld').addEventListener('change', () => {
  $('weld-tolerance-label').hidden = $('weld').value !== 'tolerance';
});

// The bar shows the latest upload: an earlier upload still going (or still opening its mesh)
// neither moves nor hides it.
let uploadSeq = 0;
async function uploadFile(file, name = file.name) {
  clearError();
  const seq = ++uploadSeq;
  const progress = $('upload-progress');
  const show = (fraction) => {
    if (seq === uploadSeq) progress.value = fraction;
  };
  progress.hidden = false;
  show(0);
  try {
    const t0 = performance.now();
    const report = await api.upload(file, name, show, weldChoice());
    show(1);
    note(`uploaded ${name}: ${report.vertices} vertices (${report.welded_vertices} welded)`);
    uploadMs = performance.now() - t0;
    await openMesh(report.id);
    refreshStored(report.id);
  } catch (error) {
    showError(`${name}: ${error.message}`);
  } finally {
    if (seq === uploadSeq) progress.hidden = true;
  }
}

// Opens a stored mesh, with the operator of `restore` (a URL hash) if given. Answers whether it
// is the mesh shown now (not replaced by a later open, no error), its spectrum looked up.
let openSeq = 0;
let uploadMs = null; // the upload's time, the open after it (for bench/bench_page.mjs)
export async function openMesh(id, restore = null) {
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
    // The report at once: a large mesh's surface takes seconds to arrive and parse.
    if (seq === openSeq) {
      renderReport(report);
      const loading = document.createElement('p');
      loading.className = 'muted small';
      loading.textContent = 'Loading the surface…';
      $('report').append(loading);
    }
    const reportShownMs = performance.now() - t0;
    const { body: glb } = await api.request('GET', `/api/meshes/${id}/mesh.glb`, {
      as: 'arraybuffer',
    });
    const t2 = performance.now();
    if (seq !== openSeq) return false;
    resetState(); // every panel's controls too (their onReset)
    state.mesh = report;
    updateMeshActions();
    const count = await viewer.loadGlb(glb);
    const t3 = performance.now();
    viewer.render(); // the first frame uploads the geometry to the GPU
    state.openTimings = {
      uploadMs,
      reportMs: t1 - t0,
      glbMs: t2 - t1,
      glbBytes: glb.byteLength,
      parseMs: t3 - t2, // the GLB parsed into the view (the BVH is built later, in idle time)
      ...viewer.loadTimings,
      firstRenderMs: performance.now() - t3,
    };
    state.framesAtOpen = viewer.frames;
    if (count !== report.vertices)
      note(`warning: the GLB has ${count} vertices, the report ${report.vertices}`, true);
    state.original = new Float32Array(viewer.positions);
    state.history.reset(state.original);
    updateCompare();
    $('drop-hint').hidden = true;
    renderReport(report);
    state.openTimings.reportShownMs = reportShownMs;
    uploadMs = null;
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
    updateColors();
    updateEditInfo();
    await loadStoredSpectrum();
    writeHash();
    return true;
  } catch (error) {
    showError(error.message);
    return false;
  }
}

function renderReport(report) {
  const bbox = (corner) => corner.map((x) => x.toFixed(3)).join(', ');
  const rows = [
    ['name', report.name],
    ['format', report.format],
    ['vertices', report.vertices],
    ['faces', report.faces],
    ['components', report.components],
    ['boundary loops', report.boundary_loops],
    ['non-manifold edges', report.non_manifold_edges],
    ['non-manifold vertices', report.non_manifold_vertices],
    ['degenerate faces', report.degenerate_faces],
    ['negative cotan weights', report.negative_cotan_weights ?? '–'],
    ['weld', report.weld ?? '–'],
    ['welded vertices', report.welded_vertices ?? '–'],
    ['unreferenced vertices removed', report.removed_unreferenced_vertices],
    ['area', report.area.toPrecision(5)],
    ['bbox', `${bbox(report.bbox.min)} → ${bbox(report.bbox.max)}`],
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
  } catch (error) {
    showError(error.message);
  }
});
$('stored-select').addEventListener('focus', () => refreshStored(state.mesh?.id));
$('stored-select').addEventListener('change', (event) => {
  if (event.target.value) openMesh(event.target.value);
});
// A file dropped anywhere on the page is opened (the view shows it goes there): the browser's own
// drop of a file beside the view would replace the page with the file. Text dragged into a field
// is left to the browser.
const viewport = $('viewport');
const carriesFiles = (event) => [...(event.dataTransfer?.types ?? [])].includes('Files');
document.addEventListener('dragover', (event) => {
  if (!carriesFiles(event)) return;
  event.preventDefault();
  viewport.classList.add('drop');
});
document.addEventListener('dragleave', (event) => {
  if (!event.relatedTarget) viewport.classList.remove('drop'); // the pointer left the window
});
document.addEventListener('drop', (event) => {
  viewport.classList.remove('drop');
  if (!carriesFiles(event)) return;
  event.preventDefault();
  const file = event.dataTransfer.files[0];
  if (file) uploadFile(file);
});
