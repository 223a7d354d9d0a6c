// REST calls of the walk tuner (server/routers/walk.py) and their types.
import { api } from "../../api";

export type ParamDef = {
  key: string;
  name: string;
  group: string;
  group_title: string;
  type: "float" | "bool";
  unit: string;
  min: number | null;
  max: number | null;
  description: string;
};
export type Schema = { groups: { id: string; title: string }[]; params: ParamDef[] };
export type Value = number | boolean;
export type AB = { a: string | null; b: string | null; active: "a" | "b" | null };
export type ParamsView = {
  robot: string;
  values: Record<string, Value>;
  active: Record<string, Value>;
  source: string;
  file_values: Record<string, Value>;
  changed: string[];
  pending: boolean;
  version: number;
  message: string;
  ab: AB;
};
export type Preset = { name: string; modified_s: number; has_backup: boolean; version: string | null };
export type Diff = { robot: string; file: string; differences: { key: string; active: Value; file: Value }[] };
export type Samples = {
  tick: number;
  last_tick: number;
  restart: boolean;
  fields: { name: string; unit: string }[];
  columns: Record<string, number[]>;
  markers: { t: number; text: string }[];
};
export type Metrics = {
  time_s: number;
  state: string;
  walking: boolean;
  steps: number;
  command: number[];
  achieved: number[];
  achieved_window_s: number;
  speed_ratio_x: number | null;
  falls: number;
  since_last_fall_s: number | null;
  fallen: boolean;
  step_period_s: number | null;
  step_period_planned_s: number;
  odometry: {
    since_s: number; distance_m: number; path_m: number; error_m: number | null; error_pct: number | null;
    heading_error_deg: number | null; void: string | null; // void: why there is no drift to show (standing, fallen)
  };
  pattern: { name: string; elapsed_s: number; seconds: number; falls: number; command: number[] } | null;
  params: { version: number; pending: boolean; rejected: number; message: string };
};

const r = (robot: string) => `/api/walk/${encodeURIComponent(robot)}`;

export const walkApi = {
  schema: () => api<Schema>("GET", "/api/walk/schema"),
  presets: () => api<{ presets: Preset[] }>("GET", "/api/walk/presets").then((x) => x.presets),
  params: (robot: string) => api<ParamsView>("GET", `${r(robot)}/params`),
  change: (robot: string, changes: Record<string, Value>) => api<ParamsView>("POST", `${r(robot)}/params`, { changes }),
  revert: (robot: string, keys: string[] | null) => api<ParamsView>("POST", `${r(robot)}/revert`, { keys }),
  load: (robot: string, name: string) => api<ParamsView>("POST", `${r(robot)}/load`, { name }),
  /** With `base_version` (the file's version in this tab's list), a file changed since is a 409 unless `force`. */
  save: (robot: string, name: string, overwrite: boolean, base_version?: string | null, force = false) =>
    api<ParamsView>("POST", `${r(robot)}/save`, { name, overwrite, base_version: base_version ?? null, force }),
  diff: (robot: string, name?: string) =>
    api<Diff>("GET", `${r(robot)}/diff${name ? `?name=${encodeURIComponent(name)}` : ""}`),
  setAB: (robot: string, a: string, b: string) => api<AB>("POST", `${r(robot)}/ab`, { a, b }),
  switchAB: (robot: string, to?: "a" | "b") => api<ParamsView>("POST", `${r(robot)}/ab/switch`, { to: to ?? null }),
  drive: (robot: string, vx: number, vy: number, va: number) =>
    api<{ command: number[] }>("POST", `${r(robot)}/drive`, { vx_m_s: vx, vy_m_s: vy, va_rad_s: va }),
  stop: (robot: string) => api("POST", `${r(robot)}/stop`),
  /** A 409 carries detail {message, robot, after_s, free_pose}: the path walks into that robot. */
  pattern: (robot: string, name: string, seconds: number, scale: number,
            opts: { force?: boolean; start_at?: number[] } = {}) =>
    api("POST", `${r(robot)}/pattern`, { name, seconds, scale, ...opts }),
  push: (robot: string, impulse: number, direction: number) =>
    api("POST", `${r(robot)}/push`, { impulse_n_s: impulse, direction_deg: direction }),
  reset: (robot: string, toStart: boolean) => api("POST", `${r(robot)}/reset`, { to_start: toStart }),
  metrics: (robot: string) => api<Metrics>("GET", `${r(robot)}/metrics`),
  resetMetrics: (robot: string) => api("POST", `${r(robot)}/metrics/reset`),
  samples: (robot: string, since: number) => api<Samples>("GET", `${r(robot)}/samples?since_tick=${since}`),
};
