// The Spectrum panel (operator, k, the job with its progress, partial pairs while it runs), the
// eigenvalue plot and the Eigenvectors panel (φ_i fetched as float32 and coloured here).
import { api, eigChannel, plot, meshPath, spectrumPath } from './services.js';
import { showError, clearError, plain } from './log.js';
import { updateColors } from './colors.js';
import { usesSpectrum, useOperator, spectrumSettled } from './steps.js';
import { writeHash } from './url-hash.js';
import { signals } from './signals.js';
import { state, onReset } from './state.js';
import { $, resetControls, enable, showFieldsFor, showValue, readField } from './dom.js';

// The stored spectrum of the open mesh and operator, if any; joins the job still computing it.
// `ended`: why the job that was computing it ended without it (spectrumSettled's).
export async function loadStoredSpectrum({ ended = null } = {}) {
  state.spectrum = null;
  updateSpectrumUi();
  try {
    const { response, body } = await api.request('GET', spectrumPath(), { allowStatus: [404] });
    if (response.status === 404) return;
    setSpectrum(body);
    // A job is still computing it (progressive spectra): join that job to follow its progress.
    if (body.complete === false && !state.job) {
      showValue($('k'), body.requested_k ?? body.k);
      await computeSpectrum();
    }
  } catch (error) {
    showError(error.message);
  } finally {
    spectrumSettled({ ended });
  }
}

function setSpectrum(body) {
  state.spectrum = {
    eigenvalues: body.eigenvalues,
    k: body.eigenvalues.length,
    complete: body.complete !== false,
    requested: body.requested_k ?? body.k,
  };
  if (!state.spectrum.complete)
    state.partialSeen = Math.max(state.partialSeen, body.eigenvalues.length);
  updateSpectrumUi();
}

export function updateSpectrumUi() {
  const count = state.spectrum ? state.spectrum.eigenvalues.length : 0;
  const requested = state.job ? state.requestedK : count;
  const max = Math.max(0, count - 1);
  $('eig-slider').max = max;
  $('eig-number').max = max;
  for (const id of ['eig-on', 'eig-slider', 'eig-number'])
    enable($(id), count > 0, spectrumNeeded());
  $('eig-info').textContent = count
    ? `λ_${state.eig.i} = ${eigenvalue(state.eig.i, 6)}` +
      ` (${count}${state.spectrum.complete ? '' : ` of ${state.spectrum.requested}, computing`} pairs)`
    : `No spectrum yet: ${spectrumNeeded()}.`;
  // The primary action in view: without a spectrum (nor a job), the plot gives way to a Compute
  // of its own.
  const compute = state.mesh !== null && count === 0 && state.job === null;
  $('no-spectrum').hidden = !compute;
  $('plot').hidden = $('plot-caption').hidden = compute;
  signals.spectrumShown.dispatch(count);
  drawPlot(requested);
}

// Why a control that needs the spectrum is disabled, and what to do.
export const spectrumNeeded = () =>
  !state.mesh
    ? 'open a mesh first'
    : state.job
      ? 'waiting for the first eigenvectors of the spectrum being computed'
      : 'compute the spectrum first (Compute, in the Spectrum panel)';

// What a filter the server refused for want of eigenpairs (spectrum_required) needs, in the
// page's words: the spectrum computed; or, when the spectrum shown has too few pairs (its answer
// says how many it needs), to wait for the job computing them or a larger k.
export function pairsNeeded(error) {
  const counts = /needs (\d+) eigenpairs but (\d+)/.exec(error.message);
  if (!state.spectrum || !counts)
    return 'it needs the spectrum of this mesh — press Compute in the Spectrum panel, then try again';
  const [needed, available] = [Number(counts[1]), Number(counts[2])];
  if (state.job && state.requestedK >= needed)
    return `it needs ${needed} eigenpairs and ${available} are computed so far — try again when the spectrum being computed has them`;
  return `it needs ${needed} eigenpairs and the spectrum has ${available} — set k to ${needed} or more in the Spectrum panel and press Compute`;
}

// The size of rounding noise on a zero eigenvalue of the spectrum shown: the solver gives the
// components' zeros exactly, and any component's first non-zero eigenvalue is far above this
// (about 1/R² and more for the cotangent and robust Laplacians with their mass, R the mesh's
// radius; π²/n² for the graph Laplacian of a path of n vertices, the least connected graph).
function zeroEigenvalue() {
  if (state.laplacian === 'graph') return 1e-12;
  const { min, max } = state.mesh?.bbox ?? { min: [0, 0, 0], max: [1, 1, 1] };
  const radius2 = min.reduce((sum, m, a) => sum + ((max[a] - m) / 2) ** 2, 0) || 1;
  return 1e-10 / radius2;
}
// λ_i to `digits` digits, 0 when it is rounding noise on 0 ('…' while it is not computed yet).
function eigenvalue(i, digits) {
  const value = state.spectrum.eigenvalues[i];
  if (value === undefined) return '…';
  return Math.abs(value) <= zeroEigenvalue() ? '0' : Number(value).toPrecision(digits);
}

// Why every eigenvalue shown is 0, and what shows the others: one 0 per component.
function zeroNote(count) {
  const components = state.mesh?.components ?? 0;
  if (components < count) return 'one per separate piece of the mesh';
  const kMax = Number($('k').max);
  return components < kMax
    ? `one per component (the mesh has ${components}): a k above ${components} shows more`
    : `one per component: the mesh has ${components}, more than the largest k (${kMax})`;
}

export function drawPlot(requested) {
  const lowpass = state.filter?.type === 'lowpass' ? state.filter.k : null;
  const count = state.spectrum ? state.spectrum.eigenvalues.length : 0;
  plot.set({
    eigenvalues: state.spectrum ? state.spectrum.eigenvalues : [],
    zero: zeroEigenvalue(),
    zeroNote: zeroNote(count),
    rejected: state.rejected,
    lowpass,
    current: state.eig.on ? state.eig.i : null,
    requested: requested ?? (state.job ? state.requestedK : 0),
  });
}

// ---------------------------------------------------------------------------------------------
// The job

let jobTimer = null;
export function stopJob() {
  if (jobTimer) clearTimeout(jobTimer);
  jobTimer = null;
  state.job = null;
  $('cancel').disabled = true;
}

async function computeSpectrum() {
  if (!state.mesh) return;
  clearError();
  const k = Number(readField($('k')));
  state.requestedK = k;
  try {
    const { response, body } = await api.request('POST', meshPath('/spectra'), {
      body: { laplacian: state.laplacian, mass: state.mass, k },
    });
    if (response.status === 200) {
      setJobProgress(1, 'stored');
      setSpectrum(body);
      spectrumSettled();
      return;
    }
    state.job = {
      id: body.job.id,
      url: body.job.url,
      state: body.job.state,
      progress: body.job.progress,
      pairs: 0,
    };
    state.progressMax = 0;
    $('cancel').disabled = false;
    setJobProgress(body.job.progress, body.job.state);
    updateSpectrumUi();
    pollJob(state.job, state.mesh.id);
  } catch (error) {
    showError(error.message);
  }
}

function setJobProgress(progress, text) {
  state.progressMax = Math.max(state.progressMax, progress);
  $('job-progress').value = progress;
  $('job-progress').hidden = false;
  $('job-text').classList.remove('error');
  $('job-text').textContent = `${Math.round(progress * 100)} % ${text ?? ''}`;
}
// A job that ended without its spectrum: said in words (red if it failed), no progress bar.
function setJobEnded(text, failed) {
  $('job-progress').value = 0;
  $('job-progress').hidden = true;
  $('job-text').classList.toggle('error', failed);
  $('job-text').textContent = text;
}
const JOB_ADVICE = 'try a larger k, or the other Laplacian';

async function pollJob(job, meshId) {
  if (state.job !== job || state.mesh?.id !== meshId) return;
  try {
    const { body } = await api.request('GET', job.url ?? `/api/jobs/${job.id}`);
    if (state.job !== job) return;
    job.state = body.state;
    job.progress = body.progress;
    if (body.state === 'done') {
      stopJob();
      setJobProgress(1, 'done');
      await loadStoredSpectrum();
      return;
    }
    if (body.state === 'failed' || body.state === 'cancelled') {
      stopJob();
      let ended = 'was cancelled';
      if (body.state === 'failed') {
        const reason = plain(body.message) || 'the solver gave up';
        setJobEnded(`failed: ${reason} — ${JOB_ADVICE}`, true);
        showError(`Computing the spectrum failed: ${reason} — ${JOB_ADVICE}.`);
        ended = `failed (${reason})`;
      } else setJobEnded('cancelled — press Compute to start again', false);
      // The pairs shown while it ran are gone with the job: show what the server has now (the
      // steps waiting for them say why they cannot be made).
      await loadStoredSpectrum({ ended });
      return;
    }
    setJobProgress(body.progress, `${body.state}${body.message ? ` — ${body.message}` : ''}`);
    // Progressive spectra: the pairs locked so far are readable while the job runs.
    if (typeof body.pairs === 'number' && body.pairs > job.pairs) {
      job.pairs = body.pairs;
      const { response, body: partial } = await api.request('GET', spectrumPath(), {
        allowStatus: [404],
      });
      if (response.status === 200 && state.job === job) setSpectrum(partial);
    }
  } catch (error) {
    showError(error.message);
    stopJob();
    return;
  }
  jobTimer = setTimeout(() => pollJob(job, meshId), 200);
}

$('compute').addEventListener('click', computeSpectrum);
$('compute-now').addEventListener('click', () => {
  $('panel-spectrum').open = true; // its progress bar and Cancel
  computeSpectrum();
});
$('cancel').addEventListener('click', async () => {
  if (!state.job) return;
  try {
    await api.request('DELETE', `/api/jobs/${state.job.id}`);
  } catch (error) {
    showError(error.message);
  }
});
$('laplacian').addEventListener('change', () => {
  state.laplacian = $('laplacian').value;
  afterOperatorChange();
});
$('mass').addEventListener('change', () => {
  state.mass = $('mass').value;
  afterOperatorChange();
});

// Shows the operator's stored spectrum (state.laplacian and state.mass are the new ones) and has
// the steps made with another operator made again with this one (steps.js's useOperator): the
// picture is always of the operator the panel names. When a spectral filter among them needs a
// spectrum the server does not store, it is computed now, with as many pairs as the one before
// (its progress here; those steps wait for it).
export async function afterOperatorChange() {
  const pairs = state.spectrum?.eigenvalues.length ?? 0;
  stopJob();
  eigCache.clear();
  state.eig.on = false;
  $('eig-on').checked = false;
  updateColors();
  writeHash();
  if (!state.mesh) return;
  await loadStoredSpectrum();
  const operator = { laplacian: state.laplacian, mass: state.mass };
  const spectralToMake = state.history.stack.some(
    (step) =>
      usesSpectrum(step) &&
      (!step.positions ||
        step.request.laplacian !== operator.laplacian ||
        step.request.mass !== operator.mass),
  );
  if (spectralToMake && !state.spectrum && !state.job) {
    if (pairs) showValue($('k'), pairs);
    await computeSpectrum();
  }
  // The operator changed again meanwhile: that change makes the steps.
  if (state.laplacian === operator.laplacian && state.mass === operator.mass) useOperator(operator);
}

// Undo or redo went to steps made with another operator: the panel shows that one (its steps are
// as they were made, nothing is recomputed).
signals.stackOperator.add(({ laplacian, mass }) => {
  state.laplacian = $('laplacian').value = laplacian;
  if (mass) state.mass = $('mass').value = mass;
  afterOperatorChange();
});

// ---------------------------------------------------------------------------------------------
// Eigenvectors

const eigCache = new Map();

// Another mesh: no job, no progress, the operator, k and i as the page starts with them.
onReset(() => {
  stopJob();
  eigCache.clear();
  resetControls($('panel-spectrum'));
  resetControls($('panel-eigen'));
  showFieldsFor($('panel-eigen'), 'auto');
  setJobEnded('', false);
  $('job-progress').hidden = false;
});

async function fetchEigenvector(i) {
  const key = `${state.laplacian}/${state.mass}/${i}`;
  if (eigCache.has(key)) return eigCache.get(key);
  const { body } = await api.request('GET', spectrumPath(`/eigenvectors/${i}`), {
    accept: 'application/octet-stream',
    as: 'arraybuffer',
  });
  const values = new Float32Array(body);
  eigCache.set(key, values);
  if (eigCache.size > 32) eigCache.delete(eigCache.keys().next().value);
  return values;
}

// Shows φ_i (clamped to the pairs there are), or only selects it with on = false.
export function setEigen(i, { on = true } = {}) {
  if (!state.spectrum) return;
  i = Math.max(0, Math.min(state.spectrum.eigenvalues.length - 1, Math.round(i)));
  state.eig.i = i;
  state.eig.on = on;
  $('eig-on').checked = on;
  showValue($('eig-slider'), i);
  showValue($('eig-number'), i);
  updateSpectrumUi();
  writeHash();
  if (!on) {
    updateColors();
    return;
  }
  const meshId = state.mesh.id;
  eigChannel.submit({
    run: () => fetchEigenvector(i),
    apply: (values) => {
      if (state.mesh?.id !== meshId || state.eig.i !== i) return;
      state.eig.values = values;
      updateColors();
      state.eigApplied = i;
    },
    fail: (error) => showError(`Eigenvector ${i} could not be shown: ${plain(error.message)}`),
  });
}

// The plot as a control: a click shows φ_i (filters-panel.js does the cutoff and band-reject),
// the bar under the pointer is named with its eigenvalue.
signals.plotAction.add((i, action) => {
  if (action === 'show') setEigen(i);
});
signals.plotHover.add((i) => {
  const known = i !== null && state.spectrum?.eigenvalues[i] !== undefined;
  $('plot-tip').textContent = known ? `i = ${i}, λ = ${eigenvalue(i, 4)}` : '';
});
$('plot-mode').addEventListener('change', () => {
  plot.mode = $('plot-mode').value;
});

$('eig-slider').addEventListener('input', () => setEigen(Number($('eig-slider').value)));
$('eig-number').addEventListener('change', () => setEigen(Number(readField($('eig-number')))));
$('color-map').addEventListener('change', () => {
  state.colorMap = $('color-map').value;
  updateColors();
  writeHash();
});
// The colours' range: the menu, and the typed range's two fields (shown for 'typed' only).
export function setColorRange({ mode, lo = null, hi = null }) {
  state.colorRange = { mode, lo, hi };
  $('color-range').value = mode;
  if (mode === 'typed') {
    showValue($('range-min'), lo ?? '');
    showValue($('range-max'), hi ?? '');
  }
  showFieldsFor($('panel-eigen'), mode);
  updateColors();
  writeHash();
}
$('color-range').addEventListener('change', () => {
  const mode = $('color-range').value;
  // A typed range starts from the range shown.
  const [lo, hi] = state.eig.range ?? [null, null];
  if (mode === 'typed')
    setColorRange({ mode, lo: Number(lo?.toPrecision(3)), hi: Number(hi?.toPrecision(3)) });
  else setColorRange({ mode });
});
for (const id of ['range-min', 'range-max'])
  $(id).addEventListener('change', () =>
    setColorRange({
      mode: 'typed',
      lo: Number(readField($('range-min'))),
      hi: Number(readField($('range-max'))),
    }),
  );
showFieldsFor($('panel-eigen'), 'auto');
$('eig-on').addEventListener('change', () => setEigen(state.eig.i, { on: $('eig-on').checked }));
