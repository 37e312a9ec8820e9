// window.lapmesh: what the browser tests (tests/web/) and bench/bench_page.mjs read of the page.
// Loaded by main.js only when the page is opened by them (window.lapmeshTestHook, set by
// tests/web/browser.mjs before the page's scripts run): the page itself never needs it.
import { api, viewer, plot, filterChannel, editChannel, eigChannel, answers } from './services.js';
import { logStats, lastLine } from './log.js';
import { preparingEdit } from './edit-panel.js';
import { recomputing } from './steps.js';
import { state } from './state.js';
import { $ } from './dom.js';
import { coarseDrawing } from './coarse.js';
import { clusterIndex } from './cluster.js';
import { writeHash } from './url-hash.js';

// The log's last entries (newest first) and the line each wrote.
const logEntries = [];
const writeLog = api.log;
api.log = (entry) => {
  writeLog(entry);
  logEntries.unshift({ ...entry, line: lastLine() });
  logEntries.splice(50);
};

const busy = () =>
  filterChannel.busy ||
  editChannel.busy ||
  eigChannel.busy ||
  state.job !== null ||
  recomputing !== null ||
  preparingEdit();
const handleScreen = () =>
  viewer.handleMarker ? viewer.toScreen(viewer.handleMarker.position) : null;

// Bytes the view hands to WebGL's buffers (bufferData and bufferSubData) since the hook loaded:
// what its frames upload.
const uploads = { bytes: 0 };
const gl = viewer.renderer.getContext();
const bytesOf = (data, srcOffset = 0, length = undefined) =>
  ArrayBuffer.isView(data)
    ? (length ?? data.length - srcOffset) * (data.BYTES_PER_ELEMENT ?? 1)
    : (data?.byteLength ?? 0);
const bufferData = gl.bufferData.bind(gl);
const bufferSubData = gl.bufferSubData.bind(gl);
gl.bufferData = (target, data, usage, ...rest) => {
  uploads.bytes += bytesOf(data, ...rest);
  return bufferData(target, data, usage, ...rest);
};
gl.bufferSubData = (target, offset, data, ...rest) => {
  uploads.bytes += bytesOf(data, ...rest);
  return bufferSubData(target, offset, data, ...rest);
};

// The index counts of the triangle draws of the last frame rendered (drawElements with TRIANGLES):
// which surface it drew, coarse or whole (coarse.js).
const drawn = { frame: -1, counts: [] };
const drawElements = gl.drawElements.bind(gl);
gl.drawElements = (mode, count, ...rest) => {
  if (drawn.frame !== viewer.frames) Object.assign(drawn, { frame: viewer.frames, counts: [] });
  if (mode === gl.TRIANGLES) drawn.counts.push(count);
  return drawElements(mode, count, ...rest);
};

// Milliseconds the view takes to draw one frame (rendered, then one pixel read back: WebGL's
// reading waits for the drawing), the coarse surface's or the whole mesh's: as the view draws
// them, or both at `pixelRatio`.
function timeDraw({ coarse = false, pixelRatio = null } = {}) {
  const [ratio, fraction] = [viewer.pixelRatio, coarseDrawing.pixelRatio];
  if (pixelRatio !== null) [viewer.pixelRatio, coarseDrawing.pixelRatio] = [pixelRatio, 1];
  const was = viewer.coarseNow;
  viewer.coarseNow = coarse;
  const pixel = new Uint8Array(4);
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
  const t0 = performance.now();
  viewer.renderSingle();
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
  const ms = performance.now() - t0;
  viewer.coarseNow = was;
  [viewer.pixelRatio, coarseDrawing.pixelRatio] = [ratio, fraction];
  return ms;
}

window.lapmesh = {
  ready: false, // set once the page has opened what its URL names (main.js)
  // What bench/bench_page.mjs polls: no positions copy.
  light() {
    return {
      meshId: state.mesh?.id ?? null,
      vertexCount: state.mesh ? viewer.vertexCount : 0,
      framesSinceOpen: state.mesh ? viewer.frames - state.framesAtOpen : 0,
      openTimings: state.openTimings,
      spectrumCount: state.spectrum ? state.spectrum.eigenvalues.length : 0,
      appliedFilter: state.appliedFilter,
      eigApplied: state.eigApplied,
      roiCount: state.roiIds.length,
      roiUpdates: state.roiUpdates,
      stack: {
        length: state.history.stack.length,
        computed: state.history.stack.filter((step) => step.positions).length,
        shown: state.history.shown,
        requests: state.history.stack.map((step) => step.request),
      },
      handle: state.edit.handle,
      camera: viewer.cameraState(),
      handleScreen: handleScreen(),
      busy: busy(),
      serverMs: logStats.serverMs,
      latency: {
        filter: filterChannel.latencies,
        edit: editChannel.latencies,
        eig: eigChannel.latencies,
      },
      phases: { filter: filterChannel.phases, edit: editChannel.phases, eig: eigChannel.phases },
      updates: viewer.updateTimings,
      lastRefitMs: viewer.lastRefitMs ?? null,
      refits: viewer.refits ?? 0,
      software: viewer.software,
      drawn: viewer.lastDrawn ?? null,
      drawnFrames: { ...(viewer.drawnFrames ?? {}) },
    };
  },
  // From how many vertices the view draws coarse while sliders move, and how long after input
  // it draws the whole mesh again (coarse.js), for a test to set.
  coarseDrawing,
  // The coarse surface (coarse.js): its index count and the whole mesh's, whether it is drawn now
  // and what the last frame drew (drawElements' counts), its triangles with a repeated corner,
  // the box of the vertices it uses and the whole mesh's.
  coarse() {
    const full = viewer.mesh.geometry.index.array;
    const index = viewer.coarseMesh?.geometry.index.array ?? null;
    const box = (ids) => {
      const p = viewer.positions;
      const lo = [Infinity, Infinity, Infinity],
        hi = [-Infinity, -Infinity, -Infinity];
      for (const v of ids)
        for (let k = 0; k < 3; ++k) {
          lo[k] = Math.min(lo[k], p[3 * v + k]);
          hi[k] = Math.max(hi[k], p[3 * v + k]);
        }
      return { lo, hi };
    };
    let repeated = 0;
    if (index)
      for (let f = 0; f < index.length; f += 3)
        if (index[f] === index[f + 1] || index[f + 1] === index[f + 2] || index[f] === index[f + 2])
          ++repeated;
    return {
      indexCount: index?.length ?? null,
      fullCount: full.length,
      coarseNow: Boolean(viewer.coarseNow),
      lastDrawn: viewer.lastDrawn ?? null,
      drawnCounts: [...drawn.counts],
      repeated,
      box: index ? box(index) : null,
      fullBox: box(full),
      buildMs: viewer.coarseBuildMs ?? null,
    };
  },
  // Draw times (timeDraw) of the whole mesh and the coarse surface, `frames` each, alternated, as
  // the view draws them ('page') and at each of `pixelRatios` (after `vertices`: the coarse
  // surface made again for that many).
  drawTimes({ frames = 3, pixelRatios = [null], vertices = null } = {}) {
    if (viewer.vertexCount < coarseDrawing.from) return null;
    if (vertices !== null && vertices !== coarseDrawing.vertices) coarseDrawing.vertices = vertices;
    if (vertices !== null || !viewer.coarseMesh) {
      const t0 = performance.now();
      viewer.setCoarse(
        clusterIndex(viewer.positions, viewer.mesh.geometry.index.array, coarseDrawing.vertices),
      );
      viewer.coarseBuildMs = performance.now() - t0;
    }
    for (const coarse of [false, true]) timeDraw({ coarse }); // uploads
    const out = {
      coarseIndexCount: viewer.coarseMesh.geometry.index.count,
      buildMs: viewer.coarseBuildMs,
    };
    for (const pixelRatio of pixelRatios)
      for (const coarse of [false, true])
        out[`${coarse ? 'coarse' : 'full'}@${pixelRatio ?? 'page'}`] = [];
    for (let i = 0; i < frames; ++i)
      for (const pixelRatio of pixelRatios)
        for (const coarse of [false, true])
          out[`${coarse ? 'coarse' : 'full'}@${pixelRatio ?? 'page'}`].push(
            timeDraw({ coarse, pixelRatio }),
          );
    viewer.requestRender();
    return out;
  },
  // The page writing its state into the hash now (as a camera at rest or a control does).
  writeHash: () => writeHash(),
  normalsDeviation: () => viewer.normalsDeviation(),
  uploadedBytes: () => uploads.bytes,
  // How the view holds its normals, and the largest difference of a component from unit float32
  // normals of the shape shown (a whole-mesh pass: what the exports write).
  normals() {
    const held = viewer.mesh.geometry.getAttribute('normal');
    const exact = viewer.floatNormals();
    let error = 0;
    for (let v = 0; v < held.count; ++v)
      for (let k = 0; k < 3; ++k)
        error = Math.max(error, Math.abs(held.getComponent(v, k) - exact[3 * v + k]));
    return {
      type: held.array.constructor.name,
      itemSize: held.itemSize,
      normalized: held.normalized,
      error,
    };
  },
  // From how many vertices whole-mesh answers come quantised (services.js), for a test to set.
  answers,
  // The surface's vertex colours (linear RGB, 3 per vertex).
  vertexColors: () => Array.from(viewer.mesh.geometry.getAttribute('color').array),
  // The shape of step i of the stack (null until computed).
  stepShape: (i) => {
    const p = state.history.stack[i]?.positions;
    return p ? Array.from(p) : null;
  },
  // The view's own pixels (no overlays) as a PNG data URL.
  canvasPng: () => viewer.screenshot(),
  // A textured input's skins (viewer.setSkins): how many layout vertices they draw, whether they
  // show, the largest distance of a layout vertex from its welded vertex (0: no tearing), the
  // welded ids.
  skins() {
    if (!viewer.skins) return null;
    const p = viewer.positions;
    let vertices = 0,
      gap = 0;
    for (const { mesh, ids } of viewer.skins) {
      const q = mesh.geometry.getAttribute('position').array;
      vertices += ids.length;
      ids.forEach((id, v) => {
        for (let k = 0; k < 3; ++k) gap = Math.max(gap, Math.abs(q[3 * v + k] - p[3 * id + k]));
      });
    }
    return {
      count: viewer.skins.length,
      vertices,
      gap,
      visible: viewer.skins[0].mesh.visible,
      ids: viewer.skins.flatMap(({ ids }) => Array.from(ids)), // each layout vertex's welded id
    };
  },
  // Times n picks at points spread over the view (the raycast alone).
  benchPick(n) {
    const rect = viewer.canvas.getBoundingClientRect();
    const times = [];
    for (let j = 0; j < n; ++j) {
      const event = {
        clientX: rect.left + rect.width * (0.3 + 0.4 * ((j * 0.618) % 1)),
        clientY: rect.top + rect.height * (0.3 + 0.4 * ((j * 0.382) % 1)),
      };
      const t0 = performance.now();
      viewer.pick(event);
      times.push(performance.now() - t0);
    }
    return times;
  },
  state() {
    const plotRect = $('plot').getBoundingClientRect();
    const { spectrum, eig, edit } = state;
    return {
      meshId: state.mesh?.id ?? null,
      report: state.mesh,
      vertexCount: state.mesh ? viewer.vertexCount : 0,
      laplacian: state.laplacian,
      mass: state.mass,
      panel: state.panel,
      spectrum: spectrum
        ? {
            count: spectrum.eigenvalues.length,
            complete: spectrum.complete,
            eigenvalues: [...spectrum.eigenvalues],
          }
        : null,
      job: state.job ? { ...state.job } : null,
      progress: Number($('job-progress').value),
      progressMax: state.progressMax,
      partialSeen: state.partialSeen,
      plotBars: plot.bars.map((b) => ({
        i: b.i,
        x: plotRect.left + b.x + b.w / 2,
        y: plotRect.top + b.y + b.h / 2,
      })),
      plotTexts: [...plot.texts],
      eig: { on: eig.on, i: eig.i, min: eig.min, max: eig.max, range: eig.range },
      histogram: eig.histogram ? { ...eig.histogram, bins: Array.from(eig.histogram.bins) } : null,
      colorRange: { ...state.colorRange },
      colorMap: state.colorMap,
      lighting: state.lighting,
      material: viewer.mesh?.material.type ?? null,
      colorbar: $('colorbar').hidden
        ? null
        : {
            min: eig.min,
            max: eig.max,
            minText: $('colorbar-min').textContent,
            maxText: $('colorbar-max').textContent,
          },
      filter: state.filter,
      appliedFilter: state.appliedFilter,
      rejected: [...state.rejected].sort((a, b) => a - b),
      resultKind: state.resultKind,
      positions: state.mesh ? Array.from(viewer.positions) : [],
      handle: edit.handle,
      anchors: [...edit.anchors],
      handleTarget: state.handleTarget,
      roiCount: state.roiIds.length,
      roiRadii: [...edit.rois.values()],
      regionRadii: [...edit.regions.values()],
      regionIds: [...state.regionIds],
      roiIds: [...state.roiIds],
      lastEdit: state.lastEdit,
      lastEditAnswer: state.lastEditAnswer,
      history: { index: state.history.index, length: state.history.length },
      banner: $('banner').hidden ? null : $('banner-text').textContent,
      tokenPrompts: logStats.tokenPrompts,
      logCount: logStats.count,
      log: logEntries.map((entry) => ({ ...entry })),
      busy: busy(),
      busyParts: {
        filter: filterChannel.busy,
        edit: editChannel.busy,
        eig: eigChannel.busy,
        job: state.job !== null,
        recomputing,
        preparingEdit: preparingEdit(),
      },
      frames: viewer.frames,
      comparing: viewer.comparing,
      camera: { ...viewer.cameraState(), target: viewer.controls.target.toArray() },
      upAxis: viewer.upAxis,
      handleScreen: handleScreen(),
      markers: viewer.markers.children.map((m) => m.position.toArray()),
      // The stack: each step's kind, request, server id of its result and error.
      steps: state.history.stack.map((step) => ({
        kind: step.kind,
        request: step.request,
        resultId: step.resultId,
        computed: step.positions !== null,
        error: step.error,
      })),
      shownStep: state.history.shown,
      stepRows: [...document.querySelectorAll('#step-list > li')].map((li) => ({
        text: li.querySelector('.step-name').textContent,
        note: li.querySelector('.step-note').textContent,
        shown: li.classList.contains('shown'),
      })),
      stepsStatus: $('steps-status').textContent,
    };
  },
};
