// What every panel shares: the HTTP client, the 3D view, the eigenvalue plot, one request
// channel per control and the mesh's routes.
import { Api, Channel } from './api.js';
import { log, askToken } from './log.js';
import { Viewer } from './viewer.js';
import { SpectrumPlot } from './plot.js';
import { signals } from './signals.js';
import { state } from './state.js';
import { $ } from './dom.js';

export const api = new Api({ log, askToken });

// Filter and edit answers both write the positions: one gate drops the older of the two.
const positionsGate = { applied: 0, next: 0 };
export const filterChannel = new Channel(positionsGate);
export const editChannel = new Channel(positionsGate);
export const eigChannel = new Channel();

export const viewer = new Viewer($('view'));
export const plot = new SpectrumPlot($('plot'), {
  onAction: (i, action) => signals.plotAction.dispatch(i, action),
  onHover: (i) => signals.plotHover.dispatch(i),
});

export const meshPath = (suffix = '') => `/api/meshes/${state.mesh.id}${suffix}`;
export const spectrumPath = (suffix = '') =>
  `${meshPath(`/spectra/${state.laplacian}`)}${suffix}?mass=${state.mass}`;

// Filter and edit answers: positions as float32 (the whole mesh, or an ROI's rows), and the
// server's id of the result when the body asks it to keep it ("keep"; X-Result-Id). With
// `positions` (a Float32Array) the request starts from that shape rather than the stored mesh's:
// a form of the JSON fields ("request") and the positions as float32 ("positions").
export async function postFloat32(path, body, positions = null) {
  let payload = body;
  if (positions) {
    payload = new FormData();
    payload.append('request', new Blob([JSON.stringify(body)], { type: 'application/json' }));
    payload.append('positions', new Blob([positions]));
  }
  const { response, body: buffer } = await api.request('POST', path, {
    body: payload,
    accept: 'application/octet-stream',
    as: 'arraybuffer',
  });
  return {
    positions: new Float32Array(buffer),
    resultId: response.headers.get('X-Result-Id'),
  };
}
