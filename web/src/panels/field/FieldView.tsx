// The 2D field view: every robot's true pose and its world model's estimate, the selected robot's
// particles and what it sees now, the true ball and each robot's ball estimate. Live from the
// `field/<selected>` channel (latest-wins, 30 Hz); drawn in requestAnimationFrame from the latest
// message only (React renders the toolbar, never a frame). Click a robot to select it (the dashboard's
// selection); drag a robot to put it somewhere else, standing (POST /api/robots/{id}/place: a kidnap
// test; the wheel turns it while dragging); drag the ball to move it. The wheel zooms about the
// pointer, dragging the field pans, "fit" shows the whole field again.
import { useEffect, useRef, useState } from "react";
import { api } from "../../api";
import { selectRobot, useStore } from "../../store";
import { stream } from "../../stream";
import {
  DEFAULT_OPTIONS, NO_ZOOM, fitView, frameShapes, hitBall, hitRobot, paintField, paintShapes, readout, robotRadiusPx, toField,
  emptyTrail, extendTrail, wrapAngle, zoomAbout, zoomedView, type Drag, type FieldMsg, type Geometry, type Options, type View, type Zoom,
} from "./draw";
import { ROLE_LETTERS, roleColor } from "../game/game";
import "./field.css";

const OPTS_KEY = "touchline.field.options";

function loadOptions(): Options {
  try {
    return { ...DEFAULT_OPTIONS, ...JSON.parse(localStorage.getItem(OPTS_KEY) ?? "{}") };
  } catch {
    return DEFAULT_OPTIONS;
  }
}

const TOGGLES: [keyof Options, string, string][] = [
  ["particles", "particles", "the selected robot's particles (opacity: weight)"],
  ["estimates", "estimates", "each robot's estimated pose (dashed) and its error line to the true pose"],
  ["spread", "2σ", "the 2-sigma ellipse of the estimate's position covariance"],
  ["balls", "ball estimates", "each robot's ball estimate (hollow, team colour)"],
  ["rays", "rays", "what the selected robot sees now: rays to the ball, posts, corners, spot; seen lines"],
  ["allRays", "all rays", "rays of every robot with perception, not only the selected one"],
  ["trail", "trail", "the selected robot's true path (solid) and estimated path (dashed) over the last 10 s"],
  ["labels", "numbers", "player numbers on the robots"],
  ["roles", "roles", "each robot's role: G goalie, A attacker, D defender, S supporter, D2 defender two"],
  ["flip", "flip", "look from the other side (+x to the left)"],
];

type DragState = { drag: Drag; startX: number; startY: number; moved: boolean };
type PanState = { startX: number; startY: number; from: Zoom };

export default function FieldView() {
  const selected = useStore((s) => s.selected);
  const generation = useStore((s) => s.status?.generation ?? 0);
  const [opts, setOpts] = useState<Options>(loadOptions);
  const [legend, setLegend] = useState(true);
  const [note, setNote] = useState("");
  const canvasRef = useRef<HTMLCanvasElement>(null);
  const readoutRef = useRef<HTMLDivElement>(null);
  const msgRef = useRef<FieldMsg | null>(null);
  const trailRef = useRef(emptyTrail());
  const geomRef = useRef<Geometry | null>(null);
  const viewRef = useRef<View | null>(null);
  const dragRef = useRef<DragState | null>(null);
  const baseRef = useRef<View | null>(null); // the fitted view, before zoom and pan
  const zoomRef = useRef<Zoom>(NO_ZOOM);
  const panRef = useRef<PanState | null>(null);
  const [zoomed, setZoomed] = useState(false);
  const dirty = useRef(true);
  const live = useRef({ selected, opts });
  live.current = { selected, opts };

  useEffect(() => {
    localStorage.setItem(OPTS_KEY, JSON.stringify(opts));
    dirty.current = true;
  }, [opts]);

  // the field geometry, once per scene
  useEffect(() => {
    api<Geometry>("GET", "/api/field")
      .then((g) => {
        geomRef.current = g;
        dirty.current = true;
      })
      .catch((e) => setNote(`no field geometry: ${e.message}`));
  }, [generation]);

  // the live data: the latest message only
  useEffect(() => {
    dirty.current = true;
    return stream.subscribe(`field/${selected}`, (m) => {
      msgRef.current = m as FieldMsg;
      trailRef.current = extendTrail(trailRef.current, m as FieldMsg, selected);
      dirty.current = true;
    }, 30);
  }, [selected]);

  // the drawing loop: one rAF per panel, drawing only when something changed
  useEffect(() => {
    const canvas = canvasRef.current!;
    const ctx = canvas.getContext("2d")!;
    let frames = 0;
    let drawMs = 0;
    let raf = 0;
    let size = [0, 0, 0];
    const resize = new ResizeObserver(() => (dirty.current = true));
    resize.observe(canvas.parentElement!);
    const draw = () => {
      raf = requestAnimationFrame(draw);
      const box = canvas.parentElement!.getBoundingClientRect();
      const dpr = window.devicePixelRatio || 1;
      const w = Math.max(1, Math.floor(box.width));
      const h = Math.max(1, Math.floor(box.height));
      if (size[0] !== w || size[1] !== h || size[2] !== dpr) {
        canvas.width = Math.round(w * dpr);
        canvas.height = Math.round(h * dpr);
        canvas.style.width = `${w}px`;
        canvas.style.height = `${h}px`;
        size = [w, h, dpr];
        dirty.current = true;
      }
      const g = geomRef.current;
      if (!dirty.current || !g) return;
      dirty.current = false;
      const t0 = performance.now();
      const { selected: sel, opts: o } = live.current;
      const base = fitView(g, w, h, o.flip);
      baseRef.current = base;
      const v = zoomedView(base, zoomRef.current);
      viewRef.current = v;
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      paintField(ctx, g, v);
      const msg = msgRef.current;
      if (msg) {
        paintShapes(ctx, v, frameShapes(msg, sel, o, dragRef.current?.moved ? dragRef.current.drag : null, trailRef.current));
        if (readoutRef.current) {
          readoutRef.current.textContent = readout(msg, sel);
          readoutRef.current.title = msg.status && msg.selected === sel ? `last reset: ${msg.status.lastReset || "none"}` : "";
        }
        canvas.dataset.tick = String(msg.tick);
        canvas.dataset.robots = String(msg.robots.length);
        canvas.dataset.particles = String(msg.selected === sel && msg.particles && o.particles ? msg.particles.n : 0);
      }
      drawMs = 0.9 * drawMs + 0.1 * (performance.now() - t0);
      canvas.dataset.drawMs = drawMs.toFixed(2); // what a frame costs (smoothed): the 30 fps budget is 33 ms
      canvas.dataset.frames = String(++frames);
      canvas.dataset.view = JSON.stringify({ scale: v.scale, ox: v.ox, oy: v.oy, flip: v.flip });
    };
    raf = requestAnimationFrame(draw);
    return () => {
      cancelAnimationFrame(raf);
      resize.disconnect();
    };
  }, []);

  const at = (e: { clientX: number; clientY: number }) => {
    const r = canvasRef.current!.getBoundingClientRect();
    return [e.clientX - r.left, e.clientY - r.top] as const;
  };

  const onPointerDown = (e: React.PointerEvent) => {
    const v = viewRef.current;
    const msg = msgRef.current;
    if (!v || !msg || e.button !== 0) return;
    const [px, py] = at(e);
    const id = hitRobot(msg.robots, v, px, py, robotRadiusPx(v) + 4);
    if (id) {
      const r = msg.robots.find((q) => q.id === id)!;
      dragRef.current = { drag: { kind: "robot", id, x: r.pose[0], y: r.pose[1], a: r.pose[2] }, startX: px, startY: py, moved: false };
    } else if (hitBall(msg.ball, v, px, py, 9) && msg.ball) {
      dragRef.current = { drag: { kind: "ball", x: msg.ball[0], y: msg.ball[1] }, startX: px, startY: py, moved: false };
    } else {
      panRef.current = { startX: px, startY: py, from: zoomRef.current };
    }
    canvasRef.current!.setPointerCapture(e.pointerId);
  };

  const onPointerMove = (e: React.PointerEvent) => {
    const d = dragRef.current;
    const v = viewRef.current;
    const canvas = canvasRef.current!;
    const [px, py] = at(e);
    const pan = panRef.current;
    if (pan && v) {
      if (pan.from.zoom > 1) {
        const s = v.flip ? -1 : 1;
        const z = pan.from;
        zoomRef.current = { zoom: z.zoom, cx: z.cx - (s * (px - pan.startX)) / v.scale, cy: z.cy + (s * (py - pan.startY)) / v.scale };
        dirty.current = true;
      }
      return;
    }
    if (!d || !v) {
      const msg = msgRef.current;
      const over = msg && v && (hitRobot(msg.robots, v, px, py, robotRadiusPx(v) + 4) || hitBall(msg.ball, v, px, py, 9));
      canvas.style.cursor = over ? "grab" : "default";
      return;
    }
    if (!d.moved && Math.hypot(px - d.startX, py - d.startY) < 4) return;
    d.moved = true;
    const [x, y] = toField(v, px, py);
    d.drag = { ...d.drag, x, y };
    canvas.style.cursor = "grabbing";
    dirty.current = true;
  };

  const onWheel = (e: React.WheelEvent) => {
    const d = dragRef.current;
    if (!d || d.drag.kind !== "robot") {
      const base = baseRef.current;
      if (!base) return;
      const [px, py] = at(e);
      zoomRef.current = zoomAbout(base, zoomRef.current, e.deltaY < 0 ? 1.25 : 0.8, px, py);
      setZoomed(zoomRef.current.zoom > 1);
      dirty.current = true;
      return;
    }
    d.drag = { ...d.drag, a: wrapAngle(d.drag.a + (e.deltaY < 0 ? 1 : -1) * (Math.PI / 12)) };
    d.moved = true;
    dirty.current = true;
  };

  const onPointerUp = async (e: React.PointerEvent) => {
    if (panRef.current) {
      panRef.current = null;
      return;
    }
    const d = dragRef.current;
    if (!d) return;
    canvasRef.current!.releasePointerCapture(e.pointerId);
    const g = geomRef.current;
    const hx = g ? g.length_m / 2 + g.border_m : 10;
    const hy = g ? g.width_m / 2 + g.border_m : 10;
    // dropped beyond the carpet: onto its edge
    const drag = { ...d.drag, x: Math.max(-hx, Math.min(hx, d.drag.x)), y: Math.max(-hy, Math.min(hy, d.drag.y)) };
    try {
      if (drag.kind === "robot") {
        selectRobot(drag.id);
        if (!d.moved) return;
        const body = { x_m: drag.x, y_m: drag.y, yaw_deg: (drag.a * 180) / Math.PI, posture: "stand" };
        await api("POST", `/api/robots/${drag.id}/place`, body);
        setNote(`${drag.id} placed at (${drag.x.toFixed(2)}, ${drag.y.toFixed(2)}) m, ${body.yaw_deg.toFixed(0)}°`);
      } else if (d.moved) {
        await api("POST", "/api/ball/place", { x_m: drag.x, y_m: drag.y });
        setNote(`ball placed at (${drag.x.toFixed(2)}, ${drag.y.toFixed(2)}) m`);
      }
    } catch (err) {
      setNote(`refused: ${(err as Error).message}`);
    } finally {
      dragRef.current = null;
      dirty.current = true;
    }
  };

  const toggle = (k: keyof Options) => setOpts((o) => ({ ...o, [k]: !o[k] }));

  return (
    <div className="fieldview" data-testid="fieldview">
      <div className="fv-bar">
        {TOGGLES.map(([k, label, title]) => (
          <label key={k} title={title}>
            <input type="checkbox" checked={Boolean(opts[k])} onChange={() => toggle(k)} data-testid={`fv-${k}`} /> {label}
          </label>
        ))}
        <label title="which pose puts the selected robot's percepts on the field: the true pose (is the detection right?) or its estimate (does the estimate explain what it sees?)">
          rays from{" "}
          <select value={opts.raysFrom} onChange={(e) => setOpts((o) => ({ ...o, raysFrom: e.target.value as Options["raysFrom"] }))}>
            <option value="truth">true pose</option>
            <option value="estimate">estimate</option>
          </select>
        </label>
        <button onClick={() => setLegend((l) => !l)} title="show or hide the legend">legend</button>
        <button
          disabled={!zoomed}
          onClick={() => {
            zoomRef.current = NO_ZOOM;
            setZoomed(false);
            dirty.current = true;
          }}
          title="the whole field again (wheel zooms about the pointer, drag the field to pan)"
        >
          fit
        </button>
      </div>
      <div className="fv-main">
        <div className="fv-inner">
          <div className="fv-canvas">
            <canvas
              ref={canvasRef}
              data-testid="field-canvas"
              onPointerDown={onPointerDown}
              onPointerMove={onPointerMove}
              onPointerUp={onPointerUp}
              onWheel={onWheel}
            />
          </div>
          {legend && (
            <div className="fv-legend" data-testid="fv-legend">
              <div><span className="sw truth" /> true pose</div>
              <div><span className="sw est" /> estimate</div>
              <div><span className="sw err" /> error</div>
              <div><span className="sw spread" /> 2σ spread</div>
              <div><span className="sw particle" /> particles (selected)</div>
              <div><span className="sw trail" /> trail (10 s)</div>
              <div><span className="sw ball" /> ball (true)</div>
              <div><span className="sw ballest" /> ball estimate</div>
              <div className="fv-roles" title="each robot's role (gcm.team.role; without team play fixed by the player number)">
                roles: {ROLE_LETTERS.map((l) => (
                  <span key={l} className="fv-role" style={{ background: roleColor(l) }}>{l}</span>
                ))}
              </div>
              <div className="fv-rays">
                rays: <span className="c-ball">ball</span> <span className="c-post">post</span> <span className="c-corner">corner</span>{" "}
                <span className="c-line">line</span> <span className="c-spot">spot</span>
              </div>
              <div className="muted">click: select · drag a robot: place it (wheel turns it) · wheel: zoom · drag: pan</div>
            </div>
          )}
        </div>
      </div>
      <div className="fv-readout" ref={readoutRef} data-testid="fv-readout">waiting for the field stream…</div>
      {note && <div className="fv-note muted" data-testid="fv-note">{note}</div>}
    </div>
  );
}
