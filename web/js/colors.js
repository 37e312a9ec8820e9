// The surface's colours: the ROI tint (and the handle regions') while editing, else φ_i (with its colour bar), else the
// base colour.
import * as THREE from 'three';
import { BASE_COLOR } from './viewer.js';
import { mapColor, colorPosition, srgbToLinear } from './plot.js';
import { viewer } from './services.js';
import { state } from './state.js';
import { $ } from './dom.js';

const ROI_TINT = new THREE.Color().setRGB(1.0, 0.62, 0.25, THREE.SRGBColorSpace);
const REGION_TINT = new THREE.Color().setRGB(1.0, 0.86, 0.1, THREE.SRGBColorSpace);

// The φ_i colours shown, for a download (null when the surface is not coloured by φ_i).
export const eigenColors = () =>
  state.eig.on && state.eig.values?.length === viewer.vertexCount
    ? colorsForEigen(state.eig.values)
    : null;

export function updateColors() {
  if (!state.mesh) return;
  const n = viewer.vertexCount;
  const tinting = $('panel-edit').open && state.roiIds.length > 0;
  // The φ_i colours give way to the ROI's tint while editing: said where the colour bar was.
  $('color-note').hidden = !(tinting && state.eig.on);
  $('color-note').textContent =
    `φ${state.eig.i} colours hidden while the Edit panel tints the ROI (orange); close Edit to see them again.`;
  if (tinting) {
    const colors = new Float32Array(n * 3);
    for (let j = 0; j < n; ++j) colors.set([BASE_COLOR.r, BASE_COLOR.g, BASE_COLOR.b], 3 * j);
    for (const v of state.roiIds) colors.set([ROI_TINT.r, ROI_TINT.g, ROI_TINT.b], 3 * v);
    for (const v of state.regionIds)
      colors.set([REGION_TINT.r, REGION_TINT.g, REGION_TINT.b], 3 * v);
    viewer.setColors(colors);
    $('colorbar').hidden = true;
    return;
  }
  if (state.eig.on && state.eig.values && state.eig.values.length === n) {
    viewer.setColors(colorsForEigen(state.eig.values));
    drawColorbar(...state.eig.range);
    drawHistogram(state.eig.histogram);
    return;
  }
  viewer.fillColor(BASE_COLOR);
  $('colorbar').hidden = true;
}

// The colour range (state.colorRange.mode): 'auto', the data's min to max, the diverging map white
// at 0 with each half over its own half of the values; 'symmetric', −m to m for m = max |φ| (white
// at 0, one scale for both signs); 'minmax', linear from min to max; 'typed', the two fields'
// values, the values beyond them in the ends' colours. Answers {lo, hi, at(v)}: the bar's ends and
// where a value sits on the bar (0 to 1).
export function colorRange(min, max) {
  const { mode, lo, hi } = state.colorRange;
  const map = state.colorMap;
  const linear = (a, b) => ({ lo: a, hi: b, at: (v) => (b > a ? (v - a) / (b - a) : 0.5) });
  if (mode === 'symmetric') {
    const m = Math.max(Math.abs(min), Math.abs(max));
    return linear(-m, m);
  }
  if (mode === 'minmax') return linear(min, max);
  if (mode === 'typed' && Number.isFinite(lo) && Number.isFinite(hi) && hi > lo)
    return linear(lo, hi);
  return { lo: min, hi: max, at: (v) => colorPosition(v, min, max, map) };
}

// Vertex colours of an eigenvector's values; sets state.eig's min and max (the data's) and the
// histogram of the values over the colour bar.
export function colorsForEigen(values) {
  let min = Infinity,
    max = -Infinity;
  for (const v of values) {
    if (v < min) min = v;
    if (v > max) max = v;
  }
  state.eig.min = min;
  state.eig.max = max;
  const range = colorRange(min, max);
  state.eig.range = [range.lo, range.hi];
  const histogram = { bins: new Uint32Array(HISTOGRAM_BINS), below: 0, above: 0 };
  const colors = new Float32Array(values.length * 3);
  const map = state.colorMap;
  for (let j = 0; j < values.length; ++j) {
    const at = range.at(values[j]);
    if (at < 0) ++histogram.below;
    else if (at > 1) ++histogram.above;
    else ++histogram.bins[Math.min(HISTOGRAM_BINS - 1, Math.floor(at * HISTOGRAM_BINS))];
    const c = mapColor(map, Math.min(1, Math.max(0, at)));
    // The map is defined in sRGB; vertex colours are in three.js's linear working space.
    colors[3 * j] = srgbToLinear(c[0]);
    colors[3 * j + 1] = srgbToLinear(c[1]);
    colors[3 * j + 2] = srgbToLinear(c[2]);
  }
  state.eig.histogram = histogram;
  return colors;
}
const HISTOGRAM_BINS = 50;

// The histogram under the colour bar: how many vertices have each stretch of the bar's colours,
// the tallest bin full height; the values beyond a typed range (coloured as its ends) as an
// orange mark at that end, whatever their count, so that the bins inside keep their scale.
function drawHistogram({ bins, below, above }) {
  const canvas = $('colorbar-histogram');
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  const tallest = Math.max(1, ...bins);
  const w = canvas.width / bins.length;
  g.fillStyle = '#555';
  bins.forEach((count, b) => {
    const h = count ? Math.max(1, Math.round((count / tallest) * canvas.height)) : 0;
    g.fillRect(Math.floor(b * w), canvas.height - h, Math.ceil(w) - 1, h);
  });
  g.fillStyle = '#d9822b';
  if (below) g.fillRect(0, 0, 2, canvas.height);
  if (above) g.fillRect(canvas.width - 2, 0, 2, canvas.height);
  canvas.title = `${(canvas.dataset.help ??= canvas.title)}${below || above ? ` — ${below} below the range, ${above} above it` : ''}`;
}

function drawColorbar(min, max) {
  const canvas = $('colorbar-canvas');
  const g = canvas.getContext('2d');
  for (let x = 0; x < canvas.width; ++x) {
    const c = mapColor(state.colorMap, x / (canvas.width - 1));
    g.fillStyle = `rgb(${c.map((v) => Math.round(v * 255)).join(',')})`;
    g.fillRect(x, 0, 1, canvas.height);
  }
  $('colorbar-min').textContent = formatValue(min);
  $('colorbar-max').textContent = formatValue(max);
  $('colorbar-label').textContent = `φ${state.eig.i}`;
  $('colorbar').hidden = false;
}
const formatValue = (v) =>
  Math.abs(v) >= 0.01 && Math.abs(v) < 1000 ? v.toFixed(3) : v.toExponential(2);

// Draws the colour bar shown (label, min, the map, max) into the bottom-left corner of a 2D
// context `scale` device pixels per CSS pixel, as the view shows it; answers whether one is shown.
export function drawLegend(g, scale) {
  if ($('colorbar').hidden) return false;
  const [pad, gap, barW, barH] = [8, 6, 200, 12].map((v) => v * scale);
  g.font = `${12 * scale}px "Liberation Sans", sans-serif`;
  g.textBaseline = 'middle';
  const texts = ['colorbar-label', 'colorbar-min', 'colorbar-max'].map((id) => $(id).textContent);
  const widths = texts.map((t) => g.measureText(t).width);
  const width = pad * 2 + widths[0] + widths[1] + widths[2] + barW + gap * 3;
  const height = pad + 16 * scale;
  const [x, y] = [12 * scale, g.canvas.height - 12 * scale - height];
  g.fillStyle = 'rgba(255, 255, 255, 0.9)';
  g.fillRect(x, y, width, height);
  const mid = y + height / 2;
  g.fillStyle = '#1d1d1f';
  let at = x + pad;
  g.fillText(texts[0], at, mid);
  at += widths[0] + gap;
  g.fillText(texts[1], at, mid);
  at += widths[1] + gap;
  g.drawImage($('colorbar-canvas'), at, mid - barH / 2, barW, barH);
  g.strokeStyle = '#999';
  g.lineWidth = scale;
  g.strokeRect(at, mid - barH / 2, barW, barH);
  at += barW + gap;
  g.fillText(texts[2], at, mid);
  return true;
}
