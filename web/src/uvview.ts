// The UV layout in the unit square (v up), in WebGL: faces filled by region, stretch or texel
// density; triangle edges only where they are more than a few pixels apart; the seams (both mates
// of a cut-path in one colour); the face under the cursor. Wheel zooms toward the cursor, a drag
// pans, a double-click fits the square again.
import * as THREE from 'three';
import { MeshBVH } from 'three-mesh-bvh';
import { NONE, REGION_RGB, View3D, densityRgb, seamRgb, stretchRgb } from './viewer';
import type { Seams } from './viewer';

export type UvColour = 'regions' | 'stretch' | 'density';

/** Edges are drawn when the mean edge is at least this many screen pixels long. */
export const EDGE_MIN_PX = 4;

export class UvView {
  uv: Float32Array | null = null;
  stretch: Float32Array | null = null;
  density: Float32Array | null = null;
  labels: Int8Array = new Int8Array();
  colorBy: UvColour = 'regions';
  seams: Seams | null = null;
  seamsVisible = true;
  readonly renderer: THREE.WebGLRenderer;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.OrthographicCamera(0, 1, 1, 0, -10, 10);
  private fill: THREE.Mesh | null = null;
  private edges: THREE.LineSegments | null = null;
  private edgesDirty = true;
  private seamLines: THREE.LineSegments | null = null;
  private readonly hover: THREE.Mesh;
  private readonly hoverRing: THREE.Mesh;
  private readonly frameBox: THREE.LineLoop;
  private bvh: MeshBVH | null = null;
  private meanEdge = 0;
  /** The view: the UV point at the canvas centre and the zoom (1 = the square fits). */
  center = new THREE.Vector2(0.5, 0.5);
  zoom = 1;
  hovered = -1;
  /** Called after the view moved (the split view's other half follows). */
  onView: (() => void) | null = null;
  /** Called with the face under the cursor (-1 for none). */
  onHover: ((face: number) => void) | null = null;
  private pending = false;
  readonly frameMs: number[] = [];

  constructor(readonly canvas: HTMLCanvasElement) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.scene.background = new THREE.Color(0xfafbfc);
    const sq = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0), new THREE.Vector3(1, 0, 0), new THREE.Vector3(1, 1, 0), new THREE.Vector3(0, 1, 0)]);
    this.frameBox = new THREE.LineLoop(sq, new THREE.LineBasicMaterial({ color: 0x9999aa }));
    this.scene.add(this.frameBox);
    const hg = new THREE.BufferGeometry();
    hg.setAttribute('position', new THREE.BufferAttribute(new Float32Array(9), 3));
    this.hover = new THREE.Mesh(hg, new THREE.MeshBasicMaterial({ color: 0xff00cc, side: THREE.DoubleSide, depthTest: false }));
    this.hover.position.z = 0.3;
    this.hover.visible = false;
    this.scene.add(this.hover);
    // A ring of 10 px around the hovered face (scaled in drawNow): a face of a dense chart is a pixel.
    this.hoverRing = new THREE.Mesh(new THREE.RingGeometry(0.75, 1, 32), new THREE.MeshBasicMaterial({ color: 0xff00cc, side: THREE.DoubleSide, depthTest: false }));
    this.hoverRing.visible = false;
    this.scene.add(this.hoverRing);
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.bindInput();
  }

  private get pxPerUnit(): number {
    return Math.max(1, Math.min(this.canvas.clientWidth, this.canvas.clientHeight) - 24) * this.zoom;
  }

  private resize(): void {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return;
    this.renderer.setSize(w, h, false);
    this.draw();
  }

  /** Fits the unit square. */
  resetView(): void {
    this.center.set(0.5, 0.5);
    this.zoom = 1;
    this.draw();
    this.onView?.();
  }

  /** Shows the same part of the square as `other`. */
  copyView(other: UvView): void {
    this.center.copy(other.center);
    this.zoom = other.zoom;
    this.draw();
  }

  /** The UV point under a canvas position. */
  uvAt(clientX: number, clientY: number): THREE.Vector2 {
    const r = this.canvas.getBoundingClientRect(), s = this.pxPerUnit;
    return new THREE.Vector2(this.center.x + (clientX - r.left - r.width / 2) / s, this.center.y - (clientY - r.top - r.height / 2) / s);
  }
  /** The canvas position of a UV point (client coordinates). */
  screenOf(u: number, v: number): { x: number; y: number } {
    const r = this.canvas.getBoundingClientRect(), s = this.pxPerUnit;
    return { x: r.left + r.width / 2 + (u - this.center.x) * s, y: r.top + r.height / 2 - (v - this.center.y) * s };
  }

  private bindInput(): void {
    const c = this.canvas;
    c.addEventListener('contextmenu', (e) => e.preventDefault());
    c.addEventListener(
      'wheel',
      (e) => {
        if (!this.uv) return;
        e.preventDefault();
        const before = this.uvAt(e.clientX, e.clientY);
        this.zoom = Math.min(4096, Math.max(0.25, this.zoom * Math.exp(-e.deltaY * 0.0015)));
        const after = this.uvAt(e.clientX, e.clientY);
        this.center.add(before.sub(after));  // the point under the cursor stays there
        this.draw();
        this.onView?.();
      },
      { passive: false },
    );
    let drag: { x: number; y: number } | null = null;
    c.addEventListener('pointerdown', (e) => {
      drag = { x: e.clientX, y: e.clientY };
      c.setPointerCapture(e.pointerId);
      c.style.cursor = 'grabbing';
    });
    c.addEventListener('pointermove', (e) => {
      if (drag) {
        const s = this.pxPerUnit;
        this.center.x -= (e.clientX - drag.x) / s;
        this.center.y += (e.clientY - drag.y) / s;
        drag = { x: e.clientX, y: e.clientY };
        this.draw();
        this.onView?.();
        return;
      }
      const f = this.pick(e.clientX, e.clientY);
      if (f !== this.hovered) {
        this.highlight(f);
        this.onHover?.(f);
      }
    });
    const end = () => {
      drag = null;
      c.style.cursor = '';
    };
    c.addEventListener('pointerup', end);
    c.addEventListener('pointercancel', end);
    c.addEventListener('pointerleave', () => {
      if (!drag && this.hovered >= 0) {
        this.highlight(-1);
        this.onHover?.(-1);
      }
    });
    c.addEventListener('dblclick', () => this.resetView());
  }

  set(uv: Float32Array | null, stretch: Float32Array | null, labels: Int8Array, density: Float32Array | null = null): void {
    const same = uv !== null && this.uv !== null && uv.length === this.uv.length;
    this.uv = uv;
    this.stretch = stretch;
    this.density = density;
    this.labels = labels;
    this.bvh = null;
    this.edgesDirty = true;
    if (!uv) {
      this.disposeFill();
      this.setSeamLines();
      this.highlight(-1);
      return this.draw();
    }
    const nf = uv.length / 6;
    if (!same || !this.fill) {
      this.disposeFill();
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(nf * 9), 3));
      g.setAttribute('color', new THREE.BufferAttribute(new Float32Array(nf * 9), 3));
      const index = new Uint32Array(nf * 3);
      for (let i = 0; i < index.length; ++i) index[i] = i;
      g.setIndex(new THREE.BufferAttribute(index, 1));
      this.fill = new THREE.Mesh(g, new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.DoubleSide }));
      this.scene.add(this.fill);
    }
    const p = (this.fill.geometry.getAttribute('position') as THREE.BufferAttribute).array as Float32Array;
    let sum = 0;
    for (let f = 0; f < nf; ++f)
      for (let k = 0; k < 3; ++k) {
        p[9 * f + 3 * k] = uv[6 * f + 2 * k];
        p[9 * f + 3 * k + 1] = uv[6 * f + 2 * k + 1];
        const k2 = (k + 1) % 3;
        if (f % 7 === 0) sum += Math.hypot(uv[6 * f + 2 * k2] - uv[6 * f + 2 * k], uv[6 * f + 2 * k2 + 1] - uv[6 * f + 2 * k + 1]);
      }
    this.meanEdge = sum / Math.max(1, 3 * Math.ceil(nf / 7));
    const pa = this.fill.geometry.getAttribute('position') as THREE.BufferAttribute;
    pa.needsUpdate = true;
    this.fill.geometry.computeBoundingSphere();
    // The regions colouring depends on the labels only (recoloured when they change).
    if (!same || this.colorBy !== 'regions' || this.labelsDirty) this.recolor();
    this.setSeamLines();
    if (this.hovered >= 0) this.highlight(this.hovered);
  }

  private disposeFill(): void {
    for (const o of [this.fill, this.edges]) {
      if (!o) continue;
      this.scene.remove(o);
      o.geometry.dispose();
    }
    this.fill = null;
    this.edges = null;
  }

  /** Per-face shade from the surface's normals (null: flat). */
  shades: Float32Array | null = null;

  faceRgb(f: number): [number, number, number] {
    if (this.colorBy === 'stretch' && this.stretch) return stretchRgb(this.stretch[f]);
    if (this.colorBy === 'density' && this.density) return densityRgb(this.density[f]);
    const c = this.labels[f] === NONE || this.labels[f] === undefined ? [0.84, 0.87, 0.92] : REGION_RGB[this.labels[f]];
    const k = this.shades && f < this.shades.length ? this.shades[f] : 1;
    return [c[0] * k, c[1] * k, c[2] * k];
  }

  /** Recolours every face (regions changed, or the colouring). */
  /** Set when the labels changed while no map was shown (the next set() recolours). */
  labelsDirty = true;

  recolor(faces?: Iterable<number>): void {
    if (!this.fill) {
      this.labelsDirty = true;
      return this.draw();
    }
    this.labelsDirty = false;
    const attr = this.fill.geometry.getAttribute('color') as THREE.BufferAttribute;
    const a = attr.array as Float32Array;
    const one = (f: number) => {
      const c = this.faceRgb(f);
      for (let k = 0; k < 3; ++k) a.set(c, 9 * f + 3 * k);
    };
    if (faces) for (const f of faces) one(f);
    else for (let f = 0; f < a.length / 9; ++f) one(f);
    attr.needsUpdate = true;
    this.draw();
  }

  setSeams(seams: Seams | null): void {
    this.seams = seams;
    this.setSeamLines();
  }
  showSeams(on: boolean): void {
    this.seamsVisible = on;
    if (this.seamLines) this.seamLines.visible = on;
    this.draw();
  }

  /** Both sides of every seam edge at the current map's UVs, coloured by cut-path. */
  private setSeamLines(): void {
    if (this.seamLines) {
      this.scene.remove(this.seamLines);
      this.seamLines.geometry.dispose();
      this.seamLines = null;
    }
    const uv = this.uv, s = this.seams;
    if (!uv || !s) return this.draw();
    const n = s.path.length;
    const pos = new Float32Array(n * 12), col = new Float32Array(n * 12);
    let m = 0;
    for (let e = 0; e < n; ++e) {
      const c = seamRgb(s.path[e]);
      for (const side of [0, 1]) {
        const f = s.sides[4 * e + 2 * side], k = s.sides[4 * e + 2 * side + 1];
        if (f < 0 || 6 * f + 5 >= uv.length) continue;
        const k2 = (k + 1) % 3;
        pos.set([uv[6 * f + 2 * k], uv[6 * f + 2 * k + 1], 0.2, uv[6 * f + 2 * k2], uv[6 * f + 2 * k2 + 1], 0.2], 6 * m);
        col.set(c, 6 * m);
        col.set(c, 6 * m + 3);
        ++m;
      }
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos.subarray(0, 6 * m), 3));
    g.setAttribute('color', new THREE.BufferAttribute(col.subarray(0, 6 * m), 3));
    this.seamLines = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ vertexColors: true, depthTest: false }));
    this.seamLines.visible = this.seamsVisible;
    this.scene.add(this.seamLines);
    this.draw();
  }
  /** Seam segments drawn (both mates). */
  get seamSegments(): number {
    return this.seamLines ? this.seamLines.geometry.getAttribute('position').count / 2 : 0;
  }

  /** The face under a canvas position, or -1. */
  pick(clientX: number, clientY: number): number {
    if (!this.fill || !this.uv) return -1;
    if (!this.bvh) this.bvh = new MeshBVH(this.fill.geometry, { indirect: true });  // built on the first hover after a change
    const p = this.uvAt(clientX, clientY);
    const ray = new THREE.Ray(new THREE.Vector3(p.x, p.y, 1), new THREE.Vector3(0, 0, -1));
    const hit = this.bvh.raycastFirst(ray, THREE.DoubleSide);
    return hit && hit.faceIndex != null ? hit.faceIndex : -1;
  }

  highlight(f: number): void {
    this.hovered = f;
    if (f < 0 || !this.uv || 6 * f + 5 >= this.uv.length) {
      this.hover.visible = this.hoverRing.visible = false;
      return this.draw();
    }
    const a = this.hover.geometry.getAttribute('position') as THREE.BufferAttribute;
    const arr = a.array as Float32Array, uv = this.uv;
    for (let k = 0; k < 3; ++k) (arr[3 * k] = uv[6 * f + 2 * k]), (arr[3 * k + 1] = uv[6 * f + 2 * k + 1]), (arr[3 * k + 2] = 0);
    a.needsUpdate = true;
    this.hover.geometry.computeBoundingSphere();
    this.hover.visible = true;
    this.hoverRing.position.set((arr[0] + arr[3] + arr[6]) / 3, (arr[1] + arr[4] + arr[7]) / 3, 0.35);
    this.hoverRing.visible = true;
    this.draw();
  }

  /** Whether triangle edges are drawn at this zoom. */
  get edgesShown(): boolean {
    return this.uv !== null && this.meanEdge * this.pxPerUnit >= EDGE_MIN_PX;
  }

  private updateEdges(): void {
    const want = this.edgesShown;
    if (!want) {
      if (this.edges) this.edges.visible = false;
      return;
    }
    if (this.edges && !this.edgesDirty) {
      this.edges.visible = true;
      return;
    }
    const uv = this.uv!, nf = uv.length / 6;
    if (this.edges) {
      this.scene.remove(this.edges);
      this.edges.geometry.dispose();
    }
    const pos = new Float32Array(nf * 18);
    for (let f = 0; f < nf; ++f)
      for (let k = 0; k < 3; ++k) {
        const k2 = (k + 1) % 3, o = 18 * f + 6 * k;
        pos[o] = uv[6 * f + 2 * k];
        pos[o + 1] = uv[6 * f + 2 * k + 1];
        pos[o + 2] = 0.1;
        pos[o + 3] = uv[6 * f + 2 * k2];
        pos[o + 4] = uv[6 * f + 2 * k2 + 1];
        pos[o + 5] = 0.1;
      }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    this.edges = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0x283246, transparent: true, opacity: 0.35, depthTest: false }));
    this.scene.add(this.edges);
    this.edgesDirty = false;
  }

  draw(): void {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => this.drawNow());
  }

  drawNow(): void {
    this.pending = false;
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return;
    const t0 = performance.now();
    const s = this.pxPerUnit;
    this.camera.left = this.center.x - w / (2 * s);
    this.camera.right = this.center.x + w / (2 * s);
    this.camera.top = this.center.y + h / (2 * s);
    this.camera.bottom = this.center.y - h / (2 * s);
    this.camera.updateProjectionMatrix();
    this.updateEdges();
    if (this.seamLines) this.seamLines.renderOrder = 3;
    if (this.edges) this.edges.renderOrder = 2;
    this.hover.renderOrder = 4;
    this.hoverRing.renderOrder = 5;
    this.hoverRing.scale.setScalar(10 / s);
    this.renderer.render(this.scene, this.camera);
    if (View3D.finishFrames) this.renderer.getContext().finish();
    this.frameMs.push(performance.now() - t0);
    if (this.frameMs.length > 2000) this.frameMs.splice(0, 1000);
  }
}
