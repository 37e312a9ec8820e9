// The lapmesh page: loads the panels (each module registers its own controls), restores the
// view the URL hash names and opens the first mesh. The modules, lowest first:
//   dom, state (history), log, signals → services (api, viewer, plot, channels) → colors,
//   url-hash, steps → spectrum-panel → filters-panel → edit-panel (edit-drag) → view-controls →
//   mesh-panel → main; test-hook only under the browser tests.
import { state } from './state.js';
import {
  setEigen,
  loadStoredSpectrum,
  afterOperatorChange,
  updateSpectrumUi,
  setColorRange,
} from './spectrum-panel.js';
import { filterFailure } from './filters-panel.js';
import { updateRoiLabel, updateEditInfo, editFromLink } from './edit-panel.js';
import { stepPositions, showStep, addStep, clearSteps, selectStep } from './steps.js';
import './step-list.js';
import { showError, plain } from './log.js';
import './edit-drag.js';
import { openPanel, setUpAxis, setLighting } from './view-controls.js';
import { COLOR_MAPS } from './plot.js';
import { openMesh, refreshStored } from './mesh-panel.js';
import { readHash, writeHash, stepToText } from './url-hash.js';
import { makeStep } from './history.js';
import { viewer } from './services.js';
import { $ } from './dom.js';

const testHook = window.lapmeshTestHook ? await import('./test-hook.js') : null;

const SPECTRAL = ['lowpass', 'bandreject', 'transfer', 'heat'];

// Recomputes a link's steps, each on the shape of the one before, from the original: they become
// the operation stack, one undo step each, and the step the link shows is shown.
// ARAP edits are solved from rest, as one edit; a drag warm-starts each frame from the one
// before, so the shape can differ from the dragged one by what the iterations had left.
async function replaySteps(steps, shown) {
  clearSteps();
  let step = null;
  try {
    for (const fields of steps) {
      const base = state.history.current;
      if (fields.type === 'edit') {
        const { edit, request } = await editFromLink(fields);
        step = makeStep({ kind: 'edit', request, edit });
      } else if (fields.type === 'stretch') {
        const request = {
          method: 'stretch',
          axis: fields.axis,
          rate: fields.rate,
          laplacian: fields.laplacian ?? state.laplacian,
        };
        step = makeStep({ kind: 'stretch', request });
      } else {
        const { laplacian: _l, mass: _m, ...filter } = fields;
        const request = SPECTRAL.includes(filter.type)
          ? { ...filter, laplacian: state.laplacian, mass: state.mass }
          : filter;
        step = makeStep({ kind: 'filter', request });
      }
      Object.assign(
        step,
        await stepPositions(step.kind === 'filter' ? '/filter' : '/edit', step.request, base),
      );
      addStep(step);
    }
  } catch (error) {
    showError(
      step?.kind === 'filter'
        ? filterFailure(step.request, error)
        : `The link's edit could not be made again: ${plain(error.message)}`,
    );
  }
  if (shown !== null) selectStep(Math.min(shown, state.history.stack.length - 1));
  else showStep();
}

// Sets what a URL hash names beyond the mesh and operator: panel, up axis, camera, lighting,
// colour map and range, eigenvector, the steps of the shape shown.
async function applyRestore(restore) {
  state.restoring = true;
  try {
    if (restore.panel) openPanel(restore.panel);
    if (restore.up && restore.up !== state.upAxis) setUpAxis(restore.up);
    if (restore.camera) viewer.setCameraPose(restore.camera);
    setLighting(restore.light ?? 'lit');
    if (restore.map && COLOR_MAPS[restore.map]) {
      state.colorMap = restore.map;
      $('color-map').value = restore.map;
    }
    if (restore.range) setColorRange(restore.range);
    if (restore.eig !== null && state.spectrum) setEigen(restore.eig);
    const stack = state.history.stack.slice(1).map(stepToText);
    // The link's own text (written by stepToText): unchanged steps are not made again.
    if (restore.steps.length && JSON.stringify(stack) !== JSON.stringify(restore.stepTexts))
      await replaySteps(restore.steps, restore.shown);
    else if (restore.shown !== null && restore.shown !== state.history.shown)
      selectStep(restore.shown);
  } finally {
    state.restoring = false;
  }
}

async function openAndRestore(id, restore) {
  if (!(await openMesh(id, restore))) return;
  await applyRestore(restore);
  writeHash();
}

// A pasted or edited link on an open page (replaceState fires no hashchange).
window.addEventListener('hashchange', () => {
  const restore = readHash();
  if (restore.mesh && restore.mesh !== state.mesh?.id) openAndRestore(restore.mesh, restore);
  else if (state.mesh) {
    if (restore.laplacian !== state.laplacian || restore.mass !== state.mass) {
      state.laplacian = restore.laplacian;
      state.mass = restore.mass;
      $('laplacian').value = state.laplacian;
      $('mass').value = state.mass;
      afterOperatorChange().then(() => applyRestore(restore));
    } else if (!state.spectrum && !state.job) {
      // Opened before its spectrum existed (say, the only stored mesh opened on the first visit
      // while a script computed it): look again before restoring spectrum-based settings.
      loadStoredSpectrum().then(() => applyRestore(restore));
    } else applyRestore(restore);
  }
});

// Any slider's move (before its panel's own handler): a large mesh draws coarse until input stops.
const onSlider = (event) => event.target.type === 'range' && viewer.interacting();
document.addEventListener('input', onSlider, true);

updateRoiLabel();
updateSpectrumUi();
updateEditInfo();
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
if (restore.mesh) await openAndRestore(restore.mesh, restore);
updateRoiLabel();
if (testHook) window.lapmesh.ready = true;
