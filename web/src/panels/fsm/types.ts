// What GET /api/robots/{id}/fsm and the fsm/<robot> stream carry (server/routers/fsm.py, server/fsm_debug.py).

export type Declared = { from: string; event: string; to: string };
export type FsmGraph = { name: string; initial: string; states: string[]; transitions: Declared[]; events: string[] };

export type Taken = {
  seq: number; // the machine's n-th transition: no gaps, so a missing one is known
  time: number;
  from: string;
  event: string; // "set_state" for a forced state
  to: string;
  values: Record<string, number | null>;
};

export type MachineStatus = {
  state: string;
  since: number;
  time_in_state: number;
  count: number;
  dropped_events: number;
  time_in: Record<string, number>;
  pending: string | null;
  history?: Taken[];
  recent?: Taken[];
};

export type Breakpoint = { id: number; robot: string; machine: string; state: string | null; event: string | null; hits: number };

export type Hit = {
  n: number;
  breakpoint: Breakpoint;
  robot: string;
  machine: string;
  transition: Taken;
  tick: number;
  time_s: number;
  message: string;
};

export type RobotFsm = {
  robot: string;
  tick: number;
  time_s: number;
  version: number;
  order: string[];
  machines: Record<string, { graph: FsmGraph; status: MachineStatus }>;
  breakpoints: Breakpoint[];
  last_hit: Hit | null;
};

export type FsmFrame = {
  robot: string;
  tick: number;
  time_s: number;
  generation: number;
  behaviour: boolean;
  version: number;
  machines: Record<string, MachineStatus>;
  breakpoints: Breakpoint[];
  last_hit: Hit | null;
};

export const FORCED = "set_state";
