// The URL hash: mesh, operator, open panel, eigenvector, the steps of the shape shown, up axis and
// camera, so that a reload or a shared link shows the same view (main.js restores it). Readable
// as it stands:
//   #mesh=ID&L=cotan&panel=filter&eig=4&map=viridis&range=-0.02,0.02&light=matcap&step=edit;method=laplacian;laplacian=cotan;anchors=;
//   handles=12,0.1,0.2,0.3;rois=12,0.4&step=lowpass;k=6&up=+z&cam=1.2,0.3,-2;0,0.1,0
// (one `step` per step of the operation stack after the original, in order: its type then
// key=value pairs, lists comma-separated; an edit's handles are vertex, x, y, z each and its ROIs
// centre, radius each; `shown=N` the step shown when it is not the last; the camera its position,
// then its target). Links of the earlier form,
// one `filter` (also as URL-encoded JSON), still read.
import { viewer } from './services.js';
import { state } from './state.js';

// Characters a fragment may hold as they are (RFC 3986 pchar), beyond encodeURIComponent's;
// readHash splits a field at its first '=', so a value may hold more.
const encode = (value) =>
  encodeURIComponent(value).replace(/%(2C|3B|3A|3D|2B|40|21|24|27|28|29|2A)/gi, (m) =>
    decodeURIComponent(m),
  );
const number = (v) => Number(v.toPrecision(6));

// A request ↔ "type;key=value;key=a,b,c". A filter's Laplacian and mass are the link's own (L,
// mass); an edit keeps its Laplacian.
const LIST_KEYS = new Set(['frequencies', 'gains', 'anchors', 'handles', 'rois', 'regions']);
const fieldsToText = (type, fields) =>
  [
    type,
    ...Object.entries(fields).map(
      ([key, value]) => `${key}=${Array.isArray(value) ? value.join(',') : value}`,
    ),
  ].join(';');
export function filterToText({ type, laplacian: _l, mass: _m, ...fields }) {
  return fieldsToText(type, fields);
}
export function filterFromText(text) {
  if (text.startsWith('{')) return JSON.parse(text); // the earlier links
  const [type, ...parts] = text.split(';');
  const filter = { type };
  for (const part of parts) {
    const [key, value = ''] = part.split('=');
    if (LIST_KEYS.has(key)) filter[key] = value === '' ? [] : value.split(',').map(Number);
    else filter[key] = value !== '' && !Number.isNaN(Number(value)) ? Number(value) : value;
  }
  return filter;
}

// A step of the operation stack as the link writes it: a filter as above; an edit its method,
// Laplacian, iterations (ARAP), anchors, handles (vertex, x, y, z) and ROIs (centre, radius); the
// stretch its axis, rate and Laplacian.
export function stepToText(step) {
  const r = step.request;
  if (step.kind === 'filter') return filterToText(r);
  if (step.kind === 'stretch')
    return fieldsToText('stretch', { axis: r.axis, rate: r.rate, laplacian: r.laplacian });
  const e = step.edit;
  const fields = { method: r.method };
  if (r.laplacian) fields.laplacian = r.laplacian;
  if (r.iterations) fields.iterations = r.iterations;
  fields.anchors = [...e.anchors].sort((a, b) => a - b);
  fields.handles = [...e.handles].flatMap(([v, p]) => [v, ...p]);
  fields.rois = [...e.rois].flatMap(([v, radius]) => [v, radius]);
  fields.regions = [...e.regions].flatMap(([v, radius]) => [v, radius]);
  if (e.handle !== null) fields.handle = e.handle;
  return fieldsToText('edit', fields);
}

// The hash's text for the page as it is.
export function hashText() {
  const fields = [];
  const add = (key, value) => fields.push(`${key}=${encode(value)}`);
  if (state.mesh) add('mesh', state.mesh.id);
  add('L', state.laplacian);
  if (state.mass !== 'voronoi') add('mass', state.mass);
  add('panel', state.panel);
  if (state.eig.on) add('eig', state.eig.i);
  if (state.colorMap !== 'diverging') add('map', state.colorMap);
  const range = state.colorRange;
  if (range.mode === 'typed') add('range', `${number(range.lo)},${number(range.hi)}`);
  else if (range.mode !== 'auto') add('range', range.mode);
  if (state.lighting !== 'lit') add('light', state.lighting);
  const { stack, shown } = state.history;
  for (const step of stack.slice(1)) add('step', stepToText(step));
  if (shown < stack.length - 1) add('shown', shown);
  if (state.mesh && state.upAxis !== 'auto') add('up', state.upAxis);
  if (state.mesh) {
    const { position, target } = viewer.cameraPose();
    add('cam', `${position.map(number).join(',')};${target.map(number).join(',')}`);
  }
  return `#${fields.join('&')}`;
}

// The hash as the page last wrote or read it. One that differs was set from outside (a pasted
// link, a navigation) and its hashchange is still queued: the page's state written over it would
// lose it, and the handler would then see no change, so writeHash leaves it to the handler.
let knownHash = location.hash;

export function writeHash() {
  if (state.restoring || location.hash !== knownHash) return;
  const hash = hashText();
  if (location.hash !== hash) window.history.replaceState(null, '', hash);
  knownHash = location.hash;
}

// The camera moves often: its hash is written once it rests.
let cameraTimer = null;
viewer.controls.addEventListener('change', () => {
  clearTimeout(cameraTimer);
  cameraTimer = setTimeout(writeHash, 250);
});

// {mesh, laplacian, mass, panel, eig, steps, stepTexts, shown, up, camera, map, range, light}
// from the hash (null where absent; steps the requests stepToText wrote, [] for none, and
// stepTexts their text).
export function readHash() {
  knownHash = location.hash;
  const params = new Map();
  const stepTexts = [];
  for (const field of location.hash.slice(1).split('&')) {
    const at = field.indexOf('=');
    if (at <= 0) continue;
    try {
      const [key, value] = [field.slice(0, at), decodeURIComponent(field.slice(at + 1))];
      if (key === 'step') stepTexts.push(value);
      else params.set(key, value);
    } catch {
      /* a malformed field is ignored */
    }
  }
  const restore = {
    mesh: params.get('mesh') ?? null,
    laplacian: params.get('L') ?? 'cotan',
    mass: params.get('mass') ?? 'voronoi',
    panel: params.get('panel') ?? null,
    eig: params.has('eig') ? Number(params.get('eig')) : null,
    steps: [],
    stepTexts,
    up: params.get('up') ?? null,
    camera: null,
    map: params.get('map') ?? null,
    range: null,
    light: params.get('light') ?? null,
    shown: null,
  };
  const range = params.get('range');
  if (range) {
    const [lo, hi] = range.split(',').map(Number);
    restore.range = range.includes(',') ? { mode: 'typed', lo, hi } : { mode: range };
  }
  const shown = Number(params.get('shown'));
  if (params.has('shown') && Number.isInteger(shown) && shown >= 0) restore.shown = shown;
  if (!stepTexts.length && params.get('filter')) stepTexts.push(params.get('filter'));
  try {
    restore.steps = stepTexts.map(filterFromText).filter((step) => step.type);
  } catch {
    /* a malformed step: none is restored */
  }
  const cam = (params.get('cam') ?? '').split(';').map((v) => v.split(',').map(Number));
  if (cam.length === 2 && cam.every((v) => v.length === 3 && v.every(Number.isFinite)))
    restore.camera = { position: cam[0], target: cam[1] };
  return restore;
}
