// The surface's colours: the ROI tint while editing, else φ_i (with its colour bar), else the
// base colour.
import * as THREE from 'three';
import { BASE_COLOR } from './viewer.js';
import { mapColor, colorPosition, srgbToLinear } from './plot.js';
import { viewer } from './services.js';
import { state } from './state.js';
import { $ } from './dom.js';

const ROI_TINT = new THREE.Color().setRGB(1.0, 0.62, 0.25, THREE.SRGBColorSpace);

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
    viewer.setColors(colors);
    $('colorbar').hidden = true;
    return;
  }
  if (state.eig.on && state.eig.values && state.eig.values.length === n) {
    viewer.setColors(colorsForEigen(state.eig.values));
    drawColorbar(state.eig.min, state.eig.max);
    return;
  }
  viewer.fillColor(BASE_COLOR);
  $('colorbar').hidden = true;
}

// Vertex colours of an eigenvector's values; sets state.eig's min and max.
export function colorsForEigen(values) {
  let min = Infinity,
    max = -Infinity;
  for (const v of values) {
    if (v < min) min = v;
    if (v > max) max = v;
  }
  state.eig.min = min;
  state.eig.max = max;
  const colors = new Float32Array(values.length * 3);
  const map = state.colorMap;
  for (let j = 0; j < values.length; ++j) {
    const c = mapColor(map, colorPosition(values[j], min, max, map));
    // The map is defined in sRGB; vertex colours are in three.js's linear working space.
    colors[3 * j] = srgbToLinear(c[0]);
    colors[3 * j + 1] = srgbToLinear(c[1]);
    colors[3 * j + 2] = srgbToLinear(c[2]);
  }
  return colors;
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
