// The Steps panel: the operation stack, one row per step ("original", "edit (1 handle)",
// "low-pass k = 8", ...), each made on the one above it. A click on a row shows that step and puts
// its values into the controls (a control moved then changes that step, and the steps below it
// are recomputed); × removes a step. While steps are recomputed the panel says which, and a step
// that failed says why.
import { describeStep, selectStep, removeStep, recomputing } from './steps.js';
import { filterChannel, editChannel } from './services.js';
import { writeHash } from './url-hash.js';
import { signals } from './signals.js';
import { state } from './state.js';
import { $ } from './dom.js';

const list = $('step-list');

// What a row says beside its name: why it failed, that it is being computed or waits.
function noteOf(step, i) {
  if (step.error) return `failed: ${step.error}`;
  if (step.positions || i === 0) return '';
  if (recomputing?.at === i)
    return recomputing.waiting ? 'waits for the spectrum being computed' : 'recomputing…';
  return 'waits for the steps above';
}

const WAITING = ": waiting for the new operator's spectrum (its progress in the Spectrum panel)";

function render() {
  const { stack, shown } = state.history;
  const rows = stack.map((step, i) => {
    const li = document.createElement('li');
    li.classList.toggle('shown', i === shown);
    li.classList.toggle('failed', step.error !== null);
    li.classList.toggle('pending', i > 0 && !step.positions && !step.error);
    const select = Object.assign(document.createElement('button'), {
      type: 'button',
      className: 'step-select',
      title:
        i === 0
          ? 'Show the original shape'
          : `Show the shape after this step, its values in the controls (a control moved changes this step; the steps below are recomputed)`,
    });
    if (i === shown) select.setAttribute('aria-current', 'step');
    const name = Object.assign(document.createElement('span'), { className: 'step-name' });
    name.textContent = describeStep(step);
    const note = Object.assign(document.createElement('span'), { className: 'step-note' });
    note.textContent = noteOf(step, i);
    select.append(name, note);
    select.addEventListener('click', () => {
      filterChannel.cancel();
      editChannel.cancel();
      selectStep(i);
      writeHash();
    });
    li.append(select);
    if (i > 0) {
      const remove = Object.assign(document.createElement('button'), {
        type: 'button',
        className: 'step-remove',
        title: 'Remove this step (the steps below are recomputed without it; undo brings it back)',
      });
      remove.textContent = '×';
      remove.setAttribute('aria-label', `Remove step ${i}: ${describeStep(step)}`);
      remove.addEventListener('click', () => {
        filterChannel.cancel();
        editChannel.cancel();
        removeStep(i);
        writeHash();
      });
      li.append(remove);
    }
    return li;
  });
  list.replaceChildren(...rows);
  const failed = stack.findIndex((step) => step.error);
  $('steps-status').textContent = recomputing
    ? `recomputing ${recomputing.at} of ${recomputing.of}${recomputing.waiting ? WAITING : ''}`
    : failed > 0
      ? `step ${failed} failed (its row says why): change or remove it`
      : '';
}

signals.stackChanged.add(render);
render();
