// Pure helpers of the keyframe editor: the motion data (as in keyframes/*.toml), the pose at a
// time (the same blend as runtime/motion/keyframes.py blend() and the player), mirroring by the
// server's mirror table (GET /api/keyframes/joints, one table shared with Python), stiffness
// fields. The undo history is in history.ts.

export type Interp = "linear" | "cosine";
export type Stiffness = number | Record<string, number>;
export type Frame = {
  duration_s: number;
  interpolation: Interp;
  note?: string;
  stiffness?: Stiffness;
  angles_deg: Record<string, number>;
};
export type Motion = { name: string; description: string; stiffness?: number; frames: Frame[] };
export type JointInfo = { name: string; min_deg: number; max_deg: number; group: string; mirror: string; mirror_sign: number };
export type GroupInfo = { id: string; title: string; joints: string[]; mirror: string };
export type JointTable = { joints: JointInfo[]; groups: GroupInfo[]; starts: string[]; bases: string[]; max_duration_s: number };
export type Pose = Record<string, number>;

export const clone = <T,>(x: T): T => JSON.parse(JSON.stringify(x));

/** A motion as the editor needs it, from a file that may be broken (its problems are shown, not hidden). */
export function normalise(raw: any, name: string): Motion {
  const m: any = raw && typeof raw === "object" ? { ...raw } : {};
  if (typeof m.name !== "string") m.name = name;
  if (typeof m.description !== "string") m.description = "";
  const frames = Array.isArray(m.frames) ? m.frames : [];
  m.frames = frames.map((f: any) => {
    const g: any = f && typeof f === "object" ? { ...f } : {};
    if (typeof g.duration_s !== "number") g.duration_s = 1.0;
    if (g.interpolation !== "linear" && g.interpolation !== "cosine") g.interpolation = "linear";
    const a = g.angles_deg && typeof g.angles_deg === "object" ? g.angles_deg : {};
    g.angles_deg = Object.fromEntries(Object.entries(a).filter(([, v]) => typeof v === "number"));
    return g;
  });
  if (!m.frames.length) m.frames = [{ duration_s: 1.0, interpolation: "cosine", angles_deg: {} }];
  return m as Motion;
}

/** Fraction of the way from the previous target at phase h (0..1): as runtime blend(). */
export function blend(h: number, interp: Interp): number {
  h = Math.min(Math.max(h, 0), 1);
  return interp === "cosine" ? 0.5 - 0.5 * Math.cos(Math.PI * h) : h;
}

/** Each frame's full target pose: joints a frame leaves out keep the previous target. */
export function targets(m: Motion, start: Pose): Pose[] {
  let q = { ...start };
  return m.frames.map((f) => (q = { ...q, ...f.angles_deg }));
}

export function frameStarts(m: Motion): number[] {
  const out: number[] = [];
  let t = 0;
  for (const f of m.frames) {
    out.push(t);
    t += f.duration_s;
  }
  return out;
}

export const totalTime = (m: Motion) => m.frames.reduce((a, f) => a + f.duration_s, 0);

/** The pose the player commands at time t (s) after the motion starts from `start`. */
export function poseAt(m: Motion, t: number, start: Pose): Pose {
  const tg = targets(m, start);
  let t0 = 0;
  for (let k = 0; k < m.frames.length; k++) {
    const d = m.frames[k].duration_s;
    if (t - t0 < d) {
      const src = k === 0 ? start : tg[k - 1];
      const w = blend((t - t0) / d, m.frames[k].interpolation);
      const out: Pose = {};
      for (const j of Object.keys(tg[k])) out[j] = src[j] + w * (tg[k][j] - src[j]);
      return out;
    }
    t0 += d;
  }
  return tg[tg.length - 1] ?? { ...start };
}

/** Which frame is being interpolated at time t. */
export function frameAt(m: Motion, t: number): number {
  let t0 = 0;
  for (let k = 0; k < m.frames.length; k++) {
    t0 += m.frames[k].duration_s;
    if (t < t0) return k;
  }
  return m.frames.length - 1;
}

// ------------------------------------------------------------------ mirror
export function mirrorAngles(a: Record<string, number>, table: JointTable): Record<string, number> {
  const by = Object.fromEntries(table.joints.map((j) => [j.name, j]));
  const out: Record<string, number> = {};
  for (const [j, v] of Object.entries(a)) out[by[j].mirror] = by[j].mirror_sign * v || 0; // exact sign flip; no -0
  return ordered(out, table);
}

const SIDE_SWAP: Record<string, string> = { larm: "rarm", rarm: "larm", lleg: "rleg", rleg: "lleg" };

export function mirrorStiffness(s: Stiffness | undefined, table: JointTable): Stiffness | undefined {
  if (s === undefined || typeof s === "number") return s;
  const by = Object.fromEntries(table.joints.map((j) => [j.name, j]));
  const out: Record<string, number> = {};
  for (const [k, v] of Object.entries(s)) out[SIDE_SWAP[k] ?? by[k]?.mirror ?? k] = v;
  return out;
}

export function mirrorFrame(f: Frame, table: JointTable): Frame {
  return { ...f, angles_deg: mirrorAngles(f.angles_deg, table), stiffness: mirrorStiffness(f.stiffness, table) };
}

/** Put group `g`'s angles (from `pose`), mirrored, onto the other side of frame `f`. */
export function mirrorLimbOnto(f: Frame, g: GroupInfo, pose: Pose, table: JointTable): Frame {
  const picked: Record<string, number> = {};
  for (const j of g.joints) picked[j] = pose[j];
  return { ...f, angles_deg: ordered({ ...f.angles_deg, ...mirrorAngles(picked, table) }, table) };
}

export const round = (v: number) => Math.round(v * 100) / 100;

export function ordered(a: Record<string, number>, table: JointTable): Record<string, number> {
  const out: Record<string, number> = {};
  for (const j of table.joints) if (j.name in a) out[j.name] = a[j.name];
  return out;
}

// ------------------------------------------------------------------ stiffness fields
export const STIFF_KEYS = ["all", "head", "larm", "lleg", "rleg", "rarm"];

export function stiffnessFields(s: Stiffness | undefined): Record<string, string> {
  const out: Record<string, string> = Object.fromEntries(STIFF_KEYS.map((k) => [k, ""]));
  if (typeof s === "number") out.all = String(s);
  else if (s) for (const k of STIFF_KEYS) if (k in s) out[k] = String(s[k]);
  return out;
}

/** Back from the fields: nothing set -> undefined (inherit); only `all` -> a number. Joint keys kept. */
export function stiffnessFrom(fields: Record<string, string>, old: Stiffness | undefined): Stiffness | undefined {
  const out: Record<string, number> = {};
  if (old && typeof old === "object") for (const [k, v] of Object.entries(old)) if (!STIFF_KEYS.includes(k)) out[k] = v;
  for (const k of STIFF_KEYS) if (fields[k] !== "" && fields[k] !== undefined) out[k] = Number(fields[k]);
  const keys = Object.keys(out);
  if (!keys.length) return undefined;
  if (keys.length === 1 && keys[0] === "all") return out.all;
  return out;
}
