// The operation stack: every step the page has shown (the original, a filter, an edit, the
// stretch), each computed from the shape of the step it names as its base, and the index of the
// one shown. Undo and redo walk the list in the order the steps were made; a step's chain (its
// bases down to the original) is what its shape is made of. It only keeps them; steps.js shows
// them.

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
// (without the positions it started from); edit: cloneEdit of the handles, anchors and ROIs (an
// edit); positions: Float32Array, its result; base: the step whose shape it started from (null for
// the original)}.
export class History {
  constructor(limit = 50) {
    this.limit = limit; // steps kept; the oldest go first (later steps keep them as their bases)
    this.entries = [];
    this.index = -1; // the step shown
  }

  // Forgets everything: `positions` (the original shape) is the only step.
  reset(positions) {
    this.entries = [{ kind: 'original', request: null, edit: null, positions, base: null }];
    this.index = 0;
  }

  // Adds a step after the one shown, dropping those that were undone.
  push(step) {
    this.entries.splice(this.index + 1);
    this.entries.push(step);
    if (this.entries.length > this.limit) this.entries.shift();
    this.index = this.entries.length - 1;
  }

  // Puts `step` in the place of the one shown (the same filter with other values), dropping the
  // steps after it.
  replace(step) {
    this.entries.splice(this.index, Infinity, step);
  }

  get current() {
    return this.entries[this.index];
  }
  get length() {
    return this.entries.length;
  }
  get canUndo() {
    return this.index > 0;
  }
  get canRedo() {
    return this.index < this.entries.length - 1;
  }

  // Makes step `index` the one shown; answers it, or null outside the list.
  go(index) {
    if (index < 0 || index >= this.entries.length) return null;
    this.index = index;
    return this.entries[index];
  }
}

// The steps whose results make `step`'s shape, from the first after the original to `step`.
export function chainOf(step) {
  const chain = [];
  for (let s = step; s && s.kind !== 'original'; s = s.base) chain.unshift(s);
  return chain;
}
