import { describe, expect, it } from "vitest";
import { fromMessage, labelNames, labelToRgba, overlayShapes, pixelAt, yuyvToRgba } from "./visionFrame";

function message(header: object, payload: Uint8Array): ArrayBuffer {
  const h = new TextEncoder().encode(JSON.stringify(header));
  const buf = new Uint8Array(4 + h.length + payload.length);
  new DataView(buf.buffer).setUint32(0, h.length, true);
  buf.set(h, 4);
  buf.set(payload, 4 + h.length);
  return buf.buffer;
}

// an 16×8 image: label A 8×4, label B 2×1
function frame() {
  const w = 16, h = 8;
  const yuyv = new Uint8Array(2 * w * h);
  for (let i = 0; i < yuyv.length; i++) yuyv[i] = i % 251;
  const la = new Uint8Array((w / 2) * (h / 2)).fill(8);
  la[3] = 1;
  const lb = new Uint8Array(2).fill(9);
  const parts = [
    { name: "yuyv", offset: 0, length: yuyv.length },
    { name: "labelA", offset: yuyv.length, length: la.length },
    { name: "labelB", offset: yuyv.length + la.length, length: lb.length },
  ];
  const payload = new Uint8Array(yuyv.length + la.length + lb.length);
  payload.set(yuyv); payload.set(la, yuyv.length); payload.set(lb, yuyv.length + la.length);
  return fromMessage(message({ width: w, height: h, parts }, payload));
}

describe("vision frames", () => {
  it("decode into the image and its label images", () => {
    const f = frame();
    expect([f.width, f.height, f.yuyv.length, f.labelA.length, f.labelB.length]).toEqual([16, 8, 256, 32, 2]);
    expect(f.yuyv[5]).toBe(5);
  });
  it("read a pixel's Y, U, V, colortable index and labels as UPenn's code does", () => {
    const f = frame();
    const p = pixelAt(f, 7, 1)!; // pair 3 of row 1: bytes 32 + 12 .. 32 + 15
    expect([p.Y, p.U, p.V]).toEqual([46, 45, 47]);
    expect(p.index).toBe(((44 >> 2) << 12) | ((45 >> 2) << 6) | (47 >> 2)); // the first Y of the pair
    expect(p.labelA).toBe(1); // label A (3, 0)
    expect(labelNames(p.labelB)).toEqual(["orange", "field"]);
    expect(pixelAt(f, 16, 0)).toBeNull();
    expect(pixelAt(f, -1, 0)).toBeNull();
  });
  it("convert grey YUYV to grey RGB and colour labels (no label transparent)", () => {
    const rgba = yuyvToRgba(new Uint8Array([100, 128, 200, 128]), 2, 1);
    expect(Array.from(rgba)).toEqual([100, 100, 100, 255, 200, 200, 200, 255]);
    expect(Array.from(labelToRgba(new Uint8Array([0, 1, 3])))).toEqual([0, 0, 0, 0, 255, 128, 0, 255, 128, 128, 128, 255]);
  });
  it("draw detections in image pixels and skip whole-frame rejections", () => {
    const h = {
      width: 640, scale_a: 2, scale_b: 4, horizon: [0, 10, 319, 12],
      percepts: {
        ball: { detect: 1, centroid: [100, 50], axisMajor: 20, r: 0.5, v: [0.5, 0, 0.03, 1] },
        goal: { detect: 1, type: 1, postBoundingBox1: [10, 14, 20, 80], v1: [3, 4, 0, 1] },
        spot: { detect: 1, bboxB: [0, 0, 0, 0], centroid: [160, 180], v: [2.7, 0, 0, 1] },
      },
      rejected: [
        { detector: "ball", text: "fill rate 0.21 < 0.35", box: [5, 6, 9, 10] },
        { detector: "goal", text: "yellow count 0 < 100", box: [0, 0, 319, 239] },
      ],
    };
    const s = overlayShapes(h);
    const ball = s.find((x) => x.cls === "ball")!;
    expect(ball).toMatchObject({ kind: "circle", cx: 200, cy: 100, r: 20 });
    expect(ball.label).toBe("ball 0.50 m 0°");
    expect(s.find((x) => x.cls === "post")).toMatchObject({ x: 20, y: 40, w: 10, h: 122, label: "post L 5.00 m" });
    expect(s.find((x) => x.cls === "spot")).toMatchObject({ kind: "circle", cx: 320, cy: 360, label: "spot 2.70 m" });
    const rej = s.filter((x) => x.cls === "rejected");
    expect(rej).toHaveLength(1);
    expect(rej[0]).toMatchObject({ x: 10, y: 12, w: 10, h: 10, title: "ball: fill rate 0.21 < 0.35" });
    expect(s.find((x) => x.cls === "horizon")).toMatchObject({ x1: 0, y1: 20, x2: 638, y2: 24 });
    expect(overlayShapes(h, false).some((x) => x.cls === "rejected")).toBe(false);
  });
});
