// The operation stack and its undo history. The stack is a list of steps, the original first and
// each later one computed from the shape of the one before it (its base); one of them is shown.
// Every change to the stack (a step added, changed or removed, a start from the original) makes a
// new state of it; undo and redo walk those states, so that they bring a removed or changed step
// back. A step never changes once made: a later step whose base changed is a new step, its shape
// recomputed (steps.js). It only keeps them; steps.js changes and shows them.

// A copy of an edit (state.edit) that later changes to it leave alone.
export function cloneEdit(edit) {
  return {
    handle: edit.handle,
    anchors: new Set(edit.anchors),
    handles: new Map([...edit.handles].map(([v, p]) => [v, [...p]])),
    rois: new Map(edit.rois),
    regions: new Map(edit.regions),
  };
}

// A step: {kind: 'original', 'filter', 'edit' or 'stretch'; request: the filter's or edit's body
// (without what it starts from); edit: cloneEdit of the handles, anchors and ROIs (an edit);
// base: the step before it in the stack (null for the original); positions: Float32Array, its
// result (null until computed); resultId: the server's id of that result (its X-Result-Id, for
// later requests' "base"), or null; error: why it could not be computed, or null}.
export const makeStep = (fields) => ({
  request: null,
  edit: null,
  positions: null,
  resultId: null,
  error: null,
  ...fields,
});

// A state: {steps: the stack, shown: the index of the step shown, made: {at, key} of the change
// that made it (another change of the same step with the same key replaces the state: a slider's
// moves are one undo step), or null}.
export class History {
  constructor(limit = 50) {
    this.limit = limit; // states kept; the oldest go first
    this.states = [];
    this.index = -1; // the state the page is in
    this.reset(null); // no mesh yet: an original without positions
  }

  // Forgets everything: `positions` (the original shape) is the only step.
  reset(positions) {
    const original = makeStep({ kind: 'original', base: null, positions });
    this.states = [{ steps: [original], shown: 0, made: null }];
    this.index = 0;
  }

  get state() {
    return this.states[this.index];
  }
  // The stack of the current state, the original first.
  get stack() {
    return this.state.steps;
  }
  get current() {
    return this.state.steps[this.state.shown];
  }
  get shown() {
    return this.state.shown;
  }
  get length() {
    return this.states.length;
  }
  get canUndo() {
    return this.index > 0;
  }
  get canRedo() {
    return this.index < this.states.length - 1;
  }

  // A new state of the stack, `steps` with step `shown` shown, after the current one, or in its
  // place when `made` repeats the change that made it; either way the states undone are dropped
  // (redo would bring back steps made on what this change replaced).
  commit(steps, shown, made = null) {
    const state = { steps, shown, made };
    const last = this.state.made;
    this.states.splice(this.index + 1);
    if (made?.key && last && last.at === made.at && last.key === made.key) {
      this.states[this.index] = state;
      return;
    }
    this.states.push(state);
    if (this.states.length > this.limit) this.states.shift();
    this.index = this.states.length - 1;
  }

  // Shows step `i` of the stack (not a change of it: no new state); answers it, or null outside.
  show(i) {
    if (i < 0 || i >= this.stack.length) return null;
    this.state.shown = i;
    return this.stack[i];
  }

  // Makes state `index` the current one (undo, redo); answers it, or null outside the list.
  go(index) {
    if (index < 0 || index >= this.states.length) return null;
    this.index = index;
    return this.states[index];
  }
}

// The steps whose results make `step`'s shape, from the first after the original to `step`.
export function chainOf(step) {
  const chain = [];
  for (let s = step; s && s.kind !== 'original'; s = s.base) chain.unshift(s);
  return chain;
}
