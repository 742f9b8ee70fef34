// flexloop serve — the plots: a figure of the report crate (panels, axes,
// lines, markers, areas, as JSON) drawn as SVG, its legend as HTML beside or
// below each panel (never on the data), and the layout of each figure on the
// page. Loaded before app.js, whose helpers (h, s, SVG_NS, PALETTE) it uses
// when called.
//
// Sections: plot renderer (scales, ticks, clipping, paths) · legend · figure
// layout.

/* ===================== plot renderer ===================== */

let clipCounter = 0;

/** Map an axis onto [p0, p1] pixels (log axes map log10). */
function scale(axis, p0, p1) {
  const log = axis.log && axis.min > 0 && axis.max > 0;
  const a = log ? Math.log10(axis.min) : axis.min;
  const b = log ? Math.log10(axis.max) : axis.max;
  const k = (p1 - p0) / ((b - a) || 1);
  const f = log ? (v) => (v > 0 ? p0 + (Math.log10(v) - a) * k : NaN) : (v) => p0 + (v - a) * k;
  f.invert = (px) => { const u = a + (px - p0) / k; return log ? Math.pow(10, u) : u; };
  f.log = log;
  return f;
}

/** A 1-2-5 step giving about `target` intervals over `range`. */
function niceStep(range, target) {
  const raw = range / Math.max(1, target);
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  const f = raw / p;
  return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * p;
}

/** A tick label on a linear axis with tick spacing `step`. */
function fmtTick(v, step) {
  if (Math.abs(v) < step * 1e-6) return '0';
  const mag = Math.floor(Math.log10(Math.abs(v)));
  const smag = Math.floor(Math.log10(step) + 1e-9);
  let t;
  if (mag >= 5 || mag < -3) t = v.toExponential(Math.max(0, mag - smag)).replace(/\.?0+e/, 'e').replace('e+', 'e');
  else t = v.toFixed(Math.max(0, -smag));
  return t.replace(/-/g, '−');
}

const SUPERSCRIPT = { '-': '⁻', 0: '⁰', 1: '¹', 2: '²', 3: '³', 4: '⁴', 5: '⁵', 6: '⁶', 7: '⁷', 8: '⁸', 9: '⁹' };
/** 10^d as a tick label: plain for 0.01 … 1000, else 10 with a superscript. */
const fmtDecade = (d) => (d >= -2 && d <= 3 ? String(Number(Math.pow(10, d).toPrecision(1)))
  : `10${String(d).split('').map((c) => SUPERSCRIPT[c]).join('')}`);

/** Ticks of an axis: {major: [{v, label}], minor: [v]}. */
function ticks(axis, lengthPx, spacingPx) {
  const target = Math.max(2, Math.floor(lengthPx / spacingPx));
  if (axis.log && axis.min > 0 && axis.max > axis.min) {
    const lo = Math.log10(axis.min), hi = Math.log10(axis.max);
    const d0 = Math.ceil(lo - 1e-9), d1 = Math.floor(hi + 1e-9);
    if (d1 - d0 >= 1) {
      const every = Math.max(1, Math.ceil((d1 - d0 + 1) / target));
      const major = [], minor = [];
      for (let d = Math.floor(lo); d <= d1; d++) {
        if (d >= d0 && d % every === 0) major.push({ v: Math.pow(10, d), label: fmtDecade(d) });
        else if (d >= d0) minor.push(Math.pow(10, d));
        if (every === 1 && hi - lo <= 12) {
          for (let m = 2; m <= 9; m++) { const v = m * Math.pow(10, d); if (v > axis.min && v < axis.max) minor.push(v); }
        }
      }
      return { major, minor };
    }
    // Less than a decade: 1-2-5 steps on the values themselves.
  }
  const step = niceStep(axis.max - axis.min, target);
  const k0 = Math.ceil(axis.min / step - 1e-9), k1 = Math.floor(axis.max / step + 1e-9);
  const major = [];
  for (let k = k0; k <= k1 && major.length < 100; k++) {
    const v = k * step;
    if (!axis.log || v > 0) major.push({ v, label: fmtTick(v, step) });
  }
  return { major, minor: [] };
}

/** Clip segment a→b to rectangle r (Liang–Barsky); null when outside. */
function clipSegment(ax, ay, bx, by, r) {
  let t0 = 0, t1 = 1;
  const dx = bx - ax, dy = by - ay;
  const p = [-dx, dx, -dy, dy], q = [ax - r.x0, r.x1 - ax, ay - r.y0, r.y1 - ay];
  for (let i = 0; i < 4; i++) {
    if (p[i] === 0) { if (q[i] < 0) return null; continue; }
    const t = q[i] / p[i];
    if (p[i] < 0) { if (t > t1) return null; if (t > t0) t0 = t; } else { if (t < t0) return null; if (t < t1) t1 = t; }
  }
  return [ax + t0 * dx, ay + t0 * dy, ax + t1 * dx, ay + t1 * dy, t0, t1];
}

/** Pixel points of an item's data (null for a missing coordinate). */
const toPixels = (points, X, Y) => points.map((p) => {
  if (!p || p[0] === null || p[1] === null) return null;
  const px = X(p[0]), py = Y(p[1]);
  return Number.isFinite(px) && Number.isFinite(py) ? [px, py] : null;
});

/** SVG path data of a polyline (data points through scales X, Y) clipped
 *  to r; a null coordinate breaks the line. Steps under 0.3 px are merged
 *  (the curves are dense). */
function linePath(points, X, Y, r) {
  let d = '', lx = 0, ly = 0, ax = 0, ay = 0, prev = false, pen = false;
  const inR = (x, y) => x >= r.x0 && x <= r.x1 && y >= r.y0 && y <= r.y1;
  for (const p of points) {
    const bx = p && p[0] !== null ? X(p[0]) : NaN, by = p && p[1] !== null ? Y(p[1]) : NaN;
    if (!Number.isFinite(bx) || !Number.isFinite(by)) { prev = false; pen = false; continue; }
    if (prev) {
      let x0 = ax, y0 = ay, x1 = bx, y1 = by, t0 = 0, t1 = 1;
      const c = inR(ax, ay) && inR(bx, by) ? true : clipSegment(ax, ay, bx, by, r);
      if (c === null) pen = false;
      else {
        if (c !== true) [x0, y0, x1, y1, t0, t1] = c;
        const moved = !(pen && t0 === 0);
        if (moved) { d += `M${x0.toFixed(1)} ${y0.toFixed(1)}`; lx = x0; ly = y0; }
        if (moved || t1 < 1 || Math.abs(x1 - lx) >= 0.3 || Math.abs(y1 - ly) >= 0.3) {
          d += `L${x1.toFixed(1)} ${y1.toFixed(1)}`;
          lx = x1; ly = y1;
        }
        pen = t1 === 1;
      }
    }
    ax = bx; ay = by; prev = true;
  }
  return d;
}

/** Clip a polygon to r (Sutherland–Hodgman). */
function clipPolygon(pts, r) {
  const edges = [
    [(p) => p[0] >= r.x0, (a, b) => [r.x0, a[1] + (b[1] - a[1]) * (r.x0 - a[0]) / (b[0] - a[0])]],
    [(p) => p[0] <= r.x1, (a, b) => [r.x1, a[1] + (b[1] - a[1]) * (r.x1 - a[0]) / (b[0] - a[0])]],
    [(p) => p[1] >= r.y0, (a, b) => [a[0] + (b[0] - a[0]) * (r.y0 - a[1]) / (b[1] - a[1]), r.y0]],
    [(p) => p[1] <= r.y1, (a, b) => [a[0] + (b[0] - a[0]) * (r.y1 - a[1]) / (b[1] - a[1]), r.y1]],
  ];
  let out = pts;
  for (const [inside, cut] of edges) {
    const input = out;
    out = [];
    input.forEach((b, i) => {
      const a = input[(i + input.length - 1) % input.length];
      if (inside(b)) { if (!inside(a)) out.push(cut(a, b)); out.push(b); } else if (inside(a)) out.push(cut(a, b));
    });
    if (!out.length) break;
  }
  return out;
}

/** Path data of markers of `shape` and radius `sz` at pixel points inside r. */
function markerPath(pix, shape, sz, r) {
  let d = '';
  for (const p of pix) {
    if (!p || p[0] < r.x0 || p[0] > r.x1 || p[1] < r.y0 || p[1] > r.y1) continue;
    const y = p[1].toFixed(1);
    if (shape === 'cross') {
      d += `M${(p[0] - sz).toFixed(1)} ${(p[1] - sz).toFixed(1)}l${2 * sz} ${2 * sz}m0 ${-2 * sz}l${-2 * sz} ${2 * sz}`;
    } else {
      d += `M${(p[0] - sz).toFixed(1)} ${y}a${sz} ${sz} 0 1 0 ${2 * sz} 0a${sz} ${sz} 0 1 0 ${-2 * sz} 0z`;
    }
  }
  return d;
}

/** Draw one item into the data group g. */
function drawItem(g, item, X, Y, r) {
  if (item.kind === 'line') {
    const d = linePath(item.points, X, Y, r);
    if (!d) return;
    g.append(s('path', { class: 'series', d, stroke: item.color, 'stroke-width': item.width || 1, 'stroke-dasharray': item.dash || null }));
  } else if (item.kind === 'points') {
    const sz = Math.max(2, (item.size || 4) * 0.8);
    const d = markerPath(toPixels(item.points, X, Y), item.shape, sz, r);
    if (!d) return;
    const filled = item.shape === 'dot';
    g.append(s('path', { class: `markers ${item.shape}`, d, stroke: item.color, 'stroke-width': filled ? 0.5 : 1.5, fill: filled ? item.color : 'none' }));
  } else if (item.kind === 'area') {
    const pix = toPixels(item.points, X, Y).filter((p) => p);
    const poly = pix.length > 2 ? clipPolygon(pix, r) : [];
    if (poly.length < 3) return;
    const d = `M${poly.map((p) => `${p[0].toFixed(1)} ${p[1].toFixed(1)}`).join('L')}Z`;
    g.append(s('path', { class: 'area', d, fill: item.color, 'fill-opacity': item.opacity ?? 0.2, stroke: 'none' }));
  } else if (item.kind === 'text') {
    const x = X(item.at[0]), y = Y(item.at[1]);
    if (!(x >= r.x0 && x <= r.x1 && y >= r.y0 && y <= r.y1)) return;
    g.append(s('text', { class: 'annot', x: x + 3, y, fill: item.color, 'dominant-baseline': 'middle' }, item.text));
  }
  // color_bar: not drawn (no heat maps on this page).
}

/** Width of `text` in px in the panels' font (`bold`: the title's). */
const measure = { ctx: document.createElement('canvas').getContext('2d'), family: null, cache: new Map() };
function textWidth(text, bold = false) {
  const key = (bold ? 'b' : 'n') + text;
  let w = measure.cache.get(key);
  if (w === undefined) {
    measure.family = measure.family || getComputedStyle(document.body).fontFamily;
    const font = `${bold ? '600 12px' : '11px'} ${measure.family}`;
    if (measure.ctx.font !== font) measure.ctx.font = font;
    w = measure.ctx.measureText(text).width;
    if (measure.cache.size > 20000) measure.cache.clear();
    measure.cache.set(key, w);
  }
  return w;
}

/** Break text into at most `maxLines` lines no wider than `px`. */
function wrapText(text, px, maxLines, bold) {
  const lines = [];
  let cur = '';
  for (const w of text.split(' ')) {
    const next = cur ? `${cur} ${w}` : w;
    if (cur && textWidth(next, bold) > px) { lines.push(cur); cur = w; } else cur = next;
  }
  if (cur) lines.push(cur);
  if (lines.length > maxLines) { lines.length = maxLines; lines[maxLines - 1] += ' …'; }
  lines[lines.length - 1] = clipText(lines[lines.length - 1], px, bold);
  return lines;
}

/** `text` cut to `px` with an ellipsis. */
function clipText(text, px, bold = false) {
  if (textWidth(text, bold) <= px) return text;
  let n = text.length;
  while (n > 1 && textWidth(`${text.slice(0, n)}…`, bold) > px) n--;
  return `${text.slice(0, n)}…`;
}

/** Whether a panel is a complex plane drawn with equal scales. */
const isComplexPlane = (p) => !p.x.log && !p.y.log && /^real part/.test(p.x.label) && /^imaginary part/.test(p.y.label);

/** A panel's geometry in px: title lines, margins, size, ticks.
 *  opts: {width, height, equal (equal scales when the shape allows),
 *  minLeft, minRight, minTop (to line up the plot areas of panels)}. */
function panelGeometry(panel, opts) {
  const W = Math.round(opts.width);
  const titleLines = wrapText(panel.title, W - 12, 3, true);
  const top = Math.max(opts.minTop || 0, 8 + titleLines.length * 15), bottom = 40;
  const ratio = (panel.y.max - panel.y.min) / (panel.x.max - panel.x.min);
  const equal = opts.equal && ratio > 0.2 && ratio < 1.6;
  const minLeft = opts.minLeft || 0, minRight = opts.minRight || 0;
  let left = Math.max(minLeft, 60), right = Math.max(minRight, 14), H = Math.round(opts.height), xt, yt;
  for (let pass = 0; pass < 2; pass++) {
    if (equal) H = Math.round((W - left - right) * ratio + top + bottom);
    yt = ticks(panel.y, H - top - bottom, 34);
    left = Math.max(minLeft, Math.ceil(30 + Math.max(12, ...yt.major.map((m) => textWidth(m.label)))));
    xt = ticks(panel.x, W - left - right, 80);
    // Half of the last x label may reach past the plot area's right end.
    const last = xt.major[xt.major.length - 1];
    right = Math.max(minRight, 14, last ? Math.ceil(textWidth(last.label) / 2 + 3) : 0);
  }
  if (equal) H = Math.round((W - left - right) * ratio + top + bottom);
  return { W, H, top, bottom, left, right, titleLines, xt, yt };
}

/** One panel as <svg class="panel">: title, grid, ticks, axis labels, the
 *  clipped data in g.data, and a coordinate read-out under the pointer. */
function renderPanel(panel, geo) {
  const { W, H, top, bottom, left, right, titleLines, xt, yt } = geo;
  const pw = W - left - right, ph = H - top - bottom;
  const r = { x0: left, y0: top, x1: left + pw, y1: top + ph };
  const X = scale(panel.x, r.x0, r.x1), Y = scale(panel.y, r.y1, r.y0);

  const svg = s('svg', { class: 'panel', 'data-title': panel.title, width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-label': panel.title });
  svg.append(s('title', {}, panel.title));
  titleLines.forEach((line, i) => svg.append(s('text', { class: 'panel-title', x: 6, y: 4 + (i + 1) * 14 }, line)));
  svg.append(s('rect', { class: 'plot-area', x: r.x0, y: r.y0, width: pw, height: ph }));

  // Grid lines and ticks.
  const grid = s('g', { class: 'grid' });
  for (const v of xt.minor) { const x = X(v); if (x > r.x0 && x < r.x1) grid.append(s('line', { class: 'gridline minor', x1: x, x2: x, y1: r.y0, y2: r.y1 })); }
  for (const v of yt.minor) { const y = Y(v); if (y > r.y0 && y < r.y1) grid.append(s('line', { class: 'gridline minor', x1: r.x0, x2: r.x1, y1: y, y2: y })); }
  const axes = s('g', { class: 'axes' });
  for (const t of xt.major) {
    const x = X(t.v);
    if (!(x >= r.x0 - 0.5 && x <= r.x1 + 0.5)) continue;
    grid.append(s('line', { class: 'gridline', x1: x, x2: x, y1: r.y0, y2: r.y1 }));
    axes.append(s('line', { class: 'tick', x1: x, x2: x, y1: r.y1, y2: r.y1 + 4 }));
    axes.append(s('text', { class: 'tick-label', x, y: r.y1 + 15, 'text-anchor': 'middle' }, t.label));
  }
  for (const t of yt.major) {
    const y = Y(t.v);
    if (!(y >= r.y0 - 0.5 && y <= r.y1 + 0.5)) continue;
    grid.append(s('line', { class: 'gridline', x1: r.x0, x2: r.x1, y1: y, y2: y }));
    axes.append(s('line', { class: 'tick', x1: r.x0 - 4, x2: r.x0, y1: y, y2: y }));
    axes.append(s('text', { class: 'tick-label', x: r.x0 - 6, y, 'text-anchor': 'end', 'dominant-baseline': 'middle' }, t.label));
  }
  svg.append(grid);

  // The data, clipped to the plot area.
  const id = `clip-${++clipCounter}`;
  const clip = s('clipPath', { id });
  clip.append(s('rect', { x: r.x0, y: r.y0, width: pw, height: ph }));
  svg.append(clip);
  const g = s('g', { class: 'data', 'clip-path': `url(#${id})` });
  for (const item of panel.items) drawItem(g, item, X, Y, r);
  svg.append(g);
  svg.append(s('rect', { class: 'frame', x: r.x0, y: r.y0, width: pw, height: ph }));
  svg.append(axes);

  // Axis labels.
  svg.append(s('text', { class: 'axis-label', x: r.x0 + pw / 2, y: H - 6, 'text-anchor': 'middle' }, clipText(panel.x.label, pw)));
  const yl = s('text', { class: 'axis-label', x: 0, y: 0, 'text-anchor': 'middle', transform: `translate(12 ${r.y0 + ph / 2}) rotate(-90)` }, clipText(panel.y.label, ph));
  svg.append(yl);

  // Read-out of the coordinates under the pointer.
  const readout = s('text', { class: 'readout', x: r.x1 - 4, y: r.y0 + 12, 'text-anchor': 'end' }, '');
  svg.append(readout);
  svg.addEventListener('mousemove', (e) => {
    const b = svg.getBoundingClientRect();
    const px = e.clientX - b.left, py = e.clientY - b.top;
    readout.textContent = px >= r.x0 && px <= r.x1 && py >= r.y0 && py <= r.y1
      ? `${fmtSig(X.invert(px))}, ${fmtSig(Y.invert(py))}` : '';
  });
  svg.addEventListener('mouseleave', () => { readout.textContent = ''; });
  return svg;
}

/* ===================== legend ===================== */

/** A small sample of an item's line, marker or fill. */
function swatch(item) {
  const sw = s('svg', { width: 28, height: 12, viewBox: '0 0 28 12', 'aria-hidden': 'true' });
  if (item.kind === 'line') {
    sw.append(s('line', { x1: 1, x2: 27, y1: 6, y2: 6, stroke: item.color, 'stroke-width': Math.min(item.width || 1, 4), 'stroke-dasharray': item.dash || null }));
  } else if (item.kind === 'points') {
    const d = markerPath([[14, 6]], item.shape, 4, { x0: 0, y0: 0, x1: 28, y1: 12 });
    const filled = item.shape === 'dot';
    sw.append(s('path', { d, stroke: item.color, 'stroke-width': filled ? 0.5 : 1.5, fill: filled ? item.color : 'none' }));
  } else if (item.kind === 'area') {
    sw.append(s('rect', { x: 1, y: 1, width: 26, height: 10, fill: item.color, 'fill-opacity': Math.max(0.25, item.opacity ?? 0.2) }));
  }
  return sw;
}

/** The panel's legend (labelled items, identical labels once), or null. */
function legendFor(panel) {
  const seen = new Set();
  const ul = h('ul', { class: 'legend' });
  for (const it of panel.items) {
    if (!it.label || !['line', 'points', 'area'].includes(it.kind) || seen.has(it.label)) continue;
    seen.add(it.label);
    ul.append(h('li', {}, swatch(it), h('span', { text: it.label })));
  }
  return seen.size ? ul : null;
}

/* ===================== figure layout ===================== */

/** The width available to a figure's panels. */
const contentWidth = () => Math.max(560, ($('figures').clientWidth || 1000) - 22);

/** Where each panel goes: [{index, box (px), height, legend ('right'|'below'),
 *  legendW, equal}] in display order. */
function layoutFigure(fig, W) {
  const GAP = 12;
  const n = fig.panels.length;
  const nativeAspect = Math.min(1, Math.max(0.3, (fig.height / Math.max(1, fig.rows)) / (fig.width / Math.max(1, fig.cols))));
  const one = (index, box, height, legend, legendW = 0) => ({ index, box, height, legend, legendW, equal: isComplexPlane(fig.panels[index]) });
  const all = (box, height, legend, legendW) => fig.panels.map((_, i) => one(i, box, height, legend, legendW));
  const legendRight = Math.min(300, Math.round(W * 0.27));
  switch (fig.name) {
    case 'bode':
    case 'channels':
      return all(W, 232, 'right', legendRight);
    case 'nyquist': {
      const near = fig.panels.findIndex((p) => /critical point/.test(p.title));
      if (near < 0 || n !== 2) break;
      // The region near −1 large; the overview small, its legend beside it.
      const small = Math.min(420, Math.round(W * 0.4));
      return [one(near, W, 400, 'below'), one(1 - near, W, 300, 'right', W - small - 8)];
    }
    case 'pole_zero': {
      const cols = W >= 1000 ? 4 : 3;
      const small = Math.floor((W - GAP * (cols - 1)) / cols);
      return fig.panels.map((_, i) => (i === 0 ? one(0, W, 340, 'right', legendRight) : one(i, small, small, 'below')));
    }
    case 'step': {
      const cols = W >= 900 ? 4 : 2;
      const small = Math.floor((W - GAP * (cols - 1)) / cols);
      return all(small, Math.round(small * 0.85), 'below', 0);
    }
    case 'disturbance':
      return all(W, 300, 'right', legendRight);
    case 'nonlinear':
      return all(W, 240, 'right', legendRight);
    default: break;
  }
  const cols = Math.max(1, fig.cols);
  const box = Math.floor((W - GAP * (cols - 1)) / cols);
  // A legend column on the right for every panel when any has one there.
  const legend = fig.panels.some((p) => p.legend === 'right') && box > 500 ? 'right' : 'below';
  const legendW = legend === 'right' ? legendRight : 0;
  return fig.panels.map((_, i) => one(i, box, Math.min(320, Math.max(180, Math.round((box - legendW) * nativeAspect))), legend, legendW));
}

/** <figure class="plot"> with each panel in a div.panel-box (svg + legend).
 *  Panels of the same width share their left and right margins, so that the
 *  plot areas of stacked panels line up. */
function figureElement(fig, W) {
  const body = h('div', { class: 'fig-body' });
  const layout = layoutFigure(fig, W);
  const svgWidth = (L) => (L.legend === 'right' ? L.box - L.legendW - 8 : L.box);
  const margins = new Map();
  for (const L of layout) {
    const g = panelGeometry(fig.panels[L.index], { width: svgWidth(L), height: L.height, equal: L.equal });
    const m = margins.get(svgWidth(L)) || { left: 0, right: 0, top: 0 };
    margins.set(svgWidth(L), { left: Math.max(m.left, g.left), right: Math.max(m.right, g.right), top: Math.max(m.top, g.top) });
  }
  for (const L of layout) {
    const panel = fig.panels[L.index];
    const legend = legendFor(panel);
    const right = L.legend === 'right';
    const m = margins.get(svgWidth(L));
    const box = h('div', { class: `panel-box ${right ? 'legend-right' : 'legend-below'}` });
    box.style.width = `${L.box}px`;
    box.append(renderPanel(panel, panelGeometry(panel, { width: svgWidth(L), height: L.height, equal: L.equal, minLeft: m.left, minRight: m.right, minTop: m.top })));
    if (legend) {
      if (right) legend.style.width = `${L.legendW}px`;
      else legend.style.maxWidth = `${L.box}px`;
      box.append(legend);
    }
    body.append(box);
  }
  const cap = h('figcaption', {}, h('h2', { text: fig.title }),
    fig.caption ? h('details', {}, h('summary', { text: 'about this figure' }), h('p', { text: fig.caption })) : null);
  return h('figure', { class: 'plot', 'data-name': fig.name }, cap, body);
}

/** Replace the View's figures, in FIGURE_ORDER, keeping open captions. */
function renderFigures(figures) {
  const box = $('figures');
  const W = contentWidth();
  const rank = (f) => { const i = FIGURE_ORDER.indexOf(f.name); return i < 0 ? FIGURE_ORDER.length : i; };
  const sorted = figures.slice().sort((a, b) => rank(a) - rank(b));
  const keep = new Set(sorted.map((f) => f.name));
  for (const old of [...box.children]) if (!keep.has(old.dataset.name)) old.remove();
  let after = null;
  for (const f of sorted) {
    const el = figureElement(f, W);
    const old = [...box.children].find((c) => c.dataset.name === f.name);
    if (old) {
      if (old.querySelector('details[open]')) el.querySelector('details')?.setAttribute('open', '');
      old.replaceWith(el);
    } else if (after) after.after(el); else box.prepend(el);
    after = el;
  }
}
