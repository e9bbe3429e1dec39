// uvbrush's painting interface: paint R_a / R_f on the model, run the initial and assisted maps
// on the server, compare any two result slots (initial, descent, spring, live preview) side by
// side, export. Every rule and default is the server's (the core's): this file parses, asks and
// draws.
import './style.css';
import * as THREE from 'three';
import { Api, ApiError, Frame, Json } from './api';
import { ADJUST, CAMERA_HELP, View3D, orbitAround, DENSITY_LOG2_RANGE, FIXED, ModelView, NONE, REGION_RGB, RemeshView, STRETCH_LOG2_RANGE, Surface, UpAxis, densityRgb, stretchRgb } from './viewer';
import type { Seams } from './viewer';
import { UvColour, UvView } from './uvview';

type Slot = 'initial' | 'descent' | 'spring' | 'preview';
const SLOTS: Slot[] = ['initial', 'descent', 'spring', 'preview'];
const SLOT_LABEL: Record<Slot, string> = { initial: 'initial', descent: 'assisted (descent)', spring: 'assisted (spring)', preview: 'live preview' };
interface MapData { uv: Float32Array; stretch: Float32Array | null; density: Float32Array | null; metrics: Json }

const $ = <T extends HTMLElement = HTMLElement>(id: string) => document.getElementById(id) as T;

const api = new Api();
const model = new ModelView($<HTMLCanvasElement>('model'));
const modelB = new ModelView($<HTMLCanvasElement>('model-b'));
const remesh = new RemeshView($<HTMLCanvasElement>('remesh'));
const uvView = new UvView($<HTMLCanvasElement>('uv'));
const uvViewB = new UvView($<HTMLCanvasElement>('uv-b'));

// ---- per-mesh state (reset by resetMeshState whenever another mesh is loaded or generated) ----
let state: Json = {};
let faceInput: Int32Array<ArrayBufferLike> = new Int32Array();
let inputFaces = 0;
let vertexFaces: Uint32Array[] = [];
let maps: Partial<Record<Slot, MapData>> = {};
let seams: Seams | null = null;
let uvFaces: Uint32Array | null = null;  // the initial map's UV faces (3 wedges per face)
let mapGeneration = 0;
let lastRun: Slot | null = null;
let reloading = false;  // a new mesh or initial map is being fetched: no preview of the old one starts  // the last solver run (descent / spring): what "after" shows before a preview  // a new mesh or initial map: a preview still in flight is dropped
let show: Slot = 'initial';
let compare: Slot | '' = '';
let undo: Int8Array[] = [], redo: Int8Array[] = [];
let jobRunning = false;

/** Figures and hooks the end-to-end tests read (window.uvbrush). */
const stats = {
  paintSegmentsMs: [] as number[],
  previewMs: [] as number[],
  previews: 0,
  ready: false,
  lastError: '',
  meshLoads: 0,
  up: 'y',
};
const hooks = {
  /** Where face f's centroid appears on the model canvas, if the face is visible there. */
  screenOfFace(f: number): { x: number; y: number } | null {
    const F = model.faces, P = model.positions;
    const c = new THREE.Vector3();
    for (let k = 0; k < 3; ++k) c.add(new THREE.Vector3(P[3 * F[3 * f + k]], P[3 * F[3 * f + k] + 1], P[3 * F[3 * f + k] + 2]));
    c.divideScalar(3).project(model.camera);
    const r = model.canvas.getBoundingClientRect();
    const x = r.left + ((c.x + 1) / 2) * r.width, y = r.top + ((1 - c.y) / 2) * r.height;
    if (x < r.left + 4 || x > r.right - 4 || y < r.top + 4 || y > r.bottom - 4) return null;
    const hit = model.pick(x, y);
    return hit && hit.face === f ? { x, y } : null;
  },
  /** Where face f's UV centroid appears on the UV canvas. */
  uvScreenOfFace(f: number): { x: number; y: number } | null {
    const uv = uvView.uv;
    if (!uv) return null;
    const u = (uv[6 * f] + uv[6 * f + 2] + uv[6 * f + 4]) / 3, v = (uv[6 * f + 1] + uv[6 * f + 3] + uv[6 * f + 5]) / 3;
    return uvView.screenOf(u, v);
  },
  /** The UV point under a client position of the UV canvas. */
  uvAt(x: number, y: number): number[] {
    return uvView.uvAt(x, y).toArray();
  },
  displayFacesOfInput(ids: number[]): number[] {
    const want = new Set(ids), out: number[] = [];
    for (let f = 0; f < faceInput.length; ++f) if (want.has(faceInput[f])) out.push(f);
    return out;
  },
  view(): Json {
    return {
      show, compare, split: !$('model-b').hidden,
      camera: model.camera.position.toArray(), target: model.controls.target.toArray(), up: model.camera.up.toArray(),
      modelB: modelB.camera.position.toArray(),
      uvZoom: uvView.zoom, uvCenter: uvView.center.toArray(), uvEdges: uvView.edgesShown,
      hoverModel: model.hovered, hoverUv: uvView.hovered,
      seamsModel: model.seamCount, seamsUv: uvView.seamSegments,
      labels: [...model.labels].reduce((n, x) => n + +(x !== NONE), 0),
      undo: undo.length, faces: model.faceCount,
      box: [model.box.min.toArray(), model.box.max.toArray()],
    };
  },
  /** Painted input faces (ids of the mesh as loaded, which a re-map does not renumber). */
  inputCounts(): { adjust: number; fixed: number } {
    const s = selectionJson();
    return { adjust: s.adjust.length, fixed: s.fixed.length };
  },
  /** Centroids of the faces in each region (the mirror test). */
  regionCentroids(): { adjust: number[][] } {
    const out: number[][] = [], F = model.faces, P = model.positions;
    for (let f = 0; f < model.faceCount; ++f) {
      if (model.labels[f] !== ADJUST) continue;
      const c = [0, 0, 0];
      for (let k = 0; k < 3; ++k) for (let d = 0; d < 3; ++d) c[d] += P[3 * F[3 * f + k] + d] / 3;
      out.push(c);
    }
    return { adjust: out };
  },
  frameMs(): Json {
    return { model: model.frameMs.slice(), uv: uvView.frameMs.slice() };
  },
  resetFrameMs(): void {
    model.frameMs.length = uvView.frameMs.length = 0;
    View3D.finishFrames = true;  // from now on a frame's time includes the GPU's work
  },
};
(window as any).uvbrush = Object.assign(stats, hooks);

// ---- formatting ---------------------------------------------------------------------------------

/** A number with `sig` significant digits, plain from 1e-3 to 1e6, else in exponent form. */
function fmt(x: unknown, sig = 4): string {
  if (typeof x !== 'number' || !Number.isFinite(x)) return '—';
  if (x === 0) return '0';
  const a = Math.abs(x);
  if (a >= 1e-3 && a < 1e6) return x.toFixed(Math.min(8, Math.max(0, sig - 1 - Math.floor(Math.log10(a)))));
  return x.toExponential(sig - 1);
}
function fmtMs(ms: unknown): string {
  if (typeof ms !== 'number' || !Number.isFinite(ms)) return '—';
  return ms < 1000 ? `${ms.toFixed(ms < 10 ? 1 : 0)} ms` : `${(ms / 1000).toPrecision(3)} s`;
}
function fmtPct(x: unknown): string {
  return typeof x === 'number' && Number.isFinite(x) ? `${fmt(x, 3)} %` : '—';
}

// ---- messages -----------------------------------------------------------------------------------

let errorTimer = 0;
function showError(e: unknown): void {
  const msg = e instanceof Error ? e.message : String(e);
  stats.lastError = msg;
  const box = $('error');
  status(`failed: ${msg}`);
  box.textContent = msg;
  box.hidden = false;
  clearTimeout(errorTimer);
  errorTimer = window.setTimeout(() => (box.hidden = true), 8000);
}
/** The status line: the running job, or the last result or failure. */
function status(s: string): void {
  const el = $('status');
  el.textContent = s;
  el.title = s;  // the whole text when the line is cut
  if (!s.startsWith('failed')) $('error').hidden = true;  // a later result replaces an old failure's toast
}
async function guarded(f: () => Promise<void>): Promise<void> {
  try {
    await f();
  } catch (e) {
    showError(e);
  } finally {
    updateControls();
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

function regionCounts(): { a: number; f: number } {
  let a = 0, f = 0;
  for (const x of model.labels) (a += +(x === ADJUST)), (f += +(x === FIXED));
  return { a, f };
}

let modelBLabelsDirty = true;  // the split half's region colours are older than the painting
function selectionChanged(faces?: Iterable<number>): void {
  model.recolor(faces);
  if (!$('model-b').hidden) {
    modelB.labels = model.labels;
    modelB.recolor(faces);
  } else {
    modelBLabelsDirty = true;
  }
  const { a, f } = regionCounts();
  $('counts').innerHTML = `R<sub>a</sub> ${a} · R<sub>f</sub> ${f} faces`;
  uvView.labels = uvViewB.labels = model.labels;
  uvView.labelsDirty = uvViewB.labelsDirty = true;  // recoloured at the stroke's end (uvRecolor) or by the next map
  // A stroke segment (`faces` given) changes what the controls allow only when the painting
  // becomes empty or not: the rest of a stroke leaves the DOM's controls alone.
  const painted = a + f > 0;
  if (!faces || painted !== controlsSawPainting) updateControls();
}
let controlsSawPainting = false;  // whether the controls were last set for a painted mesh

function uvRecolor(): void {
  uvView.recolor();
  if (!$('uv-b').hidden) uvViewB.recolor();
}

/** The painting as one label per input face: it survives a re-run initial map (chord splits renumber the display faces). */
function inputLabels(): Int8Array {
  const out = new Int8Array(inputFaces).fill(NONE);
  const l = model.labels;
  for (let f = 0; f < l.length; ++f) if (l[f] !== NONE) out[faceInput[f]] = l[f];
  return out;
}
function setInputLabels(s: Int8Array): void {
  const l = model.labels;
  for (let f = 0; f < l.length; ++f) l[f] = s[faceInput[f]] ?? NONE;
}

function pushUndo(): void {
  undo.push(inputLabels());
  if (undo.length > 100) undo.shift();
  redo.length = 0;
  updateControls();  // Undo becomes possible, Redo not
}

function restore(from: Int8Array[], to: Int8Array[]): void {
  const s = from.pop();
  if (!s) return;
  to.push(inputLabels());
  setInputLabels(s);
  selectionChanged();
  uvRecolor();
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
  uvRecolor();
  schedulePreview();
}

// ---- painting -----------------------------------------------------------------------------------

function tool(): string {
  return (document.querySelector('input[name=tool]:checked') as HTMLInputElement).value;
}
function setTool(t: string): void {
  (document.querySelector(`input[name=tool][value=${t}]`) as HTMLInputElement).checked = true;
  toolChanged();
}
function toolChanged(): void {
  const t = tool();
  for (const v of [model, modelB]) {
    v.canvas.style.cursor = t === 'orbit' ? 'grab' : 'crosshair';
    if (t === 'orbit') v.showBrush(null, 0);
  }
}
function brushRadius(): number {
  return (parseFloat($<HTMLInputElement>('radius').value) / 100) * model.diag;
}
function mirrorAxis(): 'x' | 'y' | 'z' | null {
  const v = $<HTMLSelectElement>('mirror').value;
  return v === 'x' || v === 'y' || v === 'z' ? v : null;
}
/** A face's fixed pseudo-random number in [0, 1) (the soft falloff's stipple). */
function faceHash(f: number): number {
  let h = Math.imul(f ^ 0x9e3779b9, 0x85ebca6b);
  h = Math.imul(h ^ (h >>> 13), 0xc2b2ae35);
  return ((h ^ (h >>> 16)) >>> 0) / 4294967296;
}

let stroke: { last: THREE.Vector3 | null; view: ModelView } | null = null;

/** One stroke segment under the cursor on `view` (either half of the split view: one painting). */
function paintAt(view: ModelView, clientX: number, clientY: number): void {
  const t0 = performance.now();
  const hit = view.pick(clientX, clientY);
  const radius = brushRadius(), axis = mirrorAxis();
  view.showBrush(hit, radius, axis);
  if (!hit || !stroke) return;
  const value = tool() === 'adjust' ? ADJUST : tool() === 'fixed' ? FIXED : NONE;
  const soft = $<HTMLSelectElement>('falloff').value === 'soft';
  const centers = [hit.point];
  if (stroke.last) {
    const d = stroke.last.distanceTo(hit.point), steps = Math.min(32, Math.floor(d / (radius * 0.5)));
    for (let i = 1; i <= steps; ++i) centers.push(stroke.last.clone().lerp(hit.point, i / (steps + 1)));
  }
  stroke.last = hit.point.clone();
  if (axis) for (const c of centers.slice()) centers.push(view.mirror(c, axis));
  const changed: number[] = [];
  for (const c of centers)
    for (const { face, dist } of view.facesInBall(c, radius)) {
      // soft: the outer 40 % of the ball paints a share of its faces that falls to 0 at the rim.
      if (soft && dist > 0.6 * radius && faceHash(face) >= (radius - dist) / (0.4 * radius)) continue;
      if (model.labels[face] !== value) {
        model.labels[face] = value;
        changed.push(face);
      }
    }
  if (changed.length) selectionChanged(changed);
  view.renderNow();
  view.renderer.getContext().finish();  // the measured time includes drawing the frame
  stats.paintSegmentsMs.push(performance.now() - t0);
}

const endStroke = () => {
  if (!stroke) return;
  stroke = null;
  // With the live preview on, the UV view is recoloured when the preview arrives: drawing it now
  // would take the CPU from the server's re-solve (software GL shares the machine's cores).
  if (!schedulePreview()) uvRecolor();
};
for (const view of [model, modelB]) {
  const canvas = view.canvas;
  canvas.addEventListener(
    'pointerdown',
    (e) => {
      // Left paints in a brush tool; Alt+left, right and middle always move the camera.
      if (e.button !== 0 || e.altKey || tool() === 'orbit' || !view.mesh) return;
      e.stopImmediatePropagation();  // capture phase: OrbitControls never sees a painting stroke
      canvas.setPointerCapture(e.pointerId);
      pushUndo();
      stroke = { last: null, view };
      paintAt(view, e.clientX, e.clientY);
    },
    true,
  );
  canvas.addEventListener('pointermove', (e) => {
    if (stroke) return stroke.view === view ? paintAt(view, e.clientX, e.clientY) : undefined;
    if (e.buttons) return;  // the camera is moving
    const hit = view.pick(e.clientX, e.clientY);
    if (tool() !== 'orbit') view.showBrush(hit, brushRadius(), mirrorAxis());
    hoverFace(hit ? hit.face : -1);
  });
  canvas.addEventListener('pointerup', endStroke);
  canvas.addEventListener('pointercancel', endStroke);
  canvas.addEventListener('pointerleave', () => {
    view.showBrush(null, 0);
    hoverFace(-1);
  });
}

/** The face under the cursor, highlighted in the model and the UV views alike. */
function hoverFace(f: number): void {
  if (f === model.hovered && f === uvView.hovered) return;
  for (const v of [model, modelB]) v.highlight(f);
  for (const v of [uvView, uvViewB]) v.highlight(f);
}
uvView.onHover = uvViewB.onHover = (f) => hoverFace(f);

// ---- live preview (spring re-solve into its own slot) -------------------------------------------

let previewBusy = false, previewAgain = false;
/** Starts (or queues) a preview; false when the live preview is off or cannot run. */
function schedulePreview(): boolean {
  if (!$<HTMLInputElement>('live').checked || !maps.initial || jobRunning || reloading || !state.initial?.assist_ready) return false;
  if (previewBusy) {
    previewAgain = true;
    return true;
  }
  void runPreview();
  return true;
}

async function runPreview(): Promise<void> {
  previewBusy = true;
  const t0 = performance.now();
  const gen = mapGeneration;
  try {
    const sel = selectionJson();
    const t1 = performance.now();
    const colours = coloursNeeded(), compact = !colours && uvFaces !== null;
    const f: Frame = await api.postFrame('/api/preview', { strength: parseFloat($<HTMLInputElement>('strength').value) || 1, selection: sel, colours, compact });
    const t2 = performance.now();
    if (gen !== mapGeneration) return;  // another mesh or initial map meanwhile: this preview is of the old one
    if (compact && !uvFaces) return;
    if (compact) {
      // Wedge UVs through the initial map's UV faces (the preview keeps them): a sixth of the bytes.
      const w = f.arrays.wedge_uv as Float32Array, F = uvFaces!, uv = new Float32Array(2 * F.length);
      for (let c = 0; c < F.length; ++c) (uv[2 * c] = w[2 * F[c]]), (uv[2 * c + 1] = w[2 * F[c] + 1]);
      f.arrays.uv = uv;
    }
    maps.preview = mapData(f);
    state.slots = { ...(state.slots ?? {}), preview: f.header.metrics };
    state.assisted_slot = 'preview';
    if (state.remesh) delete state.remesh.preview, delete state.remesh.assisted;  // the server dropped them
    // The preview never replaces the descent or spring result: it shows where the initial map or
    // the preview is shown (unless a split view compares with it), elsewhere only in its metrics
    // column and a split half showing it.
    const before = show;
    if (compare === '' && (show === 'initial' || show === 'preview')) show = 'preview';
    refreshViews(show !== before || show === 'preview');
    if (uvView.labelsDirty) uvRecolor();  // the stroke's labels, when the views show another slot
    const t3 = performance.now();
    model.renderNow();
    model.renderer.getContext().finish();
    const t4 = performance.now();
    stats.previewMs.push(t4 - t0);
    const rt = performance.getEntriesByType('resource').filter((e) => e.name.includes('/api/preview')).pop() as PerformanceResourceTiming | undefined;
    performance.clearResourceTimings();
    (stats as any).previewParts = { selection: t1 - t0, request: t2 - t1, wait: rt ? rt.responseStart - rt.requestStart : null, download: rt ? rt.responseEnd - rt.responseStart : null, connect: rt ? rt.requestStart - rt.startTime : null, server: f.header.server_ms, views: t3 - t2, render: t4 - t3 };
    stats.previews++;
    const pm = f.header.metrics ?? {};
    status(`preview in ${fmtMs(t4 - t0)}${pm.adjust?.faces ? `: R_a density ${fmt(pm.adjust.density_after, 3)}` : ''}`);
  } catch (e) {
    showError(e);
  } finally {
    previewBusy = false;
    if (previewAgain) {
      previewAgain = false;
      schedulePreview();  // its checks again: the live box, a running job, a new mesh
    }
  }
}

// ---- views --------------------------------------------------------------------------------------

function mapData(f: Frame): MapData {
  return { uv: f.arrays.uv as Float32Array, stretch: (f.arrays.stretch as Float32Array) ?? null, density: (f.arrays.density as Float32Array) ?? null, metrics: f.header.metrics };
}
/** Whether a view colours by stretch or texel density (the preview leaves them out otherwise). */
function coloursNeeded(): boolean {
  const kinds = [$<HTMLSelectElement>('surface').value, $<HTMLSelectElement>('uv-color').value];
  return kinds.includes('stretch') || kinds.includes('density');
}
/** A slot shown with stretch or density colours that came without them is fetched whole. */
async function ensureColours(): Promise<void> {
  if (!coloursNeeded()) return;
  for (const s of [show, compare] as (Slot | '')[])
    if (s && maps[s] && !maps[s]!.stretch) maps[s] = mapData(await api.frame('/api/uv', { which: s }));
  refreshViews(false);
}

function slotsPresent(): Slot[] {
  return SLOTS.filter((s) => maps[s]);
}

/** Shows `show` (and `compare` in the split halves) in every view. */
function refreshViews(remeshToo = true): void {
  if (!maps[show]) show = 'initial';
  if (compare && !maps[compare]) compare = '';
  const m = maps[show];
  model.setUv(m ? m.uv : null, m ? m.stretch : null, m ? m.density : null);
  uvView.set(m ? m.uv : null, m ? m.stretch : null, model.labels, m ? m.density : null);
  $('uv-empty').hidden = !!m;
  const split = compare !== '';
  const wasSplit = !$('model-b').hidden;
  $('model-b').hidden = $('uv-b').hidden = !split;
  $('model-fig').classList.toggle('split', split);
  $('uv-fig').classList.toggle('split', split);
  if (split) {
    if (modelB.faceCount !== model.faceCount || modelB.positions !== model.positions) {
      modelB.copyGeometryFrom(model);
      modelB.setSurface(model.surface);
      modelB.setSeams(seams);
      modelB.showSeams(model.seamsVisible);
      syncCamera(model, modelB);
    }
    modelB.labels = model.labels;
    const b = maps[compare as Slot]!;
    modelB.setUv(b.uv, b.stretch, b.density);
    if (modelBLabelsDirty) modelB.recolor();
    modelBLabelsDirty = false;
    uvViewB.setSeams(seams);
    uvViewB.set(b.uv, b.stretch, model.labels, b.density);
    uvViewB.copyView(uvView);
    if (!wasSplit)
      requestAnimationFrame(() => {
        model.resize();  // the halves are narrower: the new aspect first, then the frame that fits it
        modelB.resize();
        model.frameModel();
      });
  }
  const label = (s: Slot) => `${SLOT_LABEL[s]}: L2 ${fmt(maps[s]!.metrics?.L2_stretch)}, ${maps[s]!.metrics?.flipped ?? '?'} flipped`;
  $('model-caption').textContent = m ? `(${SLOT_LABEL[show]}${split ? ` | ${SLOT_LABEL[compare as Slot]}` : ''})` : '';
  $('uv-caption').textContent = m ? `(${label(show)}${split ? ` | ${label(compare as Slot)}` : ''})` : '';
  // The selectors follow.
  const present = slotsPresent();
  const options = (sel: HTMLSelectElement, withNone: boolean, value: string) => {
    sel.innerHTML = (withNone ? ['<option value="">—</option>'] : []).concat(SLOTS.map((s) => `<option value="${s}"${present.includes(s) ? '' : ' disabled'}>${SLOT_LABEL[s]}</option>`)).join('');
    sel.value = value;
  };
  options($<HTMLSelectElement>('show'), false, show);
  options($<HTMLSelectElement>('compare'), true, compare);
  (document.querySelector(`input[name=which][value=${show === 'initial' ? 'initial' : 'assisted'}]`) as HTMLInputElement).checked = true;
  if (remeshToo) void guarded(showRemesh);
  renderMetrics();
  renderLegends();
  updateControls();
}

function syncCamera(from: ModelView | RemeshView, to: ModelView | RemeshView): void {
  to.camera.position.copy(from.camera.position);
  if (!to.camera.up.equals(from.camera.up)) {
    to.camera.up.copy(from.camera.up);
    orbitAround(to.controls, to.camera.up);
  }
  to.controls.target.copy(from.controls.target);
  to.camera.near = from.camera.near;
  to.camera.far = from.camera.far;
  to.camera.updateProjectionMatrix();
  to.controls.update();
}
let syncing = false;
for (const [a, others] of [[model, [modelB, remesh]], [modelB, [model, remesh]]] as const)
  a.controls.addEventListener('change', () => {
    if (syncing || (a === modelB && $('model-b').hidden)) return;
    syncing = true;
    for (const o of others) syncCamera(a, o);
    syncing = false;
  });
uvView.onView = () => uvViewB.copyView(uvView);
uvViewB.onView = () => uvView.copyView(uvViewB);

async function showRemesh(): Promise<void> {
  const s = state.remesh?.[show];
  if (!s) {
    remesh.setMesh(null, null);
    $('remesh-caption').textContent = maps.initial ? (canRemesh() ? `(${SLOT_LABEL[show]}: press Remesh)` : `(${remeshWhyNot()})`) : '';
    return;
  }
  const want = show;
  const f = await api.frame('/api/remesh', { which: want });
  if (want !== show) return;
  remesh.setMesh(f.arrays.positions as Float32Array, f.arrays.faces as Uint32Array);
  $('remesh-caption').textContent = `(${SLOT_LABEL[show]}, ${s.grid}×${s.grid}: ${s.faces} faces, mean Hausdorff ${fmtPct(s.hausdorff?.mean_pct_diag)} of the diagonal)`;
}

function renderMetrics(): void {
  const slots = SLOTS.filter((s) => state.slots?.[s]);
  const S = (s: Slot) => state.slots[s] as Json;
  const R = (s: Slot) => state.remesh?.[s] as Json | undefined;
  // R_a density on the initial map: the density before of the latest assisted map.
  const last = state.assisted_slot as Slot | null;
  const latest = last && state.slots?.[last] ? S(last) : null;
  const diag = (s: Slot) => R(s)?.hausdorff?.diag;
  const rows: [string, string, (s: Slot) => string][] = [
    ['L2 stretch', 'L2', (s) => fmt(S(s).L2_stretch)],
    ['L∞ stretch', 'Linf', (s) => fmt(S(s).Linf_stretch)],
    ['flipped faces', 'flipped', (s) => String(S(s).flipped ?? '—')],
    ['R_a faces', 'adjust_faces', (s) => String((s === 'initial' ? latest?.adjust?.faces : S(s).adjust?.faces) ?? '—')],
    ['R_a density', 'density', (s) => (!(s === 'initial' ? latest : S(s))?.adjust?.faces ? '—' : fmt(s === 'initial' ? latest?.adjust?.density_before : S(s).adjust?.density_after))],
    ['R_a L2 stretch', 'adjust_L2', (s) => (s === 'initial' || !S(s).adjust?.faces ? '—' : fmt(S(s).adjust?.L2_stretch))],
    ['R_f max UV change', 'fixed_change', (s) => (s === 'initial' ? '—' : S(s).fixed?.faces ? fmt(S(s).max_fixed_uv_change) : 'no R_f')],
    ['edge distortion', 'edge', (s) => fmt(S(s).edge_distortion)],
    ['angle distortion', 'angle', (s) => fmt(S(s).angle_distortion)],
    ['area distortion', 'area', (s) => fmt(S(s).area_distortion)],
    ['remesh Hausdorff mean', 'h_mean', (s) => fmtPct(R(s)?.hausdorff?.mean_pct_diag)],
    ['remesh Hausdorff max', 'h_max', (s) => fmtPct(R(s)?.hausdorff?.max_pct_diag)],
    ['remesh Hausdorff mean on R_a', 'h_adjust', (s) => (R(s)?.hausdorff_adjust && diag(s) ? fmtPct((100 * R(s)!.hausdorff_adjust.mean) / diag(s)) : '—')],
    ['solver', 'solver', (s) => (s === 'initial' ? (S(s).from_file ? 'file UVs' : `${S(s).method ?? '—'}`) : `${S(s).solver ?? '—'}${S(s).preview ? ' (preview)' : ''}`)],
    ['time', 'time', (s) => fmtMs(s === 'initial' ? S(s).time_ms : S(s).assist_ms ?? S(s).time_ms)],
  ];
  const table = $('metrics');
  table.querySelector('thead')!.innerHTML = `<tr><th></th>${slots.map((s) => `<th data-slot="${s}" title="${SLOT_LABEL[s]}">${s}</th>`).join('')}</tr>`;
  table.querySelector('tbody')!.innerHTML = rows
    .map(([label, key, cell]) => `<tr><td>${label}</td>${slots.map((s) => `<td data-key="${s}.${key}">${cell(s)}</td>`).join('')}</tr>`)
    .join('');
  const warnings = slots.flatMap((s) => ((S(s).warnings ?? []) as string[]).map((w) => `${SLOT_LABEL[s]}: ${w}`));
  $('warnings').textContent = warnings.join(' · ');
}

// ---- legends ------------------------------------------------------------------------------------

function scaleLegend(title: string, rgb: (x: number) => [number, number, number], range: [number, number], extra: string, step = 0.5): string {
  const stops: string[] = [], ticks: string[] = [];
  for (let i = 0; i <= 12; ++i) {
    const t = range[0] + ((range[1] - range[0]) * i) / 12, c = rgb(2 ** t);
    stops.push(`rgb(${Math.round(c[0] * 255)},${Math.round(c[1] * 255)},${Math.round(c[2] * 255)}) ${((100 * i) / 12).toFixed(1)}%`);
  }
  for (let t = range[0]; t <= range[1] + 1e-9; t += step) {
    const x = 2 ** t;
    const label = t === range[0] ? `≤${fmt(x, 2)}` : t === range[1] ? `≥${fmt(x, 2)}` : fmt(x, 2);
    ticks.push(`<span style="left:${((100 * (t - range[0])) / (range[1] - range[0])).toFixed(1)}%">${label}</span>`);
  }
  return `<span class="title">${title}</span><span class="scale"><span class="bar" style="background:linear-gradient(to right,${stops.join(',')})"></span><span class="ticks">${ticks.join('')}</span></span><span class="note">${extra}</span>`;
}
function regionLegend(): string {
  const sw = (v: number, name: string) => {
    const c = REGION_RGB[v];
    return `<span class="swatch" style="background:rgb(${c.map((x) => Math.round(x * 255)).join(',')})"></span>${name}`;
  };
  return `<span>${sw(ADJUST, 'R<sub>a</sub>')} ${sw(FIXED, 'R<sub>f</sub>')} ${sw(NONE, 'unpainted')}</span>`;
}
function legendFor(kind: string): string {
  if (kind === 'stretch') return scaleLegend('per-face L2 stretch', stretchRgb, STRETCH_LOG2_RANGE, 'log scale; 1 = the mesh mean; red: under-sampled; black: flipped');
  if (kind === 'density') return scaleLegend('texel density', densityRgb, DENSITY_LOG2_RANGE, 'UV-area share / surface-area share, log scale; green: more texels', 1);
  return regionLegend();
}
function renderLegends(): void {
  const surface = $<HTMLSelectElement>('surface').value;
  const m = maps[show];
  $('model-legend').innerHTML = surface === 'checker' ? (m ? `${regionLegend()}<span class="note">checker: ${$<HTMLInputElement>('checker').value} squares per UV unit</span>` : regionLegend()) : legendFor(surface);
  $('uv-legend').innerHTML = m ? legendFor($<HTMLSelectElement>('uv-color').value) : '';
  $('uv-legend').hidden = !m;
}

// ---- controls that cannot work are disabled, with the reason ------------------------------------

function canRemesh(): boolean {
  return remeshWhyNot() === '';
}
function remeshWhyNot(): string {
  if (!state.model) return 'load a mesh first';
  if (!maps.initial) return 'run the initial map first';
  if (state.initial?.geometry_image) return `no geometry image: ${state.initial.geometry_image}`;  // the core's reason
  return '';
}
function setEnabled(id: string, why: string, title = ''): void {
  const el = $<HTMLButtonElement | HTMLInputElement | HTMLSelectElement>(id);
  el.disabled = why !== '';
  el.title = why || title;
  el.closest('label')?.classList.toggle('disabled', why !== '');
}
function updateControls(): void {
  const busy = jobRunning ? 'wait: a job is running' : '';
  const noMesh = state.model ? '' : 'load or generate a mesh first';
  const noMap = maps.initial ? '' : 'run the initial map first';
  const { a, f } = regionCounts();
  controlsSawPainting = a + f > 0;
  const painted = a + f > 0 ? '' : 'nothing is painted';
  setEnabled('run-param', busy || noMesh, 'cut, then map onto the square or circle');
  setEnabled('run-adopt', busy || noMesh || (state.model?.has_uv ? '' : 'this mesh has no UVs of its own (OBJ vt, glTF TEXCOORD_0, PLY s t)'), 'use the file\'s own UVs as the initial map (one chart on the square)');
  setEnabled('run-assist', busy || noMesh || noMap || (state.initial?.assist_ready === false ? 'this map cannot be assisted (it has several parts or flipped faces)' : '') || (painted ? 'paint R_a or R_f first' : ''), '');
  setEnabled('run-remesh', busy || remeshWhyNot() || gridWhyNot, 'geometry-image remesh of the shown map');
  setEnabled('remesh-grid', remeshWhyNot());
  for (const id of ['grow', 'shrink', 'clear']) setEnabled(id, noMesh || painted);
  setEnabled('undo', undo.length ? '' : 'nothing to undo', 'Ctrl+Z');
  setEnabled('redo', redo.length ? '' : 'nothing to redo', 'Ctrl+Shift+Z or Ctrl+Y');
  setEnabled('sharp', noMesh);
  setEnabled('export-obj', noMesh || (maps[show] ? '' : 'run the initial map first'), `the ${SLOT_LABEL[show]} map as an OBJ with UVs`);
  const remeshed = remeshWhyNot() || (state.remesh?.[show] ? '' : `remesh the ${SLOT_LABEL[show]} map first`);
  setEnabled('export-gi', noMesh || remeshed, 'the geometry image as a 16-bit PNG');
  setEnabled('export-remesh', noMesh || remeshed, 'the remesh as an OBJ');
  setEnabled('export-selection', noMesh || painted);
  setEnabled('import-selection', noMesh);
  $('import-label').classList.toggle('disabled', !!noMesh);
  $('import-label').title = noMesh;
  const afterRadio = document.querySelector('input[name=which][value=assisted]') as HTMLInputElement;
  afterRadio.disabled = slotsPresent().every((s) => s === 'initial');
  afterRadio.parentElement!.title = afterRadio.disabled ? 'no assisted map yet: paint (live preview) or run the assisted map' : '';
  for (const t of document.querySelectorAll<HTMLInputElement>('input[name=tool]')) t.disabled = !!noMesh;
  setEnabled('checker', $<HTMLSelectElement>('surface').value === 'checker' ? '' : 'the surface is not the checkerboard');
  const solver = $<HTMLSelectElement>('solver').value;
  $('solver-note').textContent = solver === 'spring'
    ? 'spring: one linear re-solve; R_f is held as a constraint (its UVs do not move), and a step that would fold a triangle is shortened'
    : 'descent: random-descent optimizer; R_f is frozen and no step may flip a triangle';
}

// ---- state from the server ----------------------------------------------------------------------

function applyState(s: Json): void {
  state = s;
  const m = s.model;
  $('mesh-info').textContent = m
    ? `${m.name}: ${m.vertices} V, ${m.faces} F, genus ${m.genus ?? '?'}, ${m.boundary_loops ?? '?'} boundary loops${m.has_uv ? ', own UVs' : ''}${m.repairs?.length ? ' (' + m.repairs.join('; ') + ')' : ''}`
    : 'drop a mesh file anywhere, or open / generate one';
  const input = $<HTMLInputElement>('remesh-grid');
  const i = s.initial;
  // Any n: the server (core's GridSupport) says which sizes this map serves as it is and which it
  // re-quantises; the list only suggests some.
  const options: number[] = i && i.domain === 'square' && Array.isArray(i.grids) ? i.grids : [];
  $('remesh-grids').innerHTML = options.map((n) => `<option value="${n}"></option>`).join('');
  if (!input.value || !(parseInt(input.value) >= 2)) input.value = i && options.includes(i.grid) ? String(i.grid) : options.length ? String(options[0]) : '';
  if (options.length) void showGridFit();
  else $('grid-fit').textContent = '';
}

// How the map serves the chosen size, as the server says.
let gridWhyNot = '';  // the server's answer for the chosen n: '' when it can be made
let gridAsk = 0;  // the latest /api/grids question (older answers are dropped)
async function showGridFit(): Promise<void> {
  const raw = $<HTMLInputElement>('remesh-grid').value.trim();
  const out = $('grid-fit');
  if (!state?.initial || state.initial.geometry_image) {
    out.textContent = '';
    gridWhyNot = '';
    return updateControls();
  }
  const ask = ++gridAsk;
  try {
    const g = await api.get('/api/grids', { n: raw });  // the server checks the number too
    if (ask !== gridAsk) return;  // a later keystroke asked again
    gridWhyNot = g.fit === 'too coarse' ? `n = ${g.n} is too coarse for this cut (the smallest is ${g.min_grid})` : g.allowed === false ? `n = ${g.n} is more than this server makes (at most ${g.max_grid})` : '';
    out.textContent = g.fit === 'exact' ? 'exact fit' : g.fit === 'requantize' ? 're-quantised' : gridWhyNot;
  } catch (e) {
    if (ask !== gridAsk) return;
    gridWhyNot = (e as Error).message;
    out.textContent = gridWhyNot;
  }
  updateControls();
}

/** Everything that belongs to one mesh goes: selection, undo stack, maps, seams, remesh, views. */
function resetMeshState(): void {
  ++mapGeneration;
  $<HTMLInputElement>('remesh-grid').value = '';  // the next map suggests its own size
  gridWhyNot = '';
  maps = {};
  seams = null;
  uvFaces = null;
  lastRun = null;
  show = 'initial';
  compare = '';
  undo = [];
  redo = [];
  stroke = null;
  previewAgain = false;
  remesh.setMesh(null, null);
  uvView.setSeams(null);
  uvViewB.setSeams(null);
  uvView.resetView();
  hoverFace(-1);
}

/** The display mesh; `keepSelection` carries the painting over (the same mesh re-mapped, with chord splits). */
async function loadGeometry(keepSelection: boolean): Promise<void> {
  const previous = keepSelection && model.faceCount ? selectionJson() : null;
  const f = await api.frame('/api/geometry');
  inputFaces = f.header.input_faces;
  faceInput = f.arrays.face_input as Int32Array;
  model.setGeometry(f.arrays.positions as Float32Array, f.arrays.faces as Uint32Array, keepSelection);
  if (!keepSelection) applyUp();
  const nv = (f.arrays.positions as Float32Array).length / 3, F = model.faces;
  const count = new Uint32Array(nv);
  for (const v of F) count[v]++;
  vertexFaces = Array.from(count, (c) => new Uint32Array(c));
  count.fill(0);
  for (let t = 0; t < F.length; ++t) vertexFaces[F[t]][count[F[t]]++] = Math.floor(t / 3);
  uvView.shades = uvViewB.shades = model.faceShades();
  if (previous) applySelection(previous);
  else selectionChanged();
}

async function loadMaps(): Promise<void> {
  maps = {};
  seams = null;
  uvFaces = null;
  for (const s of SLOTS) {
    if (!state.slots?.[s]) continue;
    const f = await api.frame('/api/uv', { which: s });
    maps[s] = mapData(f);
    if (s === 'initial' && f.arrays.seam_sides) seams = { sides: f.arrays.seam_sides as Int32Array, path: f.arrays.seam_path as Int32Array };
    if (s === 'initial') uvFaces = (f.arrays.uv_faces as Uint32Array) ?? null;
  }
  model.setSeams(seams);
  modelB.setSeams(seams);
  uvView.setSeams(seams);
  uvViewB.setSeams(seams);
  refreshViews();
  void showGridFit();
}

/** A new mesh on the server (upload or generate): every per-mesh state starts afresh. */
async function newMesh(s: Json): Promise<void> {
  resetMeshState();
  reloading = true;
  try {
    applyState(s);
    await loadGeometry(false);
    await loadMaps();
  } finally {
    reloading = false;
    ++mapGeneration;
  }
  stats.meshLoads++;
}

async function refreshAll(): Promise<void> {
  applyState(await api.get('/api/state'));
  if (state.model) await loadGeometry(false);
  await loadMaps();
}

// ---- up axis ------------------------------------------------------------------------------------

function applyUp(): void {
  const choice = $<HTMLSelectElement>('up').value;
  // auto: the server's suggestion for this mesh (from its bounding box).
  const up: UpAxis = choice === 'auto' ? (state.model?.up === 'z' ? 'z' : 'y') : (choice as UpAxis);
  model.setUp(up);  // the split half and the remesh follow its camera
  $<HTMLSelectElement>('up').title = `up: ${up.toUpperCase()}${choice === 'auto' ? ' (auto: the server suggests it from the bounding box)' : ''}`;
  stats.up = up;
}
$('up').addEventListener('change', () => applyUp());

// ---- jobs ---------------------------------------------------------------------------------------

async function runJob(path: string, body: Json): Promise<Json> {
  let job = await api.post(path, body);
  const panel = $('job');
  panel.hidden = false;
  jobRunning = true;
  updateControls();
  try {
    while (job.state === 'running') {
      $('job-kind').textContent = job.kind;
      $('job-stage').textContent = job.stage;
      $<HTMLProgressElement>('job-progress').value = job.progress;
      status(`${job.kind}: ${job.stage || 'starting'} (${Math.round(100 * job.progress)} %)`);
      await new Promise((r) => setTimeout(r, 120));
      job = await api.get('/api/job');
    }
  } finally {
    panel.hidden = true;
    jobRunning = false;
  }
  if (job.state === 'failed') throw new ApiError(0, `${job.kind} failed: ${job.error}`);
  if (job.state === 'cancelled') throw new ApiError(0, `${job.kind} ${job.error}`);
  const r = job.result ?? {};
  const detail = job.kind === 'remesh' ? `mean Hausdorff ${fmtPct(r.hausdorff?.mean_pct_diag)} of the diagonal` : `L2 ${fmt(r.L2_stretch)}, ${r.flipped ?? 0} flipped`;
  status(`${job.kind} done in ${fmtMs(job.elapsed_ms)}: ${detail}`);
  return job;
}

$('cancel').addEventListener('click', () => guarded(async () => void (await api.post('/api/job/cancel'))));

async function afterInitialMap(): Promise<void> {
  ++mapGeneration;
  lastRun = null;
  reloading = true;
  try {
    applyState(await api.get('/api/state'));
    await loadGeometry(true);  // chord splits may have added faces; the painting stays
    show = 'initial';
    compare = '';
    await loadMaps();
  } finally {
    reloading = false;
    ++mapGeneration;
  }
}
$('run-param').addEventListener('click', () =>
  guarded(async () => {
    await runJob('/api/jobs/param', { domain: $<HTMLSelectElement>('domain').value, grid: parseInt($<HTMLSelectElement>('grid').value) });
    await afterInitialMap();
  }),
);
$('run-adopt').addEventListener('click', () =>
  guarded(async () => {
    await runJob('/api/jobs/param', { init: 'file' });
    await afterInitialMap();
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
    const solver = $<HTMLSelectElement>('solver').value as Slot;
    await runJob('/api/jobs/assist', {
      solver,
      strength: parseFloat($<HTMLInputElement>('strength').value) || 1,
      ...counts,
      selection: selectionJson(),
    });
    applyState(await api.get('/api/state'));
    show = lastRun = solver;
    await loadMaps();
  }),
);

$('remesh-grid').addEventListener('change', () => void showGridFit());
$('remesh-grid').addEventListener('input', () => void showGridFit());
$('run-remesh').addEventListener('click', () =>
  guarded(async () => {
    if (show !== 'initial') await api.post('/api/selection', selectionJson());  // R_a's distances are of the painted faces
    await runJob('/api/jobs/remesh', { which: show, grid: parseInt($<HTMLInputElement>('remesh-grid').value) });
    applyState(await api.get('/api/state'));
    await showRemesh();
    renderMetrics();
  }),
);

// ---- loading meshes -----------------------------------------------------------------------------

async function openFile(file: File): Promise<void> {
  status(`uploading ${file.name} (${(file.size / 1e6).toFixed(1)} MB)…`);
  try {
    const s = await api.upload(file, file.name);
    status(`reading ${file.name}…`);
    await newMesh(s);
  } catch (e) {
    throw new ApiError(0, `could not open ${file.name}: ${(e as Error).message}`);
  }
  status(`${file.name} loaded: ${state.model?.faces} faces`);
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
    const shape = $<HTMLSelectElement>('shape').value;
    status(`generating ${shape}…`);
    const raw = $<HTMLInputElement>('shape-n').value.trim(), n = Number(raw);  // the server says what is out of range
    await newMesh(await api.post('/api/generate', { shape, n: raw === '' || !Number.isFinite(n) ? 30 : n }));
    status(`${state.model?.name} generated: ${state.model?.faces} faces`);
  }),
);

// ---- the rest of the controls -------------------------------------------------------------------

const radius = $<HTMLInputElement>('radius');
radius.addEventListener('input', () => ($('radius-v').textContent = radius.value));
function stepRadius(d: number): void {
  radius.value = String(Math.min(parseFloat(radius.max), Math.max(parseFloat(radius.min), parseFloat(radius.value) + d)));
  $('radius-v').textContent = radius.value;
}
$('grow').addEventListener('click', () => growShrink(true));
$('shrink').addEventListener('click', () => growShrink(false));
$('undo').addEventListener('click', () => restore(undo, redo));
$('redo').addEventListener('click', () => restore(redo, undo));
$('clear').addEventListener('click', () => {
  pushUndo();
  model.labels.fill(NONE);
  selectionChanged();
  uvRecolor();
  schedulePreview();
});
for (const t of document.querySelectorAll<HTMLInputElement>('input[name=tool]')) t.addEventListener('change', toolChanged);
$('frame').addEventListener('click', () => model.frameModel());
$('reset-view').addEventListener('click', () => {
  model.resetView();
  uvView.resetView();
});
$('solver').addEventListener('change', () => updateControls());
// A chosen option gives the keyboard back to the shortcuts (a focused select would eat B, N, E, O).
document.addEventListener('change', (e) => {
  if (e.target instanceof HTMLSelectElement || (e.target instanceof HTMLInputElement && e.target.type === 'radio')) e.target.blur();
});
document.addEventListener('keydown', (e) => {
  const target = e.target as HTMLElement;
  const typing = target instanceof HTMLInputElement && target.type !== 'radio' && target.type !== 'checkbox' && target.type !== 'range';
  if (typing || target instanceof HTMLSelectElement || target instanceof HTMLTextAreaElement) return;
  const k = e.key.toLowerCase();
  if (e.ctrlKey || e.metaKey) {
    if (k === 'z' && !e.shiftKey) restore(undo, redo), e.preventDefault();
    else if ((k === 'z' && e.shiftKey) || k === 'y') restore(redo, undo), e.preventDefault();
    return;
  }
  if (e.altKey) return;
  if (k === '[') stepRadius(-0.5);
  else if (k === ']') stepRadius(0.5);
  else if (k === 'b') setTool('adjust');
  else if (k === 'n') setTool('fixed');
  else if (k === 'e') setTool('erase');
  else if (k === 'o') setTool('orbit');
  else if (k === 'f') model.frameModel();
  else if (e.key === 'Home') model.resetView(), uvView.resetView();
  else return;
  e.preventDefault();
});
$('sharp').addEventListener('click', () =>
  guarded(async () => {
    const r = await api.post('/api/sharp', { angle: parseFloat($<HTMLInputElement>('sharp-angle').value) });
    pushUndo();
    applySelection(r, true);
    uvRecolor();
    schedulePreview();
    status(`${r.adjust.length} faces at edges sharper than ${$<HTMLInputElement>('sharp-angle').value}° added to R_a`);
  }),
);
for (const el of document.querySelectorAll<HTMLInputElement>('input[name=which]'))
  el.addEventListener('change', () => {
    show = el.value === 'initial' ? 'initial' : (lastRun && maps[lastRun] ? lastRun : (state.assisted_slot as Slot) ?? slotsPresent().filter((s) => s !== 'initial').pop() ?? 'initial');
    refreshViews();
    void guarded(ensureColours);
  });
$<HTMLSelectElement>('show').addEventListener('change', (e) => {
  show = (e.target as HTMLSelectElement).value as Slot;
  refreshViews();
  void guarded(ensureColours);
});
$<HTMLSelectElement>('compare').addEventListener('change', (e) => {
  compare = (e.target as HTMLSelectElement).value as Slot | '';
  refreshViews(false);
  void guarded(ensureColours);
});
$<HTMLSelectElement>('surface').addEventListener('change', (e) => {
  const s = (e.target as HTMLSelectElement).value as Surface;
  model.setSurface(s);
  modelB.setSurface(s);
  renderLegends();
  void guarded(ensureColours);
});
const checker = $<HTMLInputElement>('checker');
checker.addEventListener('input', () => {
  $('checker-v').textContent = checker.value;
  model.setCheckerScale(parseFloat(checker.value));
  modelB.setCheckerScale(parseFloat(checker.value));
  renderLegends();
});
model.setCheckerScale(parseFloat(checker.value));
modelB.setCheckerScale(parseFloat(checker.value));
$<HTMLSelectElement>('uv-color').addEventListener('change', (e) => {
  uvView.colorBy = uvViewB.colorBy = (e.target as HTMLSelectElement).value as UvColour;
  uvRecolor();
  renderLegends();
  void guarded(ensureColours);
});
$<HTMLInputElement>('seams').addEventListener('change', (e) => {
  const on = (e.target as HTMLInputElement).checked;
  for (const v of [model, modelB]) v.showSeams(on);
  for (const v of [uvView, uvViewB]) v.showSeams(on);
});
$('camera-help').textContent = CAMERA_HELP;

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
  status(`exported the ${SLOT_LABEL[show]} ${params.what === 'obj' ? 'map' : params.what === 'gi_png' ? 'geometry image' : 'remesh'}`);
}
$('export-obj').addEventListener('click', () => guarded(() => checkedDownload({ what: 'obj', which: show })));
$('export-gi').addEventListener('click', () => guarded(() => checkedDownload({ what: 'gi_png', which: show })));
$('export-remesh').addEventListener('click', () => guarded(() => checkedDownload({ what: 'remesh', which: show })));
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
    uvRecolor();
    schedulePreview();
    status(`imported ${sel.adjust.length} R_a and ${sel.fixed.length} R_f faces`);
  });
});

toolChanged();
updateControls();
void guarded(async () => {
  applyState(await api.start());
  await refreshAll();
  stats.ready = true;
  status(state.model ? `${state.model.name} ready` : 'ready: open or generate a mesh');
});
