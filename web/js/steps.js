// The step of the operation stack (history.js) that the view shows: its shape, the status that
// names its chain, and the panels told (signals.stepShown: the Filters panel's controls take the
// step's values, the Edit panel's handles follow the surface). Every filter and edit is asked for
// on the shape of a step, its base (stepPositions).
import { viewer, meshPath, postFloat32 } from './services.js';
import { chainOf } from './history.js';
import { signals } from './signals.js';
import { state, onReset } from './state.js';
import { $ } from './dom.js';

// The positions a step of `route` ('/filter' or '/edit') with `body` gives on `base`'s shape:
// the server's own positions for the original (no positions sent), else `base`'s.
export const stepPositions = (route, body, base) =>
  postFloat32(meshPath(route), body, base && base.kind !== 'original' ? base.positions : null);

const SMOOTHING = {
  laplacian_explicit: 'explicit smoothing',
  laplacian_implicit: 'implicit smoothing',
  taubin: 'Taubin smoothing',
};
const short = (x) => Number(x.toPrecision(3));

// A step in a few words: "low-pass k = 6", "band-reject 3, 7", "edit (2 handles)".
export function describeStep(step) {
  const r = step.request;
  switch (step.kind) {
    case 'original':
      return 'original';
    case 'stretch':
      return `stretch ${r.axis} ×${1 + r.rate}`;
    case 'edit': {
      const n = step.edit.handles.size;
      return `${r.method === 'arap' ? 'ARAP edit' : 'edit'} (${n} handle${n === 1 ? '' : 's'})`;
    }
  }
  switch (r.type) {
    case 'lowpass':
      return `low-pass k = ${r.k}`;
    case 'bandreject':
      return `band-reject ${r.frequencies.join(', ')}`;
    case 'heat':
      return `heat kernel t = ${r.t.toExponential(1)}`;
    case 'transfer':
      return 'band gains';
    default:
      return `${SMOOTHING[r.type] ?? r.type} ×${r.iterations}${r.lambda !== undefined ? ` λ = ${short(r.lambda)}` : ''}`;
  }
}

// The chain of the step shown, short: "original → edit (1 handle) → low-pass k = 6"; past four
// steps the earliest are an ellipsis.
export function chainText(step = state.history.current) {
  const chain = chainOf(step).map(describeStep);
  const shown = chain.length > 4 ? ['…', ...chain.slice(-4)] : ['original', ...chain];
  return shown.join(' → ');
}

function writeStatus() {
  const step = state.history.current;
  const text = `shown: ${chainText(step)}`;
  $('filter-info').textContent = step && step.kind !== 'original' ? text : '';
  $('steps-info').textContent = text;
  $('undo').disabled = !state.history.canUndo;
  $('redo').disabled = !state.history.canRedo;
}

// Shows the history's current step: its shape (unless the Original toggle shows the original),
// the status, and every panel told.
export function showStep() {
  const step = state.history.current;
  state.result = step.kind === 'original' ? null : step.positions;
  state.resultKind = step.kind;
  state.appliedFilter = step.kind === 'filter' ? step.request : null;
  if (!state.showOriginal) viewer.setPositions(step.positions);
  writeStatus();
  signals.stepShown.dispatch(step);
}

// Adds a step after the one shown (or in its place, `replace`) and shows it.
export function addStep(step, { replace = false } = {}) {
  if (replace) state.history.replace(step);
  else state.history.push(step);
  showStep();
}

// Undo and redo: the step before or after the one shown.
export function goToStep(index) {
  if (!state.history.go(index)) return;
  showStep();
}

// Another mesh: its original is what is shown.
onReset(writeStatus);
writeStatus();
