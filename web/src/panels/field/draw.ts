// The 2D field view's pure logic: the view transform (field metres <-> canvas pixels), robot-frame
// percepts on the field, pose errors, hit tests, and the frame as a list of shapes in field
// coordinates (`frameShapes`), which `paint` draws on a canvas. Message format: server/field_view.py.
import { roleColor } from "../game/game";

export type Vec2 = [number, number];
export type Pose = [number, number, number]; // x, y (m), heading (rad)

export type Geometry = {
  name: string;
  length_m: number;
  width_m: number;
  border_m: number;
  line_width_m: number;
  lines: { name: string; p1: Vec2; p2: Vec2 }[];
  centre_circle: { x: number; y: number; radius_m: number };
  penalty_marks: { x: number; y: number; size: number }[];
  goal_posts: { name: string; x: number; y: number }[];
  post_diameter_m: number;
  goals: { name: string; x: number; back_x: number; half_width: number }[];
  landmarks: { name: string; kind: string; x: number; y: number }[];
  ball_radius_m: number;
  colors: { carpet: string; line: string; goal: string; ball: string };
};

export type Sees = {
  ball?: Vec2;
  posts?: Vec2[];
  postType?: number;
  corner?: { v: Vec2; type: number };
  lines?: [number, number, number, number][];
  spot?: Vec2;
};

export type FieldRobot = {
  id: string;
  team: string;
  number: number;
  pose: Pose;
  upright: number;
  role?: string; // G, A, D, S, D2 (gcm.team.role; server/field_view.py)
  est?: { pose: Pose; std: [number, number, number]; cov: [number, number, number]; time: number };
  ball?: { field: Vec2; rel: Vec2; p: number; age: number };
  sees?: Sees;
};

export type FieldMsg = {
  channel: string;
  tick: number;
  sim_time_s: number;
  generation: number;
  ball: Vec2 | null;
  robots: FieldRobot[];
  selected?: string;
  // pxx, pyy, pxy: the paper's filter's position covariance per hypothesis (absent for particles)
  particles?: { n: number; x: number[]; y: number[]; a: number[]; w: number[]; pxx?: number[]; pyy?: number[]; pxy?: number[] };
  status?: { mode: string; filter: string; ess: number; agreement: number; resets: number; lastReset: string; dropped: number; injections: number };
};

export type Options = {
  particles: boolean;
  rays: boolean;
  raysFrom: "truth" | "estimate"; // which pose puts the robot-frame percepts on the field
  estimates: boolean; // estimate arrows and error lines
  spread: boolean; // the estimate's 2-sigma position ellipse
  balls: boolean; // each robot's ball estimate
  labels: boolean;
  roles: boolean; // each robot's role as a badge beside it
  allRays: boolean; // rays of every robot, not only the selected one
  flip: boolean; // look from the other side: +x to the left
  trail: boolean; // the selected robot's true and estimated path over the last TRAIL_S seconds
};

export const TRAIL_S = 10;
export const TRAIL_JUMP_M = 0.5; // farther than this between two messages: a jump, not a path

/** The selected robot's recent true and estimated positions (sim time, truth x y, estimate x y or NaN). */
export type Trail = { robot: string; generation: number; t: number[]; truth: number[]; est: number[] };

export const emptyTrail = (robot = "", generation = 0): Trail => ({ robot, generation, t: [], truth: [], est: [] });

/** The trail with this message's sample added and samples older than TRAIL_S dropped (a new robot,
 * scene or a jump back in time, e.g. a reset, starts a new trail). */
export function extendTrail(trail: Trail, msg: FieldMsg, robot: string): Trail {
  const r = msg.robots.find((q) => q.id === robot);
  let t = trail;
  const last = t.t.length ? t.t[t.t.length - 1] : -Infinity;
  if (t.robot !== robot || t.generation !== msg.generation || msg.sim_time_s < last) t = emptyTrail(robot, msg.generation);
  if (!r || msg.sim_time_s === last) return t;
  // a jump (a robot placed by hand, a filter reset) breaks the line instead of drawing it
  const jumped = (xy: number[], x: number, y: number) =>
    xy.length >= 2 && Math.hypot(x - xy[xy.length - 2], y - xy[xy.length - 1]) > TRAIL_JUMP_M;
  const ex = r.est ? r.est.pose[0] : NaN;
  const ey = r.est ? r.est.pose[1] : NaN;
  const gapTruth = jumped(t.truth, r.pose[0], r.pose[1]);
  const gapEst = jumped(t.est, ex, ey);
  if (gapTruth || gapEst) {
    t.t.push(msg.sim_time_s);
    t.truth.push(gapTruth ? NaN : r.pose[0], gapTruth ? NaN : r.pose[1]);
    t.est.push(gapEst ? NaN : ex, gapEst ? NaN : ey);
  }
  t.t.push(msg.sim_time_s);
  t.truth.push(r.pose[0], r.pose[1]);
  t.est.push(ex, ey);
  let drop = 0;
  while (drop < t.t.length && t.t[drop] < msg.sim_time_s - TRAIL_S) drop++;
  if (drop) {
    t.t.splice(0, drop);
    t.truth.splice(0, 2 * drop);
    t.est.splice(0, 2 * drop);
  }
  return t;
}

export const DEFAULT_OPTIONS: Options = {
  particles: true, rays: true, raysFrom: "truth", estimates: true, spread: true, balls: true, labels: true,
  roles: true, allRays: false, flip: false, trail: true,
};

export const TEAM_COLORS: Record<string, string> = { blue: "#3ba7f0", red: "#f05aa8" };
export const teamColor = (team: string) => TEAM_COLORS[team] ?? "#cccccc";

// ------------------------------------------------------------------------------------------ view

/** Canvas px = (ox + sx * x, oy - sy * y) with sx = ±scale; flipped views turn the field by 180°. */
export type View = { scale: number; ox: number; oy: number; flip: boolean };

/** The view that fits the carpet (field + border) into a width x height canvas, centred. */
export function fitView(g: Pick<Geometry, "length_m" | "width_m" | "border_m">, width: number, height: number,
                        flip = false, marginPx = 4): View {
  const w = g.length_m + 2 * g.border_m;
  const h = g.width_m + 2 * g.border_m;
  const scale = Math.max(1e-6, Math.min((width - 2 * marginPx) / w, (height - 2 * marginPx) / h));
  return { scale, ox: width / 2, oy: height / 2, flip };
}

/** Zoom and pan on top of the fitted view: `zoom` x the fitted scale, field point (cx, cy) at the centre. */
export type Zoom = { zoom: number; cx: number; cy: number };
export const NO_ZOOM: Zoom = { zoom: 1, cx: 0, cy: 0 };

export function zoomedView(base: View, z: Zoom): View {
  const scale = base.scale * z.zoom;
  const s = base.flip ? -1 : 1;
  return { scale, ox: base.ox - s * scale * z.cx, oy: base.oy + s * scale * z.cy, flip: base.flip };
}

/** The zoom after scaling by `factor` about canvas point (px, py): the field point under it stays put. */
export function zoomAbout(base: View, z: Zoom, factor: number, px: number, py: number): Zoom {
  const zoom = Math.min(12, Math.max(1, z.zoom * factor));
  if (zoom === 1) return NO_ZOOM;
  const [fx, fy] = toField(zoomedView(base, z), px, py);
  const after = zoomedView(base, { zoom, cx: z.cx, cy: z.cy });
  const [gx, gy] = toField(after, px, py);
  return { zoom, cx: z.cx + fx - gx, cy: z.cy + fy - gy };
}

export function toCanvas(v: View, x: number, y: number): Vec2 {
  const s = v.flip ? -1 : 1;
  return [v.ox + s * v.scale * x, v.oy - s * v.scale * y];
}

export function toField(v: View, px: number, py: number): Vec2 {
  const s = v.flip ? -1 : 1;
  return [(px - v.ox) / (s * v.scale), -(py - v.oy) / (s * v.scale)];
}

/** A heading on the field as a canvas angle (canvas y points down). */
export function canvasAngle(v: View, heading: number): number {
  return -(heading + (v.flip ? Math.PI : 0));
}

// ------------------------------------------------------------------------------------------ geometry

export function wrapAngle(a: number): number {
  const t = (a + Math.PI) % (2 * Math.PI);
  return (t < 0 ? t + 2 * Math.PI : t) - Math.PI;
}

/** A point in a robot's ground frame (x ahead, y left) on the field, seen from `pose`. */
export function robotToField(pose: Pose, p: Vec2): Vec2 {
  const c = Math.cos(pose[2]);
  const s = Math.sin(pose[2]);
  return [pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]];
}

export function poseError(truth: Pose, est: Pose): { dist: number; heading: number } {
  return { dist: Math.hypot(est[0] - truth[0], est[1] - truth[1]), heading: wrapAngle(est[2] - truth[2]) };
}

/** Semi-axes (1 sigma) and direction of a position covariance [xx, yy, xy]. */
export function covEllipse(cov: [number, number, number]): { a: number; b: number; angle: number } {
  const [xx, yy, xy] = cov;
  const mean = (xx + yy) / 2;
  const d = Math.sqrt(Math.max(0, ((xx - yy) / 2) ** 2 + xy * xy));
  return { a: Math.sqrt(Math.max(0, mean + d)), b: Math.sqrt(Math.max(0, mean - d)), angle: 0.5 * Math.atan2(2 * xy, xx - yy) };
}

/** Per hypothesis of the paper's filter, the 2-sigma ellipse of its position Gaussian (m, rad). */
export type Gaussians = { a: number[]; b: number[]; angle: number[] };

export function gaussianEllipses(pxx: number[], pyy: number[], pxy: number[], sigmas = 2): Gaussians {
  const out: Gaussians = { a: [], b: [], angle: [] };
  for (let i = 0; i < pxx.length; i++) {
    const e = covEllipse([pxx[i], pyy[i], pxy[i]]);
    out.a.push(sigmas * e.a);
    out.b.push(sigmas * e.b);
    out.angle.push(e.angle);
  }
  return out;
}

/** Opacity of a particle from its log-weight (0 = best). */
export function particleAlpha(w: number): number {
  return Number.isFinite(w) ? Math.min(1, Math.max(0.12, Math.exp(w))) : 0.12;
}

/** The robot whose true pose is under the canvas point (within `radiusPx`, nearest first), or null. */
export function hitRobot(robots: FieldRobot[], v: View, px: number, py: number, radiusPx: number): string | null {
  let best: string | null = null;
  let bestD = radiusPx;
  for (const r of robots) {
    const [cx, cy] = toCanvas(v, r.pose[0], r.pose[1]);
    const d = Math.hypot(cx - px, cy - py);
    if (d <= bestD) {
      best = r.id;
      bestD = d;
    }
  }
  return best;
}

export function hitBall(ball: Vec2 | null, v: View, px: number, py: number, radiusPx: number): boolean {
  if (!ball) return false;
  const [cx, cy] = toCanvas(v, ball[0], ball[1]);
  return Math.hypot(cx - px, cy - py) <= radiusPx;
}

/** Robot radius on screen: a NAO's ~0.15 m, never smaller than 7 px. */
export const robotRadiusPx = (v: View) => Math.max(7, 0.15 * v.scale);

// ------------------------------------------------------------------------------------------ shapes

export type Role = "trail" | "truth" | "estimate" | "error" | "spread" | "ball" | "ballEstimate" | "particles" | "ray" | "percept" | "label" | "drag" | "roleBadge";

export type Shape =
  | { k: "arrow"; role: Role; x: number; y: number; a: number; color: string; hollow: boolean; selected?: boolean; fallen?: boolean; id?: string }
  | { k: "line"; role: Role; x1: number; y1: number; x2: number; y2: number; color: string; widthPx: number; dash?: number[]; alpha?: number; id?: string; what?: string }
  | { k: "dot"; role: Role; x: number; y: number; rPx: number; color: string; fill: boolean; alpha?: number; id?: string; what?: string }
  | { k: "ellipse"; role: Role; x: number; y: number; a: number; b: number; angle: number; color: string; id?: string }
  | { k: "particles"; role: Role; x: number[]; y: number[]; a: number[]; alpha: number[]; color: string; ell?: Gaussians }
  | { k: "text"; role: Role; x: number; y: number; text: string; color: string }
  | { k: "badge"; role: Role; x: number; y: number; text: string; color: string; id?: string }
  | { k: "path"; role: Role; xy: number[]; color: string; widthPx: number; dash?: number[]; alpha?: number };

export type Drag = { kind: "robot"; id: string; x: number; y: number; a: number } | { kind: "ball"; x: number; y: number };

export const PARTICLE_COLOR = "#f2f2f2";
export const PERCEPT_COLORS = { ball: "#ff8c1a", post: "#ffd900", corner: "#7df07d", line: "#ff4a4a", spot: "#b9a4ff" };

/** Rays from a robot to what it sees now, its percepts put on the field through `pose`. */
export function perceptShapes(id: string, pose: Pose, sees: Sees): Shape[] {
  const out: Shape[] = [];
  const ray = (what: keyof typeof PERCEPT_COLORS, p: Vec2) => {
    const [x, y] = robotToField(pose, p);
    out.push({ k: "line", role: "ray", x1: pose[0], y1: pose[1], x2: x, y2: y, color: PERCEPT_COLORS[what], widthPx: 1.2,
               alpha: 0.85, id, what });
    // rings: a percept is where the robot saw something, not the thing (the true ball is the filled dot)
    out.push({ k: "dot", role: "percept", x, y, rPx: 3.5, color: PERCEPT_COLORS[what], fill: false, id, what });
  };
  if (sees.ball) ray("ball", sees.ball);
  for (const p of sees.posts ?? []) ray("post", p);
  if (sees.corner) ray("corner", sees.corner.v);
  if (sees.spot) ray("spot", sees.spot);
  for (const l of sees.lines ?? []) {
    const [x1, y1] = robotToField(pose, [l[0], l[1]]);
    const [x2, y2] = robotToField(pose, [l[2], l[3]]);
    out.push({ k: "line", role: "percept", x1, y1, x2, y2, color: PERCEPT_COLORS.line, widthPx: 2.5, alpha: 0.75, id, what: "line" });
  }
  return out;
}

/** Everything of one message to draw, back to front, in field coordinates. */
export function frameShapes(msg: FieldMsg, selected: string, o: Options, drag: Drag | null = null,
                            trail: Trail | null = null): Shape[] {
  const out: Shape[] = [];
  if (o.trail && trail && trail.robot === selected && trail.t.length > 1) {
    const sel = msg.robots.find((r) => r.id === selected);
    const c = sel ? teamColor(sel.team) : "#ffffff";
    out.push({ k: "path", role: "trail", xy: trail.truth, color: c, widthPx: 2, alpha: 0.55 });
    out.push({ k: "path", role: "trail", xy: trail.est, color: c, widthPx: 1.5, dash: [4, 3], alpha: 0.8 });
  }
  const robots = msg.robots.map((r) =>
    drag?.kind === "robot" && drag.id === r.id ? { ...r, pose: [drag.x, drag.y, drag.a] as Pose } : r);
  const ball = drag?.kind === "ball" ? ([drag.x, drag.y] as Vec2) : msg.ball;

  if (o.particles && msg.particles && msg.selected === selected) {
    const p = msg.particles;
    const shape: Shape = { k: "particles", role: "particles", x: p.x, y: p.y, a: p.a, alpha: p.w.map(particleAlpha), color: PARTICLE_COLOR };
    if (p.pxx && p.pyy && p.pxy && p.pxx.length === p.x.length) shape.ell = gaussianEllipses(p.pxx, p.pyy, p.pxy);
    out.push(shape);
  }
  for (const r of robots) {
    if (!r.est || !o.estimates) continue;
    const c = teamColor(r.team);
    const [ex, ey] = r.est.pose;
    if (o.spread && (r.id === selected || !o.particles)) {
      const e = covEllipse(r.est.cov);
      if (e.a > 0) out.push({ k: "ellipse", role: "spread", x: ex, y: ey, a: 2 * e.a, b: 2 * e.b, angle: e.angle, color: c, id: r.id });
    }
    out.push({ k: "line", role: "error", x1: r.pose[0], y1: r.pose[1], x2: ex, y2: ey, color: "#f0c040", widthPx: 1.5, dash: [3, 3], id: r.id });
  }
  if (o.balls) {
    for (const r of robots) {
      if (!r.ball || !r.est) continue;
      const fresh = r.ball.age < 1.0;
      out.push({ k: "line", role: "ballEstimate", x1: r.est.pose[0], y1: r.est.pose[1], x2: r.ball.field[0], y2: r.ball.field[1],
                 color: teamColor(r.team), widthPx: 1, dash: [1, 3], alpha: fresh ? 0.6 : 0.25, id: r.id });
      out.push({ k: "dot", role: "ballEstimate", x: r.ball.field[0], y: r.ball.field[1], rPx: 5, color: teamColor(r.team), fill: false,
                 alpha: fresh ? 1 : 0.4, id: r.id });
    }
  }
  if (o.rays) {
    for (const r of robots) {
      if (!r.sees || (r.id !== selected && !o.allRays)) continue;
      const from = o.raysFrom === "estimate" && r.est ? r.est.pose : r.pose;
      out.push(...perceptShapes(r.id, from, r.sees));
    }
  }
  if (ball) out.push({ k: "dot", role: "ball", x: ball[0], y: ball[1], rPx: 5, color: "#ff8c1a", fill: true });
  for (const r of robots) {
    const c = teamColor(r.team);
    if (r.est && o.estimates) out.push({ k: "arrow", role: "estimate", x: r.est.pose[0], y: r.est.pose[1], a: r.est.pose[2], color: c, hollow: true, id: r.id });
    out.push({ k: "arrow", role: "truth", x: r.pose[0], y: r.pose[1], a: r.pose[2], color: c, hollow: false,
               selected: r.id === selected, fallen: r.upright < 0.5, id: r.id });
    if (o.labels) out.push({ k: "text", role: "label", x: r.pose[0], y: r.pose[1], text: String(r.number), color: "#000000" });
  }
  // role badges last: on top of every robot, readable where robots crowd
  if (o.roles) {
    for (const r of robots) {
      if (r.role) out.push({ k: "badge", role: "roleBadge", x: r.pose[0], y: r.pose[1], text: r.role, color: roleColor(r.role), id: r.id });
    }
  }
  if (drag?.kind === "robot") {
    const orig = msg.robots.find((r) => r.id === drag.id);
    if (orig) out.push({ k: "line", role: "drag", x1: orig.pose[0], y1: orig.pose[1], x2: drag.x, y2: drag.y, color: "#ffffff", widthPx: 1, dash: [4, 4] });
  }
  return out;
}

/** The selected robot's readout: truth, estimate, error, spread, filter status, ball error. */
export function readout(msg: FieldMsg, selected: string): string {
  const r = msg.robots.find((q) => q.id === selected);
  if (!r) return `${selected}: not in this scene`;
  const deg = (a: number) => (a * 180) / Math.PI;
  const pose = (p: Pose) => `(${p[0].toFixed(2)}, ${p[1].toFixed(2)}) m ${deg(p[2]).toFixed(0)}°`;
  const parts = [`${r.id} true ${pose(r.pose)}`];
  if (!r.est) {
    parts.push(r.sees ? "no estimate: its world model is not running" : "no world model (perception off)");
  } else {
    const e = poseError(r.pose, r.est.pose);
    parts.push(`est ${pose(r.est.pose)}`, `error ${(e.dist * 100).toFixed(0)} cm ${deg(e.heading).toFixed(1)}°`,
               `σ ${(r.est.std[0] * 100).toFixed(0)}/${(r.est.std[1] * 100).toFixed(0)} cm ${deg(r.est.std[2]).toFixed(0)}°`);
  }
  if (msg.status && msg.selected === r.id) {
    const st = msg.status;
    parts.push(`${st.mode} · ESS ${st.ess.toFixed(2)} · fit ${st.agreement.toFixed(2)} · resets ${st.resets} · injections ${st.injections}`);
  }
  if (r.ball && msg.ball) {
    const d = Math.hypot(r.ball.field[0] - msg.ball[0], r.ball.field[1] - msg.ball[1]);
    parts.push(`ball err ${(d * 100).toFixed(0)} cm, p ${r.ball.p.toFixed(2)}, age ${r.ball.age.toFixed(1)} s`);
  }
  return parts.join(" · ");
}

// ------------------------------------------------------------------------------------------ painting

export function paintField(ctx: CanvasRenderingContext2D, g: Geometry, v: View): void {
  const { scale } = v;
  ctx.fillStyle = "#14171c";
  ctx.fillRect(0, 0, ctx.canvas.width, ctx.canvas.height);
  const [cx0, cy0] = toCanvas(v, -(g.length_m / 2 + g.border_m), g.width_m / 2 + g.border_m);
  const [cx1, cy1] = toCanvas(v, g.length_m / 2 + g.border_m, -(g.width_m / 2 + g.border_m));
  ctx.fillStyle = g.colors.carpet;
  ctx.fillRect(Math.min(cx0, cx1), Math.min(cy0, cy1), Math.abs(cx1 - cx0), Math.abs(cy1 - cy0));
  ctx.strokeStyle = g.colors.line;
  ctx.lineWidth = Math.max(1, g.line_width_m * scale);
  ctx.globalAlpha = 0.9;
  ctx.beginPath();
  for (const l of g.lines) {
    ctx.moveTo(...toCanvas(v, l.p1[0], l.p1[1]));
    ctx.lineTo(...toCanvas(v, l.p2[0], l.p2[1]));
  }
  for (const m of g.penalty_marks) {
    const h = m.size / 2;
    ctx.moveTo(...toCanvas(v, m.x - h, m.y));
    ctx.lineTo(...toCanvas(v, m.x + h, m.y));
    ctx.moveTo(...toCanvas(v, m.x, m.y - h));
    ctx.lineTo(...toCanvas(v, m.x, m.y + h));
  }
  ctx.stroke();
  ctx.beginPath();
  const [ccx, ccy] = toCanvas(v, g.centre_circle.x, g.centre_circle.y);
  ctx.arc(ccx, ccy, g.centre_circle.radius_m * scale, 0, 2 * Math.PI);
  ctx.stroke();
  // goals: the frame behind the line, and the posts
  ctx.strokeStyle = g.colors.goal;
  ctx.lineWidth = Math.max(1.5, 0.04 * scale);
  for (const goal of g.goals) {
    ctx.beginPath();
    ctx.moveTo(...toCanvas(v, goal.x, goal.half_width));
    ctx.lineTo(...toCanvas(v, goal.back_x, goal.half_width));
    ctx.lineTo(...toCanvas(v, goal.back_x, -goal.half_width));
    ctx.lineTo(...toCanvas(v, goal.x, -goal.half_width));
    ctx.stroke();
  }
  ctx.fillStyle = g.colors.goal;
  for (const p of g.goal_posts) {
    ctx.beginPath();
    ctx.arc(...toCanvas(v, p.x, p.y), Math.max(2.5, (g.post_diameter_m / 2) * scale), 0, 2 * Math.PI);
    ctx.fill();
  }
  ctx.globalAlpha = 1;
  // +x: towards the red half
  ctx.font = `${Math.max(10, Math.round(0.22 * scale))}px system-ui, sans-serif`;
  ctx.textBaseline = "middle";
  ctx.textAlign = "center";
  ctx.globalAlpha = 0.55;
  for (const [team, sx] of [["blue", -1], ["red", 1]] as const) {
    const [tx, ty] = toCanvas(v, sx * g.length_m / 4, -(g.width_m / 2 + g.border_m / 2));
    ctx.fillStyle = teamColor(team);
    ctx.fillText(`${team} half`, tx, ty);
  }
  ctx.globalAlpha = 1;
}

function arrow(ctx: CanvasRenderingContext2D, v: View, s: Extract<Shape, { k: "arrow" }>): void {
  const [x, y] = toCanvas(v, s.x, s.y);
  const r = robotRadiusPx(v);
  const ang = canvasAngle(v, s.a);
  ctx.save();
  ctx.translate(x, y);
  if (s.selected) {
    ctx.strokeStyle = "#ffd54a";
    ctx.lineWidth = 2.5;
    ctx.beginPath();
    ctx.arc(0, 0, r + 4, 0, 2 * Math.PI);
    ctx.stroke();
  }
  ctx.rotate(ang);
  ctx.beginPath();
  // a disc with a pointed nose: the body and where it faces
  ctx.moveTo(r * 1.7, 0);
  ctx.arc(0, 0, r, 0.55, 2 * Math.PI - 0.55);
  ctx.closePath();
  if (s.hollow) {
    ctx.strokeStyle = "#0b0d10"; // a dark edge keeps the dashes visible over particles and lines
    ctx.lineWidth = 4;
    ctx.globalAlpha = 0.6;
    ctx.stroke();
    ctx.globalAlpha = 1;
    ctx.setLineDash([4, 2]);
    ctx.strokeStyle = s.color;
    ctx.lineWidth = 2;
    ctx.stroke();
    ctx.setLineDash([]);
  } else {
    ctx.fillStyle = s.color;
    ctx.globalAlpha = s.fallen ? 0.45 : 1;
    ctx.fill();
    ctx.globalAlpha = 1;
    ctx.strokeStyle = "#0b0d10";
    ctx.lineWidth = 1;
    ctx.stroke();
    if (s.fallen) {
      ctx.rotate(-ang);
      ctx.strokeStyle = "#f0c040";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(-r * 0.7, -r * 0.7);
      ctx.lineTo(r * 0.7, r * 0.7);
      ctx.moveTo(r * 0.7, -r * 0.7);
      ctx.lineTo(-r * 0.7, r * 0.7);
      ctx.stroke();
    }
  }
  ctx.restore();
}

export function paintShapes(ctx: CanvasRenderingContext2D, v: View, shapes: Shape[]): void {
  for (const s of shapes) {
    ctx.globalAlpha = 1;
    switch (s.k) {
      case "particles": {
        // one path per opacity level: 1000 particles cost a few canvas calls, not thousands
        const LEVELS = 6;
        const len = Math.max(5, 0.12 * v.scale);
        ctx.fillStyle = s.color;
        ctx.strokeStyle = s.color;
        ctx.lineWidth = 1;
        for (let level = 0; level < LEVELS; level++) {
          const members: number[] = [];
          for (let i = 0; i < s.x.length; i++) {
            if (Math.min(LEVELS - 1, Math.floor(s.alpha[i] * LEVELS)) === level) members.push(i);
          }
          if (!members.length) continue;
          ctx.globalAlpha = (level + 1) / LEVELS;
          ctx.beginPath();
          for (const i of members) {
            const [px, py] = toCanvas(v, s.x[i], s.y[i]);
            const a = canvasAngle(v, s.a[i]);
            ctx.rect(px - 1.5, py - 1.5, 3, 3);
            ctx.moveTo(px, py);
            ctx.lineTo(px + len * Math.cos(a), py + len * Math.sin(a));
          }
          ctx.fill();
          ctx.stroke();
          if (s.ell) {
            // the paper's filter: each hypothesis' position Gaussian (2 sigma) around its mean, outlined
            ctx.beginPath();
            for (const i of members) {
              const [px, py] = toCanvas(v, s.x[i], s.y[i]);
              const ea = Math.max(1, s.ell.a[i] * v.scale);
              const ang = canvasAngle(v, s.ell.angle[i]);
              ctx.moveTo(px + ea * Math.cos(ang), py + ea * Math.sin(ang));
              ctx.ellipse(px, py, ea, Math.max(1, s.ell.b[i] * v.scale), ang, 0, 2 * Math.PI);
            }
            ctx.globalAlpha = 0.5 * (level + 1) / LEVELS;
            ctx.stroke();
          }
        }
        break;
      }
      case "line": {
        ctx.globalAlpha = s.alpha ?? 1;
        ctx.strokeStyle = s.color;
        ctx.lineWidth = s.widthPx;
        ctx.setLineDash(s.dash ?? []);
        ctx.beginPath();
        ctx.moveTo(...toCanvas(v, s.x1, s.y1));
        ctx.lineTo(...toCanvas(v, s.x2, s.y2));
        ctx.stroke();
        ctx.setLineDash([]);
        break;
      }
      case "dot": {
        ctx.globalAlpha = s.alpha ?? 1;
        ctx.beginPath();
        ctx.arc(...toCanvas(v, s.x, s.y), s.rPx, 0, 2 * Math.PI);
        if (s.fill) {
          ctx.fillStyle = s.color;
          ctx.fill();
          ctx.strokeStyle = "#000000";
          ctx.lineWidth = 0.8;
          ctx.stroke();
        } else {
          ctx.strokeStyle = s.color;
          ctx.lineWidth = 2;
          ctx.stroke();
        }
        break;
      }
      case "ellipse": {
        const [x, y] = toCanvas(v, s.x, s.y);
        ctx.strokeStyle = s.color;
        ctx.globalAlpha = 0.9;
        ctx.lineWidth = 1.5;
        ctx.setLineDash([3, 2]);
        ctx.beginPath();
        ctx.ellipse(x, y, Math.max(1, s.a * v.scale), Math.max(1, s.b * v.scale), canvasAngle(v, s.angle), 0, 2 * Math.PI);
        ctx.stroke();
        ctx.setLineDash([]);
        break;
      }
      case "arrow":
        arrow(ctx, v, s);
        break;
      case "path": {
        ctx.globalAlpha = s.alpha ?? 1;
        ctx.strokeStyle = s.color;
        ctx.lineWidth = s.widthPx;
        ctx.setLineDash(s.dash ?? []);
        ctx.beginPath();
        let pen = false;
        for (let i = 0; i < s.xy.length; i += 2) {
          if (!Number.isFinite(s.xy[i])) {
            pen = false; // no estimate then: a gap
            continue;
          }
          const [px, py] = toCanvas(v, s.xy[i], s.xy[i + 1]);
          if (pen) ctx.lineTo(px, py);
          else ctx.moveTo(px, py);
          pen = true;
        }
        ctx.stroke();
        ctx.setLineDash([]);
        break;
      }
      case "badge": {
        // a rounded tag up and to the right of the robot (screen space: the same place whatever the heading)
        const [x, y] = toCanvas(v, s.x, s.y);
        const r = robotRadiusPx(v);
        const h = Math.max(11, Math.round(r * 1.05));
        ctx.font = `bold ${Math.round(h * 0.78)}px system-ui, sans-serif`;
        const w = Math.max(h, ctx.measureText(s.text).width + 6);
        const bx = x + r * 0.75;
        let by = y - r * 0.75 - h;
        if (by < 1) by = y + r * 0.75; // at the top edge (a robot out on the border strip): below it
        ctx.fillStyle = s.color;
        ctx.strokeStyle = "#0b0d10";
        ctx.lineWidth = 1;
        ctx.beginPath();
        ctx.roundRect(bx, by, w, h, 3);
        ctx.fill();
        ctx.stroke();
        ctx.fillStyle = "#111111";
        ctx.textAlign = "center";
        ctx.textBaseline = "middle";
        ctx.fillText(s.text, bx + w / 2, by + h / 2 + 0.5);
        break;
      }
      case "text": {
        const [x, y] = toCanvas(v, s.x, s.y);
        ctx.font = `bold ${Math.max(9, Math.round(robotRadiusPx(v) * 1.1))}px system-ui, sans-serif`;
        ctx.textAlign = "center";
        ctx.textBaseline = "middle";
        ctx.fillStyle = s.color;
        ctx.fillText(s.text, x, y + 0.5);
        break;
      }
    }
  }
  ctx.globalAlpha = 1;
}
