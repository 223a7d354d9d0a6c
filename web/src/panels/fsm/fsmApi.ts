// REST calls of the FSM panel (server/routers/fsm.py; OpenAPI at /docs).
import { api } from "../../api";
import type { Breakpoint, Hit, RobotFsm } from "./types";

async function del<T>(path: string): Promise<T> {
  const res = await fetch(path, { method: "DELETE" });
  const data = await res.json().catch(() => ({}));
  if (!res.ok) {
    const msg = typeof data.detail === "string" ? data.detail : data.detail?.message ?? `${res.status} ${res.statusText}`;
    throw Object.assign(new Error(msg), { status: res.status, detail: data.detail });
  }
  return data as T;
}

const r = (robot: string) => `/api/robots/${encodeURIComponent(robot)}/fsm`;

export type BreakpointSpec = { robot: string; machine: string; state?: string; event?: string };

export const fsmApi = {
  get: (robot: string, since = 0) => api<RobotFsm>("GET", `${r(robot)}?since=${since}`),
  force: (robot: string, machine: string, state: string) =>
    api<{ message: string; pending: string }>("POST", `${r(robot)}/${encodeURIComponent(machine)}/state`, { state }),
  event: (robot: string, machine: string, event: string) =>
    api<{ message: string; leads_to: string | null }>("POST", `${r(robot)}/${encodeURIComponent(machine)}/event`, { event }),
  breakpoints: () => api<{ breakpoints: Breakpoint[]; hits: Hit[]; last_hit: Hit | null }>("GET", "/api/fsm/breakpoints"),
  addBreakpoint: (spec: BreakpointSpec) => api<Breakpoint>("POST", "/api/fsm/breakpoints", spec),
  removeBreakpoint: (id: number) => del<Breakpoint>(`/api/fsm/breakpoints/${id}`),
};

/** The breakpoint of `spec` among `bps` (same robot, machine, state or event), if set. */
export function findBreakpoint(bps: Breakpoint[], spec: BreakpointSpec): Breakpoint | undefined {
  return bps.find(
    (b) => b.robot === spec.robot && b.machine === spec.machine && b.state === (spec.state ?? null) && b.event === (spec.event ?? null),
  );
}

/** Breakpoints that can stop `robot`'s `machine` (its own and any robot's). */
export function breakpointsFor(bps: Breakpoint[], robot: string, machine: string): Breakpoint[] {
  return bps.filter((b) => b.machine === machine && (b.robot === robot || b.robot === "any"));
}
