// uvbrush's painting interface: paint R_a / R_f on the model, run the initial and assisted maps
// on the server, compare before/after (checkerboard, UV layout, remesh, metrics), export.
import './style.css';
import * as THREE from 'three';
import { Api, ApiError, Frame, Json } from './api';
import { ADJUST, FIXED, ModelView, NONE, RemeshView, Surface } from './viewer';
import { UvView } from './uvview';

type Which = 'initial' | 'assisted';
const $ = <T extends HTMLElement = HTMLElement>(id: string) => document.getElementById(id) as T;

/** Figures the end-to-end tests read (window.uvbrush). */
const stats = {
  paintSegmentsMs: [] as number[],
  previewMs: [] as number[],
  previews: 0,
  ready: false,
  lastError: '',
};
(window as any).uvbrush = stats;
/** Test hook: where face f's centroid appears on screen, if the face is visible there. */
(stats as any).screenOfFace = (f: number): { x: number; y: number } | null => {
  const F = model.faces, P = model.positions;
  const c = new THREE.Vector3();
  for (let k = 0; k < 3; ++k) c.add(new THREE.Vector3(P[3 * F[3 * f + k]], P[3 * F[3 * f + k] + 1], P[3 * F[3 * f + k] + 2]));
  c.divideScalar(3).project(model.camera);
  const r = model.canvas.getBoundingClientRect();
  const x = r.left + ((c.x + 1) / 2) * r.width, y = r.top + ((1 - c.y) / 2) * r.height;
  if (x < r.left + 4 || x > r.right - 4 || y < r.top + 4 || y > r.bottom - 4) return null;
  const hit = model.pick(x, y);
  return hit && hit.face === f ? { x, y } : null;
};
(stats as any).displayFacesOfInput = (ids: number[]): number[] => {
  const want = new Set(ids), out: number[] = [];
  for (let f = 0; f < faceInput.length; ++f) if (want.has(faceInput[f])) out.push(f);
  return out;
};

const api = new Api();
const model = new ModelView($<HTMLCanvasElement>('model'));
const remesh = new RemeshView($<HTMLCanvasElement>('remesh'));
const uvView = new UvView($<HTMLCanvasElement>('uv'));

let state: Json = {};
let faceInput: Int32Array<ArrayBufferLike> = new Int32Array();
let inputFaces = 0;
let vertexFaces: Uint32Array[] = [];
const maps: Partial<Record<Which, { uv: Float32Array; stretch: Float32Array; metrics: Json }>> = {};
let which: Which = 'initial';
const undo: Int8Array[] = [], redo: Int8Array[] = [];

// ---- messages -----------------------------------------------------------------------------------

let errorTimer = 0;
function showError(e: unknown): void {
  const msg = e instanceof Error ? e.message : String(e);
  stats.lastError = msg;
  const box = $('error');
  box.textContent = msg;
  box.hidden = false;
  clearTimeout(errorTimer);
  errorTimer = window.setTimeout(() => (box.hidden = true), 8000);
}
function status(s: string): void {
  $('status').textContent = s;
}
async function guarded(f: () => Promise<void>): Promise<void> {
  try {
    await f();
  } catch (e) {
    showError(e);
  }
}

// ---- selection ----------------------------------------------------------------------------------

function selectionJson(): Json {
  const adjust = new Set<number>(), fixed = new Set<number>();
  const l = model.labels;
  for (let f = 0; f < l.length; ++f) {
    if (l[f] === ADJUST) adjust.add(faceInput[f]);
    else if (l[f] === FIXED) fixed.add(faceInput[f]);
  }
  return { adjust: [...adjust].sort((a, b) => a - b), fixed: [...fixed].sort((a, b) => a - b) };
}

function applySelection(sel: Json, merge = false): void {
  const input = new Int8Array(inputFaces).fill(NONE);
  for (const f of sel.adjust ?? []) input[f] = ADJUST;
  for (const f of sel.fixed ?? []) input[f] = FIXED;
  const l = model.labels;
  for (let f = 0; f < l.length; ++f) {
    const v = input[faceInput[f]];
    if (!merge || (v !== NONE && l[f] !== FIXED)) l[f] = v;
  }
  selectionChanged();
}

function selectionChanged(faces?: Iterable<number>): void {
  model.recolor(faces);
  let a = 0, f = 0;
  for (const x of model.labels) (a += +(x === ADJUST)), (f += +(x === FIXED));
  $('counts').innerHTML = `R<sub>a</sub> ${a} · R<sub>f</sub> ${f} faces`;
  uvView.labels = model.labels;
}

function pushUndo(): void {
  undo.push(model.labels.slice());
  if (undo.length > 100) undo.shift();
  redo.length = 0;
}

function restore(from: Int8Array[], to: Int8Array[]): void {
  const s = from.pop();
  if (!s) return;
  to.push(model.labels.slice());
  model.labels.set(s);
  selectionChanged();
  uvView.draw();
  schedulePreview();
}

function activeRegion(): number {
  return tool() === 'fixed' ? FIXED : ADJUST;
}

function growShrink(grow: boolean): void {
  const r = activeRegion(), l = model.labels, F = model.faces;
  pushUndo();
  const change: number[] = [];
  for (let f = 0; f < l.length; ++f) {
    if ((l[f] === r) === grow) continue;
    // grow: a face outside next to the region joins; shrink: a region face next to the outside leaves.
    let touches = false;
    for (let k = 0; k < 3 && !touches; ++k)
      for (const g of vertexFaces[F[3 * f + k]]) if ((l[g] === r) === grow && g !== f) { touches = true; break; }
    if (touches) change.push(f);
  }
  for (const f of change) l[f] = grow ? (l[f] === FIXED && r === ADJUST ? FIXED : r) : NONE;
  selectionChanged(change);
  uvView.draw();
  schedulePreview();
}

// ---- painting -----------------------------------------------------------------------------------

function tool(): string {
  return (document.querySelector('input[name=tool]:checked') as HTMLInputElement).value;
}
function brushRadius(): number {
  return (parseFloat($<HTMLInputElement>('radius').value) / 100) * model.diag;
}

let stroke: { last: THREE.Vector3 | null } | null = null;

function paintAt(clientX: number, clientY: number): void {
  const t0 = performance.now();
  const hit = model.pick(clientX, clientY);
  const radius = brushRadius();
  model.showBrush(hit, radius);
  if (!hit || !stroke) return;
  const value = tool() === 'adjust' ? ADJUST : tool() === 'fixed' ? FIXED : NONE;
  const centers = [hit.point];
  if (stroke.last) {
    const d = stroke.last.distanceTo(hit.point), steps = Math.min(32, Math.floor(d / (radius * 0.5)));
    for (let i = 1; i <= steps; ++i) centers.push(stroke.last.clone().lerp(hit.point, i / (steps + 1)));
  }
  stroke.last = hit.point.clone();
  const changed: number[] = [];
  for (const c of centers)
    for (const f of model.facesInBall(c, radius))
      if (model.labels[f] !== value) {
        model.labels[f] = value;
        changed.push(f);
      }
  if (changed.length) selectionChanged(changed);
  model.renderNow();
  model.renderer.getContext().finish();  // the measured time includes drawing the frame
  stats.paintSegmentsMs.push(performance.now() - t0);
}

const modelFigure = $('model').parentElement!;
modelFigure.addEventListener(
  'pointerdown',
  (e) => {
    if (e.button !== 0 || tool() === 'orbit' || !model.mesh) return;
    model.controls.enabled = false;  // capture phase: before OrbitControls sees the event
    $('model').setPointerCapture(e.pointerId);
    pushUndo();
    stroke = { last: null };
    paintAt(e.clientX, e.clientY);
  },
  true,
);
$('model').addEventListener('pointermove', (e) => {
  if (tool() === 'orbit') return;
  if (stroke) paintAt(e.clientX, e.clientY);
  else model.showBrush(model.pick(e.clientX, e.clientY), brushRadius());
});
const endStroke = () => {
  if (!stroke) return;
  stroke = null;
  model.controls.enabled = true;
  uvView.draw();
  schedulePreview();
};
$('model').addEventListener('pointerup', endStroke);
$('model').addEventListener('pointercancel', endStroke);
$('model').addEventListener('pointerleave', () => model.showBrush(null, 0));

// ---- live preview (spring re-solve) -------------------------------------------------------------

let previewBusy = false, previewAgain = false;
function schedulePreview(): void {
  if (!$<HTMLInputElement>('live').checked || !maps.initial || state.job?.state === 'running') return;
  if (previewBusy) {
    previewAgain = true;
    return;
  }
  void runPreview();
}

async function runPreview(): Promise<void> {
  previewBusy = true;
  const t0 = performance.now();
  try {
    const sel = selectionJson();
    const t1 = performance.now();
    const f: Frame = await api.postFrame('/api/preview', { strength: parseFloat($<HTMLInputElement>('strength').value) || 1, selection: sel });
    const t2 = performance.now();
    maps.assisted = { uv: f.arrays.uv as Float32Array, stretch: f.arrays.stretch as Float32Array, metrics: f.header.metrics };
    state.assisted = f.header.metrics;
    delete state.remesh?.assisted;
    setWhich('assisted');
    const t3 = performance.now();
    model.renderNow();
    model.renderer.getContext().finish();
    const t4 = performance.now();
    stats.previewMs.push(t4 - t0);
    (stats as any).previewParts = { selection: t1 - t0, request: t2 - t1, views: t3 - t2, render: t4 - t3 };
    stats.previews++;
    status(`preview ${Math.round(performance.now() - t0)} ms`);
  } catch (e) {
    showError(e);
  } finally {
    previewBusy = false;
    if (previewAgain) {
      previewAgain = false;
      void runPreview();
    }
  }
}

// ---- views --------------------------------------------------------------------------------------

function setWhich(w: Which): void {
  which = w;
  (document.querySelector(`input[name=which][value=${w}]`) as HTMLInputElement).checked = true;
  const m = maps[w];
  model.setUv(m ? m.uv : null, m ? m.stretch : null);
  uvView.set(m ? m.uv : null, m ? m.stretch : null, model.labels);
  $('model-caption').textContent = m ? `(${w})` : '';
  $('uv-caption').textContent = m ? `(${w}: L2 ${fmt(m.metrics.L2_stretch)}, ${m.metrics.flipped} flipped)` : '';
  void showRemesh();
  renderMetrics();
}

async function showRemesh(): Promise<void> {
  const s = state.remesh?.[which];
  if (!s) {
    remesh.setMesh(null, null);
    $('remesh-caption').textContent = maps.initial ? '(press Remesh)' : '';
    return;
  }
  const f = await api.frame('/api/remesh', { which });
  remesh.setMesh(f.arrays.positions as Float32Array, f.arrays.faces as Uint32Array);
  $('remesh-caption').textContent = `(${which}, ${s.grid}×${s.grid}: ${s.faces} faces, mean H ${fmt(s.hausdorff.mean)})`;
}

function fmt(x: unknown, digits = 4): string {
  return typeof x === 'number' ? (Math.abs(x) >= 1e4 || (x !== 0 && Math.abs(x) < 1e-3) ? x.toExponential(2) : x.toPrecision(digits)) : '—';
}

function renderMetrics(): void {
  const i = state.initial, a = state.assisted, ri = state.remesh?.initial, ra = state.remesh?.assisted;
  const rows: [string, string, unknown, unknown][] = [
    ['L2 stretch', 'L2', i?.L2_stretch, a?.L2_stretch],
    ['L∞ stretch', 'Linf', i?.Linf_stretch, a?.Linf_stretch],
    ['flipped faces', 'flipped', i?.flipped, a?.flipped],
    ['R_a faces', 'adjust_faces', a?.adjust?.faces, a?.adjust?.faces],
    ['R_a density', 'density', a?.adjust?.density_before, a?.adjust?.density_after],
    ['R_a L2 stretch', 'adjust_L2', undefined, a?.adjust?.L2_stretch],
    ['R_f max UV change', 'fixed_change', undefined, a?.max_fixed_uv_change],
    ['edge distortion', 'edge', i?.edge_distortion, a?.edge_distortion],
    ['angle distortion', 'angle', i?.angle_distortion, a?.angle_distortion],
    ['area distortion', 'area', i?.area_distortion, a?.area_distortion],
    ['remesh H mean', 'h_mean', ri?.hausdorff?.mean, ra?.hausdorff?.mean],
    ['remesh H max', 'h_max', ri?.hausdorff?.max, ra?.hausdorff?.max],
    ['remesh H mean on R_a', 'h_adjust', ri?.hausdorff_adjust?.mean, ra?.hausdorff_adjust?.mean],
    ['solver', 'solver', i ? `${i.method}` : undefined, a ? `${a.solver}${a.preview ? ' (preview)' : ''}` : undefined],
    ['time ms', 'time', i?.time_ms, a?.assist_ms],
  ];
  const cell = (v: unknown) => (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : fmt(v)) : typeof v === 'string' ? v : '—');
  $('metrics').querySelector('tbody')!.innerHTML = rows
    .map(([label, key, x, y]) => `<tr><td>${label}</td><td data-key="initial.${key}">${cell(x)}</td><td data-key="assisted.${key}">${cell(y)}</td></tr>`)
    .join('');
}

// ---- state from the server ----------------------------------------------------------------------

function applyState(s: Json): void {
  state = s;
  const m = s.model;
  $('mesh-info').textContent = m
    ? `${m.name}: ${m.vertices} V, ${m.faces} F, genus ${m.genus ?? '?'}, ${m.boundary_loops ?? '?'} boundary loops${m.repairs?.length ? ' (' + m.repairs.join('; ') + ')' : ''}`
    : 'drop a mesh file anywhere, or open / generate one';
  const input = $<HTMLInputElement>('remesh-grid');
  const i = s.initial;
  // Any n: the server (core's GridSupport) says which sizes this map serves as it is and which it
  // re-quantises; the list only suggests some.
  const options: number[] = i && i.domain === 'square' && Array.isArray(i.grids) ? i.grids : [];
  $('remesh-grids').innerHTML = options.map((n) => `<option value="${n}"></option>`).join('');
  if (!input.value || !(parseInt(input.value) >= 2)) input.value = i && options.includes(i.grid) ? String(i.grid) : options.length ? String(options[0]) : '';
  input.disabled = options.length === 0;
  if (options.length) void showGridFit();
  $<HTMLButtonElement>('run-remesh').disabled = options.length === 0;
  renderMetrics();
}

// How the map serves the chosen size, as the server says.
async function showGridFit(): Promise<void> {
  const n = parseInt($<HTMLInputElement>('remesh-grid').value);
  const out = $('grid-fit');
  if (!(n >= 2) || !state?.initial) {
    out.textContent = '';
    return;
  }
  try {
    const g = await api.get('/api/grids', { n });
    out.textContent = g.fit === 'exact' ? 'exact fit' : g.fit === 'requantize' ? 're-quantised' : `too coarse (min ${g.min_grid})`;
  } catch (e) {
    out.textContent = (e as Error).message;
  }
}

async function loadGeometry(): Promise<void> {
  const previous = model.faceCount ? selectionJson() : null;
  const f = await api.frame('/api/geometry');
  inputFaces = f.header.input_faces;
  faceInput = f.arrays.face_input as Int32Array;
  model.setGeometry(f.arrays.positions as Float32Array, f.arrays.faces as Uint32Array);
  remesh.framed = false;
  const nv = (f.arrays.positions as Float32Array).length / 3, F = model.faces;
  const count = new Uint32Array(nv);
  for (const v of F) count[v]++;
  vertexFaces = Array.from(count, (c) => new Uint32Array(c));
  count.fill(0);
  for (let t = 0; t < F.length; ++t) vertexFaces[F[t]][count[F[t]]++] = Math.floor(t / 3);
  if (previous) applySelection(previous);
  else selectionChanged();
  undo.length = redo.length = 0;
}

async function loadMaps(): Promise<void> {
  delete maps.initial;
  delete maps.assisted;
  for (const w of ['initial', 'assisted'] as Which[]) {
    if (!state[w]) continue;
    const f = await api.frame('/api/uv', { which: w });
    maps[w] = { uv: f.arrays.uv as Float32Array, stretch: f.arrays.stretch as Float32Array, metrics: f.header.metrics };
  }
  setWhich(maps.assisted && which === 'assisted' ? 'assisted' : 'initial');
}

async function refreshAll(): Promise<void> {
  applyState(await api.get('/api/state'));
  if (state.model) await loadGeometry();
  await loadMaps();
}

// ---- jobs ---------------------------------------------------------------------------------------

async function runJob(path: string, body: Json): Promise<Json> {
  let job = await api.post(path, body);
  const panel = $('job');
  panel.hidden = false;
  state.job = job;
  while (job.state === 'running') {
    $('job-kind').textContent = job.kind;
    $('job-stage').textContent = job.stage;
    $<HTMLProgressElement>('job-progress').value = job.progress;
    await new Promise((r) => setTimeout(r, 120));
    job = await api.get('/api/job');
    state.job = job;
  }
  panel.hidden = true;
  if (job.state === 'failed') throw new ApiError(0, `${job.kind} failed: ${job.error}`);
  if (job.state === 'cancelled') throw new ApiError(0, `${job.kind} ${job.error}`);
  status(`${job.kind} done in ${Math.round(job.elapsed_ms)} ms`);
  return job;
}

$('cancel').addEventListener('click', () => guarded(async () => void (await api.post('/api/job/cancel'))));

$('run-param').addEventListener('click', () =>
  guarded(async () => {
    await runJob('/api/jobs/param', { domain: $<HTMLSelectElement>('domain').value, grid: parseInt($<HTMLSelectElement>('grid').value) });
    applyState(await api.get('/api/state'));
    await loadGeometry();  // chord splits may have added faces
    which = 'initial';
    await loadMaps();
  }),
);

$('run-assist').addEventListener('click', () =>
  guarded(async () => {
    // Empty count fields leave the core's defaults in force (the front end holds none).
    const counts: Record<string, number> = {};
    for (const [id, key] of [['global-steps', 'global_steps'], ['sweeps', 'sweeps']] as const) {
      const v = parseInt($<HTMLInputElement>(id).value);
      if (Number.isFinite(v) && v >= 0) counts[key] = v;
    }
    await runJob('/api/jobs/assist', {
      solver: $<HTMLSelectElement>('solver').value,
      strength: parseFloat($<HTMLInputElement>('strength').value) || 1,
      ...counts,
      selection: selectionJson(),
    });
    applyState(await api.get('/api/state'));
    which = 'assisted';
    await loadMaps();
  }),
);

$('remesh-grid').addEventListener('change', () => void showGridFit());
$('run-remesh').addEventListener('click', () =>
  guarded(async () => {
    if (which === 'assisted' && state.assisted?.preview) await api.post('/api/selection', selectionJson());
    await runJob('/api/jobs/remesh', { which, grid: parseInt($<HTMLInputElement>('remesh-grid').value) });
    applyState(await api.get('/api/state'));
    await showRemesh();
    renderMetrics();
  }),
);

// ---- loading meshes -----------------------------------------------------------------------------

async function openFile(file: File): Promise<void> {
  status(`uploading ${file.name} (${(file.size / 1e6).toFixed(1)} MB)…`);
  applyState(await api.upload(file, file.name));
  await loadGeometry();
  await loadMaps();
  status(`${file.name} loaded`);
}

$<HTMLInputElement>('file').addEventListener('change', (e) => {
  const f = (e.target as HTMLInputElement).files?.[0];
  if (f) void guarded(() => openFile(f));
  (e.target as HTMLInputElement).value = '';
});
document.addEventListener('dragover', (e) => {
  e.preventDefault();
  document.body.classList.add('dragging');
});
document.addEventListener('dragleave', (e) => {
  if (!e.relatedTarget) document.body.classList.remove('dragging');
});
document.addEventListener('drop', (e) => {
  e.preventDefault();
  document.body.classList.remove('dragging');
  const f = e.dataTransfer?.files?.[0];
  if (f) void guarded(() => openFile(f));
});
$('generate').addEventListener('click', () =>
  guarded(async () => {
    applyState(await api.post('/api/generate', { shape: $<HTMLSelectElement>('shape').value, n: parseInt($<HTMLInputElement>('shape-n').value) || 30 }));
    await loadGeometry();
    await loadMaps();
  }),
);

// ---- the rest of the controls -------------------------------------------------------------------

$<HTMLInputElement>('radius').addEventListener('input', (e) => ($('radius-v').textContent = (e.target as HTMLInputElement).value));
$('grow').addEventListener('click', () => growShrink(true));
$('shrink').addEventListener('click', () => growShrink(false));
$('undo').addEventListener('click', () => restore(undo, redo));
$('redo').addEventListener('click', () => restore(redo, undo));
$('clear').addEventListener('click', () => {
  pushUndo();
  model.labels.fill(NONE);
  selectionChanged();
  uvView.draw();
  schedulePreview();
});
document.addEventListener('keydown', (e) => {
  if (!(e.ctrlKey || e.metaKey)) return;
  if (e.key === 'z') restore(undo, redo), e.preventDefault();
  if (e.key === 'y') restore(redo, undo), e.preventDefault();
});
$('sharp').addEventListener('click', () =>
  guarded(async () => {
    const r = await api.post('/api/sharp', { angle: parseFloat($<HTMLInputElement>('sharp-angle').value) });
    pushUndo();
    applySelection(r, true);
    uvView.draw();
    schedulePreview();
  }),
);
for (const el of document.querySelectorAll<HTMLInputElement>('input[name=which]'))
  el.addEventListener('change', () => setWhich(el.value as Which));
$<HTMLSelectElement>('surface').addEventListener('change', (e) => model.setSurface((e.target as HTMLSelectElement).value as Surface));
$<HTMLSelectElement>('uv-color').addEventListener('change', (e) => {
  uvView.colorBy = (e.target as HTMLSelectElement).value as 'regions' | 'stretch';
  uvView.draw();
});
model.controls.addEventListener('change', () => {
  remesh.camera.position.copy(model.camera.position);
  remesh.controls.target.copy(model.controls.target);
  remesh.camera.near = model.camera.near;
  remesh.camera.far = model.camera.far;
  remesh.camera.updateProjectionMatrix();
  remesh.controls.update();
});

function download(params: Record<string, string>): void {
  const a = document.createElement('a');
  a.href = api.url('/api/export', params);
  a.download = '';
  document.body.appendChild(a);
  a.click();
  a.remove();
}
async function checkedDownload(params: Record<string, string>): Promise<void> {
  // Ask first so that a refusal shows as a message instead of a broken download.
  const res = await fetch(api.url('/api/export', params), { method: 'GET' });
  if (!res.ok) throw new ApiError(res.status, (await res.json()).error);
  download(params);
}
$('export-obj').addEventListener('click', () => guarded(() => checkedDownload({ what: 'obj', which })));
$('export-gi').addEventListener('click', () => guarded(() => checkedDownload({ what: 'gi_png', which })));
$('export-remesh').addEventListener('click', () => guarded(() => checkedDownload({ what: 'remesh', which })));
$('export-selection').addEventListener('click', () =>
  guarded(async () => {
    await api.post('/api/selection', selectionJson());
    download({ what: 'selection' });
  }),
);
$<HTMLInputElement>('import-selection').addEventListener('change', (e) => {
  const input = e.target as HTMLInputElement;
  const f = input.files?.[0];
  input.value = '';
  if (!f) return;
  void guarded(async () => {
    let parsed: Json;
    try {
      parsed = JSON.parse(await f.text());
    } catch {
      throw new ApiError(400, `${f.name}: not JSON`);
    }
    const sel = await api.post('/api/selection', parsed);  // the server validates ids and keys
    pushUndo();
    applySelection(sel);
    uvView.draw();
    schedulePreview();
    status(`imported ${sel.adjust.length} R_a and ${sel.fixed.length} R_f faces`);
  });
});

void guarded(async () => {
  applyState(await api.start());
  await refreshAll();
  stats.ready = true;
  status('ready');
});
