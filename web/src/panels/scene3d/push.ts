// Shift+drag pushes in the 3D view: the impulse a drag on the ground asks for, what the server will
// apply (its limits: GET /api/limits, configs/server/dashboard.toml) and the readout shown while dragging.

export type Limits = {
  ball_max_n_s: number;
  robot_max_n_s: number;
  over_limit: "clamp" | "refuse";
  ball_mass_kg: number;
  robot_mass_kg: number;
};

/** A drag this long on the ground (m) asks for the target's limit: the whole range in one easy drag. */
export const DRAG_FULL_M = 2.0;

export type PushPlan = {
  requested: [number, number, number]; // N·s, sent to the server
  size: number;
  applied: number; // N·s the server will apply (0 when it will refuse)
  limit: number;
  over: boolean;
  text: string;
};

export function planPush(dx_m: number, dy_m: number, target: string, limits: Limits): PushPlan {
  const ball = target === "ball";
  const limit = ball ? limits.ball_max_n_s : limits.robot_max_n_s;
  const scale = limit / DRAG_FULL_M;
  const requested: [number, number, number] = [dx_m * scale, dy_m * scale, 0];
  const size = Math.hypot(dx_m, dy_m) * scale;
  const over = size > limit * (1 + 1e-9);
  const refuse = over && limits.over_limit === "refuse";
  const applied = refuse ? 0 : Math.min(size, limit);
  let text = `${target}: ${size.toFixed(2)} N·s`;
  if (over) text += refuse ? ` — over the limit of ${limit} N·s: will be refused` : ` → clamped to ${limit} N·s (limit)`;
  if (ball && applied > 0) text += ` · leaves at ≈${(applied / limits.ball_mass_kg).toFixed(1)} m/s`;
  return { requested, size, applied, limit, over, text };
}
