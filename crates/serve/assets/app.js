// flexloop serve — the page's script: tune a controller by dragging its
// parameters and watching the loops (margins, certification, Bode, Nyquist,
// pole-zero map, steps, the nonlinear arm). No framework, no build step, no
// resource from anywhere but the server.
//
// Sections: helpers and formatting · requests · controls · tables ·
// start-up. The plots are drawn by plot.js.
'use strict';

/* ===================== helpers and formatting ===================== */

const SVG_NS = 'http://www.w3.org/2000/svg';
const SLIDER_MAX = 1000;
/** The numeric fields of a model row, in table order. */
const MODEL_FIELDS = [
  ['gain_margin_db', 'GM dB'], ['gain_margin_freq_rad_s', '@ rad/s'],
  ['phase_margin_deg', 'PM °'], ['phase_margin_freq_rad_s', '@ rad/s'],
  ['delay_margin_s', 'delay s'], ['disk_alpha', 'disk α'], ['ms', 'Ms'],
  ['settling_time_s', 'settling s'], ['overshoot_pct', 'overshoot %'],
];
/** The report crate's model colours (model i is drawn in PALETTE[i % 10]). */
const PALETTE = ['#1f77b4', '#ff7f0e', '#2ca02c', '#9467bd', '#8c564b', '#e377c2', '#17becf', '#bcbd22', '#464646', '#000080'];
/** The order in which the View's figures are shown (others follow). */
const FIGURE_ORDER = ['bode', 'channels', 'nyquist', 'pole_zero', 'step', 'disturbance'];

const $ = (id) => document.getElementById(id);

/** An HTML element: attributes (`text` sets textContent) and children. */
function h(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === 'text') e.textContent = v; else e.setAttribute(k, v === true ? '' : String(v));
  }
  for (const c of children) if (c !== null && c !== undefined && c !== '') e.append(c);
  return e;
}

/** An SVG element with attributes. */
function s(tag, attrs = {}, text) {
  const e = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== null && v !== undefined) e.setAttribute(k, String(v));
  if (text !== undefined) e.textContent = text;
  return e;
}

/** `v` to `digits` significant digits, as the report crate's fmt_sig writes it. */
function fmtSig(v, digits = 4) {
  if (v === null || v === undefined) return '—';
  if (Number.isNaN(v)) return 'NaN';
  if (!Number.isFinite(v)) return v > 0 ? '∞' : '−∞';
  if (v === 0) return '0';
  const mag = Math.floor(Math.log10(Math.abs(v)));
  let t;
  if (mag < -4 || mag >= 6) {
    t = v.toExponential(digits - 1).replace('e+', 'e');
  } else {
    t = v.toFixed(Math.max(0, digits - 1 - mag));
    if (t.includes('.')) t = t.replace(/0+$/, '').replace(/\.$/, '');
  }
  return t.replace(/-/g, '−');
}

/** A parameter's value as its field shows it (6 significant digits). */
const fmtField = (v) => (Number.isFinite(v) ? String(Number(v.toPrecision(6))) : '');

const sameValues = (a, b) => a.length === b.length && a.every((x, i) => x === b[i]);

/** Set a data-*-seq counter on <body> one higher. */
function bump(attr) {
  const n = Number(document.body.getAttribute(attr) || 0) + 1;
  document.body.setAttribute(attr, String(n));
}

/** The status line: kind "error" | "warn" | "note"; `source` lets a later
 *  success of the same request clear its own error only. */
let statusSource = null;
function setStatus(kind, text, source = null) {
  const st = $('status');
  st.className = kind;
  st.textContent = text;
  statusSource = source;
}
function clearStatus(source) {
  if (statusSource === source) setStatus('', '', null);
}

/* ===================== requests ===================== */

/** The page's state; `window.flexloop` exposes the latest answers. */
const app = {
  state: null, view: null, proof: null, arm: null, values: [],
  cert: null,            // {result, values}: the latest certification
  gen: 0,                // +1 per state loaded (a design replaces the workbench)
  evalInFlight: false,
  proveInFlight: 0, proveSeq: 0, armSeq: 0, certSeq: 0,
  design: { source: null, seen: 0, retries: 0 },
};
window.flexloop = { state: null, view: null, proof: null, arm: null, values: [] };

function setValues(values) {
  app.values = values;
  window.flexloop.values = values;
}

/** GET (no body) or POST JSON; resolves to the parsed answer, throws with the
 *  server's `{"error"}` message. */
async function api(path, body) {
  const opts = body === undefined ? {} : {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body),
  };
  let r;
  try {
    r = await fetch(path, opts);
  } catch (e) {
    throw new Error(`${path}: no answer from the server (${e.message})`);
  }
  const text = await r.text();
  let data = null;
  try { data = JSON.parse(text); } catch (_) { /* not JSON */ }
  if (r.ok && data !== null && typeof data.error !== 'string') return data;
  const err = new Error(data && typeof data.error === 'string' ? data.error : `${path}: HTTP ${r.status}`);
  err.status = r.status;
  throw err;
}

function updateBusy() {
  const busy = app.evalInFlight || app.proveInFlight > 0;
  document.body.setAttribute('data-busy', busy ? '1' : '0');
}

/** Evaluate the current values; at most one request in flight: when it
 *  returns and the values (or the state) changed meanwhile, the latest go. */
function requestEvaluate() {
  if (!app.evalInFlight) sendEvaluate();
}

async function sendEvaluate() {
  app.evalInFlight = true;
  updateBusy();
  const values = app.values.slice();
  const gen = app.gen;
  try {
    const view = await api('/api/evaluate', { values });
    renderView(view);
    clearStatus('evaluate');
  } catch (e) {
    setStatus('error', `evaluate: ${e.message}`, 'evaluate');
  }
  app.evalInFlight = false;
  if (gen !== app.gen || !sameValues(values, app.values)) sendEvaluate();
  else updateBusy();
}

/** Prove the box at the current values; only the latest answer is shown. */
async function runProve() {
  const seq = ++app.proveSeq;
  const values = app.values.slice();
  app.proveInFlight++;
  updateBusy();
  setProofState('running');
  try {
    const p = await api('/api/prove', { values });
    if (seq === app.proveSeq) renderProof(p);
  } catch (e) {
    if (seq === app.proveSeq) renderProofError(e.message);
  } finally {
    app.proveInFlight--;
    updateBusy();
  }
}

/** Simulate the nonlinear arm at the current values (latest answer only). */
async function runArm() {
  const seq = ++app.armSeq;
  const values = app.values.slice();
  const note = $('arm').querySelector('.arm-note');
  if (note) { note.classList.add('running'); note.textContent = 'simulating the nonlinear arm…'; }
  try {
    const a = await api('/api/arm', { values });
    if (seq === app.armSeq) renderArm(a);
  } catch (e) {
    if (seq === app.armSeq) {
      $('arm').replaceChildren(h('p', { class: 'arm-note', text: `nonlinear arm: ${e.message}` }));
      setStatus('error', `arm: ${e.message}`, 'arm');
    }
  }
}

/** The arm while a slider moves (a simulation takes tens of ms): one request
 *  at a time, and when it returns the latest values next, like evaluate. */
function requestArm() {
  if (app.armInFlight) { app.armAgain = true; return; }
  app.armInFlight = true;
  app.armAgain = false;
  runArm().finally(() => {
    app.armInFlight = false;
    if (app.armAgain) requestArm();
  });
}

/** After a release or a typed value: the view, the proof and the arm. */
function commit() {
  requestEvaluate();
  runProve();
  runArm();
}

/** The certify button: the refined grid, the proof, the nonlinear arm. */
async function runCertify() {
  const seq = ++app.certSeq;
  const values = app.values.slice();
  const btn = $('certify-btn');
  btn.disabled = true;
  setStatus('note', 'certifying over the box…', 'certify');
  try {
    const c = await api('/api/certify', { values });
    if (seq !== app.certSeq || !sameValues(values, app.values)) return;
    app.cert = { result: c, values };
    renderCertTable();
    if (c.proof) { ++app.proveSeq; renderProof(c.proof); }
    setStatus('note', `certification: ${c.pass ? 'every requirement holds' : 'a requirement fails'} (${Math.round(c.compute_ms)} ms)`, 'certify');
  } catch (e) {
    setStatus('error', `certify: ${e.message}`, 'certify');
  } finally {
    btn.disabled = false;
  }
}

/** Start a design, then follow its progress. */
async function startDesign() {
  try {
    await api('/api/design', {});
  } catch (e) {
    setStatus('error', `design: ${e.message}`, 'design');
    // 409: a design is running (started elsewhere): follow it.
    if (e.status === 409 && !app.design.source) { $('progress').textContent = ''; attachDesign(0); }
    return;
  }
  $('progress').textContent = '';
  attachDesign(0);
}

/** Follow the design's server-sent events from line `seen` on. */
function attachDesign(seen) {
  setDesignRunning(true);
  const d = app.design;
  const es = new EventSource(`/api/design/events?seen=${seen}`);
  d.source = es;
  d.seen = seen;
  const finish = () => { es.close(); d.source = null; setDesignRunning(false); };
  es.addEventListener('progress', (e) => {
    d.retries = 0;
    d.seen++;
    let line = e.data;
    try { line = JSON.parse(e.data); } catch (_) { /* keep the raw line */ }
    const pre = $('progress');
    pre.textContent += (pre.textContent ? '\n' : '') + line;
    pre.scrollTop = pre.scrollHeight;
    setStatus('note', 'designing…', 'design');
  });
  es.addEventListener('done', (e) => {
    finish();
    setStatus('note', 'design finished: the new controller is loaded', 'design');
    try { applyState(JSON.parse(e.data)); } catch (err) { setStatus('error', `design: ${err.message}`, 'design'); }
  });
  es.addEventListener('failed', (e) => {
    finish();
    let msg = e.data;
    try { msg = JSON.parse(e.data).error || msg; } catch (_) { /* raw */ }
    setStatus('error', `design failed: ${msg}`, 'design');
  });
  es.addEventListener('idle', () => { finish(); clearStatus('design'); });
  es.onerror = () => {
    if (d.source !== es) return;
    // The stream broke mid-run: reattach from the lines already shown.
    es.close();
    d.source = null;
    if (++d.retries > 20) { setDesignRunning(false); setStatus('error', 'design: lost the progress stream', 'design'); return; }
    setTimeout(() => attachDesign(d.seen), 1000);
  };
}

function setDesignRunning(running) {
  const btn = $('design-btn');
  btn.textContent = running ? 'Designing…' : 'Design';
  btn.disabled = running || !(app.state && app.state.can_design);
}

/** A header's text; `json`: the value is a JSON string (the server writes
 *  non-ASCII characters as JSON's \uXXXX escapes). */
function decodeHeader(v, json = false) {
  if (!json) return v;
  try { return String(JSON.parse(v)); } catch (_) { return v; }
}

/** POST, then save the answer as a file (blob → object URL → <a download>). */
async function download(path, body, what) {
  setStatus('note', `preparing ${what}…`, 'download');
  try {
    const r = await fetch(path, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    if (!r.ok) {
      let msg = `HTTP ${r.status}`;
      try { msg = (await r.json()).error || msg; } catch (_) { /* not JSON */ }
      throw new Error(msg);
    }
    const disposition = (r.headers.get('Content-Disposition') || '').match(/filename="([^"]+)"/);
    const name = decodeHeader(r.headers.get('X-Flexloop-File') || '') || (disposition && disposition[1]) || 'flexloop-download';
    const warning = r.headers.get('X-Flexloop-Warning');
    const url = URL.createObjectURL(await r.blob());
    const a = h('a', { href: url, download: name });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 30000);
    if (warning) setStatus('warn', `${name}: ${decodeHeader(warning, true)}`, 'download');
    else setStatus('note', `saved ${name}`, 'download');
  } catch (e) {
    setStatus('error', `${what}: ${e.message}`, 'download');
  }
}

function downloadExport() {
  const body = { values: app.values, format: $('export-format').value, numeric: $('export-numeric').value };
  const ts = parseFloat($('export-ts').value);
  if (Number.isFinite(ts) && ts > 0) body.ts_s = ts;
  download('/api/download/export', body, `the ${body.format} export`);
}

/* ===================== controls ===================== */

/** Whether parameter p's slider is logarithmic. */
const isLog = (p) => p.log_scale && p.lower > 0 && p.upper > p.lower;

/** The value at slider position t (0…SLIDER_MAX). */
function valueAt(p, t) {
  const f = t / SLIDER_MAX;
  return isLog(p) ? p.lower * Math.pow(p.upper / p.lower, f) : p.lower + (p.upper - p.lower) * f;
}

/** The slider position of value v (pinned to the ends outside the bounds). */
function positionOf(p, v) {
  let f;
  if (isLog(p)) f = v > 0 ? Math.log(v / p.lower) / Math.log(p.upper / p.lower) : 0;
  else f = p.upper > p.lower ? (v - p.lower) / (p.upper - p.lower) : 0;
  return Math.round(Math.min(1, Math.max(0, f)) * SLIDER_MAX);
}

/** One slider and one number field per parameter. */
function buildControls(state) {
  const box = $('params');
  box.replaceChildren();
  state.parameters.forEach((p, i) => {
    const label = h('label', { class: 'param-label', for: `field-${i}`, title: `${p.name}: ${p.log_scale ? 'logarithmic' : 'linear'} slider over [${fmtSig(p.lower, 6)}, ${fmtSig(p.upper, 6)}]` },
      h('span', { class: 'sym', text: p.symbol }), p.unit ? h('span', { class: 'unit', text: p.unit }) : null);
    const field = h('input', { type: 'number', class: 'param-field', id: `field-${i}`, 'data-index': i, step: 'any' });
    const slider = h('input', { type: 'range', class: 'param-slider', id: `slider-${i}`, 'data-index': i, min: 0, max: SLIDER_MAX, step: 1, 'aria-label': p.symbol });
    const range = h('div', { class: 'param-range' },
      h('span', { text: fmtSig(p.lower) }), h('span', { text: p.log_scale ? 'log' : 'linear' }), h('span', { text: fmtSig(p.upper) }));
    slider.addEventListener('input', onSlider);
    slider.addEventListener('change', (e) => { onSlider(e); commit(); });  // release
    field.addEventListener('change', onField);
    box.append(h('div', { class: 'param' }, h('div', { class: 'param-head' }, label, field), slider, range));
  });
  syncControls();
}

/** Sliders and fields from the exact values (values are not rounded). */
function syncControls() {
  app.state.parameters.forEach((p, i) => {
    const v = app.values[i];
    $(`slider-${i}`).value = String(positionOf(p, v));
    const f = $(`field-${i}`);
    f.value = fmtField(v);
    f.classList.toggle('out', !(v >= p.lower && v <= p.upper));
  });
}

/** A slider moved: its value from its position, then a live evaluation. */
function onSlider(e) {
  const i = Number(e.target.dataset.index);
  const p = app.state.parameters[i];
  const v = valueAt(p, Number(e.target.value));
  if (app.values[i] !== v) {
    const values = app.values.slice();
    values[i] = v;
    setValues(values);
  }
  const f = $(`field-${i}`);
  f.value = fmtField(v);
  f.classList.remove('out');
  markStale();
  requestEvaluate();
  requestArm();
}

/** A value typed: kept exactly; its slider follows (pinned outside bounds). */
function onField(e) {
  const i = Number(e.target.dataset.index);
  const p = app.state.parameters[i];
  const v = parseFloat(e.target.value);
  if (!Number.isFinite(v)) {
    setStatus('error', `${p.symbol}: "${e.target.value}" is not a number`, 'field');
    e.target.value = fmtField(app.values[i]);
    return;
  }
  clearStatus('field');
  const values = app.values.slice();
  values[i] = v;
  setValues(values);
  $(`slider-${i}`).value = String(positionOf(p, v));
  e.target.classList.toggle('out', !(v >= p.lower && v <= p.upper));
  markStale();
  commit();
}

/** The proof and a certification no longer match the values. */
function markStale() {
  $('proof').classList.add('stale');
  if (app.cert) { app.cert = null; renderCertTable(); }
}

/** The left column's description of the design. */
function renderInfo(st) {
  document.title = `flexloop — ${st.source}`;
  $('title').replaceChildren('flexloop — ', h('span', { class: 'source', text: st.source }));
  const origin = { result: 'a result file', starting_point: 'a design file (starting point, not yet designed)', design: 'designed on this page' };
  $('origin').textContent = `loaded: ${origin[st.origin] || st.origin}`;
  $('structure').textContent = st.structure;
  $('formula').textContent = st.formula;
  $('plant').textContent = st.plant;
  $('box').textContent = st.uncertainty_box || 'none (scenarios only)';
  const req = [`GM ≥ ${fmtSig(st.gain_margin_db)} dB`, `PM ≥ ${fmtSig(st.phase_margin_deg)}°`];
  if (st.sample_time_s) req.push(`Ts = ${fmtSig(st.sample_time_s)} s`);
  $('requirements').textContent = req.join(', ');
  $('export-format').replaceChildren(...st.formats.map((f) => h('option', { value: f, text: f })));
  const db = $('design-btn');
  db.title = st.can_design ? 'run the design file’s optimization; its progress shows below'
    : `${st.source} is a result: start the page with its design file to design (flexloop serve DESIGN.toml, or --design DESIGN.toml)`;
  $('export-ts').title = `sample time of the export, s (empty: ${st.sample_time_s ? `the design's ${fmtSig(st.sample_time_s)} s` : 'the exporter’s default'})`;
  setDesignRunning(!!app.design.source);
}

/** A new state (page load, or a design finished): controls, then everything. */
function applyState(st) {
  app.state = st;
  app.gen++;
  window.flexloop.state = st;
  setValues(st.values.slice());
  app.cert = null;
  renderInfo(st);
  buildControls(st);
  commit();
}

/* ===================== tables ===================== */

/** A <tr> of <th> cells; a label starting with "#" is right-aligned. */
const headRow = (labels) => h('tr', {}, ...labels.map((l) => (l.startsWith('#')
  ? h('th', { class: 'num', text: l.slice(1) }) : h('th', { text: l }))));

/** The per-model table: margins, sensitivities, steps, verdict. */
function renderModels(models) {
  const st = app.state;
  const table = h('table', { id: 'models', class: 'data' });
  table.append(h('thead', {}, headRow(['model', 'role', 'loop', ...MODEL_FIELDS.map(([, l]) => `#${l}`), 'verdict'])));
  const body = h('tbody');
  models.forEach((m, i) => {
    const tr = h('tr', { class: 'model-row', 'data-label': m.label });
    const sw = h('span', { class: 'swatch', 'aria-hidden': 'true' });
    sw.style.background = PALETTE[i % PALETTE.length];
    tr.append(h('td', {}, sw, m.label));
    tr.append(h('td', { class: 'sub', text: m.role }));
    tr.append(h('td', { class: `verdict ${m.stability === 'stable' ? 'pass' : 'fail'}`, text: m.stability }));
    for (const [field] of MODEL_FIELDS) {
      const v = m[field];
      const td = h('td', { class: field.endsWith('_freq_rad_s') ? 'num sub' : 'num', 'data-q': field, 'data-value': JSON.stringify(v === undefined ? null : v), text: fmtSig(v) });
      if (st && v !== null && ((field === 'gain_margin_db' && Math.abs(v) < st.gain_margin_db)
        || (field === 'phase_margin_deg' && Math.abs(v) < st.phase_margin_deg))) td.classList.add('bad');
      tr.append(td);
    }
    // Every requirement on this model; "margins ok": stable with GM and PM as required.
    tr.append(h('td', { class: `verdict ${m.meets_requirements ? 'pass' : 'fail'}`, title: m.meets_spec ? 'stable with the margins required' : 'unstable or a margin short',
      text: m.meets_requirements ? 'pass' : (m.meets_spec ? 'fail (margins ok)' : 'fail') }));
    body.append(tr);
  });
  table.append(body);
  $('models').replaceWith(table);
}

/** Rows of requirement/bound/worst/at/verdict, each `<tr class=cls>`; the
 *  tables have fixed columns, a cell too long ends in an ellipsis and shows
 *  the whole text as its tooltip (withBound false: the bound only there). */
function requirementRows(rows, cls, withBound = true) {
  return rows.map((r) => h('tr', { class: cls, 'data-requirement': r.requirement },
    h('td', { class: 'mono', title: withBound ? r.requirement : `${r.requirement}: ${r.bound}`, text: r.requirement }),
    withBound ? h('td', { title: r.bound, text: r.bound }) : null,
    h('td', { class: 'num', title: r.worst === null ? r.worst_text : `${r.worst_text} (${r.worst})`, text: r.worst_text }),
    h('td', { class: 'sub', title: r.at, text: r.at }),
    h('td', { class: `verdict ${r.verdict}`, text: r.verdict })));
}

/** The certification table: a certification of the current values, else the
 *  live grid of the latest View. */
function renderCertTable() {
  const table = h('table', { id: 'cert', class: 'data fixed' });
  table.append(h('thead', {}, headRow(['requirement', 'bound', '#worst', 'at', 'verdict'])));
  const body = h('tbody');
  const title = $('cert-title');
  const cert = app.cert && sameValues(app.cert.values, app.values) ? app.cert.result : null;
  if (cert) {
    title.replaceChildren('Certification', h('span', { class: `badge ${cert.pass ? 'pass' : 'fail'}`, text: cert.pass ? 'pass' : 'fail' }),
      h('span', { class: 'method', title: cert.grid.method, text: cert.grid.method }));
    body.append(...requirementRows(cert.grid.rows, 'cert-row'), ...requirementRows(cert.arm, 'cert-row'));
  } else if (app.view && app.view.grid) {
    const g = app.view.grid;
    title.replaceChildren('Grid check', h('span', { class: `badge ${g.pass ? 'pass' : 'fail'}`, text: g.pass ? 'pass' : 'fail' }),
      h('span', { class: 'method', title: g.method, text: g.method }));
    body.append(...requirementRows(g.rows, 'cert-row'));
  } else {
    title.replaceChildren('Grid check');
    if (app.view) body.append(h('tr', {}, h('td', { class: 'empty', colspan: 5, text: 'no continuous uncertainty box: the scenarios only (models above)' })));
  }
  table.append(body);
  $('cert').replaceWith(table);
}

function setProofState(state) {
  const div = $('proof');
  div.setAttribute('data-state', state);
  let head = div.querySelector('.card-head');
  if (!head) { head = h('div', { class: 'card-head' }); div.prepend(head); }
  if (state === 'running') head.replaceChildren(h('h2', { text: 'Proof over the box' }), h('span', { class: 'muted', text: 'proving…' }));
}

/** The proof: verdict per requirement and the summary (or why none). */
function renderProof(p) {
  app.proof = p;
  window.flexloop.proof = p;
  const div = $('proof');
  // A proof of other values than the sliders' now hold (they moved while it
  // ran) is shown as stale: it is not the verdict of the controller shown.
  div.classList.toggle('stale', !sameValues(p.values || [], app.values));
  if (p.unavailable !== undefined) {
    div.replaceChildren(h('div', { class: 'card-head' }, h('h2', { text: 'Proof over the box' })),
      h('p', { class: 'reason', text: `no proof: ${p.unavailable}` }));
    div.setAttribute('data-state', 'unavailable');
  } else {
    const verdicts = p.rows.map((r) => r.verdict);
    const overall = p.certified ? 'pass' : (verdicts.includes('violated') ? 'fail' : 'undecided');
    const table = h('table', { class: 'data fixed' }, h('thead', {}, headRow(['requirement', '#proved / worst seen', 'at', 'verdict'])));
    table.append(h('tbody', {}, ...requirementRows(p.rows, 'proof-row', false)));
    div.replaceChildren(
      h('div', { class: 'card-head' }, h('h2', { text: 'Proof over the box' }),
        h('span', { class: `badge ${overall}`, text: p.certified ? 'certified' : (overall === 'fail' ? 'violated' : 'undecided') })),
      h('div', { class: 'table-wrap' }, table),
      h('p', { class: 'summary', text: `${p.summary} · ${Math.round(p.compute_ms)} ms` }));
    div.setAttribute('data-state', 'done');
  }
  bump('data-proof-seq');
}

function renderProofError(msg) {
  const div = $('proof');
  div.replaceChildren(h('div', { class: 'card-head' }, h('h2', { text: 'Proof over the box' })), h('p', { class: 'reason', text: msg }));
  div.setAttribute('data-state', 'error');
}

/** The controller's parameters and derived gains, and its coefficients. */
function renderController(view) {
  $('derived').replaceChildren(...view.parameters.map((p) => h('tr', {},
    h('td', { text: p.name }), h('td', { class: 'num', text: fmtSig(p.value, 5) }), h('td', { class: 'unit', text: p.unit }))));
  const lines = [];
  const arr = (a) => `[${a.map((x) => fmtSig(x, 6)).join(', ')}]`;
  const isNums = (a) => Array.isArray(a) && a.every((x) => typeof x === 'number');
  for (const [k, v] of Object.entries(view.controller)) {
    if (isNums(v)) lines.push(`${k}: ${arr(v)}`);
    else if (v && typeof v === 'object') {
      for (const [k2, v2] of Object.entries(v)) if (isNums(v2)) lines.push(`${k}.${k2}: ${arr(v2)}`);
    }
  }
  $('controller').textContent = lines.join('\n');
  $('warnings').replaceChildren(...view.warnings.map((w) => h('li', { text: w })));
}

/** Everything from one View; data-view-seq counts Views rendered. */
function renderView(view) {
  app.view = view;
  window.flexloop.view = view;
  renderModels(view.models);
  renderCertTable();
  renderController(view);
  renderFigures(view.figures);
  $('eval-time').textContent = `evaluated in ${Math.round(view.compute_ms)} ms`;
  bump('data-view-seq');
}

/** The nonlinear arm's figure (or why there is none). */
function renderArm(a) {
  app.arm = a;
  window.flexloop.arm = a;
  const box = $('arm');
  const earlier = !sameValues(a.values || [], app.values);
  box.classList.toggle('stale', earlier);
  const note = h('p', { class: 'arm-note', text: `${a.note}${a.figure ? ` · ${Math.round(a.compute_ms)} ms` : ''}${earlier ? ' · for earlier parameter values (updating)' : ''}` });
  box.replaceChildren(note);
  if (a.figure) box.append(figureElement(a.figure, contentWidth()));
  bump('data-arm-seq');
}

/* ===================== start-up ===================== */

async function start() {
  $('design-btn').addEventListener('click', startDesign);
  $('certify-btn').addEventListener('click', runCertify);
  $('download-result').addEventListener('click', () => download('/api/download/result', { values: app.values }, 'the result file'));
  $('download-export').addEventListener('click', downloadExport);
  $('export-format').addEventListener('change', () => {
    // CMSIS-DSP has no double-precision filters.
    const cmsis = $('export-format').value === 'cmsis';
    const num = $('export-numeric');
    num.querySelector('option[value="f64"]').disabled = cmsis;
    if (cmsis && num.value === 'f64') num.value = 'f32';
  });
  let resizeTimer = 0;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      if (app.view) renderFigures(app.view.figures);
      const old = $('arm').querySelector('figure');
      if (app.arm && app.arm.figure && old) old.replaceWith(figureElement(app.arm.figure, contentWidth()));
    }, 150);
  });
  let st;
  try {
    st = await api('/api/state');
  } catch (e) {
    setStatus('error', `state: ${e.message}`, 'state');
    return;
  }
  applyState(st);
  if (st.design_running) attachDesign(0);
}

start();
