// Undo/redo of edits: a bounded list of snapshots (positions and the edit's handles, anchors and
// ROIs) and the index of the one shown. It only keeps them; the Edit panel shows them.

// A copy of an edit (state.edit) that later changes to it leave alone.
export function cloneEdit(edit) {
  return {
    handle: edit.handle,
    anchors: new Set(edit.anchors),
    handles: new Map([...edit.handles].map(([v, p]) => [v, [...p]])),
    rois: new Map(edit.rois),
  };
}

export class History {
  constructor(limit = 50) {
    this.limit = limit; // snapshots kept; the oldest go first
    this.entries = []; // {positions: Float32Array, edit, preset: the stretch preset's result}
    this.index = -1; // the entry shown
  }

  // Forgets everything: `positions` (the original shape, no edit) is the only entry.
  reset(positions, edit) {
    this.entries = [{ positions, edit: cloneEdit(edit), preset: false }];
    this.index = 0;
  }

  // Adds a snapshot after the one shown, dropping those that were undone.
  push(positions, edit, { preset = false } = {}) {
    this.entries.splice(this.index + 1);
    this.entries.push({ positions: new Float32Array(positions), edit: cloneEdit(edit), preset });
    if (this.entries.length > this.limit) this.entries.shift();
    this.index = this.entries.length - 1;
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

  // Makes entry `index` the one shown; answers it, or null outside the list.
  go(index) {
    if (index < 0 || index >= this.entries.length) return null;
    this.index = index;
    return this.entries[index];
  }
}
