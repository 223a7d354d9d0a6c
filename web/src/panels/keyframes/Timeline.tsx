// The keyframe editor's timeline: a ruler to scrub, one block per frame as wide as its duration
// (click selects, drag onto another block reorders, drag the right edge resizes) and the playhead.
// The scale (px per second) is the larger of "fit the whole motion" and "the shortest frame at
// least MIN_BLOCK_PX wide" (so every frame can be clicked and labelled; the timeline then scrolls),
// until the user zooms (−/fit/+ or Ctrl+wheel around the pointer). The selected frame is scrolled
// into view.
import { useEffect, useLayoutEffect, useRef, useState } from "react";
import type { Problem } from "./api";
import { frameStarts, totalTime, type Motion } from "./model";

export const MIN_BLOCK_PX = 26; // the shortest frame's width at the automatic zoom
const MAX_SCALE = 2000; // px per second
const TICK_STEPS = [0.05, 0.1, 0.25, 0.5, 1, 2, 5, 10];

/** The automatic scale (px/s): the whole motion fits `width`, unless that makes the shortest frame
 * narrower than MIN_BLOCK_PX. */
export function autoScale(durations: number[], width: number): number {
  const total = durations.reduce((a, b) => a + b, 0);
  const fit = Math.max(20, width / Math.max(total, 0.5));
  const shortest = Math.max(0.05, Math.min(...durations, 10));
  return Math.min(MAX_SCALE, Math.max(fit, MIN_BLOCK_PX / shortest));
}

type Props = {
  motion: Motion;
  sel: number;
  t: number;
  maxDuration: number;
  problemsAt: (frame: number) => Problem[];
  onSelect: (frame: number) => void;
  onScrub: (t: number) => void;
  onMove: (from: number, to: number) => void;
  onResize: (frame: number, duration: number) => void; // during a drag: many calls, one undo step
};

export default function Timeline({ motion, sel, t, maxDuration, problemsAt, onSelect, onScrub, onMove, onResize }: Props) {
  const [dragFrom, setDragFrom] = useState<number | null>(null);
  const timelineRef = useRef<HTMLDivElement>(null);
  const [tlWidth, setTlWidth] = useState(600);
  const resizing = useRef<{ frame: number; x0: number; d0: number } | null>(null);
  const [zoom, setZoom] = useState<number | null>(null); // px/s chosen by the user; null: automatic
  useEffect(() => {
    const el = timelineRef.current;
    if (!el) return;
    const ro = new ResizeObserver(() => setTlWidth(el.clientWidth));
    ro.observe(el);
    return () => ro.disconnect();
  }, []);
  const total = totalTime(motion);
  const starts = frameStarts(motion);
  const fitScale = Math.max(20, (tlWidth - 12) / Math.max(total, 0.5));
  const scale = zoom ?? autoScale(motion.frames.map((f) => f.duration_s), tlWidth - 12); // px per second
  const scaleRef = useRef(scale);
  scaleRef.current = scale;
  const tickStep = TICK_STEPS.find((d) => d * scale >= 44) ?? 10;
  // zoom keeping the time under the pointer (or the left edge) where it is
  const zoomTo = (next: number, clientX?: number) => {
    const el = timelineRef.current;
    const s0 = scaleRef.current;
    const s1 = Math.min(MAX_SCALE, Math.max(5, next));
    setZoom(s1);
    if (!el) return;
    const x = clientX === undefined ? 0 : clientX - el.getBoundingClientRect().left - 6;
    const tAt = (x + el.scrollLeft) / s0;
    requestAnimationFrame(() => (el.scrollLeft = Math.max(0, tAt * s1 - x)));
  };
  const zoomRef = useRef(zoomTo);
  zoomRef.current = zoomTo;
  useEffect(() => {
    const el = timelineRef.current;
    if (!el) return;
    const wheel = (e: WheelEvent) => {
      if (!e.ctrlKey && !e.metaKey) return;
      e.preventDefault(); // not the page's zoom
      zoomRef.current(scaleRef.current * Math.exp(-e.deltaY * 0.002), e.clientX);
    };
    el.addEventListener("wheel", wheel, { passive: false });
    return () => el.removeEventListener("wheel", wheel);
  }, []);
  // the selected frame stays in view (arrow keys, a click on a half-hidden block)
  useLayoutEffect(() => {
    const el = timelineRef.current;
    if (!el || sel >= starts.length) return;
    const x0 = starts[sel] * scale, x1 = x0 + motion.frames[sel].duration_s * scale + 12;
    if (x0 < el.scrollLeft) el.scrollLeft = x0;
    else if (x1 > el.scrollLeft + el.clientWidth) el.scrollLeft = x1 - el.clientWidth;
  }, [sel, scale]); // eslint-disable-line
  const scrubTo = (clientX: number) => {
    const el = timelineRef.current;
    if (!el) return;
    const r = el.getBoundingClientRect();
    onScrub(Math.min(total, Math.max(0, (clientX - r.left - 6 + el.scrollLeft) / scale)));
  };

  return (
    <div className="kf-timeline-wrap">
    <div className="kf-zoom" data-testid="kf-zoom">
      <button onClick={() => zoomTo(scale / 1.5)} title="zoom out (Ctrl+wheel on the timeline)" data-testid="kf-zoom-out">−</button>
      <button onClick={() => setZoom(fitScale)} title="the whole motion in view" className={zoom !== null && Math.abs(zoom - fitScale) < 1e-6 ? "on" : ""}>fit</button>
      <button onClick={() => setZoom(null)} title={`automatic: every frame at least ${MIN_BLOCK_PX} px wide`} className={zoom === null ? "on" : ""}>auto</button>
      <button onClick={() => zoomTo(scale * 1.5)} title="zoom in (Ctrl+wheel on the timeline)" data-testid="kf-zoom-in">+</button>
      <span className="muted" data-testid="kf-scale">{Math.round(scale)} px/s</span>
    </div>
    <div className="kf-timeline" ref={timelineRef} data-testid="kf-timeline">
      <div className="kf-ruler" data-testid="kf-scrub"
           onPointerDown={(e) => { (e.target as HTMLElement).setPointerCapture(e.pointerId); scrubTo(e.clientX); }}
           onPointerMove={(e) => e.buttons & 1 && scrubTo(e.clientX)}
           style={{ width: total * scale }}>
        {Array.from({ length: Math.floor(total / tickStep + 1e-9) + 1 }, (_, i) => (
          <span key={i} className="tick" style={{ left: i * tickStep * scale }}>{+(i * tickStep).toFixed(2)}s</span>
        ))}
      </div>
      <div className="kf-blocks" style={{ width: total * scale }}>
        {motion.frames.map((f, k) => {
          const errs = problemsAt(k);
          const w = Math.max(4, f.duration_s * scale - 2);
          return (
            <div key={k} className={`kf-block ${k === sel ? "sel" : ""} ${errs.length ? "bad" : ""} ${dragFrom !== null && dragFrom !== k ? "droppable" : ""}`}
                 style={{ left: starts[k] * scale, width: w }}
                 draggable data-frame={k + 1} title={[`frame ${k + 1}: ${f.duration_s} s, ${f.interpolation}${f.note ? ` — ${f.note}` : ""}`, ...errs.map((p) => p.message)].join("\n")}
                 onClick={() => onSelect(k)}
                 onDragStart={(e) => { if (resizing.current) return e.preventDefault(); setDragFrom(k); e.dataTransfer.setData("text/plain", String(k)); }}
                 onDragEnd={() => setDragFrom(null)}
                 onDragOver={(e) => e.preventDefault()}
                 onDrop={(e) => { e.preventDefault(); const from = Number(e.dataTransfer.getData("text/plain")); setDragFrom(null); onMove(from, k); }}>
              <span className="num">{k + 1}</span>
              <span className="dur">{f.duration_s}s</span>
              {f.interpolation === "cosine" ? <span className="ic" title="cosine">∿</span> : <span className="ic" title="linear">⟋</span>}
              {f.note && <span className="note">{f.note}</span>}
              <span className="kf-resize" title="drag to change the duration" data-testid={`kf-resize-${k + 1}`}
                    style={{ width: Math.max(2, Math.min(6, w / 5)) }} // never covers a narrow block
                    onClick={(e) => e.stopPropagation()}
                    onPointerDown={(e) => {
                      e.stopPropagation();
                      e.preventDefault(); // no HTML drag (reorder) from the edge
                      (e.target as HTMLElement).setPointerCapture(e.pointerId);
                      resizing.current = { frame: k, x0: e.clientX, d0: f.duration_s };
                    }}
                    onPointerMove={(e) => {
                      const r = resizing.current;
                      if (!r) return;
                      // in 0.05 s steps
                      const d = Math.max(0.05, Math.round((r.d0 + (e.clientX - r.x0) / scale) * 20) / 20);
                      onResize(r.frame, Math.min(d, maxDuration));
                    }}
                    onPointerUp={() => (resizing.current = null)} />
            </div>
          );
        })}
      </div>
      <div className="kf-playhead" style={{ left: 6 + Math.min(t, total) * scale }} />
    </div>
    </div>
  );
}
