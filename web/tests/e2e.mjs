// End-to-end test of the painting interface in headless Chromium (Debian's /usr/bin/chromium,
// software GL through SwiftShader, driven by playwright-core), against a real `uvbrush serve`.
// Each check group leaves a screenshot named after it in --out, and the figures in e2e.json:
//   disabled_controls  controls that cannot work are disabled and say why
//   result_slots       initial / descent / spring / preview kept apart, every slot a metrics column
//   split_view         two slots side by side in the model and UV views
//   rf_spring          the spring solver holds R_f (R_f max UV change 0)
//   seams              the cut drawn on the model and on the UV chart boundary (both mates)
//   legends            colour bars with numbers for stretch and texel density, region swatches
//   uv_zoom_hover      UV zoom toward the cursor, pan, edges only when far enough apart, hover linked both ways
//   camera             orbit in a brush tool (right-drag, Alt+left) without painting, pan, zoom, F frames, Home resets
//   state_reset        fandisk painted, then armadillo: nothing selected, the assisted map uses only its own strokes
//   mirror_shortcuts   X-mirror painting on a sphere; B / N / E / O / [ / ] shortcuts
//   file_uvs           the mesh's own UVs as the initial map, and the message for UVs that cannot be one
//   speed              paint / orbit frame time p95 and live-preview latency on armadillo and a 100k-face torus
//   layout             1280x800 and 1920x1080: text scales, nothing below the fold while a job runs
//
//   node web/tests/e2e.mjs --uvbrush build/cli/uvbrush --meshes ../shared/meshes --out build/web-e2e
// Exit 0 = pass, 77 = skipped (no shared meshes / no Chromium outside CI), other = fail.
import { spawn, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';

const arg = (name, def) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : def;
};
const uvbrush = path.resolve(arg('uvbrush', 'build/cli/uvbrush'));
const meshes = path.resolve(arg('meshes', '../shared/meshes'));
const out = path.resolve(arg('out', 'build/web-e2e'));
const browserPath = arg('chromium', '/usr/bin/chromium');
const CI = process.env.CI === 'true';
fs.mkdirSync(out, { recursive: true });

function skip(why) {
  if (CI) {
    console.error(`e2e: FAIL under CI=true: ${why}`);
    process.exit(1);
  }
  console.error(`\n*** e2e: SKIPPED: ${why} ***\n`);
  process.exit(77);
}
for (const m of ['fandisk.obj', 'armadillo.obj'])
  if (!fs.existsSync(path.join(meshes, m))) skip(`shared mesh ${m} not found in ${meshes}`);
if (!fs.existsSync(browserPath)) skip(`${browserPath} not found (apt-get install chromium chromium-driver)`);

const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
  return ok;
};
const median = (a) => {
  const s = [...a].sort((x, y) => x - y);
  return s.length ? s[Math.floor(s.length / 2)] : NaN;
};
const pct = (a, p) => {
  const s = [...a].sort((x, y) => x - y);
  return s.length ? s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))] : NaN;
};
const r2 = (x) => Math.round(x * 100) / 100;

// ---- the server -------------------------------------------------------------------------------
const server = spawn(uvbrush, ['serve', '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
server.stderr.on('data', (d) => process.stderr.write(`[serve] ${d}`));
const url = await new Promise((resolve, reject) => {
  let buf = '';
  server.stdout.on('data', (d) => {
    buf += d;
    const m = buf.match(/serving on (http:\/\/\S+)/);
    if (m) resolve(m[1]);
  });
  server.on('exit', (c) => reject(new Error(`uvbrush serve exited with ${c}`)));
  setTimeout(() => reject(new Error('uvbrush serve did not start in 20 s')), 20000);
});
console.log(`e2e: server at ${url}`);

const browser = await chromium.launch({
  executablePath: browserPath,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
         '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const summary = { url, viewport: '1280x800' };
let exitCode = 0;
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, acceptDownloads: true });
  const page = await context.newPage();
  page.on('console', (m) => m.type() === 'error' && console.error(`[page] ${m.text()}`));
  page.on('pageerror', (e) => failures.push(`page error: ${e.message}`));
  await page.goto(url);
  await page.waitForFunction(() => window.uvbrush?.ready, null, { timeout: 20000 });
  check(true, 'page loaded and made a session');

  const shot = (name, locator = null) => (locator ? page.locator(locator) : page).screenshot({ path: path.join(out, `${name}.png`) });
  const view = () => page.evaluate(() => window.uvbrush.view());
  const apiState = () => page.evaluate(async () => (await fetch(`/api/state?session=${sessionStorage.getItem('uvbrush.session')}`)).json());
  const cell = (key) => page.locator(`#metrics td[data-key="${key}"]`).innerText();
  const number = async (key) => parseFloat(await cell(key));
  const disabledWhy = (id) => page.evaluate((i) => { const e = document.getElementById(i); return e.disabled ? e.title : ''; }, id);
  const counts = async () => {
    const t = await page.locator('#counts').innerText();
    const m = t.match(/(\d+)\D+(\d+)/);
    return { a: parseInt(m[1]), f: parseInt(m[2]) };
  };
  const loadMesh = async (file, name) => {
    const before = await page.evaluate(() => window.uvbrush.meshLoads);
    await page.setInputFiles('#file', file);
    await page.waitForFunction((n) => window.uvbrush.meshLoads > n, before, { timeout: 60000 });
    check((await page.locator('#mesh-info').innerText()).includes(name), `${name} loaded`);
  };
  const waitIdle = () => page.waitForFunction(() => document.getElementById('job').hidden && !document.getElementById('run-param').disabled, null, { timeout: 180000 });
  const runParam = async () => {
    await page.click('#run-param');
    await page.waitForFunction(() => document.querySelector('#metrics td[data-key="initial.L2"]') && document.getElementById('job').hidden, null, { timeout: 180000 });
    await waitIdle();
  };
  const stroke = async (a, b, steps = 12, button = 'left') => {
    await page.mouse.move(a.x, a.y);
    await page.mouse.down({ button });
    await page.mouse.move(b.x, b.y, { steps });
    await page.mouse.up({ button });
  };
  const previewAfter = async (fn) => {
    const n = await page.evaluate(() => window.uvbrush.previews);
    await fn();
    await page.waitForFunction((k) => window.uvbrush.previews > k, n, { timeout: 30000 });
  };
  const modelBox = async () => page.locator('#model').boundingBox();
  // The speed figures of one mesh: painting segments, orbit frames, live previews (ms).
  const speed = async (paint, orbit, preview) => ({
    faces: (await view()).faces,
    paint_segment_ms: { n: paint.length, median: r2(median(paint)), p95: r2(pct(paint, 95)) },
    orbit_frame_ms: { n: orbit.length, median: r2(median(orbit)), p95: r2(pct(orbit, 95)) },
    preview_ms: { n: preview.length, median: r2(median(preview)), max: r2(Math.max(...preview)) },
    preview_parts: await page.evaluate(() => window.uvbrush.previewParts),
  });

  // ---- disabled controls: no mesh yet ----
  let why = await disabledWhy('run-param');
  check(why.includes('load or generate'), `no mesh: "Run initial map" disabled: "${why}"`);
  check((await disabledWhy('export-obj')) !== '', 'no mesh: exports disabled');

  // ---- fandisk: initial map ----
  await loadMesh(path.join(meshes, 'fandisk.obj'), 'fandisk');
  check((await page.locator('#mesh-info').innerText()).includes('12946 F'), 'fandisk: 12946 faces');
  why = await disabledWhy('run-assist');
  check(why.includes('initial map'), `before a map: "Run assisted map" disabled: "${why}"`);
  why = await disabledWhy('run-adopt');
  check(why.includes('no UVs'), `a mesh without UVs: "Start from the file's UVs" disabled: "${why}"`);
  await runParam();
  const l2Initial = await number('initial.L2');
  check(l2Initial > 1 && l2Initial < 1.5, `initial map L2 ${l2Initial} in (1, 1.5)`);
  check((await number('initial.flipped')) === 0, 'initial map has 0 flipped faces');
  why = await disabledWhy('run-assist');
  check(why.includes('paint'), `nothing painted: "Run assisted map" disabled: "${why}"`);
  why = await disabledWhy('export-remesh');
  check(why.includes('remesh'), `no remesh yet: "Remesh OBJ" disabled: "${why}"`);
  await shot('disabled_controls');

  // ---- seams ----
  let v = await view();
  check(v.seamsModel > 0 && v.seamsUv === 2 * v.seamsModel, `seams: ${v.seamsModel} cut edges on the model, ${v.seamsUv} UV segments (both mates)`);
  summary.seams = { model_edges: v.seamsModel, uv_segments: v.seamsUv };
  await page.selectOption('#surface', 'regions');
  await shot('seams', '.views');

  // ---- result slots: preview, descent, spring kept apart ----
  const sharpPts = await page.evaluate(async () => {
    const res = await fetch(`/api/sharp?session=${sessionStorage.getItem('uvbrush.session')}`, { method: 'POST', body: '{"angle":30}', headers: { 'Content-Type': 'application/json' } });
    const faces = window.uvbrush.displayFacesOfInput((await res.json()).adjust);
    const pts = [];
    for (const f of faces) {
      const p = window.uvbrush.screenOfFace(f);
      if (p) pts.push(p);
    }
    return pts;
  });
  check(sharpPts.length > 20, `${sharpPts.length} crease faces visible on screen`);
  const a0 = sharpPts[Math.floor(sharpPts.length / 2)];
  let b0 = sharpPts.find((p) => { const d = Math.hypot(p.x - a0.x, p.y - a0.y); return d > 60 && d < 160; }) ?? sharpPts[sharpPts.length - 1];
  await page.keyboard.press('b');
  check((await page.evaluate(() => document.querySelector('input[name=tool]:checked').value)) === 'adjust', 'B selects the R_a brush');
  await page.fill('#radius', '2');
  await previewAfter(() => stroke(a0, b0, 16));
  let c = await counts();
  check(c.a > 0, `stroke painted ${c.a} R_a faces`);
  const previewDensity = await number('preview.density');
  check(previewDensity > 1, `live preview slot: R_a density ${previewDensity} > 1`);
  for (let i = 0; i < 5; ++i) {
    const p = sharpPts[(i * 7 + 3) % sharpPts.length];
    await previewAfter(() => stroke(p, { x: p.x + 12, y: p.y + 6 }, 4));
  }
  summary.fandisk_preview_ms = { n: (await page.evaluate(() => window.uvbrush.previewMs)).length, median: r2(median(await page.evaluate(() => window.uvbrush.previewMs))) };
  await page.selectOption('#solver', 'descent');
  await page.fill('#sweeps', '10');
  await page.click('#run-assist');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="descent.solver"]')?.textContent === 'descent', null, { timeout: 180000 });
  await waitIdle();
  const descentL2 = await cell('descent.L2');
  check((await number('descent.flipped')) === 0 && (await number('descent.density')) > 1, `descent slot: density ${await cell('descent.density')} > 1, 0 flipped`);
  check((await view()).show === 'descent', 'after the descent the views show the descent slot');
  // One more stroke: the preview column changes, the descent result stays and stays shown.
  const previewL2Before = await cell('preview.L2');
  const p2 = sharpPts[(sharpPts.length * 3) >> 2];
  await previewAfter(() => stroke(p2, { x: p2.x + 30, y: p2.y - 20 }, 8));
  check((await cell('descent.L2')) === descentL2, `a stroke after the descent leaves the descent column (L2 ${descentL2})`);
  check((await cell('preview.L2')) !== previewL2Before, `the preview column updates (L2 ${previewL2Before} -> ${await cell('preview.L2')})`);
  check((await view()).show === 'descent', 'the live preview does not replace the shown descent result');
  await page.selectOption('#solver', 'spring');
  await page.click('#run-assist');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="spring.solver"]')?.textContent === 'spring', null, { timeout: 60000 });
  await waitIdle();
  const heads = await page.locator('#metrics thead th').allInnerTexts();
  check(['initial', 'descent', 'spring', 'preview'].every((s) => heads.some((h) => h.includes(s === 'initial' ? 'initial' : s === 'preview' ? 'preview' : s))), `metrics columns: ${heads.slice(1).join(' | ')}`);
  summary.slots = { heads: heads.slice(1), descent_L2: descentL2, spring_L2: await cell('spring.L2'), preview_L2: await cell('preview.L2') };
  await shot('result_slots');

  // ---- split view ----
  await page.selectOption('#show', 'descent');
  await page.selectOption('#compare', 'initial');
  v = await view();
  check(v.split && v.show === 'descent' && v.compare === 'initial', 'split view: descent | initial');
  const split = await page.evaluate(() => [...document.querySelectorAll('#model, #model-b, #uv, #uv-b')].map((e) => e.getBoundingClientRect().width));
  check(split.every((w) => w > 100), `split view: four canvases ${split.map(Math.round).join(', ')} px wide`);
  await page.selectOption('#surface', 'checker');
  await page.waitForTimeout(200);
  // The right half paints and hovers as the left one does (one painting).
  const bBox = await page.locator('#model-b').boundingBox();
  const before = (await counts()).a;
  await page.keyboard.press('b');
  await stroke({ x: bBox.x + bBox.width * 0.45, y: bBox.y + bBox.height * 0.45 }, { x: bBox.x + bBox.width * 0.55, y: bBox.y + bBox.height * 0.55 }, 6);
  check((await counts()).a > before, `painting on the split view's right half (${before} -> ${(await counts()).a} R_a faces)`);
  await page.mouse.move(bBox.x + bBox.width * 0.5, bBox.y + bBox.height * 0.5);
  await page.mouse.move(bBox.x + bBox.width * 0.5 + 1, bBox.y + bBox.height * 0.5);
  v = await view();
  check(v.hoverModel >= 0 && v.hoverUv === v.hoverModel, `hover on the right half lights face ${v.hoverModel} in the UV views`);
  await shot('split_view', '.views');
  await page.check('input[name=which][value=initial]');
  check((await view()).show === 'initial', 'the before/after toggle still works in split view');
  await page.selectOption('#compare', '');

  // ---- R_f with the spring solver ----
  await page.keyboard.press('n');
  const q = sharpPts[(sharpPts.length / 4) | 0];
  const q2 = sharpPts.find((p) => { const d = Math.hypot(p.x - q.x, p.y - q.y); return d > 15 && d < 40; }) ?? { x: q.x + 10, y: q.y };
  await previewAfter(() => stroke(q, q2, 6));
  c = await counts();
  check(c.f > 0, `R_f brush painted ${c.f} faces`);
  await page.click('#run-assist');
  await page.waitForFunction(() => document.getElementById('job').hidden && document.querySelector('#metrics td[data-key="spring.fixed_change"]')?.textContent !== 'no R_f', null, { timeout: 60000 });
  await waitIdle();
  const rfChange = await cell('spring.fixed_change');
  check(parseFloat(rfChange) === 0, `spring holds R_f: max UV change ${rfChange}`);
  check((await page.locator('#solver-note').innerText()).includes('R_f'), `the solver note says what happens to R_f: "${await page.locator('#solver-note').innerText()}"`);
  summary.rf_spring_max_uv_change = parseFloat(rfChange);
  await shot('rf_spring');

  // ---- legends ----
  await page.selectOption('#surface', 'stretch');
  await page.selectOption('#uv-color', 'density');
  const ml = await page.locator('#model-legend').innerText(), ul = await page.locator('#uv-legend').innerText();
  check(/stretch/.test(ml) && /≤0\.5/.test(ml) && /≥4/.test(ml) && /\b1\b/.test(ml), `stretch legend with numbers: "${ml.replace(/\s+/g, ' ')}"`);
  check(/texel density/.test(ul) && /≤0\.25/.test(ul) && /\b0\.50\b/.test(ul) && /≥4/.test(ul), `density legend with numbers: "${ul.replace(/\s+/g, ' ')}"`);
  await shot('legends', '.views');
  await page.selectOption('#surface', 'regions');
  check(/R\s*a/.test(await page.locator('#model-legend').innerText()), 'regions legend');
  await page.selectOption('#uv-color', 'regions');
  const timeCell = await cell('initial.time');
  check(/ (ms|s)$/.test(timeCell), `times carry units: "${timeCell}"`);

  // ---- remesh, export, import ----
  await page.selectOption('#show', 'descent');
  await page.click('#run-remesh');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="descent.h_mean"]')?.textContent !== '—', null, { timeout: 60000 });
  await waitIdle();
  summary.remesh_h_mean = await cell('descent.h_mean');
  check(/%$/.test(summary.remesh_h_mean) && parseFloat(summary.remesh_h_mean) > 0 && parseFloat(summary.remesh_h_mean) < 1, `remesh Hausdorff mean ${summary.remesh_h_mean} of the diagonal`);
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#export-obj')]);
  const objPath = path.join(out, 'fandisk_descent.obj');
  await download.saveAs(objPath);
  const metrics = JSON.parse(execFileSync(uvbrush, ['metrics', objPath, '--json']).toString());
  check(metrics.flipped === 0 && metrics.faces === 12946, `exported OBJ parses with the CLI: ${metrics.faces} faces, ${metrics.flipped} flipped, L2 ${metrics.L2_stretch}`);
  const [selDownload] = await Promise.all([page.waitForEvent('download'), page.click('#export-selection')]);
  const selPath = path.join(out, 'fandisk_selection.json');
  await selDownload.saveAs(selPath);
  const sel = JSON.parse(fs.readFileSync(selPath, 'utf8'));
  check(sel.adjust.length > 0, `exported selection JSON has ${sel.adjust.length} R_a faces`);
  await page.click('#clear');
  check((await counts()).a === 0, 'clear empties the selection');
  await page.setInputFiles('#import-selection', selPath);
  await page.waitForFunction((n) => document.getElementById('status').textContent.includes(`imported ${n} R_a`), sel.adjust.length, { timeout: 10000 });
  check(true, 'selection JSON imported back');

  // ---- UV zoom / pan / linked hover ----
  const uvBox = await page.locator('#uv').boundingBox();
  v = await view();
  const edgesAt1 = v.uvEdges;
  const probe = await page.evaluate(() => {
    for (let f = 0; f < 12946; f += 97) {
      const p = window.uvbrush.uvScreenOfFace(f);
      const r = document.getElementById('uv').getBoundingClientRect();
      if (p && p.x > r.left + 40 && p.x < r.right - 40 && p.y > r.top + 40 && p.y < r.bottom - 40) return { f, ...p };
    }
    return null;
  });
  const cursor = { x: Math.round(probe.x), y: Math.round(probe.y) };
  await page.mouse.move(cursor.x, cursor.y);
  const under0 = await page.evaluate((p) => window.uvbrush.uvAt(p.x, p.y), cursor);
  for (let i = 0; i < 6; ++i) await page.mouse.wheel(0, -400);
  await page.waitForTimeout(100);
  const under1 = await page.evaluate((p) => window.uvbrush.uvAt(p.x, p.y), cursor);
  v = await view();
  check(v.uvZoom > 4, `UV wheel zoom: ${r2(v.uvZoom)}x`);
  const drift = Math.hypot(under1[0] - under0[0], under1[1] - under0[1]);
  check(drift < 1e-6, `UV zoom toward the cursor: the UV point under it moved ${drift.toExponential(1)}`);
  check(v.uvEdges, `UV edges drawn at ${r2(v.uvZoom)}x (at 1x: ${edgesAt1 ? 'drawn' : 'hidden'})`);
  const centre0 = v.uvCenter;
  await stroke({ x: uvBox.x + uvBox.width / 2, y: uvBox.y + uvBox.height / 2 }, { x: uvBox.x + uvBox.width / 2 + 80, y: uvBox.y + uvBox.height / 2 + 40 }, 6);
  v = await view();
  check(Math.hypot(v.uvCenter[0] - centre0[0], v.uvCenter[1] - centre0[1]) > 1e-3, 'UV drag pans');
  // Hover linked both ways.
  const f3 = await page.evaluate(() => {
    const r = document.getElementById('uv').getBoundingClientRect();
    for (let f = 0; f < 12946; f += 13) {
      const p = window.uvbrush.uvScreenOfFace(f);
      if (p && p.x > r.left + 10 && p.x < r.right - 10 && p.y > r.top + 10 && p.y < r.bottom - 10) return { f, ...p };
    }
    return null;
  });
  await page.mouse.move(f3.x, f3.y);
  await page.mouse.move(f3.x + 0.5, f3.y + 0.5);
  v = await view();
  check(v.hoverUv === f3.f && v.hoverModel === f3.f, `hover in UV (face ${f3.f}) highlights it in 3D (${v.hoverModel})`);
  await shot('uv_zoom_hover', '.views');
  await page.dblclick('#uv');
  check((await view()).uvZoom === 1, 'double-click fits the UV square again');
  const f4 = sharpPts[5];
  await page.keyboard.press('o');
  await page.mouse.move(f4.x, f4.y);
  await page.mouse.move(f4.x + 0.5, f4.y);
  v = await view();
  check(v.hoverModel >= 0 && v.hoverUv === v.hoverModel, `hover in 3D (face ${v.hoverModel}) highlights it in UV (${v.hoverUv})`);

  // ---- camera: orbit in a brush tool, pan, zoom, frame, reset ----
  await page.keyboard.press('b');
  await page.keyboard.press('Home');
  const home = await view();
  const mb = await modelBox();
  const mc = { x: mb.x + mb.width / 2, y: mb.y + mb.height / 2 };
  const labels0 = home.labels;
  await stroke(mc, { x: mc.x + 120, y: mc.y + 30 }, 10, 'right');
  v = await view();
  const moved = (p, q) => Math.hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]);
  check(moved(v.camera, home.camera) > 0.01 * moved(home.camera, home.target) && v.labels === labels0, `right-drag orbits in the R_a brush tool (camera moved, ${v.labels - labels0} faces painted)`);
  await page.keyboard.down('Alt');
  const cam1 = v.camera;
  await stroke(mc, { x: mc.x - 100, y: mc.y - 40 }, 10);
  await page.keyboard.up('Alt');
  v = await view();
  check(moved(v.camera, cam1) > 0.01 * moved(home.camera, home.target) && v.labels === labels0, `Alt+left-drag orbits in the brush tool (${v.labels - labels0} faces painted)`);
  await page.keyboard.down('Shift');
  for (let i = 0; i < 3; ++i) await stroke({ x: mb.x + 20, y: mc.y }, { x: mb.x + mb.width - 20, y: mc.y }, 8, 'right');
  await page.keyboard.up('Shift');
  v = await view();
  const panned = moved(v.target, home.target);
  check(panned > 0.2 * moved(home.camera, home.target), `Shift+right-drag pans (target moved ${r2(panned)})`);
  await shot('camera_off_screen', '#model-fig');
  await page.keyboard.press('f');
  v = await view();
  const centre = [0, 1, 2].map((k) => (v.box[0][k] + v.box[1][k]) / 2);
  check(moved(v.target, centre) < 1e-6 * (1 + moved(v.box[0], v.box[1])), 'F frames the model (the target is its centre)');
  const d0 = moved(v.camera, v.target);
  await page.mouse.move(mc.x, mc.y);
  await page.mouse.wheel(0, -300);
  await page.waitForTimeout(100);
  v = await view();
  check(moved(v.camera, v.target) < d0, `the wheel zooms (distance ${r2(d0)} -> ${r2(moved(v.camera, v.target))})`);
  await page.keyboard.press('Home');
  v = await view();
  check(moved(v.camera, home.camera) < 1e-6 * (1 + d0) && moved(v.target, home.target) < 1e-6 * (1 + d0), 'Home resets the view');
  check((await page.locator('#camera-help').innerText()).includes('Alt+left'), 'the UI says how the camera moves');
  // Up axis Z: the camera's up is Z and a horizontal orbit turns around Z (its height stays).
  await page.selectOption('#up', 'z');
  v = await view();
  const h0 = v.camera[2] - v.target[2], d1 = moved(v.camera, v.target);
  await stroke(mc, { x: mc.x + 150, y: mc.y }, 12, 'right');
  const vz = await view();
  check(vz.up[2] === 1 && Math.abs(vz.camera[2] - vz.target[2] - h0) < 0.02 * d1 && moved(vz.camera, v.camera) > 0.1 * d1, `up Z: a horizontal right-drag orbits around Z (height ${r2(h0)} -> ${r2(vz.camera[2] - vz.target[2])}, moved ${r2(moved(vz.camera, v.camera))})`);
  await page.selectOption('#up', 'auto');
  await shot('camera', '#model-fig');

  // ---- a second tab has its own state ----
  const tab2 = await context.newPage();
  await tab2.goto(url);
  await tab2.waitForFunction(() => window.uvbrush?.ready, null, { timeout: 20000 });
  const s1 = await page.evaluate(() => sessionStorage.getItem('uvbrush.session'));
  const s2 = await tab2.evaluate(() => sessionStorage.getItem('uvbrush.session'));
  check(s1 !== s2 && (await tab2.locator('#mesh-info').innerText()).startsWith('drop'), 'a second tab has its own session and no mesh');
  await tab2.close();

  // ---- errors reach the UI and the status line does not stick ----
  const bad = path.join(out, 'broken.obj');
  fs.writeFileSync(bad, 'v 0 0 0\nv 1 0 nan\nf 1 2 3\n');
  await page.setInputFiles('#file', bad);
  await page.waitForFunction(() => !document.getElementById('error').hidden, null, { timeout: 10000 });
  const err = await page.locator('#error').innerText(), st = await page.locator('#status').innerText();
  check(/broken\.obj/.test(err) && /failed/.test(st) && !/uploading/.test(st), `bad upload: "${err}"; status "${st}"`);

  // ---- state reset: fandisk painted (sharp edges), then armadillo ----
  await page.click('#sharp');
  await page.waitForFunction(() => parseInt(document.getElementById('counts').textContent.match(/(\d+)/)[1]) > 1000, null, { timeout: 10000 });
  const fandiskA = (await counts()).a;
  await loadMesh(path.join(meshes, 'armadillo.obj'), 'armadillo');
  v = await view();
  c = await counts();
  const st2 = await apiState();
  check(c.a === 0 && c.f === 0 && v.labels === 0, `after fandisk (R_a ${fandiskA}) armadillo has 0 faces selected (${c.a} / ${c.f})`);
  check(st2.selection.adjust === 0 && Object.keys(st2.slots).length === 0 && v.undo === 0 && (await disabledWhy('undo')) !== '', 'the server and the client dropped the maps, the selection and the undo stack');
  check(!(await page.locator('#uv-empty').isHidden()), 'the UV view is empty until armadillo is mapped');
  await runParam();
  check(!(await view()).uvEdges, 'armadillo at 1x: UV edges hidden (closer than a few pixels)');
  await page.keyboard.press('b');
  await page.fill('#radius', '3');
  const amb = await modelBox();
  const ac = { x: amb.x + amb.width / 2, y: amb.y + amb.height / 2 };
  await page.evaluate(() => (window.uvbrush.paintSegmentsMs.length = 0, window.uvbrush.previewMs.length = 0, window.uvbrush.resetFrameMs()));
  await previewAfter(() => stroke({ x: ac.x - 80, y: ac.y - 60 }, { x: ac.x + 80, y: ac.y + 60 }, 60));
  const armPaint = await page.evaluate(() => window.uvbrush.paintSegmentsMs.slice());
  c = await counts();
  await page.selectOption('#solver', 'spring');
  await page.click('#run-assist');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="spring.solver"]')?.textContent === 'spring', null, { timeout: 120000 });
  await waitIdle();
  const springFaces = await number('spring.adjust_faces');
  const sentSel = await page.evaluate(async () => (await fetch(`/api/selection?session=${sessionStorage.getItem('uvbrush.session')}`)).json());
  check(c.a > 0 && springFaces === c.a && sentSel.adjust.length <= c.a, `the assisted map uses only armadillo's own ${c.a} painted faces (R_a faces ${springFaces}, ${sentSel.adjust.length} input ids sent)`);
  summary.state_reset = { fandisk_adjust: fandiskA, armadillo_after_load: 0, armadillo_painted: c.a, spring_adjust_faces: springFaces };
  await shot('state_reset');

  // ---- speed on armadillo: painting, orbiting, live preview ----
  for (let i = 0; i < 6; ++i) await previewAfter(() => stroke({ x: ac.x - 40 + 12 * i, y: ac.y + 50 }, { x: ac.x - 30 + 12 * i, y: ac.y + 70 }, 6));
  const armPreview = await page.evaluate(() => window.uvbrush.previewMs.slice());
  await page.evaluate(() => window.uvbrush.resetFrameMs());
  await stroke(ac, { x: ac.x + 200, y: ac.y + 40 }, 40, 'right');
  await page.waitForTimeout(100);
  const armOrbit = (await page.evaluate(() => window.uvbrush.frameMs())).model;
  summary.armadillo = await speed(armPaint, armOrbit, armPreview);
  check(armPaint.length >= 30, `armadillo painting: ${armPaint.length} segments, p95 ${r2(pct(armPaint, 95))} ms`);
  check(armOrbit.length >= 10, `armadillo orbit: ${armOrbit.length} frames, p95 ${r2(pct(armOrbit, 95))} ms`);
  // The target is 250 ms; the check fails at 400 ms (a regression toward the 1.5 s of the
  // old client), so that a slower CI machine reports the figure instead of hiding every other one.
  check(median(armPreview) <= 400, `armadillo live preview median ${r2(median(armPreview))} ms (target 250 ms: ${median(armPreview) <= 250 ? 'met' : 'MISSED'})`);

  // ---- mirror painting and shortcuts on a symmetric sphere ----
  await page.selectOption('#shape', 'sphere');
  await page.fill('#shape-n', '16');
  const loads = await page.evaluate(() => window.uvbrush.meshLoads);
  await page.click('#generate');
  await page.waitForFunction((n) => window.uvbrush.meshLoads > n, loads, { timeout: 30000 });
  check((await counts()).a === 0, 'generating a mesh also starts with nothing selected');
  await page.keyboard.press('b');
  const r0 = parseFloat(await page.inputValue('#radius'));
  await page.keyboard.press(']');
  await page.keyboard.press(']');
  await page.keyboard.press('[');
  check(parseFloat(await page.inputValue('#radius')) === r0 + 0.5, `] and [ change the radius (${r0} -> ${await page.inputValue('#radius')})`);
  await page.keyboard.press('e');
  check((await page.evaluate(() => document.querySelector('input[name=tool]:checked').value)) === 'erase', 'E selects the eraser');
  await page.keyboard.press('b');
  await page.selectOption('#mirror', 'x');
  const sb = await modelBox();
  const sc = { x: sb.x + sb.width / 2, y: sb.y + sb.height / 2 };
  // The sphere's right half on screen: its +x side (the default camera looks from -x, +y, +z).
  const side = await page.evaluate(() => window.uvbrush.view());
  await stroke({ x: sc.x + 40, y: sc.y - 30 }, { x: sc.x + 60, y: sc.y + 30 }, 10);
  const cents = (await page.evaluate(() => window.uvbrush.regionCentroids())).adjust;
  const cx0 = (side.box[0][0] + side.box[1][0]) / 2;
  const left = cents.filter((p) => p[0] < cx0).length, right = cents.filter((p) => p[0] > cx0).length;
  check(left > 5 && right > 5 && Math.abs(left - right) <= 0.25 * Math.max(left, right), `X-mirror painting: ${left} faces on one side, ${right} on the other`);
  summary.mirror = { left, right };
  // The undo stack survives a re-run initial map (its faces are renumbered by chord splits).
  // (Counted in input faces: the map's chord splits renumber the display faces.)
  const inputA = async () => (await page.evaluate(() => window.uvbrush.inputCounts())).adjust;
  const painted = await inputA();
  await page.selectOption('#mirror', '');
  await stroke({ x: sc.x - 60, y: sc.y + 20 }, { x: sc.x - 40, y: sc.y + 50 }, 6);
  const painted2 = await inputA();
  check(painted2 > painted, 'a second stroke paints more');
  await runParam();
  check((await inputA()) === painted2, 'a new initial map keeps the painting');
  await page.keyboard.press('Control+z');
  check((await inputA()) === painted, `Ctrl+Z after a new initial map restores the painting before the last stroke (${await inputA()} = ${painted} input faces)`);
  await page.keyboard.press('Control+Shift+z');
  check((await inputA()) === painted2, 'Ctrl+Shift+Z redoes it');
  await shot('mirror_shortcuts', '#model-fig');
  await page.selectOption('#mirror', '');

  // ---- the mesh's own UVs ----
  const uvObj = path.join(out, 'fandisk_param.obj');
  execFileSync(uvbrush, ['param', path.join(meshes, 'fandisk.obj'), '-o', uvObj, '--grid', '65', '-q', '--force']);
  await loadMesh(uvObj, 'fandisk_param');
  check((await page.locator('#mesh-info').innerText()).includes('own UVs') && (await disabledWhy('run-adopt')) === '', 'a mesh with UVs: "Start from the file\'s UVs" enabled');
  await page.click('#run-adopt');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="initial.solver"]')?.textContent.includes('file UVs'), null, { timeout: 60000 });
  await waitIdle();
  const fileL2 = await number('initial.L2');
  const cliL2 = JSON.parse(execFileSync(uvbrush, ['metrics', uvObj, '--json']).toString()).L2_stretch;
  check(Math.abs(fileL2 - cliL2) < 1e-3 * cliL2, `the file's UVs are the initial map: L2 ${fileL2} (the CLI reads ${r2(cliL2 * 1e4) / 1e4})`);
  await shot('file_uvs');
  const squeezed = path.join(out, 'fandisk_half_uv.obj');
  fs.writeFileSync(squeezed, fs.readFileSync(uvObj, 'utf8').replace(/^vt (\S+) (\S+)/gm, (_, s, t) => `vt ${parseFloat(s) / 2} ${parseFloat(t) / 2}`));
  await loadMesh(squeezed, 'fandisk_half_uv');
  await page.click('#run-adopt');
  await page.waitForFunction(() => !document.getElementById('error').hidden, null, { timeout: 30000 });
  const refusal = await page.locator('#error').innerText();
  check(/cannot be the initial map/.test(refusal), `UVs that are not one square chart: "${refusal}"`);
  await shot('file_uvs_refused');

  // ---- the circle domain: remesh disabled with the reason ----
  await page.selectOption('#domain', 'circle');
  await runParam();
  why = await disabledWhy('run-remesh');
  check(why.includes('square'), `circle map: "Remesh" disabled: "${why}"`);
  await page.selectOption('#domain', 'square');

  // ---- speed on a generated 100k-face torus ----
  await page.selectOption('#shape', 'torus');
  await page.fill('#shape-n', '317');
  const loads2 = await page.evaluate(() => window.uvbrush.meshLoads);
  await page.click('#generate');
  await page.waitForFunction((n) => window.uvbrush.meshLoads > n, loads2, { timeout: 60000 });
  await runParam();
  await page.keyboard.press('b');
  await page.fill('#radius', '2');
  const tb = await modelBox();
  const tc = { x: tb.x + tb.width / 2, y: tb.y + tb.height / 2 };
  // Strokes across the ring right of the hole (the default view looks at the torus from above and to the side).
  const on = { x: tc.x + 40, y: tc.y };
  await page.evaluate(() => (window.uvbrush.paintSegmentsMs.length = 0, window.uvbrush.previewMs.length = 0));
  for (let i = 0; i < 8; ++i) await previewAfter(() => stroke({ x: on.x + 8 * i, y: on.y - 40 }, { x: on.x + 8 * i + 5, y: on.y + 40 }, 8));
  const torusPaint = await page.evaluate(() => window.uvbrush.paintSegmentsMs.slice());
  const torusPreview = await page.evaluate(() => window.uvbrush.previewMs.slice());
  await page.evaluate(() => window.uvbrush.resetFrameMs());
  await stroke(tc, { x: tc.x + 200, y: tc.y + 50 }, 40, 'right');
  await page.waitForTimeout(100);
  const torusOrbit = (await page.evaluate(() => window.uvbrush.frameMs())).model;
  summary.torus100k = await speed(torusPaint, torusOrbit, torusPreview);
  check(summary.torus100k.faces >= 100000, `generated torus: ${summary.torus100k.faces} faces`);
  check(torusPaint.length >= 20 && (await counts()).a > 0, `100k torus painting: ${torusPaint.length} segments, p95 ${r2(pct(torusPaint, 95))} ms`);
  check(median(torusPreview) <= 400, `100k torus live preview median ${r2(median(torusPreview))} ms (target 250 ms: ${median(torusPreview) <= 250 ? 'met' : 'MISSED'})`);
  summary.preview_target_met = median(armPreview) <= 250 && median(torusPreview) <= 250;
  await shot('speed_torus100k');

  // ---- layout: 1280x800 and 1920x1080 ----
  const fontAt = async () => page.evaluate(() => parseFloat(getComputedStyle(document.documentElement).fontSize));
  const f1280 = await fontAt();
  // A job running: the export buttons stay on screen.
  await page.click('#run-param');
  await page.waitForFunction(() => !document.getElementById('job').hidden, null, { timeout: 10000 });
  const exp = await page.locator('#export-selection').boundingBox();
  check(exp && exp.y + exp.height <= 800, `1280x800 with a job running: the export buttons end at ${exp && Math.round(exp.y + exp.height)} px (<= 800)`);
  await shot('layout_1280x800');
  await waitIdle();
  await page.setViewportSize({ width: 1920, height: 1080 });
  await page.waitForTimeout(300);
  const f1920 = await fontAt();
  check(f1920 > f1280, `text scales with the window: ${f1280} px at 1280, ${f1920} px at 1920`);
  summary.layout = { root_font_px_1280: f1280, root_font_px_1920: f1920 };
  await shot('layout_1920x1080');
} catch (e) {
  failures.push(`exception: ${e.stack ?? e}`);
} finally {
  await browser.close();
  server.kill('SIGTERM');
}
summary.failures = failures;
fs.writeFileSync(path.join(out, 'e2e.json'), JSON.stringify(summary, null, 2) + '\n');
console.log(JSON.stringify(summary, null, 2));
console.log(`e2e: screenshots and e2e.json in ${out}`);
if (failures.length) {
  console.error(`e2e: ${failures.length} failure(s):\n  ${failures.join('\n  ')}`);
  exitCode = 1;
}
process.exit(exitCode);
