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

// Whole-mesh filter and edit answers of a mesh of at least `compactFrom` vertices come quantised
// ("encoding": "quantized": half the bytes, which is what Chromium's reading of a large answer
// costs; within extent / 131070 per axis of the float32 answer); smaller meshes' as float32.
// The server holds the result (keep) as float32 either way. The view's normals are compact from
// the same size (surface.js's normalAttribute). The tests set it.
export const answers = { compactFrom: 250000 };

export const viewer = new Viewer($('view'), answers);
viewer.positionsComing = () => filterChannel.inflight || editChannel.inflight;
export const plot = new SpectrumPlot($('plot'), {
  onAction: (i, action) => signals.plotAction.dispatch(i, action),
  onHover: (i) => signals.plotHover.dispatch(i),
});

export const meshPath = (suffix = '') => `/api/meshes/${state.mesh.id}${suffix}`;
export const spectrumPath = (suffix = '') =>
  `${meshPath(`/spectra/${state.laplacian}`)}${suffix}?mass=${state.mass}`;

// A "quantized" answer (server/http/encode.h): six float64, the box's minimum and the step per
// axis, then three uint16 per vertex; as float32 positions, into `positions` when it has their
// length.
export function dequantize(buffer, positions = null) {
  const box = new Float64Array(buffer, 0, 6);
  const q = new Uint16Array(buffer, 48);
  if (positions?.length !== q.length) positions = new Float32Array(q.length);
  const [x0, y0, z0, dx, dy, dz] = box;
  for (let j = 0; j < q.length; j += 3) {
    positions[j] = x0 + q[j] * dx;
    positions[j + 1] = y0 + q[j + 1] * dy;
    positions[j + 2] = z0 + q[j + 2] * dz;
  }
  return positions;
}

// Filter and edit answers: positions as float32 (the whole mesh, or an ROI's rows; with
// `compact`, a whole-mesh answer quantised, decoded here), and the server's id of the result when
// the body asks it to keep it ("keep"; X-Result-Id). With `positions` (a Float32Array) the
// request starts from that shape rather than the stored mesh's: a form of the JSON fields
// ("request") and the positions as float32 ("positions").
export async function postFloat32(path, body, positions = null, { compact = false } = {}) {
  let payload = compact ? { ...body, encoding: 'quantized' } : body;
  if (positions) {
    const fields = payload;
    payload = new FormData();
    payload.append('request', new Blob([JSON.stringify(fields)], { type: 'application/json' }));
    payload.append('positions', new Blob([positions]));
  }
  const answer = api.request('POST', path, {
    body: payload,
    accept: 'application/octet-stream',
    as: 'arraybuffer',
  });
  // The decoded positions' array made (and its pages touched) while the server works: a fresh
  // array of a large mesh costs its page faults when first written, several times the decoding.
  const decoded = compact ? new Float32Array(3 * viewer.vertexCount).fill(0) : null;
  const { response, body: buffer } = await answer;
  return {
    positions: compact ? dequantize(buffer, decoded) : new Float32Array(buffer),
    resultId: response.headers.get('X-Result-Id'),
  };
}
