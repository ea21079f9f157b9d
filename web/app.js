// The larvamech explorer. Everything physical comes from the server (`/api/run`, `/api/sweep`):
// this file only turns controls into a config (the TOML file's nested form, as JSON), shows the
// server's messages next to the controls they name, and draws what comes back.

/* global uPlot */

const $ = (sel, root = document) => root.querySelector(sel);
const $$ = (sel, root = document) => [...root.querySelectorAll(sel)];

// State the end-to-end tests read (`window.explorer`).
const explorer = {
  meta: null,
  lastConfig: null,
  lastRun: null,
  frame: 0,
  plots: {},
  sweep: null,
};
window.explorer = explorer;

// ---------------------------------------------------------------------------------------------
// Controls <-> config

const form = $('#config-form');
const field = (name) => form.elements.namedItem(name);

/** A number from a text box; the raw text when it is not one (the server then names it). */
function num(name) {
  const text = field(name).value.trim();
  if (text === '') return undefined;
  const v = Number(text);
  return Number.isFinite(v) ? v : text;
}

function intList(name) {
  const text = field(name).value.trim();
  if (text === '') return [];
  return text.split(',').map((s) => {
    const v = Number(s.trim());
    return Number.isInteger(v) ? v : s.trim();
  });
}

/** The config the controls describe. */
function configFromControls() {
  const nodes = num('body.nodes');
  const config = {
    body: { nodes, topology: field('body.topology').value, pinned: intList('body.pinned') },
    friction: {
      gamma: num('friction.gamma'),
      gamma_fb: num('friction.gamma_fb'),
      gamma_ks: num('friction.gamma_ks'),
    },
    damping: { zeta: num('damping.zeta') },
    control: { kind: field('control.kind').value },
    run: {
      scheme: field('run.scheme').value,
      dt: num('run.dt'),
      t_end: num('run.t_end'),
      record_every: num('run.record_every'),
      stop_at_rest: field('run.stop_at_rest').checked,
    },
  };
  const compression = num('initial.compression');
  if (compression !== undefined && compression !== 0) {
    if (Number.isInteger(nodes) && nodes >= 1 && nodes <= 100000 && typeof compression === 'number') {
      const x = new Array(nodes).fill(0);
      x[nodes - 1] = -compression;
      config.initial = { x };
    } else if (typeof compression !== 'number') {
      config.initial = { x: [compression] };
    }
  }
  if (config.control.kind === 'feedback') {
    config.control.beta = num('control.beta');
  }
  const d = num('control.d');
  if (d !== undefined) config.control.d = d;
  const driveNode = num('drive.node');
  if (driveNode !== undefined) {
    config.drive = [{ nodes: [driveNode], amplitude: num('drive.amplitude'), omega: num('drive.omega'), phase: 0 }];
  }
  if (config.run.scheme === 'exact') config.run.max_events = num('run.max_events');
  // Drop empty values so that the server's defaults (and its messages) apply.
  for (const table of Object.values(config)) {
    if (table && typeof table === 'object' && !Array.isArray(table)) {
      for (const [k, v] of Object.entries(table)) if (v === undefined) delete table[k];
    }
  }
  return config;
}

/** Fills the controls from a config (a preset, or a sweep's run). */
function controlsFromConfig(c) {
  const set = (name, v) => { field(name).value = v === undefined || v === null ? '' : String(v); };
  const body = c.body || {};
  set('body.nodes', body.nodes ?? 11);
  set('body.topology', body.topology ?? 'ring');
  set('body.pinned', (body.pinned || []).join(','));
  const f = c.friction || {};
  set('friction.gamma', f.gamma ?? 0.9);
  set('friction.gamma_fb', f.gamma_fb ?? 0.9);
  set('friction.gamma_ks', f.gamma_ks ?? 0.1);
  set('damping.zeta', (c.damping || {}).zeta ?? 0);
  const x = (c.initial || {}).x;
  set('initial.compression', x && x.length ? -x[x.length - 1] || 0 : 0);
  const ctl = c.control || {};
  set('control.kind', ctl.kind ?? 'none');
  set('control.beta', ctl.beta ?? 0.105);
  set('control.d', ctl.d ?? '');
  const drive = (c.drive || [])[0];
  set('drive.node', drive ? drive.nodes[0] : '');
  if (drive) { set('drive.amplitude', drive.amplitude); set('drive.omega', drive.omega); }
  const r = c.run || {};
  set('run.scheme', r.scheme ?? 'symplectic');
  set('run.dt', r.dt ?? 0.001);
  set('run.t_end', r.t_end ?? 40);
  set('run.record_every', r.record_every ?? 10);
  field('run.stop_at_rest').checked = !!r.stop_at_rest;
  if (r.scheme === 'exact' && r.max_events) set('run.max_events', r.max_events);
}

/** The control that shows errors about a config path (`drive[0].omega` -> `drive.omega`). */
function errorSlot(path) {
  if (!path) return $('#err-general');
  const plain = path.replace(/\[\d+\]/g, '');
  const candidates = [plain, plain.split('.').slice(0, 2).join('.'), plain.split('.')[0]];
  for (const c of candidates) {
    const el = $(`#config-form .err[data-field="${c}"]`);
    if (el) return el;
  }
  if (plain.startsWith('sweep')) return $('#err-sweep');
  return $('#err-general');
}

function clearErrors() {
  $$('.err').forEach((e) => { e.textContent = ''; });
  $$('.invalid').forEach((e) => e.classList.remove('invalid'));
}

function showError(err) {
  const slot = errorSlot(err.field);
  slot.textContent = err.error;
  const input = slot.previousElementSibling && slot.previousElementSibling.querySelector('input, select');
  if (input) input.classList.add('invalid');
  return slot;
}

async function postJson(url, body) {
  const resp = await fetch(url, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  });
  const type = resp.headers.get('content-type') || '';
  if (!resp.ok) {
    const err = type.includes('json') ? await resp.json() : { error: await resp.text(), field: null };
    throw Object.assign(new Error(err.error), { api: err, status: resp.status });
  }
  return resp;
}

// ---------------------------------------------------------------------------------------------
// Running

async function run() {
  clearErrors();
  const config = configFromControls();
  const status = $('#run-status');
  status.textContent = 'running…';
  $('#run-button').disabled = true;
  try {
    const resp = await postJson('/api/run', config);
    const out = await resp.json();
    explorer.lastConfig = config;
    explorer.lastRun = out;
    const s = out.summary;
    status.textContent = `${s.status}: ${s.samples} samples, ${s.steps} steps`;
    showRun(out);
  } catch (e) {
    status.textContent = 'not run';
    if (e.api) showError(e.api); else showError({ error: String(e), field: null });
  } finally {
    $('#run-button').disabled = false;
  }
}

async function download(name) {
  clearErrors();
  const config = configFromControls();
  const url = name === 'config.toml' ? '/api/config/toml' : `/api/run/files/${name}`;
  try {
    const resp = await postJson(url, config);
    saveBlob(await resp.blob(), name);
  } catch (e) {
    if (e.api) showError(e.api); else showError({ error: String(e), field: null });
  }
}

function saveBlob(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

// ---------------------------------------------------------------------------------------------
// Colours

/** Strain colour: blue compressed, light grey at rest length, red stretched; `s` in [-1, 1]. */
function strainColour(s) {
  const t = Math.max(-1, Math.min(1, s));
  const grey = [233, 233, 233];
  const end = t < 0 ? [44, 111, 187] : [200, 65, 47];
  const a = Math.abs(t);
  const c = grey.map((g, i) => Math.round(g + (end[i] - g) * a));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

function niceTicks(lo, hi, count) {
  const span = hi - lo || 1;
  const step0 = span / count;
  const mag = 10 ** Math.floor(Math.log10(step0));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0) || step0;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) ticks.push(+v.toPrecision(12));
  return ticks;
}

const fmt = (v) => (Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(2) : +v.toPrecision(4)).toString();

// ---------------------------------------------------------------------------------------------
// The animated larva

const larva = {
  canvas: $('#larva'),
  playing: true,
  last: null,
  t: 0, // simulated time shown
};

function frameAt(t) {
  const ts = explorer.lastRun.samples.t;
  let lo = 0;
  let hi = ts.length - 1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (ts[mid] <= t) lo = mid; else hi = mid - 1;
  }
  return lo;
}

function drawLarva(k) {
  const out = explorer.lastRun;
  if (!out) return;
  const cv = larva.canvas;
  const ctx = cv.getContext('2d');
  const W = cv.width;
  const H = cv.height;
  ctx.clearRect(0, 0, W, H);
  const { x, v, u, strain, t } = out.samples;
  const n = x[0].length;
  const pos = x[k].map((xi, i) => i + xi);
  const com = pos.reduce((a, b) => a + b, 0) / n;
  // The view follows the centre of mass; the ground's tick marks show the motion.
  const span = Math.max(n + 3, 8);
  const scale = (W - 40) / span;
  const px = (p) => W / 2 + (p - com) * scale;
  const groundY = H - 60;
  const bodyTop = groundY - 70;
  const bodyH = 44;
  const maxStrain = out.maxStrain;
  const maxU = out.maxU;

  // Ground with a tick at every rest length.
  ctx.strokeStyle = '#8a8f98';
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.moveTo(0, groundY + 0.5);
  ctx.lineTo(W, groundY + 0.5);
  ctx.stroke();
  ctx.fillStyle = '#5d6878';
  ctx.font = '11px system-ui, sans-serif';
  ctx.textAlign = 'center';
  const first = Math.floor(com - span / 2);
  for (let g = first; g <= com + span / 2 + 1; g++) {
    const gx = px(g);
    ctx.beginPath();
    ctx.moveTo(gx, groundY);
    ctx.lineTo(gx, groundY + (g % 5 === 0 ? 10 : 5));
    ctx.stroke();
    if (g % 5 === 0) ctx.fillText(String(g), gx, groundY + 22);
  }
  ctx.fillText('position along the substrate (rest segment lengths)', W / 2, H - 8);

  // Segments as blocks coloured by strain; the ring's head–tail link as an arc above.
  out.segments.forEach(([tail, head], j) => {
    const s = strain[k][j] / maxStrain;
    if (head === tail + 1) {
      const x0 = px(pos[tail]);
      const x1 = px(pos[head]);
      ctx.fillStyle = strainColour(s);
      ctx.strokeStyle = '#59606b';
      ctx.beginPath();
      ctx.roundRect(Math.min(x0, x1), bodyTop, Math.abs(x1 - x0), bodyH, 6);
      ctx.fill();
      ctx.stroke();
      // Muscle tension as a bar above the segment.
      if (maxU > 0 && u[k][j] > 0) {
        const h = 26 * (u[k][j] / maxU);
        ctx.fillStyle = '#e08a1e';
        ctx.fillRect(Math.min(x0, x1) + 3, bodyTop - 4 - h, Math.abs(x1 - x0) - 6, h);
      }
    } else {
      const x0 = px(pos[tail]);
      const x1 = px(pos[head]);
      ctx.strokeStyle = strainColour(s);
      ctx.lineWidth = 4;
      ctx.setLineDash([8, 5]);
      ctx.beginPath();
      const mid = (x0 + x1) / 2;
      ctx.moveTo(x0, bodyTop + bodyH / 2);
      ctx.quadraticCurveTo(mid, bodyTop - 60, x1, bodyTop + bodyH / 2);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.lineWidth = 1;
    }
  });

  // Denticle bands at the nodes: filled when stuck (velocity exactly zero with friction).
  for (let i = 0; i < n; i++) {
    const cx = px(pos[i]);
    const stuck = out.friction && v[k][i] === 0;
    ctx.beginPath();
    ctx.rect(cx - 5, bodyTop + bodyH + 2, 10, groundY - (bodyTop + bodyH + 2));
    ctx.fillStyle = stuck ? '#222' : '#fff';
    ctx.strokeStyle = '#777';
    ctx.lineWidth = 1.5;
    ctx.fill();
    ctx.stroke();
    ctx.lineWidth = 1;
  }
  ctx.fillStyle = '#1d2430';
  ctx.textAlign = 'left';
  ctx.font = '12px system-ui, sans-serif';
  ctx.fillText('tail', px(pos[0]) - 10, bodyTop + bodyH / 2 + 4 - 34);
  ctx.textAlign = 'right';
  ctx.fillText('head →', px(pos[n - 1]) + 20, bodyTop + bodyH / 2 + 4 - 34);
  ctx.textAlign = 'left';
  ctx.fillText(`t = ${t[k].toFixed(2)}   centre of mass ${com.toFixed(3)}`, 10, 18);

  larva.canvas.dataset.frame = String(k);
  explorer.frame = k;
  $('#scrub').value = String(k);
  $('#time').textContent = `t = ${t[k].toFixed(2)} / ${t[t.length - 1].toFixed(2)}`;
  // The cursor on the time plots follows the animation.
  for (const p of [explorer.plots.com, explorer.plots.energy]) {
    if (p) p.setCursor({ left: p.valToPos(t[k], 'x'), top: 10 }, false);
  }
}

function tick(now) {
  const out = explorer.lastRun;
  if (out && larva.playing) {
    const dt = larva.last === null ? 0 : (now - larva.last) / 1000;
    const speed = Number($('#speed').value);
    const ts = out.samples.t;
    const tEnd = ts[ts.length - 1];
    larva.t += dt * speed;
    if (larva.t > tEnd) larva.t = ts[0];
    drawLarva(frameAt(larva.t));
  }
  larva.last = now;
  requestAnimationFrame(tick);
}

// ---------------------------------------------------------------------------------------------
// Plots

function plotWidth(el) {
  return Math.max(420, el.parentElement.clientWidth - 30);
}

function timePlot(el, title, series, data, yLabel, extra = {}) {
  el.innerHTML = '';
  const opts = {
    title,
    width: plotWidth(el),
    height: 260,
    scales: { x: { time: false }, ...(extra.scales || {}) },
    axes: [
      { label: 'time t (units of t_c)', grid: { stroke: '#eee' } },
      { label: yLabel, grid: { stroke: '#eee' }, size: 70 },
      ...(extra.axes || []),
    ],
    series: [{ label: 't', value: (u, v) => (v == null ? '–' : v.toFixed(2)) }, ...series],
    legend: { live: true },
  };
  return new uPlot(opts, data, el);
}

function drawKymograph(out) {
  const cv = $('#kymo');
  const ctx = cv.getContext('2d');
  const W = cv.width;
  const H = cv.height;
  ctx.clearRect(0, 0, W, H);
  const { t, strain } = out.samples;
  const m = strain[0].length;
  const L = { left: 56, right: 80, top: 10, bottom: 44 };
  const pw = W - L.left - L.right;
  const ph = H - L.top - L.bottom;
  const img = ctx.createImageData(pw, ph);
  const t0 = t[0];
  const t1 = t[t.length - 1];
  const maxS = out.maxStrain;
  for (let col = 0; col < pw; col++) {
    const k = frameAt(t0 + ((t1 - t0) * col) / (pw - 1 || 1));
    for (let row = 0; row < ph; row++) {
      const j = Math.min(m - 1, Math.floor(((ph - 1 - row) / ph) * m));
      const rgb = strainColour(strain[k][j] / maxS).match(/\d+/g).map(Number);
      const p = 4 * (row * pw + col);
      img.data[p] = rgb[0]; img.data[p + 1] = rgb[1]; img.data[p + 2] = rgb[2]; img.data[p + 3] = 255;
    }
  }
  ctx.putImageData(img, L.left, L.top);
  axesBox(ctx, L, W, H, [t0, t1], [0, m], 'time t (units of t_c)', 'segment (0 = tail)');
  colourBar(ctx, W - L.right + 18, L.top, 14, ph, -maxS, maxS, 'strain s_j');
}

function axesBox(ctx, L, W, H, [x0, x1], [y0, y1], xLabel, yLabel, opts = {}) {
  const pw = W - L.left - L.right;
  const ph = H - L.top - L.bottom;
  ctx.strokeStyle = '#59606b';
  ctx.strokeRect(L.left - 0.5, L.top - 0.5, pw + 1, ph + 1);
  ctx.fillStyle = '#1d2430';
  ctx.font = '11px system-ui, sans-serif';
  ctx.textAlign = 'center';
  const xt = opts.xTicks || niceTicks(x0, x1, 6).map((v) => [v, fmt(v)]);
  for (const [v, label] of xt) {
    const X = L.left + ((v - x0) / (x1 - x0 || 1)) * pw;
    ctx.fillRect(X, L.top + ph, 1, 4);
    ctx.fillText(label, X, L.top + ph + 16);
  }
  ctx.fillText(xLabel, L.left + pw / 2, H - 6);
  ctx.textAlign = 'right';
  const yt = opts.yTicks || niceTicks(y0, y1, 5).map((v) => [v, fmt(v)]);
  for (const [v, label] of yt) {
    const Y = L.top + ph - ((v - y0) / (y1 - y0 || 1)) * ph;
    ctx.fillRect(L.left - 4, Y, 4, 1);
    ctx.fillText(label, L.left - 6, Y + 4);
  }
  ctx.save();
  ctx.translate(14, L.top + ph / 2);
  ctx.rotate(-Math.PI / 2);
  ctx.textAlign = 'center';
  ctx.fillText(yLabel, 0, 0);
  ctx.restore();
}

function colourBar(ctx, x, y, w, h, lo, hi, label, colour = (f) => strainColour(2 * f - 1)) {
  for (let i = 0; i < h; i++) {
    ctx.fillStyle = colour(1 - i / (h - 1));
    ctx.fillRect(x, y + i, w, 1);
  }
  ctx.strokeStyle = '#59606b';
  ctx.strokeRect(x - 0.5, y - 0.5, w + 1, h + 1);
  ctx.fillStyle = '#1d2430';
  ctx.textAlign = 'left';
  ctx.font = '11px system-ui, sans-serif';
  ctx.fillText(fmt(hi), x + w + 4, y + 8);
  ctx.fillText(fmt((lo + hi) / 2), x + w + 4, y + h / 2 + 4);
  ctx.fillText(fmt(lo), x + w + 4, y + h);
  ctx.save();
  ctx.translate(x + w + 48, y + h / 2);
  ctx.rotate(-Math.PI / 2);
  ctx.textAlign = 'center';
  ctx.fillText(label, 0, 0);
  ctx.restore();
}

function showRun(out) {
  const { samples, energy } = out;
  out.maxStrain = Math.max(1e-12, ...samples.strain.map((r) => Math.max(...r.map(Math.abs))));
  out.maxU = Math.max(0, ...samples.u.map((r) => Math.max(0, ...r)));
  const n = samples.x[0].length;
  const com = samples.x.map((row) => row.reduce((a, b) => a + b, 0) / n);
  explorer.plots.com = timePlot($('#com-plot'), '',
    [{ label: 'centre of mass displacement', stroke: '#1f5fae', width: 2 }],
    [samples.t, com], 'displacement (rest lengths)');
  const e = energy;
  explorer.plots.energy = timePlot($('#energy-plot'), '',
    [
      { label: 'kinetic', stroke: '#1f77b4', width: 1.5 },
      { label: 'elastic', stroke: '#2ca02c', width: 1.5 },
      { label: 'dissipated: viscosity', stroke: '#9467bd', width: 1.5 },
      { label: 'dissipated: friction', stroke: '#8c564b', width: 1.5 },
      { label: 'muscle work', stroke: '#e08a1e', width: 1.5 },
      { label: 'drive work', stroke: '#17becf', width: 1.5 },
      { label: 'balance error (relative)', stroke: '#d62728', width: 1, dash: [4, 3], scale: 'err',
        value: (u, v) => (v == null ? '–' : v.toExponential(2)) },
    ],
    [samples.t, e.kinetic, e.elastic, e.viscous, e.friction, e.muscle_work, e.drive_work, e.balance_error],
    'energy (units of k L²)',
    { scales: { err: {} }, axes: [{ scale: 'err', side: 1, label: 'balance error (relative)', size: 80, grid: { show: false },
      values: (u, vals) => vals.map((v) => v.toExponential(0)) }] });
  drawKymograph(out);
  const s = out.summary;
  const rows = [
    ['status', s.status],
    ['end time', fmt(s.t_end)],
    ['steps / events', `${s.steps} / ${s.events}`],
    ['movements', s.movements],
    ['centre of mass moved', s.centre_of_mass_displacement.toPrecision(6)],
    ['at rest since', s.rest_time == null ? '–' : fmt(s.rest_time)],
    ['energy: kinetic, elastic', `${fmt(s.energy.kinetic)}, ${fmt(s.energy.elastic)}`],
    ['dissipated: viscosity, friction', `${fmt(s.energy.viscous)}, ${fmt(s.energy.friction)}`],
    ['work: muscles, drives', `${fmt(s.energy.muscle_work)}, ${fmt(s.energy.drive_work)}`],
    ['ledger balance error (relative)', s.energy.balance_error.toExponential(3)],
  ];
  $('#summary').innerHTML = rows.map(([k, v]) => `<tr><th>${k}</th><td data-key="${k}">${v}</td></tr>`).join('');
  const scrub = $('#scrub');
  scrub.max = String(samples.t.length - 1);
  larva.t = samples.t[0];
  drawLarva(0);
}

// ---------------------------------------------------------------------------------------------
// Sweeps

const SWEEPABLE = [
  ['friction.gamma_fb', 'γ_fb (friction ratio)'],
  ['friction.gamma', 'γ (static friction)'],
  ['friction.gamma_ks', 'γ_ks (kinetic ratio)'],
  ['damping.zeta', 'ζ (damping)'],
  ['control.beta', 'β (feedback gain)'],
  ['control.d', 'd (muscle limit)'],
  ['drive[0].omega', 'ω (drive frequency)'],
  ['drive[0].amplitude', 'F (drive amplitude)'],
  ['run.dt', 'dt'],
];

const COLUMNS = [
  ['centre_of_mass_displacement', 'centre of mass displacement'],
  ['movements', 'movements'],
  ['kinetic', 'final kinetic energy'],
  ['elastic', 'final elastic energy'],
  ['viscous', 'dissipated by viscosity'],
  ['friction', 'dissipated by friction'],
  ['muscle_work', 'muscle work'],
  ['drive_work', 'drive work'],
  ['balance_error', 'ledger balance error'],
  ['rest_time', 'time at rest'],
  ['t_end', 'end time'],
];

function setupSweepForm() {
  $$('#sweep-form .axis').forEach((axis, i) => {
    const sel = $('select[name="path"]', axis);
    sel.innerHTML = (i === 1 ? '<option value="">none</option>' : '')
      + SWEEPABLE.map(([p, label]) => `<option value="${p}">${label}</option>`).join('');
    if (i === 1) sel.value = 'damping.zeta';
  });
  $('#sweep-column').innerHTML = COLUMNS.map(([c, l]) => `<option value="${c}">${l}</option>`).join('');
  $('#sweep-column').addEventListener('change', () => drawSweep());
}

function sweepAxes() {
  return $$('#sweep-form .axis').map((axis) => {
    const get = (n) => $(`[name="${n}"]`, axis).value.trim();
    const toNum = (s) => (Number.isFinite(Number(s)) && s !== '' ? Number(s) : s);
    return { path: get('path'), start: toNum(get('start')), stop: toNum(get('stop')), num: toNum(get('num')), scale: get('scale') };
  }).filter((a) => a.path);
}

async function startSweep() {
  clearErrors();
  if (explorer.sweep && explorer.sweep.source) explorer.sweep.source.close();
  const config = configFromControls();
  const axes = sweepAxes();
  const sweep = {};
  for (const a of axes) sweep[a.path] = { start: a.start, stop: a.stop, num: a.num, scale: a.scale };
  const request = { ...config, sweep };
  const status = $('#sweep-status');
  let job;
  try {
    job = await (await postJson('/api/sweep', request)).json();
  } catch (e) {
    status.textContent = 'not started';
    if (e.api) showError(e.api.field && !e.api.field.startsWith('sweep') ? e.api : { ...e.api, field: 'sweep' });
    return;
  }
  const state = { id: job.id, axes, columns: job.columns, total: job.runs, rows: [], config, source: null };
  explorer.sweep = state;
  const progress = $('#sweep-progress');
  progress.max = job.runs;
  progress.value = 0;
  status.textContent = `0 / ${job.runs} runs`;
  $('#sweep-cancel').disabled = false;
  $('#sweep-button').disabled = true;
  $('#sweep-download').disabled = false;
  const source = new EventSource(`/api/sweep/${job.id}/events`);
  state.source = source;
  source.addEventListener('row', (ev) => { state.rows.push(JSON.parse(ev.data)); });
  source.addEventListener('progress', (ev) => {
    const p = JSON.parse(ev.data);
    progress.value = p.done;
    status.textContent = `${p.done} / ${p.total} runs`;
    drawSweep();
  });
  source.addEventListener('done', (ev) => {
    const d = JSON.parse(ev.data);
    state.status = d.status;
    status.textContent = `${d.status}: ${d.done} / ${d.total} runs${d.error ? ` (${d.error})` : ''}`;
    source.close();
    $('#sweep-cancel').disabled = true;
    $('#sweep-button').disabled = false;
    drawSweep();
  });
  source.onerror = () => {
    if (state.status) return;
    status.textContent = 'the event stream closed';
    source.close();
    $('#sweep-button').disabled = false;
  };
}

function sweepValues(state, axis) {
  return [...new Set(state.rows.map((r) => r[axis.path]))].sort((a, b) => a - b);
}

function drawSweep() {
  const state = explorer.sweep;
  if (!state) return;
  const column = $('#sweep-column').value;
  const label = COLUMNS.find(([c]) => c === column)[1];
  const line = $('#sweep-line');
  const heat = $('#sweep-heat');
  if (state.axes.length === 1) {
    heat.hidden = true;
    line.hidden = false;
    const a = state.axes[0];
    const rows = [...state.rows].sort((p, q) => p[a.path] - q[a.path]);
    const xs = rows.map((r) => r[a.path]);
    const ys = rows.map((r) => r[column]);
    line.innerHTML = '';
    const plot = new uPlot({
      width: plotWidth(line), height: 360,
      scales: { x: { time: false, distr: a.scale === 'log' ? 3 : 1 } },
      axes: [{ label: SWEEPABLE.find(([p]) => p === a.path)[1], grid: { stroke: '#eee' } }, { label, size: 70, grid: { stroke: '#eee' } }],
      series: [{ label: a.path }, { label, stroke: '#1f5fae', width: 2, points: { show: true, size: 7 } }],
      hooks: { ready: [(u) => u.over.addEventListener('click', () => {
        const k = u.cursor.idx;
        if (k != null) openSweepRun(rows[k]);
      })] },
    }, [xs, ys], line);
    explorer.plots.sweep = plot;
    return;
  }
  line.hidden = true;
  heat.hidden = false;
  const [ax, ay] = state.axes;
  const xs = sweepValues(state, ax);
  const ys = sweepValues(state, ay);
  const cells = state.rows.filter((r) => typeof r[column] === 'number');
  const vals = cells.map((r) => r[column]);
  const lo = Math.min(...vals);
  const hi = Math.max(...vals);
  const ctx = heat.getContext('2d');
  const W = heat.width;
  const H = heat.height;
  ctx.clearRect(0, 0, W, H);
  const L = { left: 70, right: 110, top: 12, bottom: 48 };
  const pw = W - L.left - L.right;
  const ph = H - L.top - L.bottom;
  const cw = pw / Math.max(1, xs.length);
  const ch = ph / Math.max(1, ys.length);
  const viridis = (f) => {
    // A perceptual ramp (dark blue -> green -> yellow), interpolated between five stops.
    const stops = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
    const g = Math.max(0, Math.min(1, f)) * (stops.length - 1);
    const i = Math.min(stops.length - 2, Math.floor(g));
    const w = g - i;
    const c = stops[i].map((s, j) => Math.round(s + (stops[i + 1][j] - s) * w));
    return `rgb(${c[0]},${c[1]},${c[2]})`;
  };
  for (const r of state.rows) {
    const i = xs.indexOf(r[ax.path]);
    const j = ys.indexOf(r[ay.path]);
    const v = r[column];
    ctx.fillStyle = typeof v === 'number' ? viridis(hi > lo ? (v - lo) / (hi - lo) : 0.5) : '#ccc';
    ctx.fillRect(L.left + i * cw, L.top + ph - (j + 1) * ch, Math.ceil(cw), Math.ceil(ch));
  }
  const label2 = (a) => SWEEPABLE.find(([p]) => p === a.path)[1];
  axesBox(ctx, L, W, H, [0, xs.length], [0, ys.length], label2(ax), label2(ay), {
    xTicks: xs.map((v, i) => [i + 0.5, fmt(v)]),
    yTicks: ys.map((v, j) => [j + 0.5, fmt(v)]),
  });
  colourBar(ctx, W - L.right + 18, L.top, 14, ph, lo, hi, label, (f) => viridis(f));
  heat.dataset.cells = String(state.rows.length);
  heat.onclick = (ev) => {
    const rect = heat.getBoundingClientRect();
    const X = ((ev.clientX - rect.left) * W) / rect.width - L.left;
    const Y = ((ev.clientY - rect.top) * H) / rect.height - L.top;
    const i = Math.floor(X / cw);
    const j = Math.floor((ph - Y) / ch);
    const row = state.rows.find((r) => r[ax.path] === xs[i] && r[ay.path] === ys[j]);
    if (row) openSweepRun(row);
  };
}

/** Opens a sweep's run in the Run tab: the base config with that run's values set. */
function openSweepRun(row) {
  const state = explorer.sweep;
  const config = JSON.parse(JSON.stringify(state.config));
  for (const a of state.axes) {
    const parts = a.path.split('.');
    let node = config;
    parts.forEach((part, idx) => {
      const m = part.match(/^(\w+)\[(\d+)\]$/);
      const last = idx === parts.length - 1;
      if (m) {
        node = node[m[1]][Number(m[2])];
      } else if (last) {
        node[part] = row[a.path];
      } else {
        node[part] = node[part] || {};
        node = node[part];
      }
    });
  }
  controlsFromConfig(config);
  selectTab('run');
  run();
}

// ---------------------------------------------------------------------------------------------
// Wiring

function selectTab(name) {
  $$('nav button').forEach((b) => b.setAttribute('aria-selected', String(b.dataset.tab === name)));
  $('#panel-run').hidden = name !== 'run';
  $('#panel-sweep').hidden = name !== 'sweep';
}

async function init() {
  const meta = await (await fetch('/api/meta')).json();
  explorer.meta = meta;
  $('#version').textContent = `larvamech ${meta.version}`;
  field('body.topology').innerHTML = meta.topologies.map((t) => `<option>${t}</option>`).join('');
  field('run.scheme').innerHTML = meta.schemes.map((s) => `<option>${s}</option>`).join('');
  const preset = $('#preset');
  preset.innerHTML = meta.presets.map((p) => `<option value="${p.id}">${p.title}</option>`).join('');
  preset.addEventListener('change', () => {
    const p = meta.presets.find((q) => q.id === preset.value);
    controlsFromConfig(p.config);
    run();
  });
  controlsFromConfig(meta.presets[0].config);
  setupSweepForm();
  form.addEventListener('submit', (ev) => { ev.preventDefault(); run(); });
  $$('[data-download]').forEach((b) => b.addEventListener('click', () => download(b.dataset.download)));
  $$('nav button').forEach((b) => b.addEventListener('click', () => selectTab(b.dataset.tab)));
  $('#play').addEventListener('click', () => {
    larva.playing = !larva.playing;
    $('#play').textContent = larva.playing ? 'Pause' : 'Play';
  });
  $('#scrub').addEventListener('input', (ev) => {
    larva.playing = false;
    $('#play').textContent = 'Play';
    const k = Number(ev.target.value);
    larva.t = explorer.lastRun.samples.t[k];
    drawLarva(k);
  });
  $('#sweep-form').addEventListener('submit', (ev) => { ev.preventDefault(); startSweep(); });
  $('#sweep-cancel').addEventListener('click', async () => {
    if (explorer.sweep) await fetch(`/api/sweep/${explorer.sweep.id}`, { method: 'DELETE' });
  });
  $('#sweep-download').addEventListener('click', async () => {
    if (!explorer.sweep) return;
    const resp = await fetch(`/api/sweep/${explorer.sweep.id}/runs.csv`);
    saveBlob(await resp.blob(), 'runs.csv');
  });
  requestAnimationFrame(tick);
  await run();
  document.body.dataset.ready = 'true';
}

init();
