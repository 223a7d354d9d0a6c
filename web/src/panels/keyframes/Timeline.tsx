// The keyframe editor's timeline: a ruler to scrub, one block per frame as wide as its duration
// (click selects, drag onto another block reorders, drag the right edge resizes) and the playhead.
// The scale (px per second) fits the whole motion into the timeline's width.
import { useEffect, useRef, useState } from "react";
import type { Problem } from "./api";
import { frameStarts, totalTime, type Motion } from "./model";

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
  useEffect(() => {
    const el = timelineRef.current;
    if (!el) return;
    const ro = new ResizeObserver(() => setTlWidth(el.clientWidth));
    ro.observe(el);
    return () => ro.disconnect();
  }, []);
  const total = totalTime(motion);
  const starts = frameStarts(motion);
  const scale = Math.max(20, (tlWidth - 12) / Math.max(total, 0.5)); // px per second
  const scrubTo = (clientX: number) => {
    const el = timelineRef.current;
    if (!el) return;
    const r = el.getBoundingClientRect();
    onScrub(Math.min(total, Math.max(0, (clientX - r.left - 6 + el.scrollLeft) / scale)));
  };

  return (
    <div className="kf-timeline" ref={timelineRef} data-testid="kf-timeline">
      <div className="kf-ruler" data-testid="kf-scrub"
           onPointerDown={(e) => { (e.target as HTMLElement).setPointerCapture(e.pointerId); scrubTo(e.clientX); }}
           onPointerMove={(e) => e.buttons & 1 && scrubTo(e.clientX)}
           style={{ width: total * scale }}>
        {Array.from({ length: Math.floor(total / 0.5) + 1 }, (_, i) => (
          <span key={i} className="tick" style={{ left: i * 0.5 * scale }}>{i % 2 === 0 ? `${i / 2}s` : ""}</span>
        ))}
      </div>
      <div className="kf-blocks" style={{ width: total * scale }}>
        {motion.frames.map((f, k) => {
          const errs = problemsAt(k);
          return (
            <div key={k} className={`kf-block ${k === sel ? "sel" : ""} ${errs.length ? "bad" : ""} ${dragFrom !== null && dragFrom !== k ? "droppable" : ""}`}
                 style={{ left: starts[k] * scale, width: Math.max(4, f.duration_s * scale - 2) }}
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
  );
}
