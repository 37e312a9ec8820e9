// The URL hash: mesh, operator, open panel, eigenvector and filter, so that a reload or a shared
// link shows the same view (main.js restores it).
import { state } from './state.js';

export function writeHash() {
  if (state.restoring) return;
  const params = new URLSearchParams();
  if (state.mesh) params.set('mesh', state.mesh.id);
  params.set('L', state.laplacian);
  if (state.mass !== 'voronoi') params.set('mass', state.mass);
  params.set('panel', state.panel);
  if (state.eig.on) params.set('eig', state.eig.i);
  if (state.filter) params.set('filter', JSON.stringify(state.filter));
  const hash = `#${params}`;
  if (location.hash !== hash) window.history.replaceState(null, '', hash);
}

// {mesh, laplacian, mass, panel, eig, filter} from the hash (null where absent).
export function readHash() {
  const params = new URLSearchParams(location.hash.slice(1));
  const restore = {
    mesh: params.get('mesh'),
    laplacian: params.get('L') ?? 'cotan',
    mass: params.get('mass') ?? 'voronoi',
    panel: params.get('panel'),
    eig: params.has('eig') ? Number(params.get('eig')) : null,
    filter: null,
  };
  try {
    if (params.get('filter')) restore.filter = JSON.parse(params.get('filter'));
  } catch {
    /* ignore */
  }
  return restore;
}
