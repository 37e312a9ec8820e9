// The URL hash: mesh, operator, open panel, eigenvector, filter, up axis and camera, so that a
// reload or a shared link shows the same view (main.js restores it). Readable as it stands:
//   #mesh=ID&L=cotan&panel=filter&eig=4&filter=lowpass;k=6&up=+z&cam=1.2,0.3,-2;0,0.1,0
// (a filter is its type then key=value pairs, lists comma-separated; the camera its position,
// then its target). Links of the earlier form, the filter as URL-encoded JSON, still read.
import { viewer } from './services.js';
import { state } from './state.js';

// Characters a fragment may hold as they are (RFC 3986 pchar), beyond encodeURIComponent's;
// readHash splits a field at its first '=', so a value may hold more.
const encode = (value) =>
  encodeURIComponent(value).replace(/%(2C|3B|3A|3D|2B|40|21|24|27|28|29|2A)/gi, (m) =>
    decodeURIComponent(m),
  );
const number = (v) => Number(v.toPrecision(6));

// Filter request ↔ "type;key=value;key=a,b,c".
const LIST_KEYS = new Set(['frequencies', 'gains']);
export function filterToText({ type, laplacian, mass, ...fields }) {
  const parts = [type];
  for (const [key, value] of Object.entries(fields))
    parts.push(`${key}=${Array.isArray(value) ? value.join(',') : value}`);
  return parts.join(';');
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

// The hash's text for the page as it is.
export function hashText() {
  const fields = [];
  const add = (key, value) => fields.push(`${key}=${encode(value)}`);
  if (state.mesh) add('mesh', state.mesh.id);
  add('L', state.laplacian);
  if (state.mass !== 'voronoi') add('mass', state.mass);
  add('panel', state.panel);
  if (state.eig.on) add('eig', state.eig.i);
  if (state.filter) add('filter', filterToText(state.filter));
  if (state.mesh && state.upAxis !== 'auto') add('up', state.upAxis);
  if (state.mesh) {
    const { position, target } = viewer.cameraPose();
    add('cam', `${position.map(number).join(',')};${target.map(number).join(',')}`);
  }
  return `#${fields.join('&')}`;
}

export function writeHash() {
  if (state.restoring) return;
  const hash = hashText();
  if (location.hash !== hash) window.history.replaceState(null, '', hash);
}

// The camera moves often: its hash is written once it rests.
let cameraTimer = null;
viewer.controls.addEventListener('change', () => {
  clearTimeout(cameraTimer);
  cameraTimer = setTimeout(writeHash, 250);
});

// {mesh, laplacian, mass, panel, eig, filter, up, camera} from the hash (null where absent).
export function readHash() {
  const params = new Map();
  for (const field of location.hash.slice(1).split('&')) {
    const at = field.indexOf('=');
    if (at <= 0) continue;
    try {
      params.set(field.slice(0, at), decodeURIComponent(field.slice(at + 1)));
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
    filter: null,
    up: params.get('up') ?? null,
    camera: null,
  };
  try {
    if (params.get('filter')) restore.filter = filterFromText(params.get('filter'));
  } catch {
    /* ignore */
  }
  const cam = (params.get('cam') ?? '').split(';').map((v) => v.split(',').map(Number));
  if (cam.length === 2 && cam.every((v) => v.length === 3 && v.every(Number.isFinite)))
    restore.camera = { position: cam[0], target: cam[1] };
  return restore;
}
