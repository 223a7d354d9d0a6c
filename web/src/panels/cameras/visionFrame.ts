// A robot's vision frame as the server sends it (server/vision_debug.py): the header (percepts, rejected
// candidates, horizon, camera) and the YUYV image, label A and label B. Pure helpers: decoding, YUYV to RGB,
// label colours, the pixel under the cursor, and the overlay shapes in image pixels.
import type { Json } from "../../stream";

export type VisionFrame = {
  header: Json;
  width: number;
  height: number;
  yuyv: Uint8Array; // (H, 2W)
  labelA: Uint8Array; // (H/2, W/2)
  labelB: Uint8Array; // (H/8, W/8)
};

/** From the stream's header and payload (the binary frame already split). */
export function fromStream(header: Json, payload: ArrayBuffer): VisionFrame {
  const part = (name: string) => {
    const p = (header.parts as Json[]).find((q) => q.name === name)!;
    return new Uint8Array(payload, p.offset, p.length);
  };
  return { header, width: header.width, height: header.height, yuyv: part("yuyv"), labelA: part("labelA"), labelB: part("labelB") };
}

/** From a whole binary message ([u32 LE header length][header JSON][payload]: GET .../frames/{seq}). */
export function fromMessage(buf: ArrayBuffer): VisionFrame {
  const n = new DataView(buf).getUint32(0, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
  return fromStream(header, buf.slice(4 + n));
}

// label bits as in runtime/vision/labels.py (COLORS); several bits: grey
export const LABELS: [number, string, [number, number, number]][] = [
  [1, "orange", [255, 128, 0]],
  [2, "yellow", [255, 230, 0]],
  [4, "cyan", [0, 220, 255]],
  [8, "field", [0, 150, 0]],
  [16, "white", [255, 255, 255]],
  [32, "robot_blue", [30, 60, 255]],
  [64, "pink", [255, 80, 200]],
];
const MIXED: [number, number, number] = [128, 128, 128];

export function labelNames(v: number): string[] {
  return LABELS.filter(([bit]) => v & bit).map(([, name]) => name);
}

export function labelColor(v: number): [number, number, number] | null {
  if (!v) return null;
  const hit = LABELS.filter(([bit]) => v & bit);
  return hit.length === 1 ? hit[0][2] : MIXED;
}

const clamp = (x: number) => (x < 0 ? 0 : x > 255 ? 255 : x);

/** YUYV (BT.601 full range, as sim/camera.py) -> RGBA, one pixel per image pixel. */
export function yuyvToRgba(yuyv: Uint8Array, w: number, h: number, out?: Uint8ClampedArray): Uint8ClampedArray {
  const rgba = out ?? new Uint8ClampedArray(w * h * 4);
  for (let i = 0, o = 0; i < w * h * 2; i += 4, o += 8) {
    const y0 = yuyv[i], u = yuyv[i + 1] - 128, y1 = yuyv[i + 2], v = yuyv[i + 3] - 128;
    const r = 1.402 * v, g = -0.344136 * u - 0.714136 * v, b = 1.772 * u;
    rgba[o] = clamp(y0 + r); rgba[o + 1] = clamp(y0 + g); rgba[o + 2] = clamp(y0 + b); rgba[o + 3] = 255;
    rgba[o + 4] = clamp(y1 + r); rgba[o + 5] = clamp(y1 + g); rgba[o + 6] = clamp(y1 + b); rgba[o + 7] = 255;
  }
  return rgba;
}

/** A label image -> RGBA at its own resolution; pixels without a label are transparent (or black when `opaque`). */
export function labelToRgba(label: Uint8Array, opaque = false): Uint8ClampedArray {
  const out = new Uint8ClampedArray(label.length * 4);
  for (let i = 0; i < label.length; i++) {
    const c = labelColor(label[i]);
    if (c) {
      out[4 * i] = c[0]; out[4 * i + 1] = c[1]; out[4 * i + 2] = c[2]; out[4 * i + 3] = 255;
    } else if (opaque) out[4 * i + 3] = 255;
  }
  return out;
}

export type PixelInfo = { x: number; y: number; Y: number; U: number; V: number; index: number; labelA: number; labelB: number };

/** Y, U, V of image pixel (x, y), the colortable index (the pair's first Y, UPenn) and its labels; null outside. */
export function pixelAt(f: VisionFrame, x: number, y: number): PixelInfo | null {
  if (!(x >= 0 && y >= 0 && x < f.width && y < f.height)) return null;
  x = Math.floor(x); y = Math.floor(y);
  const q = y * f.width * 2 + (x >> 1) * 4;
  const y0 = f.yuyv[q], U = f.yuyv[q + 1], y1 = f.yuyv[q + 2], V = f.yuyv[q + 3];
  const wa = f.width >> 1, wb = wa >> 2;
  const ax = x >> 1, ay = y >> 1;
  return {
    x, y, Y: x % 2 ? y1 : y0, U, V,
    index: ((y0 >> 2) << 12) | ((U >> 2) << 6) | (V >> 2),
    labelA: f.labelA[ay * wa + ax], labelB: f.labelB[(ay >> 2) * wb + (ax >> 2)] ?? 0,
  };
}

// ---- overlays: every shape in image pixels (label A × scale_a; label B × scale_a · scale_b)
export type Shape =
  | { kind: "circle"; cx: number; cy: number; r: number; label: string; cls: string }
  | { kind: "rect"; x: number; y: number; w: number; h: number; label: string; cls: string; title?: string }
  | { kind: "line"; x1: number; y1: number; x2: number; y2: number; label: string; cls: string };

const POST_TYPES: Record<number, string> = { 0: "post ?", 1: "post L", 2: "post R", 3: "posts L+R" };
const deg = (rad: number) => (rad * 180) / Math.PI;

/** The detections (vcm tables in the header) as shapes; `rejected` adds the rejected candidates. */
export function overlayShapes(h: Json, rejected = true): Shape[] {
  const sa: number = h.scale_a ?? 2, sb: number = sa * (h.scale_b ?? 4);
  const p = h.percepts ?? {};
  const out: Shape[] = [];
  const hz = h.horizon as number[] | undefined;
  if (hz && hz.length === 4 && hz.every((v) => v !== null && Number.isFinite(v)))
    out.push({ kind: "line", x1: hz[0] * sa, y1: hz[1] * sa, x2: hz[2] * sa, y2: hz[3] * sa, label: "horizon", cls: "horizon" });
  const lines = p.line;
  if (lines?.detect) {
    for (let i = 0; i < (lines.nLines ?? 0); i++)
      out.push({
        kind: "line", x1: lines.endpoint11[i] * sa, y1: lines.endpoint12[i] * sa, x2: lines.endpoint21[i] * sa,
        y2: lines.endpoint22[i] * sa, label: "", cls: "fieldline",
      });
  }
  const c = p.corner;
  if (c?.detect) {
    const [vx, vy] = c.vc0, [ax, ay] = c.v10, [bx, by] = c.v20;
    out.push({ kind: "line", x1: vx * sa, y1: vy * sa, x2: ax * sa, y2: ay * sa, label: "", cls: "corner" });
    out.push({ kind: "line", x1: vx * sa, y1: vy * sa, x2: bx * sa, y2: by * sa, label: "", cls: "corner" });
    out.push({ kind: "circle", cx: vx * sa, cy: vy * sa, r: 6, label: c.type === 2 ? "T" : "L", cls: "corner" });
  }
  const s = p.spot;
  if (s?.detect) {
    // the spot detector gives its centre in label A (its label B box may be empty)
    const [x0, x1, y0, y1] = s.bboxB ?? [0, 0, 0, 0];
    const label = `spot ${Math.hypot(s.v[0], s.v[1]).toFixed(2)} m`;
    if (x1 > x0 || y1 > y0)
      out.push({ kind: "rect", x: x0 * sb, y: y0 * sb, w: (x1 - x0 + 1) * sb, h: (y1 - y0 + 1) * sb, label, cls: "spot" });
    else out.push({ kind: "circle", cx: s.centroid[0] * sa, cy: s.centroid[1] * sa, r: 8, label, cls: "spot" });
  }
  const g = p.goal;
  if (g?.detect) {
    const boxes = [g.postBoundingBox1].concat(g.type === 3 ? [g.postBoundingBox2] : []);
    boxes.forEach((b: number[], i: number) => {
      const [x0, x1, y0, y1] = b;
      const name = g.type === 3 ? (i === 0 ? "post L" : "post R") : POST_TYPES[g.type] ?? "post";
      const v = i === 0 ? g.v1 : g.v2;
      out.push({
        kind: "rect", x: x0 * sa, y: y0 * sa, w: (x1 - x0 + 1) * sa, h: (y1 - y0 + 1) * sa,
        label: `${name} ${Math.hypot(v[0], v[1]).toFixed(2)} m`, cls: "post",
      });
    });
  }
  const b = p.ball;
  if (b?.detect) {
    const r = Math.max(3, (b.axisMajor * sa) / 2);
    out.push({
      kind: "circle", cx: b.centroid[0] * sa, cy: b.centroid[1] * sa, r,
      label: `ball ${b.r.toFixed(2)} m ${(Math.round(deg(Math.atan2(b.v[1], b.v[0]))) + 0).toFixed(0)}°`, cls: "ball",
    });
  }
  if (rejected) {
    for (const r of (h.rejected ?? []) as Json[]) {
      const [x0, y0, x1, y1] = r.box as number[];
      if (x0 === 0 && y0 === 0 && x1 >= (h.width >> 1) - 1) continue; // a whole-frame check (colour count): no box to draw
      out.push({
        kind: "rect", x: x0 * sa, y: y0 * sa, w: (x1 - x0 + 1) * sa, h: (y1 - y0 + 1) * sa, label: "", cls: "rejected",
        title: `${r.detector}: ${r.text}`,
      });
    }
  }
  return out;
}

/** Whole-frame rejections (e.g. "orange count 0 < 6"): said in text, not drawn. */
export function frameRejections(h: Json): string[] {
  return ((h.rejected ?? []) as Json[])
    .filter((r) => r.box[0] === 0 && r.box[1] === 0 && r.box[2] >= (h.width >> 1) - 1)
    .map((r) => `${r.detector}: ${r.text}`);
}
