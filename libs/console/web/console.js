// nirtrack-console page: polls /api/state and /api/image.jpg, draws the live
// NIR image with the tracker's markers over it and their 3D positions, and
// turns clicks and buttons into tracker commands (POST /api/command, with the
// token from the URL fragment "#token=..." or the token field).
'use strict';

const STATE_PERIOD_MS = 200;
const IMAGE_PERIOD_MS = 100;
const STATE_COLOURS = { MARKER_TRACKING: '#2ecc71', MARKER_OCCLUDED: '#f39c12', MARKER_LOST: '#e74c3c',
                        MARKER_CANDIDATE: '#3498db' };

const view = {
  state: null,          // the last /api/state
  bitmap: null,         // the last frame shown
  frameSeq: -1,
  frameStamp: '',
  fullWidth: 0,         // the NIR image's own size (the frame shown is scaled down)
  fullHeight: 0,
  framesShown: 0,
  localLog: [],         // commands refused by the console itself (HTTP errors)
};

const $ = (id) => document.getElementById(id);

// ---- token ---------------------------------------------------------------

function token() { return sessionStorage.getItem('nirtrack.token') || ''; }
// State and images carry the token when the page has one (a console bound
// beyond loopback refuses them without it).
function readHeaders() { return token() ? { 'Authorization': 'Bearer ' + token() } : {}; }

function setToken(value) {
  if (value) sessionStorage.setItem('nirtrack.token', value); else sessionStorage.removeItem('nirtrack.token');
  const s = $('token-state');
  s.textContent = value ? 'commands enabled' : 'no token: view only';
  s.className = value ? 'good' : 'bad';
}

function takeTokenFromUrl() {
  const m = /(?:^|[#&])token=([^&]+)/.exec(location.hash);
  if (m) {
    setToken(decodeURIComponent(m[1]));
    // Keep the secret out of the address bar, history and screenshots.
    history.replaceState(null, '', location.pathname + location.search);
  } else {
    setToken(token());
  }
}

// ---- helpers -------------------------------------------------------------

function cell(tr, text, cls) {
  const td = document.createElement('td');
  td.textContent = text;
  if (cls) td.className = cls;
  tr.appendChild(td);
  return td;
}

function fixed(v, digits) { return (typeof v === 'number' && isFinite(v)) ? v.toFixed(digits) : '–'; }

function shortEnum(name, prefix) { return typeof name === 'string' ? name.replace(prefix, '').toLowerCase() : '?'; }

function hasPosition(m) { return m.depth_source && m.depth_source !== 'DEPTH_NONE' && m.position_nir_mm; }

function replaceRows(tbody, rows, emptyText, columns) {
  const same = rows.length > 0 && rows.length === tbody.children.length && rows.every((r, i) => tbody.children[i] === r);
  if (same) return;
  tbody.replaceChildren(...rows);
  if (rows.length === 0) {
    const tr = document.createElement('tr');
    tr.className = 'empty';
    const td = cell(tr, emptyText);
    td.colSpan = columns;
    tbody.appendChild(tr);
  }
}

// ---- commands ------------------------------------------------------------

async function sendCommand(body, path = '/api/command') {
  const entry = { kind: body.kind || 'camera', text: '', cls: 'dim', time: new Date() };
  try {
    const r = await fetch(path, {
      method: 'POST',
      headers: { 'Content-Type': 'application/json', 'Authorization': 'Bearer ' + token() },
      body: JSON.stringify(body),
    });
    const reply = await r.json().catch(() => ({}));
    if (r.status === 202) return reply.command_id;
    entry.text = `${entry.kind}: refused by the console (${r.status}): ${reply.error || r.statusText}`;
    entry.cls = 'bad';
  } catch (e) {
    entry.text = `${entry.kind}: console unreachable (${e.message})`;
    entry.cls = 'bad';
  }
  view.localLog.push(entry);
  if (view.localLog.length > 10) view.localLog.shift();
  renderCommands();
  return null;
}

function markerNear(u, v, radiusPx) {
  const markers = view.state && view.state.markers ? view.state.markers.markers : [];
  let best = null;
  let bestD = radiusPx;
  for (const m of markers) {
    const d = Math.hypot(m.u_px - u, m.v_px - v);
    if (d < bestD) { best = m; bestD = d; }
  }
  return best;
}

function onImageClick(ev) {
  if (!view.fullWidth) return;
  const canvas = $('image');
  const rect = canvas.getBoundingClientRect();
  const u = (ev.clientX - rect.left) / rect.width * view.fullWidth;
  const v = (ev.clientY - rect.top) / rect.height * view.fullHeight;
  const near = markerNear(u, v, 8 * view.fullWidth / canvas.width);
  if (near) {
    view.localLog.push({ kind: 'add', text: `marker ${near.id} is already tracked there (Remove it in the table)`,
                         cls: 'warn', time: new Date() });
    renderCommands();
    return;
  }
  sendCommand({ kind: 'add', u_px: Math.round(u * 10) / 10, v_px: Math.round(v * 10) / 10 });
}

// Exposure and gain: what the frames say now, and what the operator sets.
// Only what was changed is sent.
const cameraForm = { autoTouched: false };

function renderCamera() {
  const im = view.state.image;
  $('camera-name').textContent = im ? im.camera : '–';
  $('camera-now').textContent = im ? `now ${fixed(im.exposure_us, 0)} µs, gain ${fixed(im.gain, 1)}` : '';
  for (const [id, value] of [['exposure', im && im.exposure_us], ['gain', im && im.gain]]) {
    const input = $(id);
    if (input.value === '' && document.activeElement !== input && typeof value === 'number') input.value = String(value);
  }
}

function onCameraSubmit(ev) {
  ev.preventDefault();
  const im = view.state && view.state.image;
  if (!im) return;
  const body = { camera: im.camera };
  const exposure = Number($('exposure').value);
  const gain = Number($('gain').value);
  if ($('exposure').value !== '' && exposure !== im.exposure_us) body.exposure_us = exposure;
  if ($('gain').value !== '' && gain !== im.gain) body.gain = gain;
  if (cameraForm.autoTouched) body.auto_exposure = $('auto-exposure').checked;
  cameraForm.autoTouched = false;
  sendCommand(body, '/api/camera');
}

// ---- drawing ---------------------------------------------------------------

function drawImage() {
  const canvas = $('image');
  const ctx = canvas.getContext('2d');
  if (view.bitmap) {
    if (canvas.width !== view.bitmap.width || canvas.height !== view.bitmap.height) {
      canvas.width = view.bitmap.width;
      canvas.height = view.bitmap.height;
    }
    ctx.drawImage(view.bitmap, 0, 0);
  } else {
    ctx.fillStyle = '#000';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = '#888';
    ctx.font = '16px sans-serif';
    ctx.fillText('waiting for ' + ((view.state && view.state.console.image_topic) || 'the NIR image') + '…', 20, 30);
  }
  const markers = view.state && view.state.markers ? view.state.markers.markers : [];
  if (!view.fullWidth) return;
  const sx = canvas.width / view.fullWidth;
  const sy = canvas.height / view.fullHeight;
  ctx.lineWidth = 2;
  ctx.font = '13px sans-serif';
  for (const m of markers) {
    const colour = STATE_COLOURS[m.state] || '#fff';
    const x = m.u_px * sx;
    const y = m.v_px * sy;
    const r = Math.max(6, Math.sqrt((m.area_px || 30) / Math.PI) * sx + 4);
    ctx.strokeStyle = colour;
    ctx.setLineDash(m.state === 'MARKER_TRACKING' ? [] : [4, 3]);
    ctx.beginPath();
    ctx.arc(x, y, r, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = colour;
    ctx.fillText(String(m.id), x + r + 2, y - r + 2);
  }
}

// Two orthographic views of the markers' 3D positions: x-y (as the camera
// sees them) and x-z (from above; z is the depth from the camera).
function drawPlot() {
  const canvas = $('plot3d');
  const ctx = canvas.getContext('2d');
  ctx.fillStyle = '#0c0e10';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  const markers = (view.state && view.state.markers ? view.state.markers.markers : []).filter(hasPosition);
  canvas.dataset.points = String(markers.length);
  const half = canvas.width / 2;
  const panels = [
    { x0: 0, label: 'x → , y ↓  (camera view)', axis: 'y' },
    { x0: half, label: 'x → , z ↓  (from above)', axis: 'z' },
  ];
  ctx.font = '12px sans-serif';
  if (markers.length === 0) {
    ctx.fillStyle = '#888';
    ctx.fillText('no marker with a 3D position', 12, 20);
    return;
  }
  for (const p of panels) {
    const xs = markers.map((m) => m.position_nir_mm.x);
    const vs = markers.map((m) => m.position_nir_mm[p.axis]);
    const span = Math.max(20, Math.max(...xs) - Math.min(...xs), Math.max(...vs) - Math.min(...vs)) * 1.3;
    const cx = (Math.max(...xs) + Math.min(...xs)) / 2;
    const cv = (Math.max(...vs) + Math.min(...vs)) / 2;
    const size = Math.min(half, canvas.height) - 56;
    const ox = p.x0 + half / 2 + 8;
    const oy = canvas.height / 2 + 2;
    const scale = size / span;
    ctx.strokeStyle = '#333';
    ctx.strokeRect(ox - size / 2, oy - size / 2, size, size);
    ctx.fillStyle = '#888';
    ctx.fillText(p.label, p.x0 + 10, 16);
    ctx.fillText(`${fixed(cx - span / 2, 0)}…${fixed(cx + span / 2, 0)} mm`, ox - size / 2, oy + size / 2 + 14);
    ctx.save();
    ctx.translate(ox - size / 2 - 4, oy + size / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.fillText(`${p.axis} ${fixed(cv - span / 2, 0)}…${fixed(cv + span / 2, 0)}`, 0, 0);
    ctx.restore();
    for (const m of markers) {
      const x = ox + (m.position_nir_mm.x - cx) * scale;
      const y = oy + (m.position_nir_mm[p.axis] - cv) * scale;
      ctx.fillStyle = STATE_COLOURS[m.state] || '#fff';
      ctx.beginPath();
      ctx.arc(x, y, 4, 0, 2 * Math.PI);
      ctx.fill();
      ctx.fillText(String(m.id), x + 6, y - 4);
    }
  }
}

// ---- tables ----------------------------------------------------------------

// Rows are kept per marker id and updated in place, so that a Remove button
// stays the same element while the operator clicks it.
function markerRow(m) {
  const tbody = $('markers').tBodies[0];
  let tr = tbody.querySelector(`tr[data-marker-id="${m.id}"]`);
  if (!tr) {
    tr = document.createElement('tr');
    tr.dataset.markerId = String(m.id);
    for (let i = 0; i < 10; ++i) cell(tr, '');
    const b = document.createElement('button');
    b.type = 'button';
    b.textContent = 'Remove';
    b.addEventListener('click', () => sendCommand({ kind: 'remove', marker_id: m.id }));
    const actions = cell(tr, '');
    actions.appendChild(b);
    // A candidate (identity not known, or track.reacquire: confirm) is confirmed by the operator.
    const c = document.createElement('button');
    c.type = 'button';
    c.textContent = 'Confirm';
    c.className = 'confirm';
    c.title = 'this candidate is marker ' + m.id;
    c.addEventListener('click', () => sendCommand({ kind: 'confirm', marker_id: m.id }));
    actions.appendChild(c);
  }
  const p = hasPosition(m) ? m.position_nir_mm : {};
  const values = [String(m.id), shortEnum(m.state, 'MARKER_'), fixed(m.u_px, 1), fixed(m.v_px, 1), fixed(p.x, 2),
                  fixed(p.y, 2), fixed(p.z, 2), shortEnum(m.depth_source, 'DEPTH_'),
                  hasPosition(m) ? fixed(m.depth_age_ns / 1e6, 0) : '–', fixed(m.peak_intensity, 0)];
  values.forEach((v, i) => { if (tr.cells[i].textContent !== v) tr.cells[i].textContent = v; });
  tr.cells[1].className = 'text state-' + m.state;
  tr.cells[7].className = 'text';
  tr.dataset.state = m.state;
  const confirm = tr.querySelector('button.confirm');
  if (confirm) confirm.hidden = m.state !== 'MARKER_CANDIDATE';
  return tr;
}

function renderMarkers() {
  const a = view.state.markers;
  const markers = a ? a.markers : [];
  const rows = markers.map(markerRow);
  replaceRows($('markers').tBodies[0], rows, a ? 'no markers: click on one in the image, or Auto-detect'
                                               : 'no tracker output (tracking/markers) yet', 11);
  $('markers-info').textContent = a
    ? `${markers.length} · ${a.depth_available ? '3D available' : '2D only (no calibration or depth yet)'} · ` +
      `latency ${fixed(a.processing_latency_ns / 1e6, 1)} ms · ${fixed(a.age_s, 1)} s ago`
    : '';
  const t = view.state.tools;
  const toolRows = (t ? t.tools : []).map((x) => {
    const tr = document.createElement('tr');
    cell(tr, x.tool, 'text');
    cell(tr, x.valid ? 'yes' : 'no', x.valid ? 'good' : 'bad');
    const tr3 = x.pose && x.pose.translation_mm ? x.pose.translation_mm : {};
    cell(tr, fixed(tr3.x, 2));
    cell(tr, fixed(tr3.y, 2));
    cell(tr, fixed(tr3.z, 2));
    cell(tr, fixed(x.fit_rms_mm, 2));
    cell(tr, `${x.markers_used}/${x.markers_expected}`);
    return tr;
  });
  replaceRows($('tools').tBodies[0], toolRows, 'no tools', 7);
}

function rates(streams) {
  return (streams || []).map((s) => `${s.topic.replace(/^nirtrack\//, '')} ${fixed(s.rate_hz, 1)}`).join(', ');
}

function renderServices() {
  const rows = view.state.services.map((s) => {
    const tr = document.createElement('tr');
    tr.dataset.instance = s.instance;
    tr.dataset.service = s.service;
    if (s.stale) tr.className = 'stale';
    cell(tr, s.instance, 'text');
    cell(tr, s.service, 'text');
    cell(tr, s.host, 'text');
    cell(tr, String(s.pid));
    const state = s.stale ? 'no status' : shortEnum(s.state, 'SERVICE_');
    cell(tr, state, 'text ' + (s.stale || s.state === 'SERVICE_ERROR' ? 'bad'
                               : s.state === 'SERVICE_RUNNING' ? 'good' : 'warn'));
    cell(tr, fixed(s.age_s, 1));
    cell(tr, `${fixed(s.latency_p50_ms, 1)} / ${fixed(s.latency_p99_ms, 1)}`);
    cell(tr, rates(s.inputs), 'text');
    cell(tr, rates(s.outputs), 'text');
    cell(tr, s.last_error || '', 'text');
    return tr;
  });
  replaceRows($('services').tBodies[0], rows, 'no service seen yet (system/status)', 10);
}

function renderCalibration() {
  const box = $('calibration');
  const entries = view.state.calibration;
  if (!entries.length) {
    box.replaceChildren();
    const p = document.createElement('p');
    p.className = 'dim';
    p.textContent = 'No calibration workflow has reported progress.';
    box.appendChild(p);
    return;
  }
  box.replaceChildren(...entries.map((c) => {
    const div = document.createElement('div');
    div.className = 'calibration-entry';
    div.dataset.camera = c.camera;
    const title = document.createElement('strong');
    title.textContent = `${c.workflow} · ${c.camera} · ${c.state}`;
    title.className = c.state === 'failed' ? 'bad' : c.state === 'done' ? 'good' : 'warn';
    div.appendChild(title);
    const bar = document.createElement('progress');
    bar.max = Math.max(1, c.views_wanted);
    bar.value = Math.min(c.views, bar.max);
    div.append(' ', bar, ` ${c.views}/${c.views_wanted} views`);
    const p = document.createElement('div');
    p.textContent = `coverage ${fixed(c.image_coverage * 100, 0)} % · tilt x ${fixed(c.tilt_x_range_rad * 57.2958, 0)}° ` +
      `y ${fixed(c.tilt_y_range_rad * 57.2958, 0)}° · depth range ${fixed(c.depth_range_mm, 1)} mm · ` +
      `reprojection ${fixed(c.reprojection_rms_px, 3)} px · frames ${c.frames_seen} ` +
      `(${c.frames_without_board} without board) · ${fixed(c.age_s, 0)} s ago`;
    div.appendChild(p);
    if (c.advice) {
      const a = document.createElement('div');
      a.textContent = 'Next: ' + c.advice;
      div.appendChild(a);
    }
    return div;
  }));
}

function renderCommands() {
  const items = [];
  const fromState = view.state ? view.state.commands : [];
  for (const c of fromState) {
    const what = c.kind === 'add' ? `add at (${fixed(c.u_px, 0)}, ${fixed(c.v_px, 0)})`
      : c.kind === 'remove' ? `remove marker ${c.marker_id}` : c.kind === 'confirm' ? `confirm marker ${c.marker_id}`
      : c.kind.replace('auto_detect', 'auto-detect');
    const cls = c.result === 'applied' ? 'good' : c.result === 'rejected' || c.result === 'no answer' ? 'bad' : 'dim';
    items.push({ t: c.sent_ns / 1e6, text: `${what}: ${c.result}${c.message ? ' — ' + c.message : ''}`, cls,
                 id: c.command_id, result: c.result });
  }
  for (const e of view.localLog) items.push({ t: e.time.getTime(), text: e.text, cls: e.cls });
  items.sort((a, b) => b.t - a.t);
  $('command-log').replaceChildren(...items.slice(0, 12).map((i) => {
    const li = document.createElement('li');
    li.textContent = `${new Date(i.t).toLocaleTimeString()} ${i.text}`;
    li.className = i.cls;
    if (i.id !== undefined) { li.dataset.commandId = String(i.id); li.dataset.result = i.result; }
    return li;
  }));
}

function render() {
  const s = view.state;
  $('console-host').textContent = `${s.console.host} · nirtrack ${s.console.version}`;
  renderMarkers();
  renderServices();
  renderCalibration();
  renderCamera();
  renderCommands();
  drawImage();
  drawPlot();
}

// ---- polling ---------------------------------------------------------------

function setConnection(ok, text) {
  const c = $('connection');
  c.textContent = text;
  c.className = ok ? 'good' : 'bad';
}

async function pollState() {
  try {
    const r = await fetch('/api/state', { cache: 'no-store', headers: readHeaders() });
    if (r.status === 401) {  // a console bound beyond loopback: reading needs the token too
      setConnection(false, 'the console needs its token to show anything (enter it above)');
      setTimeout(pollState, STATE_PERIOD_MS);
      return;
    }
    if (!r.ok) throw new Error(`HTTP ${r.status}`);
    view.state = await r.json();
    if (view.state.image) {
      view.fullWidth = view.state.image.width_px;
      view.fullHeight = view.state.image.height_px;
    }
    setConnection(true, 'connected');
    render();
  } catch (e) {
    setConnection(false, `console unreachable (${e.message})`);
  }
  setTimeout(pollState, STATE_PERIOD_MS);
}

async function pollImage() {
  try {
    const r = await fetch('/api/image.jpg', { cache: 'no-store', headers: readHeaders() });
    if (r.ok) {
      const seq = r.headers.get('X-Frame-Seq');
      const stamp = r.headers.get('X-Frame-Stamp-Ns');
      if (seq !== String(view.frameSeq) || stamp !== view.frameStamp) {
        const bitmap = await createImageBitmap(await r.blob());
        if (view.bitmap) view.bitmap.close();
        view.bitmap = bitmap;
        view.frameSeq = Number(seq);
        view.frameStamp = stamp;
        view.fullWidth = Number(r.headers.get('X-Frame-Width')) || view.fullWidth;
        view.fullHeight = Number(r.headers.get('X-Frame-Height')) || view.fullHeight;
        view.framesShown += 1;
        const canvas = $('image');
        canvas.dataset.frameSeq = String(seq);
        canvas.dataset.framesShown = String(view.framesShown);
        canvas.dataset.fullWidth = String(view.fullWidth);
        canvas.dataset.fullHeight = String(view.fullHeight);
        $('frame-info').textContent = `frame ${seq} · ${view.fullWidth}×${view.fullHeight} · ` +
          new Date(Number(stamp) / 1e6).toLocaleTimeString();
        drawImage();
      }
    } else {
      const reply = await r.json().catch(() => ({}));
      $('frame-info').textContent = reply.error || `HTTP ${r.status}`;
    }
  } catch (e) {
    $('frame-info').textContent = `image unavailable (${e.message})`;
  }
  setTimeout(pollImage, IMAGE_PERIOD_MS);
}

function start() {
  takeTokenFromUrl();
  $('token-form').addEventListener('submit', (ev) => {
    ev.preventDefault();
    setToken($('token').value.trim());
    $('token').value = '';
  });
  $('image').addEventListener('click', onImageClick);
  $('camera-form').addEventListener('submit', onCameraSubmit);
  $('auto-exposure').addEventListener('change', () => { cameraForm.autoTouched = true; });
  $('auto-detect').addEventListener('click', () => sendCommand({ kind: 'auto_detect' }));
  $('reset').addEventListener('click', () => {
    if (confirm('Drop every tracked marker?')) sendCommand({ kind: 'reset' });
  });
  drawImage();
  drawPlot();
  pollState();
  pollImage();
}

start();
