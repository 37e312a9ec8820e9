// The view's toolbar (wireframe, flat, original, side by side, downloads), the panels' opening
// and the keyboard shortcuts (index.html's help dialog lists them).
import { viewer } from './services.js';
import { setEigen } from './spectrum-panel.js';
import { undo, redo, currentPositions } from './edit-panel.js';
import { updateColors, drawLegend, eigenColors } from './colors.js';
import { writeHash } from './url-hash.js';
import { signals } from './signals.js';
import { state, onReset } from './state.js';
import { $, enable } from './dom.js';

const toggle = (id, value) => {
  $(id).checked = value ?? !$(id).checked;
  $(id).dispatchEvent(new Event('change'));
};
$('wireframe').addEventListener('change', () => viewer.setWireframe($('wireframe').checked));
// The Light menu (a page setting, kept from mesh to mesh; the link carries it).
export function setLighting(mode) {
  if (!['lit', 'matcap', 'unlit'].includes(mode)) return;
  state.lighting = mode;
  $('lighting').value = mode;
  viewer.setLighting(mode);
  writeHash();
}
$('lighting').addEventListener('change', () => setLighting($('lighting').value));
$('flat').addEventListener('change', () => viewer.setFlat($('flat').checked));
$('show-original').addEventListener('change', () => {
  state.showOriginal = $('show-original').checked;
  if (!state.mesh) return;
  viewer.setPositions(state.showOriginal ? state.original : currentPositions());
});
// Another mesh opens with its own shape shown, not the original of the last one's result.
onReset(() => {
  $('show-original').checked = false;
});
$('reset-view').addEventListener('click', () => viewer.resetView());

// The stats overlay: the mesh's counts and the last frame's time (the draw call as the CPU sees
// it: on a GPU the drawing itself finishes later).
const updateStats = (frameMs) => {
  if ($('stats').hidden) return;
  const faces = state.mesh?.faces ?? 0;
  $('stats').textContent = state.mesh
    ? `${viewer.vertexCount.toLocaleString('en')} vertices · ${faces.toLocaleString('en')} faces · frame ${frameMs.toFixed(1)} ms`
    : 'no mesh';
};
viewer.onFrame = updateStats;
$('show-stats').addEventListener('change', () => {
  $('stats').hidden = !$('show-stats').checked;
  viewer.requestRender();
});

// Orientation: the up axis (per mesh, auto at a fresh start), the view presets, focus on a
// double-clicked point.
export function setUpAxis(choice) {
  state.upAxis = choice;
  $('up-axis').value = choice;
  viewer.setUpAxis(choice);
  viewer.viewFrom('home');
  writeHash();
}
$('up-axis').addEventListener('change', () => setUpAxis($('up-axis').value));
const viewFrom = (name) => {
  viewer.viewFrom(name);
  writeHash();
};
$('view-preset').addEventListener('change', () => {
  if ($('view-preset').value) viewFrom($('view-preset').value);
  $('view-preset').value = '';
});
viewer.canvas.addEventListener('dblclick', (event) => {
  if (viewer.focusAt(event)) writeHash();
});
onReset(() => {
  $('up-axis').value = 'auto';
});

// Side by side: the original left of the result.
export function updateCompare() {
  const on = $('compare').checked && state.mesh !== null;
  viewer.setCompare(on ? state.original : null);
  $('compare-labels').hidden = !on;
}
$('compare').addEventListener('change', updateCompare);

function download(name, blob) {
  const a = Object.assign(document.createElement('a'), {
    href: URL.createObjectURL(blob),
    download: name,
  });
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
const baseName = () =>
  (state.mesh ? state.mesh.name.replace(/\.[^.]+$/, '') : 'mesh') +
  (state.resultKind === 'original' ? '' : `-${state.resultKind}`);
// The PNG: opaque, with the colour legend drawn in, the handle and anchor markers if asked.
$('screenshot').addEventListener('click', () => {
  const picture = viewer.picture({ markers: $('png-markers').checked });
  drawLegend(picture.getContext('2d'), picture.width / viewer.canvas.clientWidth);
  picture.toBlob((blob) => download(`${baseName()}.png`, blob), 'image/png');
});
// GLB and OBJ downloads, with the φ_i colouring as vertex colours when "colours" is ticked.
const exportColors = () => ($('export-colors').checked ? eigenColors() : null);
const colorSuffix = (colors) => (colors ? `-phi${state.eig.i}` : '');
$('download-glb').addEventListener('click', async () => {
  if (!state.mesh) return;
  const colors = exportColors();
  download(
    `${baseName()}${colorSuffix(colors)}.glb`,
    new Blob([await viewer.glb(colors)], { type: 'model/gltf-binary' }),
  );
});
$('download-obj').addEventListener('click', () => {
  if (!state.mesh) return;
  const colors = exportColors();
  download(
    `${baseName()}${colorSuffix(colors)}.obj`,
    new Blob([viewer.obj(colors)], { type: 'text/plain' }),
  );
});
// "colours" applies while the surface is coloured by φ_i.
export const updateExportColors = () =>
  enable(
    $('export-colors'),
    state.eig.on,
    'colour the surface by φ_i first (the Eigenvectors panel, or a click on the plot)',
  );
signals.spectrumShown.add(updateExportColors);
updateExportColors();

// Copy link: the page's URL with everything the hash keeps (view-controls writes it first, the
// camera's included).
$('copy-link').addEventListener('click', async () => {
  writeHash();
  const url = location.href;
  try {
    await navigator.clipboard.writeText(url);
  } catch {
    // No clipboard API (an insecure origin such as a LAN address): the old way.
    const field = Object.assign(document.createElement('textarea'), { value: url });
    document.body.append(field);
    field.select();
    document.execCommand('copy');
    field.remove();
  }
  $('copy-link').textContent = 'Copied';
  setTimeout(() => {
    $('copy-link').textContent = 'Copy link';
  }, 1500);
});

// Panels open and close independently; state.panel is the one opened last (the URL hash keeps
// it); the Edit panel picks and tints while it is open.
for (const details of document.querySelectorAll('#panels details')) {
  details.addEventListener('toggle', () => {
    if (details.open) state.panel = details.dataset.panel;
    else if (state.panel === details.dataset.panel) {
      const open = [...document.querySelectorAll('#panels details[open]')];
      state.panel = open.length ? open[open.length - 1].dataset.panel : 'mesh';
    }
    writeHash();
    updateColors();
  });
}
export function openPanel(name) {
  const details = document.querySelector(`#panels details[data-panel="${name}"]`);
  if (details) {
    details.open = true;
    state.panel = name;
  }
}

$('help-button').addEventListener('click', () => $('help-dialog').showModal());
document.addEventListener('keydown', (event) => {
  const target = event.target;
  if (target instanceof HTMLInputElement && !['checkbox', 'range'].includes(target.type)) return;
  if (target instanceof HTMLSelectElement || document.querySelector('dialog[open]#token-dialog'))
    return;
  const key = event.key;
  if ((event.ctrlKey || event.metaKey) && key.toLowerCase() === 'z') {
    event.preventDefault();
    if (event.shiftKey) redo();
    else undo();
    return;
  }
  if ((event.ctrlKey || event.metaKey) && key.toLowerCase() === 'y') {
    event.preventDefault();
    redo();
    return;
  }
  if (event.ctrlKey || event.metaKey || event.altKey) return;
  if (key === '?') $('help-dialog').showModal();
  else if (key === 'w') toggle('wireframe');
  else if (key === 's') toggle('show-stats');
  else if (key === 'f') toggle('flat');
  else if (key === 'o') toggle('show-original');
  else if (key === 'c') toggle('compare');
  else if (key === 'r') viewer.resetView();
  else if (['1', '3', '7'].includes(event.code.replace(/^(Digit|Numpad)/, '')))
    viewFrom(
      {
        1: event.shiftKey ? 'back' : 'front',
        3: event.shiftKey ? 'left' : 'right',
        7: event.shiftKey ? 'bottom' : 'top',
      }[event.code.replace(/^(Digit|Numpad)/, '')],
    );
  else if (key === '[') setEigen(state.eig.i - 1);
  else if (key === ']') setEigen(state.eig.i + 1);
});
