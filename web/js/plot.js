// The eigenvalue bar plot (hand-written canvas: one bar per λ_i, a control: hover, click, drag)
// and the colour maps.

// What a click on a bar does: 'show' (φ_i), 'reject' (band-reject it, again to bring it back) or
// 'cutoff' (the low-pass keeps bars 0..i). Shift-click is always 'cutoff', Alt- or Ctrl-click
// always 'reject'; a drag across the bars sets the cutoff as it goes.
export const PLOT_ACTIONS = ['show', 'reject', 'cutoff'];

export class SpectrumPlot {
  // onAction(i, action) for a click or a drag; onHover(i) with the bar under the pointer (null
  // when it leaves).
  constructor(canvas, { onAction, onHover }) {
    this.canvas = canvas;
    this.eigenvalues = [];
    this.rejected = new Set();
    this.lowpass = null; // bars at or above this index are drawn as removed
    this.current = null; // the eigenvector shown
    this.requested = 0; // k asked for (bars not computed yet are outlined)
    this.zero = 0; // eigenvalues at most this (in absolute value) are 0: rounding, not a scale
    this.zeroNote = ''; // what says why every eigenvalue is 0 (under "All N eigenvalues are 0")
    this.hover = null; // the bar under the pointer
    this.mode = 'show'; // what a plain click does (PLOT_ACTIONS)
    this.bars = [];
    this.texts = []; // what the last draw wrote, in order (the tests read it)
    this.listen(onAction, onHover);
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  // The bar nearest to a pointer event's x (the gaps between bars count), or null.
  barAt(event) {
    if (!this.bars.length) return null;
    const x = event.clientX - this.canvas.getBoundingClientRect().left;
    let best = this.bars[0];
    for (const b of this.bars)
      if (Math.abs(b.x + b.w / 2 - x) < Math.abs(best.x + best.w / 2 - x)) best = b;
    return best.i;
  }

  listen(onAction, onHover) {
    const canvas = this.canvas;
    let press = null; // {i, x, dragging} while a button is down
    const hover = (i) => {
      if (i === this.hover) return;
      this.hover = i;
      this.draw();
      onHover(i);
    };
    canvas.addEventListener('pointerdown', (event) => {
      if (event.button !== 0) return;
      const i = this.barAt(event);
      if (i === null) return;
      canvas.setPointerCapture(event.pointerId);
      press = { i, x: event.clientX, dragging: false };
    });
    canvas.addEventListener('pointermove', (event) => {
      const i = this.barAt(event);
      hover(i);
      if (!press || i === null) return;
      if (!press.dragging && Math.abs(event.clientX - press.x) < 4) return;
      press.dragging = true;
      if (i !== press.last) onAction(i, 'cutoff');
      press.last = i;
    });
    canvas.addEventListener('pointerup', (event) => {
      const was = press;
      press = null;
      if (!was || was.dragging) return;
      const action = event.shiftKey
        ? 'cutoff'
        : event.altKey || event.ctrlKey || event.metaKey
          ? 'reject'
          : this.mode;
      onAction(was.i, action);
    });
    canvas.addEventListener('pointercancel', () => {
      press = null;
    });
    canvas.addEventListener('pointerleave', () => {
      if (!press) hover(null);
    });
  }

  set(values) {
    Object.assign(this, values);
    this.draw();
  }

  draw() {
    const canvas = this.canvas;
    const width = canvas.clientWidth || 300;
    const height = canvas.clientHeight || 150;
    const ratio = window.devicePixelRatio || 1;
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
    const g = canvas.getContext('2d');
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    g.clearRect(0, 0, width, height);
    const values = this.eigenvalues;
    const count = Math.max(values.length, this.requested);
    this.bars = [];
    this.texts = [];
    const write = (text, x, y) => {
      g.fillText(text, x, y);
      this.texts.push(text);
    };
    // Nothing to scale an axis by yet (no spectrum, or a job with no pairs so far): words only.
    if (!values.length) {
      g.fillStyle = '#888';
      g.font = '12px sans-serif';
      write(count ? 'waiting for the first eigenvalues…' : 'No spectrum yet.', 8, height / 2);
      return;
    }
    const left = 40,
      right = 6,
      top = 8,
      bottom = 18;
    // Every eigenvalue 0 (a mesh of more components than k: one 0 each): an axis up to the largest
    // would be a scale of rounding (or none at all); the plot says so in words instead.
    const max = Math.max(...values);
    const allZero = max <= this.zero;
    const step = (width - left - right) / count;
    const barWidth = Math.max(1, step * 0.8);
    g.strokeStyle = '#bbb';
    g.beginPath();
    g.moveTo(left, top);
    g.lineTo(left, height - bottom);
    g.lineTo(width - right, height - bottom);
    g.stroke();
    g.fillStyle = '#555';
    g.font = '10px sans-serif';
    g.textAlign = 'right';
    if (!allZero) write(max.toPrecision(3), left - 3, top + 8);
    write('0', left - 3, height - bottom);
    g.textAlign = 'center';
    write('i', width - right - 4, height - 4);
    for (let i = 0; i < count; i += Math.max(1, Math.ceil(count / 8)))
      write(String(i), left + step * (i + 0.5), height - 5);
    for (let i = 0; i < count; ++i) {
      const x = left + step * i + (step - barWidth) / 2;
      const plotHeight = height - top - bottom;
      if (i >= values.length) {
        g.strokeStyle = '#ccc';
        g.strokeRect(x, height - bottom - 3, barWidth, 2);
        continue;
      }
      const h = allZero ? 2 : Math.max(2, (values[i] / max) * plotHeight);
      const y = height - bottom - h;
      let color = '#2f6db5';
      if (this.lowpass !== null && i >= this.lowpass) color = '#c8cbd0';
      if (this.rejected.has(i)) color = '#d0362c';
      if (i === this.current) color = '#f0a000';
      g.fillStyle = color;
      g.fillRect(x, y, barWidth, h);
      if (i === this.hover) {
        g.strokeStyle = '#1d1d1f';
        g.lineWidth = 1.5;
        g.strokeRect(x - 1, y - 1, barWidth + 2, h + 2);
        g.lineWidth = 1;
      }
      this.bars.push({ i, x, y, w: barWidth, h });
    }
    if (allZero) {
      g.fillStyle = '#333';
      g.font = '12px sans-serif';
      const middle = (left + width - right) / 2;
      write(`All ${values.length} eigenvalues are 0`, middle, top + 28);
      // The note under it, in as many lines as the plot's width needs.
      g.fillStyle = '#555';
      g.font = '11px sans-serif';
      const room = width - left - right - 8;
      const lines = [];
      for (const word of this.zeroNote.split(' ').filter(Boolean)) {
        const line = lines.length ? `${lines.at(-1)} ${word}` : word;
        if (lines.length && g.measureText(line).width <= room) lines[lines.length - 1] = line;
        else lines.push(word);
      }
      lines.forEach((line, j) => write(line, middle, top + 46 + 14 * j));
    }
  }
}

// The colour maps (sRGB components in [0, 1], linear between stops): diverging blue–white–red,
// as in the server's coloured GLB (white is 0, see colorPosition), and viridis (matplotlib's
// perceptually uniform map, sampled at nine points), from the minimum to the maximum.
export const COLOR_MAPS = {
  diverging: [
    [0.0, [0.23, 0.299, 0.754]],
    [0.5, [0.969, 0.969, 0.969]],
    [1.0, [0.706, 0.016, 0.15]],
  ],
  viridis: [
    [0.0, [0.267, 0.005, 0.329]],
    [0.125, [0.283, 0.141, 0.458]],
    [0.25, [0.23, 0.322, 0.546]],
    [0.375, [0.173, 0.449, 0.558]],
    [0.5, [0.128, 0.567, 0.551]],
    [0.625, [0.135, 0.659, 0.518]],
    [0.75, [0.369, 0.789, 0.383]],
    [0.875, [0.667, 0.863, 0.196]],
    [1.0, [0.993, 0.906, 0.144]],
  ],
};

// The colour of map `name` at t in [0, 1].
export function mapColor(name, t) {
  const STOPS = COLOR_MAPS[name];
  t = Math.min(1, Math.max(0, t));
  for (let s = 1; s < STOPS.length; ++s) {
    const [t1, c1] = STOPS[s];
    const [t0, c0] = STOPS[s - 1];
    if (t <= t1) {
      const u = (t - t0) / (t1 - t0);
      return [
        c0[0] + u * (c1[0] - c0[0]),
        c0[1] + u * (c1[1] - c0[1]),
        c0[2] + u * (c1[2] - c0[2]),
      ];
    }
  }
  return STOPS[STOPS.length - 1][1];
}

// Where value v sits on the colour bar: for the diverging map [min, 0] maps to the blue half,
// [0, max] to the red half, so white is always zero; the bar's ends are the data's min and max.
export function colorPosition(v, min, max, map = 'diverging') {
  if (map === 'diverging' && min < 0 && max > 0)
    return v < 0 ? 0.5 * (1 - v / min) : 0.5 + 0.5 * (v / max);
  return max > min ? (v - min) / (max - min) : 0.5;
}

export function srgbToLinear(c) {
  return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4);
}
