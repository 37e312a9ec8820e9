// The eigenvalue bar plot (hand-written canvas: one bar per λ_i, clickable) and the diverging
// colour map.

export class SpectrumPlot {
  constructor(canvas, { onClick }) {
    this.canvas = canvas;
    this.eigenvalues = [];
    this.rejected = new Set();
    this.lowpass = null; // bars at or above this index are drawn as removed
    this.current = null; // the eigenvector shown
    this.requested = 0; // k asked for (bars not computed yet are outlined)
    this.bars = [];
    canvas.addEventListener('click', (event) => {
      const rect = canvas.getBoundingClientRect();
      const x = event.clientX - rect.left;
      const bar = this.bars.find((b) => x >= b.x - 1 && x <= b.x + b.w + 1);
      if (bar) onClick(bar.i);
    });
    new ResizeObserver(() => this.draw()).observe(canvas);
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
    if (!count) {
      g.fillStyle = '#888';
      g.font = '12px sans-serif';
      g.fillText('No spectrum yet.', 8, height / 2);
      return;
    }
    const left = 40,
      right = 6,
      top = 8,
      bottom = 18;
    const max = Math.max(...values, 1e-12);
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
    g.fillText(max.toPrecision(3), left - 3, top + 8);
    g.fillText('0', left - 3, height - bottom);
    g.textAlign = 'center';
    g.fillText('i', width - right - 4, height - 4);
    for (let i = 0; i < count; i += Math.max(1, Math.ceil(count / 8)))
      g.fillText(String(i), left + step * (i + 0.5), height - 5);
    for (let i = 0; i < count; ++i) {
      const x = left + step * i + (step - barWidth) / 2;
      const plotHeight = height - top - bottom;
      if (i >= values.length) {
        g.strokeStyle = '#ccc';
        g.strokeRect(x, height - bottom - 3, barWidth, 2);
        continue;
      }
      const h = Math.max(2, (values[i] / max) * plotHeight);
      const y = height - bottom - h;
      let color = '#2f6db5';
      if (this.lowpass !== null && i >= this.lowpass) color = '#c8cbd0';
      if (this.rejected.has(i)) color = '#d0362c';
      if (i === this.current) color = '#f0a000';
      g.fillStyle = color;
      g.fillRect(x, y, barWidth, h);
      this.bars.push({ i, x, y, w: barWidth, h });
    }
  }
}

// Diverging blue–white–red (sRGB components in [0, 1]), as in the server's coloured GLB.
const STOPS = [
  [0.0, [0.23, 0.299, 0.754]],
  [0.5, [0.969, 0.969, 0.969]],
  [1.0, [0.706, 0.016, 0.15]],
];

export function diverging(t) {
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

// Where value v sits on the colour bar: [min, 0] maps to the blue half, [0, max] to the red half,
// so white is always zero and the bar's ends are the data's min and max.
export function colorPosition(v, min, max) {
  if (min < 0 && max > 0) return v < 0 ? 0.5 * (1 - v / min) : 0.5 + 0.5 * (v / max);
  return max > min ? (v - min) / (max - min) : 0.5;
}

export function srgbToLinear(c) {
  return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4);
}
