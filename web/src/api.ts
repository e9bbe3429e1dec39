// The client of `uvbrush serve`'s API: one session per browser tab (kept in sessionStorage),
// JSON routes, and the binary frames ("UVBF" + JSON header + typed arrays) for geometry and UVs.

export type Json = Record<string, any>;

export interface Frame {
  header: Json;
  arrays: Record<string, Float32Array | Uint32Array | Int32Array>;
}

export class ApiError extends Error {
  constructor(public status: number, message: string) {
    super(message);
  }
}

export function parseFrame(buf: ArrayBuffer): Frame {
  const magic = new TextDecoder().decode(new Uint8Array(buf, 0, 4));
  if (magic !== 'UVBF') throw new ApiError(0, 'server sent a malformed frame');
  const headLen = new DataView(buf).getUint32(4, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 8, headLen))) as Json;
  let offset = 8 + headLen;
  const arrays: Frame['arrays'] = {};
  for (const a of header.arrays as { name: string; type: string; count: number }[]) {
    const ctor = a.type === 'f32' ? Float32Array : a.type === 'u32' ? Uint32Array : Int32Array;
    arrays[a.name] = new ctor(buf, offset, a.count);  // a view, no copy: the server aligns arrays to 4 bytes
    offset += 4 * a.count;
  }
  return { header, arrays };
}

export class Api {
  session = '';

  async start(): Promise<Json> {
    const saved = sessionStorage.getItem('uvbrush.session');
    if (saved) {
      this.session = saved;
      try {
        return await this.get('/api/state');
      } catch (e) {
        if (!(e instanceof ApiError) || e.status !== 404) throw e;
      }
    }
    const s = await this.request('POST', '/api/session', undefined, false);
    this.session = s.session;
    sessionStorage.setItem('uvbrush.session', this.session);
    return s;
  }

  url(path: string, params: Record<string, string | number> = {}): string {
    const q = new URLSearchParams({ session: this.session, ...Object.fromEntries(Object.entries(params).map(([k, v]) => [k, String(v)])) });
    return `${path}?${q}`;
  }

  private async request(method: string, path: string, body?: BodyInit, withSession = true, params: Record<string, string | number> = {}): Promise<any> {
    const headers: Record<string, string> = typeof body === 'string' ? { 'Content-Type': 'application/json' } : {};
    const res = await fetch(withSession ? this.url(path, params) : path, { method, body, headers });
    const type = res.headers.get('content-type') ?? '';
    if (!res.ok) {
      let msg = `${res.status} ${res.statusText}`;
      if (type.includes('json')) msg = (await res.json()).error ?? msg;
      throw new ApiError(res.status, msg);
    }
    if (type.includes('octet-stream')) return parseFrame(await res.arrayBuffer());
    if (type.includes('json')) return res.json();
    return res.text();
  }

  get(path: string, params: Record<string, string | number> = {}): Promise<any> {
    return this.request('GET', path, undefined, true, params);
  }
  post(path: string, body: Json = {}): Promise<any> {
    return this.request('POST', path, JSON.stringify(body));
  }
  upload(file: Blob, name: string): Promise<Json> {
    return this.request('POST', '/api/load', file, true, { name });
  }
  frame(path: string, params: Record<string, string | number> = {}): Promise<Frame> {
    return this.request('GET', path, undefined, true, params);
  }
  async postFrame(path: string, body: Json): Promise<Frame> {
    return this.request('POST', path, JSON.stringify(body));
  }
}
