// The 3D views: the model (checkerboard through the current UVs, region or stretch colours,
// brush painting through a BVH) and the remesh.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { CONTAINED, INTERSECTED, MeshBVH, NOT_INTERSECTED } from 'three-mesh-bvh';

export const NONE = -1, ADJUST = 0, FIXED = 1;
export type Surface = 'checker' | 'regions' | 'stretch';

const REGION_RGB: Record<number, [number, number, number]> = {
  [NONE]: [0.86, 0.86, 0.86],
  [ADJUST]: [0.25, 0.75, 0.3],
  [FIXED]: [0.98, 0.8, 0.15],
};

/** Stretch colour: white at 1, red for >= 4 (under-sampled), blue for <= 1/2, on a log scale. */
export function stretchRgb(s: number): [number, number, number] {
  if (s < 0) return [0, 0, 0];  // flipped
  const t = Math.log2(Math.max(s, 1e-9));
  if (t >= 0) {
    const a = Math.min(1, t / 2);
    return [1, 1 - a, 1 - a];
  }
  const a = Math.min(1, -t);
  return [1 - a, 1 - a, 1];
}

function checkerTexture(): THREE.Texture {
  const n = 512, checks = 24;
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
  t.magFilter = THREE.LinearFilter;
  t.minFilter = THREE.LinearMipmapLinearFilter;
  return t;
}

class View3D {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(40, 1, 0.001, 1000);
  readonly controls: OrbitControls;
  private pending = false;

  constructor(readonly canvas: HTMLCanvasElement) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.scene.background = new THREE.Color(0xf4f5f7);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667080, 1.6));
    const head = new THREE.DirectionalLight(0xffffff, 1.4);
    this.camera.add(head);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener('change', () => this.requestRender());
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

  frame(box: THREE.Box3): void {
    const c = box.getCenter(new THREE.Vector3()), r = box.getSize(new THREE.Vector3()).length() / 2 || 1;
    this.controls.target.copy(c);
    this.camera.near = r / 100;
    this.camera.far = r * 100;
    this.camera.position.copy(c).add(new THREE.Vector3(-0.9, 0.6, 1.4).normalize().multiplyScalar(r * 2.8));
    this.camera.updateProjectionMatrix();
    this.controls.update();
  }

  requestRender(): void {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => this.renderNow());
  }

  renderNow(): void {
    this.pending = false;
    this.renderer.render(this.scene, this.camera);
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
  surface: Surface = 'checker';
  diag = 1;
  private readonly checker = checkerTexture();
  private readonly brushRing: THREE.Mesh;

  constructor(canvas: HTMLCanvasElement) {
    super(canvas);
    this.brushRing = new THREE.Mesh(new THREE.RingGeometry(0.92, 1, 48), new THREE.MeshBasicMaterial({ color: 0xe040a0, side: THREE.DoubleSide, depthTest: false, transparent: true, opacity: 0.85 }));
    this.brushRing.visible = false;
    this.brushRing.renderOrder = 10;
    this.scene.add(this.brushRing);
  }

  get faceCount(): number {
    return this.faces.length / 3;
  }

  setGeometry(positions: Float32Array, faces: Uint32Array): void {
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
    this.stretch = null;
    this.diag = g.boundingBox!.getSize(new THREE.Vector3()).length();
    this.frame(g.boundingBox!);
    this.setUv(null);
  }

  /** Per-corner UVs (6 per face) or null for none; per-face stretch for the stretch colouring. */
  setUv(uv: Float32Array | null, stretch: Float32Array | null = null): void {
    if (!this.mesh) return;
    const attr = this.mesh.geometry.getAttribute('uv') as THREE.BufferAttribute;
    if (uv) (attr.array as Float32Array).set(uv);
    attr.needsUpdate = true;
    this.stretch = stretch;
    const mat = this.mesh.material as THREE.MeshLambertMaterial;
    const wantMap = uv !== null && this.surface === 'checker';
    if ((mat.map !== null) !== wantMap) {
      mat.map = wantMap ? this.checker : null;
      mat.needsUpdate = true;
    }
    this.hasUv = uv !== null;
    this.recolor();
  }
  hasUv = false;

  setSurface(s: Surface): void {
    this.surface = s;
    if (!this.mesh) return;
    const mat = this.mesh.material as THREE.MeshLambertMaterial;
    mat.map = s === 'checker' && this.hasUv ? this.checker : null;
    mat.needsUpdate = true;
    this.recolor();
  }

  faceRgb(f: number): [number, number, number] {
    if (this.surface === 'stretch' && this.stretch) return stretchRgb(this.stretch[f]);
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

  /** Faces with any point inside the ball (the brush), through the BVH. */
  facesInBall(center: THREE.Vector3, radius: number): number[] {
    if (!this.bvh) return [];
    const sphere = new THREE.Sphere(center, radius);
    const out: number[] = [];
    this.bvh.shapecast({
      intersectsBounds: (box) => {
        if (!sphere.intersectsBox(box)) return NOT_INTERSECTED;
        const corners = [box.min, box.max];
        let inside = true;
        for (const x of corners) for (const y of corners) for (const z of corners) if (center.distanceTo(new THREE.Vector3(x.x, y.y, z.z)) > radius) inside = false;
        return inside ? CONTAINED : INTERSECTED;
      },
      intersectsTriangle: (tri, index, contained) => {
        if (contained || tri.intersectsSphere(sphere)) out.push(index);
        return false;
      },
    });
    return out;
  }

  showBrush(at: { point: THREE.Vector3; normal: THREE.Vector3 } | null, radius: number): void {
    this.brushRing.visible = at !== null;
    if (at) {
      this.brushRing.position.copy(at.point);
      this.brushRing.scale.setScalar(radius);
      this.brushRing.lookAt(at.point.clone().add(at.normal));
    }
    this.requestRender();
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
      g.computeBoundingBox();
      if (!this.framed) this.frame(g.boundingBox!);
      this.framed = true;
    }
    this.requestRender();
  }
  framed = false;
}
