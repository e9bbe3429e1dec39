// The 3D views: the model (checkerboard through the current UVs, region, stretch or texel-density
// colours, seams, brush painting through a BVH, the face under the cursor) and the remesh.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { CONTAINED, INTERSECTED, MeshBVH, NOT_INTERSECTED } from 'three-mesh-bvh';

export const NONE = -1, ADJUST = 0, FIXED = 1;
export type Surface = 'checker' | 'regions' | 'stretch' | 'density';
export type UpAxis = 'y' | 'z';

export const REGION_RGB: Record<number, [number, number, number]> = {
  [NONE]: [0.86, 0.86, 0.86],
  [ADJUST]: [0.25, 0.75, 0.3],
  [FIXED]: [0.98, 0.8, 0.15],
};

/** The stretch scale's ends (log2): 1/2 and 4. The legend uses the same. */
export const STRETCH_LOG2_RANGE: [number, number] = [-1, 2];
/** The density scale's ends (log2): 1/4 and 4. */
export const DENSITY_LOG2_RANGE: [number, number] = [-2, 2];

/** Stretch colour: white at 1, red for >= 4 (under-sampled), blue for <= 1/2, on a log scale; black = flipped. */
export function stretchRgb(s: number): [number, number, number] {
  if (s < 0) return [0, 0, 0];
  const t = Math.log2(Math.max(s, 1e-9));
  if (t >= 0) {
    const a = Math.min(1, t / STRETCH_LOG2_RANGE[1]);
    return [1, 1 - a, 1 - a];
  }
  const a = Math.min(1, t / STRETCH_LOG2_RANGE[0]);
  return [1 - a, 1 - a, 1];
}

/** Texel-density colour: white at 1 (the mean rate), green for more texels (>= 4x), purple for fewer (<= 1/4), log scale. */
export function densityRgb(d: number): [number, number, number] {
  if (!(d > 0)) return [0, 0, 0];
  const t = Math.log2(d);
  if (t >= 0) {
    const a = Math.min(1, t / DENSITY_LOG2_RANGE[1]);
    return [1 - 0.8 * a, 1 - 0.3 * a, 1 - 0.75 * a];
  }
  const a = Math.min(1, t / DENSITY_LOG2_RANGE[0]);
  return [1 - 0.45 * a, 1 - 0.8 * a, 1 - 0.2 * a];
}

/** Distinct colours for the cut-paths (both mates of a path get the same). */
const SEAM_PALETTE = [0xe6194b, 0x3cb44b, 0x4363d8, 0xf58231, 0x911eb4, 0x42d4f4, 0xf032e6, 0x9a6324, 0x469990, 0x800000, 0x808000, 0x000075];
export function seamRgb(path: number): [number, number, number] {
  if (path < 0) return [0.35, 0.35, 0.35];  // the input's boundary
  const c = new THREE.Color(SEAM_PALETTE[path % SEAM_PALETTE.length]);
  return [c.r, c.g, c.b];
}

/** Seams of the initial map: per edge its two sides (face, corner; -1 on the input's boundary) and its cut-path. */
export interface Seams {
  sides: Int32Array;
  path: Int32Array;
}

function checkerTexture(): THREE.Texture {
  const n = 512, checks = 8;
  const c = document.createElement('canvas');
  c.width = c.height = n;
  const g = c.getContext('2d')!;
  for (let j = 0; j < checks; ++j)
    for (let i = 0; i < checks; ++i) {
      g.fillStyle = (i + j) % 2 ? '#202020' : '#ffffff';
      g.fillRect((i * n) / checks, (j * n) / checks, n / checks + 1, n / checks + 1);
    }
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  t.anisotropy = 8;
  t.wrapS = t.wrapT = THREE.RepeatWrapping;
  t.magFilter = THREE.LinearFilter;
  t.minFilter = THREE.LinearMipmapLinearFilter;
  return t;
}

/** OrbitControls (three r187) fixes its orbit axis from camera.up when it is made: a new up axis
 * must reach its rotation too, or orbits turn around world Y while the screen's up is Z. */
export function orbitAround(controls: OrbitControls, up: THREE.Vector3): void {
  const c = controls as unknown as { _quat?: THREE.Quaternion; _quatInverse?: THREE.Quaternion };
  if (!c._quat || !c._quatInverse) throw new Error('OrbitControls changed: no _quat to set the up axis with');
  c._quat.setFromUnitVectors(up, new THREE.Vector3(0, 1, 0));
  c._quatInverse.copy(c._quat).invert();
}

/** Camera bindings, the same in every view: left orbits in the orbit tool (Alt+left in a brush),
 * right-drag orbits, middle-drag or Shift+right pans, the wheel zooms toward the cursor. */
export const CAMERA_HELP = 'right-drag or Alt+left: orbit · middle-drag or Shift+right: pan · wheel: zoom to cursor · F: frame · Home: reset';

export class View3D {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(40, 1, 0.001, 1000);
  readonly controls: OrbitControls;
  box = new THREE.Box3(new THREE.Vector3(-1, -1, -1), new THREE.Vector3(1, 1, 1));
  up: UpAxis = 'y';
  private pending = false;
  /** Frame times (ms) of every render, for the end-to-end test. */
  readonly frameMs: number[] = [];

  constructor(readonly canvas: HTMLCanvasElement) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.scene.background = new THREE.Color(0xf4f5f7);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667080, 1.6));
    const head = new THREE.DirectionalLight(0xffffff, 1.4);
    this.camera.add(head);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.mouseButtons = { LEFT: THREE.MOUSE.ROTATE, MIDDLE: THREE.MOUSE.PAN, RIGHT: THREE.MOUSE.ROTATE };
    this.controls.zoomToCursor = true;
    this.controls.addEventListener('change', () => this.requestRender());
    canvas.addEventListener('contextmenu', (e) => e.preventDefault());
    new ResizeObserver(() => this.resize()).observe(canvas);
  }

  resize(): void {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.renderNow();
  }

  /** The up axis (scans often have Z up); the view is framed again from the default direction. */
  setUp(up: UpAxis): void {
    this.up = up;
    this.camera.up.set(0, up === 'y' ? 1 : 0, up === 'z' ? 1 : 0);
    orbitAround(this.controls, this.camera.up);
    this.resetView();
  }

  /** Looks at the whole model from where the camera is. */
  frameModel(): void {
    const c = this.box.getCenter(new THREE.Vector3()), r = this.box.getSize(new THREE.Vector3()).length() / 2 || 1;
    const dir = this.camera.position.clone().sub(this.controls.target);
    if (dir.lengthSq() < 1e-20) dir.set(0, 0, 1);
    this.place(c, dir.normalize(), r);
  }

  /** The default view: the model framed from the front, slightly above and to the left. */
  resetView(): void {
    const c = this.box.getCenter(new THREE.Vector3()), r = this.box.getSize(new THREE.Vector3()).length() / 2 || 1;
    const dir = this.up === 'y' ? new THREE.Vector3(-0.9, 0.6, 1.4) : new THREE.Vector3(-0.9, -1.4, 0.6);
    this.place(c, dir.normalize(), r);
  }

  private place(c: THREE.Vector3, dir: THREE.Vector3, r: number): void {
    this.controls.target.copy(c);
    this.camera.near = r / 100;
    this.camera.far = r * 100;
    // The bounding sphere inside the narrower of the two fields of view (a split half is tall and thin).
    const half = THREE.MathUtils.degToRad(this.camera.fov / 2);
    const fit = Math.min(half, Math.atan(Math.tan(half) * this.camera.aspect));
    this.camera.position.copy(c).add(dir.multiplyScalar((r / Math.sin(fit)) * 0.85));
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.requestRender();
  }

  requestRender(): void {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => this.renderNow());
  }

  /** Frame times include the GPU's work (glFinish): the end-to-end test's measure, off otherwise. */
  static finishFrames = false;

  renderNow(): void {
    this.pending = false;
    const t0 = performance.now();
    this.renderer.render(this.scene, this.camera);
    if (View3D.finishFrames) this.renderer.getContext().finish();
    this.frameMs.push(performance.now() - t0);
    if (this.frameMs.length > 2000) this.frameMs.splice(0, 1000);
  }
}

/** The model: a non-indexed copy of the display mesh (3 vertices per face) so each face has its own UVs and colour. */
export class ModelView extends View3D {
  mesh: THREE.Mesh | null = null;
  bvh: MeshBVH | null = null;
  faces: Uint32Array<ArrayBufferLike> = new Uint32Array();
  positions: Float32Array<ArrayBufferLike> = new Float32Array();
  labels = new Int8Array();
  stretch: Float32Array | null = null;
  density: Float32Array | null = null;
  surface: Surface = 'checker';
  diag = 1;
  hasUv = false;
  private readonly checker = checkerTexture();
  private readonly brushRing: THREE.Mesh;
  private readonly mirrorRing: THREE.Mesh;
  private readonly hover: THREE.Mesh;
  private readonly hoverRing: THREE.Mesh;
  private seamLines: THREE.LineSegments | null = null;

  constructor(canvas: HTMLCanvasElement) {
    super(canvas);
    const ring = () => {
      const m = new THREE.Mesh(new THREE.RingGeometry(0.92, 1, 48), new THREE.MeshBasicMaterial({ color: 0xe040a0, side: THREE.DoubleSide, depthTest: false, transparent: true, opacity: 0.85 }));
      m.visible = false;
      m.renderOrder = 10;
      this.scene.add(m);
      return m;
    };
    this.brushRing = ring();
    this.mirrorRing = ring();
    (this.mirrorRing.material as THREE.MeshBasicMaterial).opacity = 0.45;
    const hg = new THREE.BufferGeometry();
    hg.setAttribute('position', new THREE.BufferAttribute(new Float32Array(9), 3));
    this.hover = new THREE.Mesh(hg, new THREE.MeshBasicMaterial({ color: 0xff00cc, side: THREE.DoubleSide, depthTest: false, transparent: true, opacity: 0.75 }));
    this.hover.visible = false;
    this.hover.renderOrder = 11;
    this.scene.add(this.hover);
    this.hoverRing = new THREE.Mesh(new THREE.RingGeometry(0.7, 1, 32), new THREE.MeshBasicMaterial({ color: 0xff00cc, side: THREE.DoubleSide, depthTest: false, transparent: true, opacity: 0.9 }));
    this.hoverRing.visible = false;
    this.hoverRing.renderOrder = 11;
    this.scene.add(this.hoverRing);
  }

  get faceCount(): number {
    return this.faces.length / 3;
  }

  /** Checker squares per unit of UV (the texture holds 8 x 8). */
  setCheckerScale(squares: number): void {
    this.checker.repeat.setScalar(squares / 8);
    this.requestRender();
  }

  setGeometry(positions: Float32Array, faces: Uint32Array, keepView = false): void {
    this.positions = positions;
    this.faces = faces;
    const nf = faces.length / 3;
    const pos = new Float32Array(nf * 9);
    for (let f = 0; f < nf; ++f)
      for (let k = 0; k < 3; ++k) for (let d = 0; d < 3; ++d) pos[9 * f + 3 * k + d] = positions[3 * faces[3 * f + k] + d];
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    g.setAttribute('uv', new THREE.BufferAttribute(new Float32Array(nf * 6), 2));
    g.setAttribute('color', new THREE.BufferAttribute(new Float32Array(nf * 9), 3));
    const index = new Uint32Array(nf * 3);
    for (let i = 0; i < index.length; ++i) index[i] = i;
    g.setIndex(new THREE.BufferAttribute(index, 1));
    g.computeVertexNormals();
    g.computeBoundingBox();
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.mesh.geometry.dispose();
    }
    this.bvh = new MeshBVH(g, { indirect: true });
    const mat = new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide });
    this.mesh = new THREE.Mesh(g, mat);
    this.scene.add(this.mesh);
    this.labels = new Int8Array(nf).fill(NONE);
    this.stretch = this.density = null;
    this.diag = g.boundingBox!.getSize(new THREE.Vector3()).length();
    this.box = g.boundingBox!.clone();
    this.setSeams(null);
    this.highlight(-1);
    if (!keepView) this.resetView();
    this.setUv(null);
  }

  /** Per-corner UVs (6 per face) or null for none; per-face stretch and texel density for their colourings. */
  setUv(uv: Float32Array | null, stretch: Float32Array | null = null, density: Float32Array | null = null): void {
    if (!this.mesh) return;
    const attr = this.mesh.geometry.getAttribute('uv') as THREE.BufferAttribute;
    if (uv) (attr.array as Float32Array).set(uv);
    attr.needsUpdate = true;
    // Colours depend on the map only in the stretch and density surfaces (and on whether there is
    // one): another map of the same kind needs no recolouring (the live preview's common case).
    const recolor = this.hasUv !== (uv !== null) || this.surface === 'stretch' || this.surface === 'density';
    this.stretch = stretch;
    this.density = density;
    this.hasUv = uv !== null;
    this.applyMaterial();
    if (recolor) this.recolor();
    else this.requestRender();
  }

  setSurface(s: Surface): void {
    this.surface = s;
    if (!this.mesh) return;
    this.applyMaterial();
    this.recolor();
  }

  private applyMaterial(): void {
    const mat = this.mesh!.material as THREE.MeshLambertMaterial;
    const want = this.surface === 'checker' && this.hasUv ? this.checker : null;
    if (mat.map !== want) {
      mat.map = want;
      mat.needsUpdate = true;
    }
  }

  faceRgb(f: number): [number, number, number] {
    if (this.surface === 'stretch' && this.stretch) return stretchRgb(this.stretch[f]);
    if (this.surface === 'density' && this.density) return densityRgb(this.density[f]);
    const c = REGION_RGB[this.labels[f]];
    if (this.surface === 'checker' && this.hasUv) return this.labels[f] === NONE ? [1, 1, 1] : [0.55 + 0.45 * c[0], 0.55 + 0.45 * c[1], 0.55 + 0.45 * c[2]];
    return c;
  }

  /** Recolours all faces, or only `faces`. */
  recolor(faces?: Iterable<number>): void {
    if (!this.mesh) return;
    const attr = this.mesh.geometry.getAttribute('color') as THREE.BufferAttribute;
    const a = attr.array as Float32Array;
    const one = (f: number) => {
      const c = this.faceRgb(f);
      for (let k = 0; k < 3; ++k) a.set(c, 9 * f + 3 * k);
    };
    if (faces) for (const f of faces) one(f);
    else for (let f = 0; f < this.faceCount; ++f) one(f);
    attr.needsUpdate = true;
    this.requestRender();
  }

  /** Seams drawn on the model, coloured by cut-path (null: none). */
  setSeams(seams: Seams | null): void {
    if (this.seamLines) {
      this.scene.remove(this.seamLines);
      this.seamLines.geometry.dispose();
      this.seamLines = null;
    }
    if (!seams || !this.mesh) return this.requestRender();
    const n = seams.path.length, F = this.faces, P = this.positions;
    const pos = new Float32Array(n * 6), col = new Float32Array(n * 6);
    for (let e = 0; e < n; ++e) {
      const f = seams.sides[4 * e], k = seams.sides[4 * e + 1];
      const a = F[3 * f + k], b = F[3 * f + ((k + 1) % 3)];
      for (let d = 0; d < 3; ++d) (pos[6 * e + d] = P[3 * a + d]), (pos[6 * e + 3 + d] = P[3 * b + d]);
      const c = seamRgb(seams.path[e]);
      col.set(c, 6 * e);
      col.set(c, 6 * e + 3);
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    g.setAttribute('color', new THREE.BufferAttribute(col, 3));
    this.seamLines = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ vertexColors: true, depthTest: true }));
    this.seamLines.renderOrder = 5;
    (this.seamLines.material as THREE.LineBasicMaterial).depthFunc = THREE.LessEqualDepth;
    this.seamLines.visible = this.seamsVisible;
    this.scene.add(this.seamLines);
    this.requestRender();
  }
  seamsVisible = true;
  showSeams(on: boolean): void {
    this.seamsVisible = on;
    if (this.seamLines) this.seamLines.visible = on;
    this.requestRender();
  }
  get seamCount(): number {
    return this.seamLines ? (this.seamLines.geometry.getAttribute('position').count / 2) : 0;
  }

  /** Highlights one face (the one under the cursor here or in the UV view); -1 for none. */
  highlight(f: number): void {
    this.hovered = f;
    if (f < 0 || !this.mesh || f >= this.faceCount) {
      this.hover.visible = this.hoverRing.visible = false;
      this.requestRender();
      return;
    }
    const a = this.hover.geometry.getAttribute('position') as THREE.BufferAttribute;
    const src = (this.mesh.geometry.getAttribute('position') as THREE.BufferAttribute).array as Float32Array;
    (a.array as Float32Array).set(src.subarray(9 * f, 9 * f + 9));
    a.needsUpdate = true;
    this.hover.geometry.computeBoundingSphere();
    this.hover.visible = true;
    // A ring around it as well: a face of a dense mesh is a pixel or two.
    const arr = a.array as Float32Array;
    const p0 = new THREE.Vector3(arr[0], arr[1], arr[2]), p1 = new THREE.Vector3(arr[3], arr[4], arr[5]), p2 = new THREE.Vector3(arr[6], arr[7], arr[8]);
    const centre = p0.clone().add(p1).add(p2).divideScalar(3);
    const n = p1.clone().sub(p0).cross(p2.clone().sub(p0)).normalize();
    this.hoverRing.position.copy(centre);
    this.hoverRing.scale.setScalar(0.015 * this.diag);
    this.hoverRing.lookAt(centre.clone().add(n));
    this.hoverRing.visible = true;
    this.requestRender();
  }
  hovered = -1;

  /** The surface point under a canvas position, or null. */
  pick(clientX: number, clientY: number): { point: THREE.Vector3; face: number; normal: THREE.Vector3 } | null {
    if (!this.mesh || !this.bvh) return null;
    const r = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = this.bvh.raycastFirst(ray.ray, THREE.DoubleSide);
    if (!hit || hit.faceIndex == null) return null;
    return { point: hit.point, face: hit.faceIndex, normal: hit.face ? hit.face.normal.clone() : new THREE.Vector3(0, 0, 1) };
  }

  /** Faces touching the ball (the brush), with the distance of their nearest point to its centre. */
  facesInBall(center: THREE.Vector3, radius: number): { face: number; dist: number }[] {
    if (!this.bvh) return [];
    const sphere = new THREE.Sphere(center, radius);
    const out: { face: number; dist: number }[] = [];
    const near = new THREE.Vector3();
    this.bvh.shapecast({
      intersectsBounds: (box) => {
        if (!sphere.intersectsBox(box)) return NOT_INTERSECTED;
        const corners = [box.min, box.max];
        let inside = true;
        for (const x of corners) for (const y of corners) for (const z of corners) if (center.distanceTo(new THREE.Vector3(x.x, y.y, z.z)) > radius) inside = false;
        return inside ? CONTAINED : INTERSECTED;
      },
      intersectsTriangle: (tri, index, contained) => {
        if (contained || tri.intersectsSphere(sphere)) {
          tri.closestPointToPoint(center, near);
          out.push({ face: index, dist: near.distanceTo(center) });
        }
        return false;
      },
    });
    return out;
  }

  /** A light-from-the-camera-side shade per face in [0.72, 1] (the UV view's unpainted faces show the surface through it). */
  faceShades(): Float32Array {
    const F = this.faces, P = this.positions, nf = this.faceCount, out = new Float32Array(nf);
    const light = new THREE.Vector3(-0.4, 0.8, 0.45).normalize();
    const a = new THREE.Vector3(), b = new THREE.Vector3(), c = new THREE.Vector3();
    for (let f = 0; f < nf; ++f) {
      a.fromArray(P, 3 * F[3 * f]);
      b.fromArray(P, 3 * F[3 * f + 1]).sub(a);
      c.fromArray(P, 3 * F[3 * f + 2]).sub(a);
      const n = b.cross(c).normalize();
      out[f] = 0.72 + 0.28 * Math.abs(n.dot(light));
    }
    return out;
  }

  /** The mirror of a point across the bounding box's mid-plane normal to `axis`. */
  mirror(p: THREE.Vector3, axis: 'x' | 'y' | 'z'): THREE.Vector3 {
    const c = this.box.getCenter(new THREE.Vector3());
    const q = p.clone();
    q[axis] = 2 * c[axis] - p[axis];
    return q;
  }

  showBrush(at: { point: THREE.Vector3; normal: THREE.Vector3 } | null, radius: number, mirrorAxis: 'x' | 'y' | 'z' | null = null): void {
    this.brushRing.visible = at !== null;
    this.mirrorRing.visible = at !== null && mirrorAxis !== null;
    if (at) {
      this.brushRing.position.copy(at.point);
      this.brushRing.scale.setScalar(radius);
      this.brushRing.lookAt(at.point.clone().add(at.normal));
      if (mirrorAxis) {
        const q = this.mirror(at.point, mirrorAxis), n = at.normal.clone();
        n[mirrorAxis] = -n[mirrorAxis];
        this.mirrorRing.position.copy(q);
        this.mirrorRing.scale.setScalar(radius);
        this.mirrorRing.lookAt(q.clone().add(n));
      }
    }
    this.requestRender();
  }

  /** Another view of the same model (the split view's right half): same geometry, its own colours. */
  copyGeometryFrom(other: ModelView): void {
    this.setGeometry(other.positions as Float32Array, other.faces as Uint32Array, true);
    this.box = other.box.clone();
    this.diag = other.diag;
  }
}

/** The remesh: flat-shaded surface with its grid edges. */
export class RemeshView extends View3D {
  private group: THREE.Group | null = null;

  setMesh(positions: Float32Array | null, faces: Uint32Array | null): void {
    if (this.group) {
      this.scene.remove(this.group);
      this.group.traverse((o) => (o as THREE.Mesh).geometry?.dispose());
      this.group = null;
    }
    if (positions && faces) {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
      g.setIndex(new THREE.BufferAttribute(faces, 1));
      const flat = g.toNonIndexed();
      flat.computeVertexNormals();
      this.group = new THREE.Group();
      this.group.add(new THREE.Mesh(flat, new THREE.MeshLambertMaterial({ color: 0xb8c4d6, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1, side: THREE.DoubleSide })));
      this.group.add(new THREE.LineSegments(new THREE.WireframeGeometry(g), new THREE.LineBasicMaterial({ color: 0x334455, transparent: true, opacity: 0.5 })));
      this.scene.add(this.group);
    }
    this.requestRender();
  }
}
