// Notifications from a module to the ones above it (the three.js editor's signals, reduced to
// what the page needs), so that imports run one way: the module that changes something
// dispatches, the modules that must follow add a listener.
class Signal {
  constructor() {
    this.listeners = [];
  }
  add(listener) {
    this.listeners.push(listener);
  }
  dispatch(...args) {
    for (const listener of this.listeners) listener(...args);
  }
}

export const signals = {
  // (count) the eigenvalues shown changed (a new spectrum, more pairs of a running job, none).
  spectrumShown: new Signal(),
  // (i, action) a bar of the eigenvalue plot was clicked or dragged to (plot.js's PLOT_ACTIONS).
  plotAction: new Signal(),
  // (i) the bar under the pointer (null: none).
  plotHover: new Signal(),
  // (step) the view shows another step of the operation stack (steps.js), or the same one again.
  stepShown: new Signal(),
  // ({laplacian, mass}) undo or redo went to a stack made with another operator (mass null: any):
  // the Spectrum panel switches to it.
  stackOperator: new Signal(),
  // () the stack changed: a step added, changed, removed or recomputed, another one shown.
  stackChanged: new Signal(),
};
