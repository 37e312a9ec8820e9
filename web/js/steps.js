// The operation stack (history.js) as the page changes and shows it: a step added after the one
// shown, a step changed or removed (the later steps recomputed on the new result, in order), the
// step shown, its status, and the panels told (signals.stepShown: the Filters panel's controls
// take the step's values, the Edit panel's handles follow the surface; signals.stackChanged: the
// Steps panel redraws). Every filter and edit is asked for on the shape of a step, its base
// (stepPositions), named by the server's id of that result when it holds it.
import { viewer, meshPath, postFloat32, answers } from './services.js';
import { chainOf, makeStep } from './history.js';
import { signals } from './signals.js';
import { plain } from './log.js';
import { state, onReset } from './state.js';
import { $, userChanges, answering } from './dom.js';

// The positions a step of `route` ('/filter' or '/edit') with `body` gives on `base`'s shape, and
// the server's id of the result (`keep`: the server holds it for later steps; a drag's frames
// need not). The base goes as the server's id of its result, as its positions when the server no
// longer holds it (or never did), or not at all for the original (the stored mesh's own).
// A large mesh's whole-mesh answers come quantised (services.js's `answers`).
export async function stepPositions(route, body, base, { keep = true } = {}) {
  const path = meshPath(route);
  const fields = keep ? { ...body, keep: true } : body;
  const options = { compact: !body.answer && viewer.vertexCount >= answers.compactFrom };
  if (!base || base.kind === 'original') return postFloat32(path, fields, null, options);
  if (!base.positions) throw new Error('the step below it is not computed yet');
  if (base.resultId) {
    try {
      return await postFloat32(path, { ...fields, base: base.resultId }, null, options);
    } catch (error) {
      if (error.code !== 'base_unavailable') throw error;
      base.resultId = null; // dropped from the server's cache: the positions go from now on
    }
  }
  return postFloat32(path, fields, base.positions, options);
}

// The route a step's request goes to.
const routeOf = (step) => (step.kind === 'filter' ? '/filter' : '/edit');

// Whether a step is a spectral filter (on the basis of its request's Laplacian and mass).
export const usesSpectrum = (step) =>
  step.kind === 'filter' && step.request.laplacian !== undefined;

// The operator (the Spectrum panel's Laplacian and mass) a stack was made with: its spectral
// filters', else its linear edits' or stretch's Laplacian (mass null); null when no step uses one
// (smoothing has its own weights, ARAP the cotangent ones).
export function operatorOf(stack) {
  const spectral = stack.find(usesSpectrum);
  if (spectral) return { laplacian: spectral.request.laplacian, mass: spectral.request.mass };
  const edit = stack.find((step) => step.kind !== 'filter' && step.request?.laplacian);
  return edit ? { laplacian: edit.request.laplacian, mass: null } : null;
}

// Whether `step` was made with another operator than {laplacian, mass}; its request with them.
const otherOperator = (step, { laplacian, mass }) =>
  step.kind !== 'original' &&
  step.request.laplacian !== undefined &&
  (step.request.laplacian !== laplacian || (usesSpectrum(step) && step.request.mass !== mass));
const withOperator = (step, { laplacian, mass }) =>
  usesSpectrum(step)
    ? { ...step.request, laplacian, mass }
    : step.request.laplacian !== undefined
      ? { ...step.request, laplacian }
      : step.request;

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
// steps the earliest are an ellipsis. `then`: a step not in the stack yet after it (a drag's
// edit).
export function chainText(step = state.history.current, then = null) {
  const chain = [...chainOf(step), ...(then ? [then] : [])].map(describeStep);
  const shown = chain.length > 4 ? ['…', ...chain.slice(-4)] : ['original', ...chain];
  return shown.join(' → ');
}

// The recomputation under way: {at, of} (step `at` of the `of` after the original), or null.
export let recomputing = null;

// The status line: the chain of what the view shows. While a drag moves the surface that is the
// edit being made on its base (`drag`: {base, method, edit}, edit-panel.js), not yet a step.
export function writeStatus(drag = null) {
  const step = state.history.current;
  // A step not computed (yet) is not what the view shows: said so (the original is the mesh's own,
  // there before its positions are).
  const pending =
    drag || step.positions || step.kind === 'original'
      ? ''
      : step.error
        ? ' (failed: the view still shows the shape before)'
        : ' (being recomputed: the view still shows the shape before)';
  const text = drag
    ? `shown: ${chainText(drag.base, { kind: 'edit', request: { method: drag.method }, edit: drag.edit })} (being dragged)`
    : `shown: ${chainText(step)}${pending}`;
  $('filter-info').textContent = drag || step.kind !== 'original' ? text : '';
  $('steps-info').textContent = text;
  $('undo').disabled = !state.history.canUndo;
  $('redo').disabled = !state.history.canRedo;
  signals.stackChanged.dispatch();
}

// Shows the current step: its shape (unless the Original toggle shows the original, or it is
// still being recomputed: the view keeps the shape it has until it is in), the status, and every
// panel told.
export function showStep() {
  const step = state.history.current;
  if (step.positions) {
    state.result = step.kind === 'original' ? null : step.positions;
    state.resultKind = step.kind;
    if (!state.showOriginal) viewer.setPositions(step.positions);
  }
  state.appliedFilter = step.kind === 'filter' ? step.request : null;
  writeStatus();
  signals.stepShown.dispatch(step);
}

// `steps` made again, each on the one before, from `base` on: new steps with the same requests,
// their shapes to be recomputed.
const rebased = (steps, base) =>
  steps.map((step) => {
    base = makeStep({ kind: step.kind, request: step.request, edit: step.edit, base });
    return base;
  });

// A new state of the stack: `head` (the steps kept as they are), then `steps` (computed), then
// `later` made again on them; step `shown` shown, the later steps recomputed.
function commit(head, steps, later, shown, made) {
  const stack = [...head, ...steps];
  stack.push(...rebased(later, stack.at(-1)));
  state.history.commit(stack, shown, made);
  showStep();
  recompute();
}

// Adds `step` (computed on the step shown, its base) after the one shown and shows it; the steps
// that were after it are recomputed on it. `key`: a later change of it with the same key (the
// same slider moved again) is the same undo step.
export function addStep(step, { key = null } = {}) {
  const { stack, shown } = state.history;
  step.base = stack[shown];
  commit(stack.slice(0, shown + 1), [step], stack.slice(shown + 1), shown + 1, {
    at: shown + 1,
    key,
  });
}

// Puts `step` (computed on the base of the step shown) in the place of the one shown; the later
// steps are recomputed on it.
export function changeStep(step, { key = null } = {}) {
  const { stack, shown } = state.history;
  if (shown === 0) return;
  step.base = stack[shown - 1];
  commit(stack.slice(0, shown), [step], stack.slice(shown + 1), shown, { at: shown, key });
}

// Removes step `i` (not the original); the later steps are recomputed on the one before it, the
// step shown stays shown (the one before it when it is the one removed).
export function removeStep(i) {
  const { stack, shown } = state.history;
  if (i <= 0 || i >= stack.length) return;
  commit(stack.slice(0, i), [], stack.slice(i + 1), shown >= i ? Math.max(shown - 1, 0) : shown);
}

// Starts again from the original (undo brings the steps back).
export function clearSteps() {
  const { stack } = state.history;
  if (stack.length === 1) return;
  commit(stack.slice(0, 1), [], [], 0);
}

// Shows step `i` of the stack (a selected row of the Steps panel).
export function selectStep(i) {
  if (!state.history.show(i)) return;
  showStep();
}

// Undo and redo: the state of the stack before or after this one (made with another operator:
// the Spectrum panel switches to it, signals.stackOperator).
export function goToState(index) {
  if (!state.history.go(index)) return;
  const operator = operatorOf(state.history.stack);
  if (
    operator &&
    (operator.laplacian !== state.laplacian || (operator.mass && operator.mass !== state.mass))
  )
    signals.stackOperator.dispatch(operator);
  showStep();
  recompute();
}

// The Spectrum panel's operator is now {laplacian, mass}: the steps made with another one are
// made again with it, from the first of them on (the later ones on their new bases), in order, as
// one change of the stack (undo brings the steps of the other operator back, and the operator).
// A spectral filter waits for the new operator's spectrum while a job computes it.
export function useOperator(operator) {
  const { stack, shown } = state.history;
  const first = stack.findIndex((step) => otherOperator(step, operator));
  if (first < 0) return;
  const later = stack
    .slice(first)
    .map((step) => ({ ...step, request: withOperator(step, operator) }));
  commit(stack.slice(0, first), [], later, shown, { at: first, key: null });
}

// Computes the steps of the stack not yet computed, in order, each on the one before; the status
// says which ("recomputing 3 of 5"), a failure stays on its step (and the steps after it wait). A
// change of the stack meanwhile starts its own run: this one stops after the request it waits
// for (whose result stays with its step, which never changes).
let run = 0;
export async function recompute() {
  const mine = ++run;
  const at = userChanges(); // what the user changes meanwhile stays in the controls
  const stack = state.history.stack;
  const meshId = state.mesh?.id;
  for (let i = 1; i < stack.length; ++i) {
    const step = stack[i];
    if (step.positions) continue;
    if (step.error || step.base.error || !step.base.positions) break;
    recomputing = { at: i, of: stack.length - 1, waiting: false };
    if (usesSpectrum(step) && state.job) {
      // The operator's spectrum is being computed: this run ends here, the spectrum shown resumes
      // it (below).
      recomputing.waiting = true;
      signals.stackChanged.dispatch();
      return;
    }
    signals.stackChanged.dispatch();
    if (usesSpectrum(step) && !state.spectrum) {
      step.error = noSpectrum();
      wantsSpectrum.add(step);
      if (step === state.history.current) showStep();
      break;
    }
    try {
      const { positions, resultId } = await stepPositions(routeOf(step), step.request, step.base);
      step.positions = positions;
      step.resultId = resultId;
    } catch (error) {
      step.error = plain(error.message);
    }
    if (mine !== run || state.mesh?.id !== meshId) return;
    if (step === state.history.current) answering(at, showStep);
    if (step.error) break;
  }
  recomputing = null;
  signals.stackChanged.dispatch();
}

// The spectrum of the operator is settled (no job computing it; state.spectrum is what the server
// holds, or null): the steps that waited for it, or failed for want of it, are made (or, without
// a spectrum, fail in words: what happened to its job, when one ended without it, and what to do).
// `ended`: why the job that was to compute it ended without it ("was cancelled", "failed: …").
const wantsSpectrum = new WeakSet(); // steps that failed for want of the spectrum
let jobEnded = null;
const noSpectrum = () =>
  jobEnded
    ? `it needs the spectrum of this Laplacian, whose job ${jobEnded}: press Compute in the Spectrum panel to compute it again, or undo (Ctrl+Z) to go back to the steps before`
    : 'it needs the spectrum of this Laplacian: press Compute in the Spectrum panel';
export function spectrumSettled({ ended = null } = {}) {
  if (state.job) return;
  jobEnded = ended;
  const unspectral = state.spectrum
    ? state.history.stack.filter((step) => step.error && wantsSpectrum.has(step))
    : [];
  if (!recomputing?.waiting && !unspectral.length) return;
  for (const step of unspectral) step.error = null;
  recompute();
}

// Another mesh: its original is what is shown.
onReset(() => {
  ++run;
  recomputing = null;
  writeStatus();
});
writeStatus();
