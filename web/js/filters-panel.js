// The Filters panel: low-pass, band-reject (typed or clicked on the plot), heat kernel, band
// gains, classical smoothing, reset to the original; each filter is a step of the operation stack
// on the shape shown (steps.js). One request in flight (filterChannel).
import { filterChannel, editChannel } from './services.js';
import { stepPositions, addStep, changeStep, removeStep, clearSteps } from './steps.js';
import { makeStep } from './history.js';
import { drawPlot, updateSpectrumUi, spectrumNeeded, pairsNeeded } from './spectrum-panel.js';
import { showError, plain } from './log.js';
import { writeHash } from './url-hash.js';
import { signals } from './signals.js';
import { state, onReset } from './state.js';
import {
  $,
  resetControls,
  enable,
  showFieldsFor,
  showValue,
  readField,
  setByUser,
  userChanges,
  answering,
} from './dom.js';

const SPECTRAL = ['lowpass', 'bandreject', 'transfer', 'heat'];

// Applies a filter to the shape shown: a new step after it, or, when the step shown is a spectral
// filter of the same type (a slider moved, another bar clicked) or `change` asks (Change step, a
// smoothing step shown), that step with the new values in its place, from the same base; the later
// steps are recomputed on it (steps.js).
export function submitFilter(filter, { change = false } = {}) {
  if (!state.mesh) return;
  const spectral = SPECTRAL.includes(filter.type);
  const body = spectral ? { ...filter, laplacian: state.laplacian, mass: state.mass } : filter;
  const shown = state.history.current;
  const smoothingShown = shown.kind === 'filter' && !SPECTRAL.includes(shown.request.type);
  const replaces =
    (spectral && shown.kind === 'filter' && shown.request.type === filter.type) ||
    (change && smoothingShown)
      ? shown
      : null;
  const base = replaces ? replaces.base : shown;
  const at = userChanges(); // the controls as this request has them
  state.filter = body;
  writeHash();
  drawPlot();
  const meshId = state.mesh.id;
  filterChannel.submit({
    run: () => stepPositions('/filter', body, base),
    apply: ({ positions, resultId }) => {
      if (state.mesh?.id !== meshId) return;
      // The step shown is the base, or a filter of this type on it (the one replaced, or one an
      // earlier answer of this control made meanwhile): anything else (undone, another
      // operation since) no longer fits what is shown, and the answer is dropped.
      const current = state.history.current;
      const same =
        current === replaces ||
        (current.kind === 'filter' && current.request.type === body.type && current.base === base);
      if (current !== base && !same) return;
      const step = makeStep({ kind: 'filter', request: body, positions, resultId });
      // A slider's moves are one undo step; Change step and Smooth are one each.
      const key = spectral ? `filter:${body.type}` : null;
      // What the user changed since this request stays in the controls (dom.js's showValue).
      answering(at, () => (same ? changeStep(step, { key }) : addStep(step, { key })));
      writeHash();
    },
    fail: (error) => showError(filterFailure(body, error)),
  });
}

// What the banner says when a filter fails: in the page's words, with the next step.
export const filterFailure = (body, error) =>
  `The ${filterName(body)} failed: ${
    error.code === 'spectrum_required' ? pairsNeeded(error) : plain(error.message)
  }`;

const filterName = (f) =>
  ({
    lowpass: 'low-pass filter',
    bandreject: 'band-reject filter',
    heat: 'heat kernel',
    transfer: 'band gains',
    laplacian_explicit: 'explicit smoothing',
    laplacian_implicit: 'implicit smoothing',
    taubin: 'Taubin smoothing',
  })[f.type] ?? f.type;

// Back to the original: a stack of the original alone (undo brings the steps back).
function resetToOriginal() {
  filterChannel.cancel();
  editChannel.cancel();
  state.filter = null;
  clearSteps();
  writeHash();
}
$('reset-original').addEventListener('click', resetToOriginal);

// The controls show the values of the step shown: its filter's, and the page's defaults for the
// other filters (no red bars under a heat kernel, the low-pass keeping everything under an edit).
signals.stepShown.add((step) => {
  const filter = step.kind === 'filter' ? step.request : null;
  state.filter = filter;
  showFilterControls(filter);
  updateSpectrumUi();
  // Change step: the smoothing step shown with the controls' values (of its own type).
  const smoothing = filter && !SPECTRAL.includes(filter.type);
  $('smooth-change').hidden = !smoothing;
  if (smoothing) $('smooth-change').textContent = `Change step ${state.history.shown}`;
});

// Another mesh: every control as the page starts with it, the gains rebuilt for its spectrum.
onReset(() => {
  resetControls($('panel-filter'));
  showSmoothingFields();
  $('filter-info').textContent = '';
  $('heat-value').textContent = heatT().toExponential(1);
  gainsBuiltFor = -1;
  buildGains(0);
});

// ---------------------------------------------------------------------------------------------
// Low-pass, band-reject, heat kernel

const lowpass = (k) => {
  setByUser($('lowpass-slider'), k);
  setByUser($('lowpass-number'), k);
  submitFilter({ type: 'lowpass', k: Number(k) });
};
$('lowpass-slider').addEventListener('input', () => lowpass($('lowpass-slider').value));
$('lowpass-number').addEventListener('change', () => lowpass(readField($('lowpass-number'))));

signals.plotAction.add((i, action) => {
  if (!state.spectrum || action === 'show') return;
  if (action === 'cutoff') {
    lowpass(i + 1);
    return;
  }
  if (state.rejected.has(i)) state.rejected.delete(i);
  else state.rejected.add(i);
  applyReject();
});
// The indices typed go with Apply, Enter or Clear; a bar clicked replaces them.
function applyReject() {
  const frequencies = [...state.rejected].sort((a, b) => a - b);
  setByUser($('reject-text'), frequencies.join(', '));
  if (!frequencies.length) {
    // No frequency left: the band-reject shown is removed (undo brings it back).
    const shown = state.history.current;
    if (shown.kind === 'filter' && shown.request.type === 'bandreject') {
      filterChannel.cancel();
      removeStep(state.history.shown);
      writeHash();
    }
    return;
  }
  submitFilter({ type: 'bandreject', frequencies });
}
function rejectFromText() {
  const count = state.spectrum ? state.spectrum.eigenvalues.length : 0;
  const typed = readField($('reject-text'))
    .split(/[\s,;]+/)
    .filter(Boolean);
  const ids = typed.map(Number);
  const bad = typed.filter((_, j) => !Number.isInteger(ids[j]) || ids[j] < 0 || ids[j] >= count);
  if (bad.length) {
    showError(
      `Band-reject: ${bad.map((t) => `“${t}”`).join(', ')} ${bad.length > 1 ? 'are not frequencies' : 'is not a frequency'} of this spectrum; type whole numbers from 0 to ${count - 1}, e.g. 3, 4, 10.`,
    );
    return;
  }
  state.rejected = new Set(ids);
  applyReject();
}
$('reject-apply').addEventListener('click', rejectFromText);
$('reject-text').addEventListener('keydown', (event) => {
  if (event.key === 'Enter') rejectFromText();
});
$('reject-clear').addEventListener('click', () => {
  state.rejected = new Set();
  applyReject();
});

const heatT = () => Math.pow(10, Number($('heat-slider').value));
$('heat-slider').addEventListener('input', () => {
  $('heat-value').textContent = heatT().toExponential(1);
  submitFilter({ type: 'heat', t: heatT() });
});
$('heat-value').textContent = heatT().toExponential(1);

// ---------------------------------------------------------------------------------------------
// Band gains: four sliders over equal parts of the spectrum

const BANDS = 4;
let gainsBuiltFor = -1;
function buildGains(count) {
  if (count === gainsBuiltFor) return;
  gainsBuiltFor = count;
  const box = $('gains');
  box.replaceChildren();
  if (!count) {
    const p = Object.assign(document.createElement('p'), { className: 'muted small' });
    p.textContent = 'The gains appear with the spectrum (Compute, in the Spectrum panel).';
    box.append(p);
    return;
  }
  for (let b = 0; b < BANDS; ++b) {
    const from = Math.floor((b * count) / BANDS),
      to = Math.floor(((b + 1) * count) / BANDS) - 1;
    const label = document.createElement('label');
    label.textContent = `${from}–${to}`;
    label.htmlFor = `gain-${b}`;
    const input = Object.assign(document.createElement('input'), {
      type: 'range',
      id: `gain-${b}`,
      min: 0,
      max: 3,
      step: 0.05,
      value: 1,
      title: `Gain of the frequencies ${from}–${to}: 0 removes them, 1 keeps them, above 1 exaggerates`,
    });
    const out = document.createElement('output');
    out.textContent = '1.00';
    input.addEventListener('input', () => {
      out.textContent = Number(input.value).toFixed(2);
      submitGains(count);
    });
    box.append(label, input, out);
  }
}
function submitGains(count) {
  const gains = [];
  for (let b = 0; b < BANDS; ++b) {
    const from = Math.floor((b * count) / BANDS),
      to = Math.floor(((b + 1) * count) / BANDS);
    for (let i = from; i < to; ++i) gains[i] = Number($(`gain-${b}`).value);
  }
  submitFilter({ type: 'transfer', gains });
}

// The controls of the spectral filters, disabled until there is a spectrum (the gains are built
// only then).
const SPECTRAL_CONTROLS = [
  'lowpass-slider',
  'lowpass-number',
  'reject-text',
  'reject-apply',
  'reject-clear',
  'heat-slider',
];
// The low-pass range, the spectral filters' controls and the gains follow the pairs shown.
signals.spectrumShown.add((count) => {
  for (const id of ['lowpass-slider', 'lowpass-number']) $(id).max = Math.max(1, count);
  for (const id of SPECTRAL_CONTROLS) enable($(id), count > 0, spectrumNeeded());
  if (count && !state.filter) {
    showValue($('lowpass-slider'), count);
    showValue($('lowpass-number'), count);
  }
  buildGains(count);
});

// ---------------------------------------------------------------------------------------------
// Classical smoothing

function smoothingRequest() {
  const type = $('smooth-type').value;
  const body = {
    type,
    weights: $('smooth-weights').value,
    iterations: Number(readField($('smooth-iterations'))),
  };
  if (type !== 'laplacian_implicit') body.lambda = Number(readField($('smooth-lambda')));
  if (type === 'taubin') body.mu = Number(readField($('smooth-mu')));
  const t = readField($('smooth-t'));
  if (type === 'laplacian_implicit' && t !== '') body.t = Number(t);
  return body;
}
$('smooth-apply').addEventListener('click', () => submitFilter(smoothingRequest()));
$('smooth-change').addEventListener('click', () =>
  submitFilter(smoothingRequest(), { change: true }),
);
// Only the fields the chosen smoothing reads.
const showSmoothingFields = () => showFieldsFor($('panel-filter'), $('smooth-type').value);
$('smooth-type').addEventListener('change', showSmoothingFields);
showSmoothingFields();

// Sets the controls to a filter request's values (the step shown, a restored link), and the
// other filters' controls to the page's defaults (null: every control so): what the page shows is
// what it asks for. What the user is typing or has changed since the answer's request stays
// (dom.js's showValue).
export function showFilterControls(filter) {
  const type = filter?.type;
  const count = state.spectrum ? state.spectrum.eigenvalues.length : 0;
  const set = (id, value) => value !== undefined && showValue($(id), value);
  const k = type === 'lowpass' ? filter.k : Math.max(1, count);
  set('lowpass-slider', k);
  set('lowpass-number', k);
  state.rejected = new Set(type === 'bandreject' ? filter.frequencies : []);
  set('reject-text', [...state.rejected].sort((a, b) => a - b).join(', '));
  const heat = type === 'heat';
  if (set('heat-slider', heat ? Math.log10(filter.t) : $('heat-slider').defaultValue))
    $('heat-value').textContent = (heat ? Number(filter.t) : heatT()).toExponential(1);
  buildGains(count);
  for (let b = 0; b < BANDS && count; ++b) {
    const gain = type === 'transfer' ? filter.gains?.[Math.floor((b * count) / BANDS)] : 1;
    if (gain === undefined || !$(`gain-${b}`)) continue;
    if (set(`gain-${b}`, gain))
      $(`gain-${b}`).nextElementSibling.textContent = Number(gain).toFixed(2);
  }
  if (type && !SPECTRAL.includes(type)) {
    set('smooth-type', filter.type);
    set('smooth-weights', filter.weights);
    set('smooth-iterations', filter.iterations);
    set('smooth-lambda', filter.lambda);
    set('smooth-mu', filter.mu);
    set('smooth-t', filter.t ?? '');
    showSmoothingFields();
  }
  drawPlot();
}
