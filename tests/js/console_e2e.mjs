// End-to-end test of nirtrack-console (tests/integration/console_e2e.sh runs
// it against the bench, the tracker started with no markers, and the console):
//   1. the HTTP API refuses what it must (no or wrong token, bad JSON and
//      fields, wrong host or origin, oversized, malformed and slow requests)
//      with the right 4xx, and keeps serving;
//   2. in headless Chromium (Debian's, driven by playwright-core): the page
//      loads, the live image updates, a click on dark background is rejected
//      by the tracker, a click on a bench marker (found in the displayed image
//      itself) adds it and the tracker then tracks it in 3D; Remove,
//      Auto-detect and Reset work from the page, and so does the exposure
//      (camera/control); the page raises no errors.
//
//   node console_e2e.mjs URL TOKEN      (URL: http://127.0.0.1:PORT/)
import net from 'node:net';
import { chromium } from 'playwright-core';

const [base, token, mode] = process.argv.slice(2);
if (!base || !token) {
  console.error('usage: node console_e2e.mjs URL TOKEN [--calibration]');
  process.exit(2);
}
const url = new URL(base);
const fail = (message) => { console.error('FAIL: ' + message); process.exit(1); };
const check = (cond, message) => { if (!cond) fail(message); };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const launch = () => chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'],
});

// --calibration: while nirtrack-calibrate collects board views, the page shows its progress.
if (mode === '--calibration') {
  const browser = await launch();
  try {
    const page = await browser.newPage({ viewport: { width: 1600, height: 1100 } });
    await page.goto(new URL('/', url).href);
    await page.waitForFunction(() => {
      const e = document.querySelector('.calibration-entry[data-camera="nir"]');
      const bar = e && e.querySelector('progress');
      return e && e.textContent.includes('intrinsics') && bar && bar.value >= 2;
    }, null, { timeout: 30000 });
    const text = await page.textContent('.calibration-entry[data-camera="nir"]');
    check(/views/.test(text) && /Next: /.test(text), `calibration entry: ${text}`);
    console.log(`calibration progress on the page: ${text.replace(/\s+/g, ' ').trim()}`);
  } finally {
    await browser.close();
  }
  console.log('PASS');
  process.exit(0);
}

// ---- 1. the API --------------------------------------------------------------

async function command(body, headers = {}) {
  const r = await fetch(new URL('/api/command', url), {
    method: 'POST',
    headers: { 'Content-Type': 'application/json', ...headers },
    body: typeof body === 'string' ? body : JSON.stringify(body),
  });
  const text = await r.text();
  let json = null;
  try { json = JSON.parse(text); } catch { /* checked by the caller */ }
  return { status: r.status, json, text, headers: r.headers };
}

// A raw request on a socket, for what fetch will not send (a foreign Host,
// garbage, a request cut short). Resolves with the response text ('' if none).
function raw(bytes, { waitMs = 3000 } = {}) {
  return new Promise((resolve, reject) => {
    const s = net.connect(Number(url.port), url.hostname);
    let got = '';
    s.on('data', (d) => { got += d.toString('latin1'); });
    s.on('end', () => resolve(got));
    s.on('error', (e) => (got ? resolve(got) : reject(e)));
    s.setTimeout(waitMs, () => { s.destroy(); resolve(got); });
    s.write(Buffer.from(bytes, 'latin1'));
  });
}
const statusOf = (response) => Number((/^HTTP\/1\.1 (\d{3})/.exec(response) || [])[1] || 0);

const auth = { Authorization: 'Bearer ' + token };
{
  // The state, once the first frame is in (an add is checked against its size).
  let s = null;
  for (let i = 0; i < 100 && !(s && s.image); ++i) {
    const r = await fetch(new URL('/api/state', url));
    check(r.status === 200, `GET /api/state: ${r.status}`);
    check(r.headers.get('content-security-policy'), 'no Content-Security-Policy header');
    s = await r.json();
    if (!s.image) await sleep(100);
  }
  check(Array.isArray(s.services) && s.console && s.console.version, 'state lacks console/services');
  check(s.image && s.image.width_px === 2048, 'no NIR frame in the state within 10 s');
}
const cases = [
  ['no token', { kind: 'reset' }, {}, 401],
  ['wrong token', { kind: 'reset' }, { Authorization: 'Bearer nope' }, 401],
  ['a token of the right length but wrong', { kind: 'reset' }, { Authorization: 'Bearer ' + 'f'.repeat(token.length) }, 401],
  ['not JSON', '{"kind": "add", ', auth, 400],
  ['a JSON array', '[1, 2]', auth, 400],
  ['no kind', { u_px: 3 }, auth, 400],
  ['an unknown kind', { kind: 'explode' }, auth, 400],
  ['add without v_px', { kind: 'add', u_px: 10 }, auth, 400],
  ['add with a string pixel', { kind: 'add', u_px: '10', v_px: 10 }, auth, 400],
  ['add outside the image', { kind: 'add', u_px: 99999, v_px: 10 }, auth, 422],
  ['add at a negative pixel', { kind: 'add', u_px: -1, v_px: 10 }, auth, 422],
  ['an unknown field', { kind: 'reset', force: true }, auth, 400],
  ['remove with a negative id', { kind: 'remove', marker_id: -3 }, auth, 400],
  ['remove with a fractional id', { kind: 'remove', marker_id: 1.5 }, auth, 400],
  ['a body over 64 KiB', JSON.stringify({ kind: 'reset', pad: 'x'.repeat(70000) }), auth, 413],
];
for (const [what, body, headers, want] of cases) {
  const r = await command(body, headers);
  check(r.status === want, `${what}: HTTP ${r.status}, want ${want} (${r.text.slice(0, 200)})`);
  check(r.json && typeof r.json.error === 'string' && r.json.error.length > 0, `${what}: no JSON error message`);
  if (want === 401) check(r.headers.get('www-authenticate'), 'a 401 without WWW-Authenticate');
  if (want === 401 && headers.Authorization) {
    check(/error="invalid_token"/.test(r.headers.get('www-authenticate')), `${what}: no invalid_token in the challenge`);
  }
}
{
  const r = await fetch(new URL('/api/command', url), { method: 'POST', headers: { ...auth, 'Content-Type': 'text/plain' },
                                                        body: '{"kind":"reset"}' });
  check(r.status === 415, `text/plain command: ${r.status}`);
  const g = await fetch(new URL('/nope', url));
  check(g.status === 404, `GET /nope: ${g.status}`);
  const p = await fetch(new URL('/api/state', url), { method: 'PUT', body: '{}' });
  check(p.status === 405 && p.headers.get('allow'), `PUT /api/state: ${p.status}`);
  const c = await fetch(new URL('/api/command', url));
  check(c.status === 405, `GET /api/command: ${c.status}`);
}
const host = `${url.hostname}:${url.port}`;
const rawCases = [
  ['a foreign Host (DNS rebinding)', `GET /api/state HTTP/1.1\r\nHost: evil.example:${url.port}\r\n\r\n`, 421],
  ['a cross-origin command with the token',
   `POST /api/command HTTP/1.1\r\nHost: ${host}\r\nOrigin: http://evil.example\r\nAuthorization: Bearer ${token}\r\n` +
   `Content-Type: application/json\r\nContent-Length: 16\r\n\r\n{"kind":"reset"}`, 403],
  // What cpp-httplib refuses itself is answered with its status as the console's JSON error.
  ['garbage', '\x00\x01\x02 GARBAGE \xff\r\n\r\n', 400],
  ['a request line without a version', 'GET /\r\n\r\n', 400],
  ['HTTP/2.0', 'GET / HTTP/2.0\r\nHost: x\r\n\r\n', 400],
  // A chunked body is read (the library decodes it), so the command is judged: no token, 401.
  ['chunked', `POST /api/command HTTP/1.1\r\nHost: ${host}\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n`, 401],
  ['a bad Content-Length', `POST /api/command HTTP/1.1\r\nHost: ${host}\r\nContent-Length: -5\r\n\r\n`, 413],
  ['headers over 8 KiB', `GET / HTTP/1.1\r\nHost: ${host}\r\nX-Big: ${'a'.repeat(20000)}\r\n\r\n`, 400],
  ['a bad percent-escape', `GET /%zz HTTP/1.1\r\nHost: ${host}\r\n\r\n`, 400],
  // The console under test runs with console.request_timeout_ms=1000.
  ['a request that never finishes', `GET /api/state HTTP/1.1\r\nHost: ${host}\r\n`, 400],
];
for (const [what, bytes, want] of rawCases) {
  const response = await raw(bytes);
  check(statusOf(response) === want, `${what}: got '${response.split('\r\n')[0]}', want ${want}`);
}
// A client that connects and vanishes, and a burst of connections, leave it serving.
await new Promise((resolve) => { const s = net.connect(Number(url.port), url.hostname, () => { s.destroy(); resolve(); }); });
await Promise.all(Array.from({ length: 24 }, () => fetch(new URL('/api/state', url)).then((r) => r.status).catch(() => 0)));
{
  const r = await fetch(new URL('/api/state', url));
  check(r.status === 200, `after the bad requests: GET /api/state ${r.status}`);
}
console.log(`API: ${cases.length + rawCases.length + 4} refusals answered as specified; still serving`);

// ---- 2. the page in Chromium ---------------------------------------------------

const browser = await launch();
const errors = [];
try {
  const page = await browser.newPage({ viewport: { width: 1600, height: 1100 } });
  page.on('pageerror', (e) => errors.push('page error: ' + e.message));
  page.on('console', (m) => { if (m.type() === 'error') errors.push('console error: ' + m.text()); });
  page.on('dialog', (d) => d.accept());  // Reset asks for confirmation
  await page.goto(new URL('/#token=' + token, url).href);
  check(!page.url().includes(token), 'the token stayed in the address bar');
  await page.waitForFunction(() => document.getElementById('token-state').textContent === 'commands enabled');
  // The service table lists the tracker, running.
  await page.waitForSelector('#services tr[data-service="nirtrack-track"] td.good', { timeout: 15000 });
  // The live image updates.
  await page.waitForFunction(() => Number(document.getElementById('image').dataset.framesShown) >= 1, null, { timeout: 15000 });
  const first = await page.evaluate(() => ({ ...document.getElementById('image').dataset }));
  const t0 = Date.now();
  await page.waitForFunction((n) => Number(document.getElementById('image').dataset.framesShown) >= n + 10,
                             Number(first.framesShown), { timeout: 15000 });
  const later = await page.evaluate(() => ({ ...document.getElementById('image').dataset }));
  check(later.frameSeq !== first.frameSeq, 'the frame number did not change');
  const fps = 10 / ((Date.now() - t0) / 1000);
  console.log(`live image: ${later.fullWidth}x${later.fullHeight} shown at ${fps.toFixed(1)} frames/s (frame ${first.frameSeq} -> ${later.frameSeq})`);
  check((await page.$$('#markers tr[data-marker-id]')).length === 0, 'markers before any command (tracker not in --init command?)');

  // Where the markers are, from the displayed image itself (no overlays yet):
  // the bright blobs' centroids (gray >= 100, as the tracker's blob test), and
  // a dark spot far from all of them.
  const findBlobs = () => page.evaluate(() => {
    const c = document.getElementById('image');
    const { width, height } = c;
    const d = c.getContext('2d').getImageData(0, 0, width, height).data;
    const g = new Uint8Array(width * height);
    let max = 0;
    for (let i = 0; i < g.length; ++i) { g[i] = d[4 * i]; if (g[i] > max) max = g[i]; }
    const threshold = 100;
    const label = new Int32Array(width * height).fill(-1);
    const blobs = [];
    for (let start = 0; start < g.length; ++start) {
      if (g[start] < threshold || label[start] >= 0) continue;
      const stack = [start];
      label[start] = blobs.length;
      let n = 0, sx = 0, sy = 0;
      while (stack.length) {
        const p = stack.pop();
        const x = p % width, y = (p - x) / width;
        n += 1; sx += x; sy += y;
        for (const q of [p - 1, p + 1, p - width, p + width]) {
          if (q < 0 || q >= g.length || label[q] >= 0 || g[q] < threshold) continue;
          if (Math.abs((q % width) - x) > 1) continue;
          label[q] = blobs.length;
          stack.push(q);
        }
      }
      blobs.push({ n, x: sx / n + 0.5, y: sy / n + 0.5 });  // pixel centres
    }
    blobs.sort((a, b) => b.n - a.n);
    let dark = null;
    for (let y = 40; y < height - 40 && !dark; y += 23) {
      for (let x = 40; x < width - 40; x += 23) {
        if (g[y * width + x] < 40 && blobs.every((b) => Math.hypot(b.x - x, b.y - y) > 120)) { dark = { x, y }; break; }
      }
    }
    return { width, height, max, blobs: blobs.filter((b) => b.n >= 4).slice(0, 8), dark };
  });
  let found = await findBlobs();
  check(found.blobs.length >= 1, `no bright blob in the displayed image (max ${found.max})`);
  console.log(`displayed image ${found.width}x${found.height}: ${found.blobs.length} bright blob(s), largest ${found.blobs[0].n} px`);
  const box = await page.locator('#image').boundingBox();
  const toScreen = (p) => ({ x: box.x + p.x * box.width / found.width, y: box.y + p.y * box.height / found.height });
  const toFull = (p) => ({ u: p.x * Number(later.fullWidth) / found.width, v: p.y * Number(later.fullHeight) / found.height });

  // A click on dark background: the tracker rejects it, and the page says so.
  check(found.dark, 'no dark background spot found');
  let s = toScreen(found.dark);
  await page.mouse.click(s.x, s.y);
  await page.waitForSelector('#command-log li[data-result="rejected"]', { timeout: 10000 });
  const rejected = await page.textContent('#command-log li[data-result="rejected"]');
  check(/no untracked blob/.test(rejected), `rejection text: ${rejected}`);
  check((await page.$$('#markers tr[data-marker-id]')).length === 0, 'a marker was added on background');
  console.log(`click on background: ${rejected.trim()}`);

  // A click on the largest blob (found again: the bench moves at 1 mm/s): the
  // tracker adds it and tracks it.
  found = await findBlobs();
  const target = found.blobs[0];
  s = toScreen(target);
  const want = toFull(target);
  const clickedAt = Date.now();
  await page.mouse.click(s.x, s.y);
  // Compare with the first position the page shows (the marker moves on).
  await page.waitForSelector('#markers tr[data-marker-id][data-state="MARKER_TRACKING"]', { timeout: 10000, polling: 20 });
  const shownAfter = Date.now() - clickedAt;
  const rows = await page.$$eval('#markers tr[data-marker-id]', (trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
  check(rows.length === 1, `want 1 marker after the click, got ${rows.length}`);
  const [u, v] = [Number(rows[0][2]), Number(rows[0][3])];
  const off = Math.hypot(u - want.u, v - want.v);
  // The marker moves on between the displayed frame and the tracker's answer
  // (the page shows ~2 frames/s, later under load), so what the click must
  // give is that marker, not another: nearer the clicked blob than half the
  // way to its nearest neighbour in the same displayed frame.
  const neighbour = Math.min(...found.blobs.filter((b) => b !== target)
    .map((b) => { const f = toFull(b); return Math.hypot(f.u - want.u, f.v - want.v); }));
  const bound = Math.min(40, neighbour / 2);  // 40 px: the tracker's own search radius for a click
  check(off < bound, `tracked marker at (${u}, ${v}), clicked at (${want.u.toFixed(1)}, ${want.v.toFixed(1)}): ${off.toFixed(1)} px off (bound ${bound.toFixed(1)} px, half the way to the nearest other blob)`);
  console.log(`click on a marker at (${want.u.toFixed(1)}, ${want.v.toFixed(1)}) px: tracker tracks marker ${rows[0][0]} at (${u}, ${v}), ${off.toFixed(1)} px from the click (nearest other blob ${neighbour.toFixed(0)} px), shown ${shownAfter} ms after it`);
  await page.waitForSelector('#command-log li[data-result="applied"]', { timeout: 10000 });
  // It keeps tracking, in 3D (calibration and depth are up), and the 3D plot shows it.
  await sleep(2000);
  await page.waitForFunction(() => {
    const tr = document.querySelector('#markers tr[data-marker-id]');
    return tr && tr.dataset.state === 'MARKER_TRACKING' && isFinite(Number(tr.cells[6].textContent));
  }, null, { timeout: 10000 });
  await page.waitForFunction(() => Number(document.getElementById('plot3d').dataset.points) === 1, null, { timeout: 5000 });
  const row = await page.$eval('#markers tr[data-marker-id]', (tr) => [...tr.cells].map((c) => c.textContent));
  console.log(`after 2 s: marker ${row[0]} ${row[1]}, 3D (${row[4]}, ${row[5]}, ${row[6]}) mm, depth ${row[7]}`);

  // Remove, Auto-detect, Reset.
  await page.click('#markers tr[data-marker-id] button');
  await page.waitForFunction(() => document.querySelectorAll('#markers tr[data-marker-id]').length === 0, null, { timeout: 10000 });
  await page.click('#auto-detect');
  await page.waitForFunction(() => document.querySelectorAll('#markers tr[data-marker-id]').length >= 4, null, { timeout: 10000 });
  const auto = (await page.$$('#markers tr[data-marker-id]')).length;
  await page.click('#reset');
  await page.waitForFunction(() => document.querySelectorAll('#markers tr[data-marker-id]').length === 0, null, { timeout: 10000 });
  const log = await page.$$eval('#command-log li', (lis) => lis.map((li) => li.dataset.result || li.className));
  console.log(`remove, auto-detect (${auto} markers), reset: done; command log ${JSON.stringify(log)}`);
  // Exposure from the page: a CameraControl goes out on camera/control
  // (the test's `nirtrack echo` checks what arrives).
  await page.fill('#exposure', '20000');
  await page.click('#camera-form button[type="submit"]');
  await page.waitForFunction(() => [...document.querySelectorAll('#command-log li')]
    .some((li) => li.textContent.includes('exposure 20000 us')), null, { timeout: 5000 });
  console.log('exposure 20000 us sent from the page');
  check(errors.length === 0, 'the page reported errors:\n' + errors.join('\n'));
} finally {
  await browser.close();
}
console.log('PASS');
