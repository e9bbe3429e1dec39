// The 2D UV layout in the unit square (v up), faces filled by region or by stretch, edges drawn.
import { ADJUST, FIXED, NONE, stretchRgb } from './viewer';

const REGION_CSS: Record<number, string> = { [NONE]: '#e4e6ea', [ADJUST]: '#3fbf4d', [FIXED]: '#f9cc26' };

export class UvView {
  uv: Float32Array | null = null;
  stretch: Float32Array | null = null;
  labels: Int8Array = new Int8Array();
  colorBy: 'regions' | 'stretch' = 'regions';

  constructor(readonly canvas: HTMLCanvasElement) {
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  set(uv: Float32Array | null, stretch: Float32Array | null, labels: Int8Array): void {
    this.uv = uv;
    this.stretch = stretch;
    this.labels = labels;
    this.draw();
  }

  draw(): void {
    const c = this.canvas, dpr = Math.min(window.devicePixelRatio, 2);
    const w = Math.max(1, Math.round(c.clientWidth * dpr)), h = Math.max(1, Math.round(c.clientHeight * dpr));
    if (c.width !== w || c.height !== h) (c.width = w), (c.height = h);
    const g = c.getContext('2d')!;
    g.fillStyle = '#fafbfc';
    g.fillRect(0, 0, w, h);
    const s = Math.min(w, h) - 16 * dpr, ox = (w - s) / 2, oy = (h - s) / 2;
    g.strokeStyle = '#99a';
    g.lineWidth = dpr;
    g.strokeRect(ox, oy, s, s);
    const uv = this.uv;
    if (!uv) {
      g.fillStyle = '#889';
      g.font = `${13 * dpr}px sans-serif`;
      g.textAlign = 'center';
      g.fillText('no map yet: run the initial map', w / 2, h / 2);
      return;
    }
    const nf = uv.length / 6;
    const X = (f: number, k: number) => ox + uv[6 * f + 2 * k] * s;
    const Y = (f: number, k: number) => oy + (1 - uv[6 * f + 2 * k + 1]) * s;
    // Fill grouped by colour (few fillStyle changes), then all edges in one path.
    const groups = new Map<string, number[]>();
    for (let f = 0; f < nf; ++f) {
      let css: string;
      if (this.colorBy === 'stretch' && this.stretch) {
        const [r, gg, b] = stretchRgb(this.stretch[f]);
        css = `rgb(${Math.round(r * 15) * 17},${Math.round(gg * 15) * 17},${Math.round(b * 15) * 17})`;
      } else css = REGION_CSS[this.labels[f] ?? NONE];
      let list = groups.get(css);
      if (!list) groups.set(css, (list = []));
      list.push(f);
    }
    // Paths of at most CHUNK triangles: one path of 13k sub-paths takes Chromium 10x longer to fill.
    const CHUNK = 256;
    const path = (faces: ArrayLike<number>, from: number, to: number) => {
      g.beginPath();
      for (let i = from; i < to; ++i) {
        const f = faces[i];
        g.moveTo(X(f, 0), Y(f, 0));
        g.lineTo(X(f, 1), Y(f, 1));
        g.lineTo(X(f, 2), Y(f, 2));
        g.closePath();
      }
    };
    for (const [css, faces] of groups) {
      g.fillStyle = css;
      for (let i = 0; i < faces.length; i += CHUNK) {
        path(faces, i, Math.min(faces.length, i + CHUNK));
        g.fill();
      }
    }
    if (nf <= 200000) {
      g.strokeStyle = 'rgba(40,50,70,0.35)';
      g.lineWidth = 0.5 * dpr;
      const all = { length: nf } as ArrayLike<number>;
      const ids = Array.from(all, (_, i) => i);
      for (let i = 0; i < nf; i += CHUNK) {
        path(ids, i, Math.min(nf, i + CHUNK));
        g.stroke();
      }
    }
  }
}
