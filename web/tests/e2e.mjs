// End-to-end test of the painting interface in headless Chromium (Debian's /usr/bin/chromium,
// driven by playwright-core). Starts `uvbrush serve`, loads fandisk through the file picker,
// runs the initial map, paints a stroke over a crease with synthetic pointer events, checks the
// live preview, runs the assisted map, asserts the metrics panel (R_a density > 1, 0 flips),
// exports the OBJ and parses it with the CLI, checks that a second tab has its own session, and
// measures painting latency on armadillo. Screenshots and e2e.json go to --out.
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
if (!fs.existsSync(path.join(meshes, 'fandisk.obj'))) skip(`shared meshes not found at ${meshes}`);
if (!fs.existsSync(browserPath)) skip(`${browserPath} not found (apt-get install chromium chromium-driver)`);

const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};
const median = (a) => {
  const s = [...a].sort((x, y) => x - y);
  return s.length ? s[Math.floor(s.length / 2)] : NaN;
};
const pct = (a, p) => {
  const s = [...a].sort((x, y) => x - y);
  return s.length ? s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))] : NaN;
};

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
const summary = { url };
let exitCode = 0;
try {
  const context = await browser.newContext({ viewport: { width: 1500, height: 950 }, acceptDownloads: true });
  const page = await context.newPage();
  page.on('console', (m) => m.type() === 'error' && console.error(`[page] ${m.text()}`));
  page.on('pageerror', (e) => failures.push(`page error: ${e.message}`));
  await page.goto(url);
  await page.waitForFunction(() => window.uvbrush?.ready, null, { timeout: 20000 });
  check(true, 'page loaded and made a session');

  const cell = (key) => page.locator(`#metrics td[data-key="${key}"]`).innerText();
  const number = async (key) => parseFloat(await cell(key));

  // Load fandisk through the file picker.
  await page.setInputFiles('#file', path.join(meshes, 'fandisk.obj'));
  await page.waitForFunction(() => document.getElementById('mesh-info').textContent.includes('fandisk'), null, { timeout: 30000 });
  check((await page.locator('#mesh-info').innerText()).includes('12946 F'), 'fandisk loaded: 12946 faces');

  // Initial map.
  await page.click('#run-param');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="initial.L2"]')?.textContent !== '—', null, { timeout: 60000 });
  const l2Initial = await number('initial.L2');
  check(l2Initial > 1 && l2Initial < 1.5, `initial map L2 ${l2Initial} in (1, 1.5)`);
  check((await number('initial.flipped')) === 0, 'initial map has 0 flipped faces');
  await page.locator('#model').screenshot({ path: path.join(out, 'fandisk_checker_before.png') });
  await page.locator('#uv').screenshot({ path: path.join(out, 'fandisk_uv_before.png') });

  // A stroke over a crease: two visible faces next to sharp edges, some pixels apart.
  const sharp = await page.evaluate(async () => {
    const res = await fetch(`/api/sharp?session=${sessionStorage.getItem('uvbrush.session')}`, { method: 'POST', body: '{"angle":30}', headers: { 'Content-Type': 'application/json' } });
    const ids = (await res.json()).adjust;
    const faces = window.uvbrush.displayFacesOfInput(ids);
    const pts = [];
    for (const f of faces) {
      const p = window.uvbrush.screenOfFace(f);
      if (p) pts.push(p);
    }
    return pts;
  });
  check(sharp.length > 20, `${sharp.length} crease faces visible on screen`);
  let a = sharp[Math.floor(sharp.length / 2)], b = null;
  for (const p of sharp) {
    const d = Math.hypot(p.x - a.x, p.y - a.y);
    if (d > 60 && d < 160) { b = p; break; }
  }
  if (!b) b = sharp[sharp.length - 1];
  await page.check('input[name=tool][value=adjust]');
  await page.fill('#radius', '2');
  const previewsBefore = await page.evaluate(() => window.uvbrush.previews);
  await page.mouse.move(a.x, a.y);
  await page.mouse.down();
  await page.mouse.move(b.x, b.y, { steps: 16 });
  await page.mouse.up();
  await page.waitForFunction((n) => window.uvbrush.previews > n, previewsBefore, { timeout: 20000 });
  const counts = await page.locator('#counts').innerText();
  const painted = parseInt(counts.match(/R\S*\s*a\s*(\d+)/)?.[1] ?? counts.match(/(\d+)/)[1]);
  check(painted > 0, `stroke painted R_a faces (${counts})`);
  const previewDensity = await number('assisted.density');
  check(previewDensity > 1, `live spring preview: R_a density ${previewDensity} > 1`);
  // Live preview latency: a few more short strokes.
  for (let i = 0; i < 5; ++i) {
    const n = await page.evaluate(() => window.uvbrush.previews);
    const p = sharp[(i * 7 + 3) % sharp.length];
    await page.mouse.move(p.x, p.y);
    await page.mouse.down();
    await page.mouse.move(p.x + 12, p.y + 6, { steps: 4 });
    await page.mouse.up();
    await page.waitForFunction((k) => window.uvbrush.previews > k, n, { timeout: 20000 });
  }
  const previewMs = await page.evaluate(() => window.uvbrush.previewMs);
  summary.fandisk_preview_ms = { n: previewMs.length, median: median(previewMs), max: Math.max(...previewMs) };
  const fandiskSegs = await page.evaluate(() => window.uvbrush.paintSegmentsMs);
  summary.fandisk_paint_segment_ms = { n: fandiskSegs.length, median: median(fandiskSegs), p95: pct(fandiskSegs, 95) };

  // Painted model (regions only) for the picture.
  await page.selectOption('#surface', 'regions');
  await page.locator('#model').screenshot({ path: path.join(out, 'fandisk_painted.png') });
  await page.selectOption('#surface', 'checker');

  // The assisted map (descent, the default solver).
  await page.click('#run-assist');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="assisted.solver"]')?.textContent === 'descent', null, { timeout: 120000 });
  const density = await number('assisted.density'), flips = await number('assisted.flipped');
  summary.assisted = { density_before: await number('initial.density'), density_after: density, flipped: flips, L2: await number('assisted.L2') };
  check(density > 1, `metrics panel: R_a density ${density} > 1`);
  check(flips === 0, `metrics panel: ${flips} flipped faces`);
  await page.locator('#model').screenshot({ path: path.join(out, 'fandisk_checker_after.png') });
  await page.locator('#uv').screenshot({ path: path.join(out, 'fandisk_uv_after.png') });

  // Remesh of the assisted map.
  await page.click('#run-remesh');
  await page.waitForFunction(() => document.querySelector('#metrics td[data-key="assisted.h_mean"]')?.textContent !== '—', null, { timeout: 60000 });
  summary.remesh_h_mean = await number('assisted.h_mean');
  check(summary.remesh_h_mean > 0 && summary.remesh_h_mean < 0.05, `remesh Hausdorff mean ${summary.remesh_h_mean}`);
  await page.screenshot({ path: path.join(out, 'fandisk_app.png') });

  // Export the OBJ and parse it with the CLI.
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#export-obj')]);
  const objPath = path.join(out, 'fandisk_assisted.obj');
  await download.saveAs(objPath);
  const metrics = JSON.parse(execFileSync(uvbrush, ['metrics', objPath, '--json']).toString());
  check(metrics.flipped === 0 && metrics.faces === 12946, `exported OBJ parses with the CLI: ${metrics.faces} faces, ${metrics.flipped} flipped, L2 ${metrics.L2_stretch}`);
  const [selDownload] = await Promise.all([page.waitForEvent('download'), page.click('#export-selection')]);
  const selPath = path.join(out, 'fandisk_selection.json');
  await selDownload.saveAs(selPath);
  const sel = JSON.parse(fs.readFileSync(selPath, 'utf8'));
  check(sel.adjust.length > 0, `exported selection JSON has ${sel.adjust.length} R_a faces`);

  // Undo the whole painting, then import the exported selection back.
  await page.click('#clear');
  check((await page.locator('#counts').innerText()).includes('0 ·'), 'clear empties the selection');
  await page.setInputFiles('#import-selection', selPath);
  await page.waitForFunction((n) => document.getElementById('status').textContent.includes(`imported ${n} R_a`), sel.adjust.length, { timeout: 10000 });
  check(true, 'selection JSON imported back');

  // A second tab has its own state.
  const tab2 = await context.newPage();
  await tab2.goto(url);
  await tab2.waitForFunction(() => window.uvbrush?.ready, null, { timeout: 20000 });
  const s1 = await page.evaluate(() => sessionStorage.getItem('uvbrush.session'));
  const s2 = await tab2.evaluate(() => sessionStorage.getItem('uvbrush.session'));
  check(s1 !== s2 && (await tab2.locator('#mesh-info').innerText()).startsWith('drop'), 'a second tab has its own session and no mesh');
  await tab2.click('#generate');
  await tab2.waitForFunction(() => document.getElementById('mesh-info').textContent.includes('cube_30'), null, { timeout: 20000 });
  check((await page.locator('#mesh-info').innerText()).includes('fandisk'), 'the first tab still shows fandisk');
  await tab2.close();

  // Errors reach the UI: an unreadable file.
  const bad = path.join(out, 'broken.obj');
  fs.writeFileSync(bad, 'v 0 0 0\nv 1 0 nan\nf 1 2 3\n');
  await page.setInputFiles('#file', bad);
  await page.waitForFunction(() => !document.getElementById('error').hidden, null, { timeout: 10000 });
  const err = await page.locator('#error').innerText();
  check(/broken\.obj/.test(err), `bad upload shows "${err}"`);

  // Painting latency on armadillo (86k faces).
  if (fs.existsSync(path.join(meshes, 'armadillo.obj'))) {
    await page.setInputFiles('#file', path.join(meshes, 'armadillo.obj'));
    await page.waitForFunction(() => document.getElementById('mesh-info').textContent.includes('armadillo'), null, { timeout: 60000 });
    await page.evaluate(() => (window.uvbrush.paintSegmentsMs.length = 0));
    const box = await page.locator('#model').boundingBox();
    const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
    await page.fill('#radius', '3');
    await page.mouse.move(cx - 80, cy - 60);
    await page.mouse.down();
    await page.mouse.move(cx + 80, cy + 60, { steps: 60 });
    await page.mouse.up();
    const segs = await page.evaluate(() => window.uvbrush.paintSegmentsMs);
    summary.armadillo_paint_segment_ms = { n: segs.length, median: median(segs), p95: pct(segs, 95), max: Math.max(...segs) };
    check(segs.length >= 30, `armadillo stroke: ${segs.length} segments, median ${median(segs).toFixed(2)} ms, p95 ${pct(segs, 95).toFixed(2)} ms`);
    await page.selectOption('#surface', 'regions');
    await page.locator('#model').screenshot({ path: path.join(out, 'armadillo_painted.png') });
  } else {
    console.error('e2e: armadillo.obj missing; painting latency on 86k faces not measured');
  }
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
