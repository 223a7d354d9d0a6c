// One vision frame on a canvas: the YUYV image as RGB, label A or B blended over it, and the detections drawn
// from the frame's vcm tables as SVG (rejected candidates faint, their failing check on hover). Reports the
// pixel under the cursor, clicks and dragged rectangles in image pixels.
import { useEffect, useMemo, useRef, useState } from "react";
import "./frameview.css";
import { labelToRgba, overlayShapes, pixelAt, yuyvToRgba, type PixelInfo, type Shape, type VisionFrame } from "./visionFrame";

export type Layers = { image: boolean; label: "none" | "A" | "B"; blend: number; overlays: boolean; rejected: boolean };
export const DEFAULT_LAYERS: Layers = { image: true, label: "none", blend: 0.6, overlays: true, rejected: true };

type Props = {
  frame: VisionFrame;
  layers: Layers;
  onHover?: (p: PixelInfo | null) => void;
  onPick?: (x: number, y: number) => void;
  onRect?: (box: [number, number, number, number]) => void;
  testid?: string;
  fit?: boolean; // as large as the parent allows (the parent sets a size container), else the parent's width
};

function ShapeView({ s, onTitle }: { s: Shape; onTitle: (t: string | null) => void }) {
  const text = (x: number, y: number) =>
    s.label ? (
      <text x={x} y={y} className={`lbl ${s.cls}`}>
        {s.label}
      </text>
    ) : null;
  if (s.kind === "circle")
    return (
      <g data-testid={`ov-${s.cls}`} data-cx={s.cx} data-cy={s.cy}>
        <circle cx={s.cx} cy={s.cy} r={s.r} className={s.cls} />
        {text(s.cx + s.r + 3, s.cy - s.r)}
      </g>
    );
  if (s.kind === "line")
    return (
      <g data-testid={`ov-${s.cls}`}>
        <line x1={s.x1} y1={s.y1} x2={s.x2} y2={s.y2} className={s.cls} />
        {text(s.x2 - 60, s.y2 - 4)}
      </g>
    );
  return (
    <g data-testid={`ov-${s.cls}`} data-title={s.title}
      onMouseEnter={() => s.title && onTitle(s.title)} onMouseLeave={() => s.title && onTitle(null)}>
      <rect x={s.x} y={s.y} width={s.w} height={s.h} className={s.cls}>
        {s.title ? <title>{s.title}</title> : null}
      </rect>
      {text(s.x, s.y - 4)}
    </g>
  );
}

export default function FrameView({ frame, layers, onHover, onPick, onRect, testid, fit }: Props) {
  const canvas = useRef<HTMLCanvasElement>(null);
  const [title, setTitle] = useState<string | null>(null);
  const [drag, setDrag] = useState<{ x0: number; y0: number; x1: number; y1: number } | null>(null);
  const { width: w, height: h } = frame;

  useEffect(() => {
    const c = canvas.current;
    if (!c) return;
    c.width = w;
    c.height = h;
    const ctx = c.getContext("2d")!;
    ctx.fillStyle = "#000";
    ctx.fillRect(0, 0, w, h);
    if (layers.image) ctx.putImageData(new ImageData(yuyvToRgba(frame.yuyv, w, h) as Uint8ClampedArray<ArrayBuffer>, w, h), 0, 0);
    if (layers.label !== "none") {
      const scale = layers.label === "A" ? 2 : 8;
      const lw = w / scale, lh = h / scale;
      const off = document.createElement("canvas");
      off.width = lw;
      off.height = lh;
      const label = layers.label === "A" ? frame.labelA : frame.labelB;
      off.getContext("2d")!.putImageData(new ImageData(labelToRgba(label, !layers.image) as Uint8ClampedArray<ArrayBuffer>, lw, lh), 0, 0);
      ctx.imageSmoothingEnabled = false;
      ctx.globalAlpha = layers.image ? layers.blend : 1;
      ctx.drawImage(off, 0, 0, w, h);
      ctx.globalAlpha = 1;
    }
  }, [frame, layers.image, layers.label, layers.blend, w, h]);

  const shapes = useMemo(() => (layers.overlays ? overlayShapes(frame.header, layers.rejected) : []), [frame, layers.overlays, layers.rejected]);
  const at = (e: React.MouseEvent) => {
    const r = canvas.current!.getBoundingClientRect();
    return [Math.floor(((e.clientX - r.left) * w) / r.width), Math.floor(((e.clientY - r.top) * h) / r.height)];
  };
  return (
    <div className="frameview" data-testid={testid} data-seq={frame.header.seq} data-camera={frame.header.camera}
      style={{ aspectRatio: `${w} / ${h}`, width: fit ? `min(100cqw, calc(100cqh * ${w / h}))` : undefined }}>
      <canvas ref={canvas} />
      <svg viewBox={`0 0 ${w} ${h}`} preserveAspectRatio="none" style={{ fontSize: w / 40 }}
        onMouseMove={(e) => {
          const [x, y] = at(e);
          onHover?.(pixelAt(frame, x, y));
          if (drag) setDrag({ ...drag, x1: x, y1: y });
        }}
        onMouseLeave={() => onHover?.(null)}
        onMouseDown={(e) => {
          if (!onPick && !onRect) return;
          const [x, y] = at(e);
          setDrag({ x0: x, y0: y, x1: x, y1: y });
        }}
        onMouseUp={(e) => {
          if (!drag) return;
          const [x, y] = at(e);
          const d = { ...drag, x1: x, y1: y };
          setDrag(null);
          if (Math.abs(d.x1 - d.x0) > 3 && Math.abs(d.y1 - d.y0) > 3 && onRect) onRect([d.x0, d.y0, d.x1, d.y1]);
          else onPick?.(d.x0, d.y0);
        }}>
        {shapes.map((s, i) => (
          <ShapeView key={i} s={s} onTitle={setTitle} />
        ))}
        {drag ? (
          <rect className="drag" x={Math.min(drag.x0, drag.x1)} y={Math.min(drag.y0, drag.y1)}
            width={Math.abs(drag.x1 - drag.x0)} height={Math.abs(drag.y1 - drag.y0)} />
        ) : null}
      </svg>
      {title ? <div className="rejtip" data-testid="rejected-tip">{title}</div> : null}
    </div>
  );
}
