// The scrub bar's pure logic: ticks <-> positions on the track, the keyboard shortcuts, labels.
// The server's side is server/timeline.py (GET /api/timeline, the `timeline` stream channel).

export const TICK_S = 0.01;

export type BranchInfo = { name: string; start_tick: number; end_tick: number; snapshots: number; fork_tick: number | null };
export type TimelineStatus = {
  enabled: boolean;
  error?: string | null;
  interval_s: number;
  branch: string;
  keep_future: boolean;
  start_tick: number;
  end_tick: number;
  tick: number;
  time_s: number;
  in_past: boolean;
  running: boolean;
  snapshots: number;
  snapshot_ticks: number[];
  memory_bytes: number;
  snapshot_ms: number | null;
  branches: BranchInfo[];
};

/** What the bar shows as its whole width: the held range, and at least one interval (a fresh scene). */
export function span(st: Pick<TimelineStatus, "start_tick" | "end_tick" | "tick" | "interval_s">): [number, number] {
  const lo = st.start_tick;
  const hi = Math.max(st.end_tick, st.tick, lo + Math.round(st.interval_s / TICK_S));
  return [lo, hi];
}

/** Position (0..1) of a tick on the track. */
export function tickToFraction(tick: number, lo: number, hi: number): number {
  if (hi <= lo) return 0;
  return Math.min(1, Math.max(0, (tick - lo) / (hi - lo)));
}

/** The tick under a position on the track, inside the held range [lo, end] (the future beyond the
 * end is not there yet). */
export function fractionToTick(f: number, lo: number, hi: number, end: number): number {
  const t = Math.round(lo + Math.min(1, Math.max(0, f)) * (hi - lo));
  return Math.min(Math.max(t, lo), Math.max(lo, end));
}

/** The newest snapshot strictly before `tick` (the start when there is none). */
export function prevSnapshot(ticks: number[], tick: number, start: number): number {
  let best = start;
  for (const t of ticks) if (t < tick && t > best) best = t;
  return Math.min(best, tick);
}

/** The oldest snapshot strictly after `tick`, else the end of the branch. */
export function nextSnapshot(ticks: number[], tick: number, end: number): number {
  let best = end;
  for (const t of ticks) if (t > tick && t < best) best = t;
  return Math.max(best, tick);
}

export type KeyAction =
  | { kind: "seek"; tick: number }
  | { kind: "step"; ticks: number }
  | null;

/** The shortcut of a key press (Space play/pause stays with the controls bar):
 * ← / → one tick back / forward, with Shift the previous / next snapshot, Home / End the ends of
 * the held range. Forward from the end of the branch is a plain step (the game goes on). */
export function keyAction(key: string, shift: boolean, st: TimelineStatus | null): KeyAction {
  if (!st || !st.enabled) return null;
  const { tick, start_tick: start, end_tick: end } = st;
  switch (key) {
    case "ArrowLeft":
      if (tick <= start) return null;
      return { kind: "seek", tick: shift ? prevSnapshot(st.snapshot_ticks, tick, start) : tick - 1 };
    case "ArrowRight":
      if (shift) {
        const next = nextSnapshot(st.snapshot_ticks, tick, end);
        return next > tick ? { kind: "seek", tick: next } : { kind: "step", ticks: Math.round(st.interval_s / TICK_S) };
      }
      return { kind: "step", ticks: 1 };
    case "Home":
      return tick === start ? null : { kind: "seek", tick: start };
    case "End":
      return tick === end ? null : { kind: "seek", tick: end };
  }
  return null;
}

/** 83.45 s -> "1:23.45". */
export function formatTime(s: number): string {
  const sign = s < 0 ? "-" : "";
  const a = Math.abs(s);
  const m = Math.floor(a / 60);
  const rest = a - 60 * m;
  return `${sign}${m}:${rest.toFixed(2).padStart(5, "0")}`;
}

export function formatBytes(n: number): string {
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(0)} KiB`;
  return `${(n / 1024 / 1024).toFixed(1)} MiB`;
}

/** Markers of the kept branches on the track: where each forks off the current one (null when it
 * shares nothing with it, e.g. its past was evicted). */
export function branchMarks(st: TimelineStatus, lo: number, hi: number): { name: string; at: number | null; end: number }[] {
  return st.branches.map((b) => ({
    name: b.name,
    at: b.fork_tick === null ? null : tickToFraction(b.fork_tick, lo, hi),
    end: b.end_tick,
  }));
}

/** Latest-wins sender: at most one request in flight; a newer one replaces a waiting one. */
export class LatestOnly<T> {
  private busy = false;
  private next: T | null = null;
  constructor(private send: (v: T) => Promise<unknown>) {}
  push(v: T): void {
    if (this.busy) {
      this.next = v;
      return;
    }
    this.busy = true;
    this.send(v)
      .catch(() => {})
      .finally(() => {
        this.busy = false;
        const n = this.next;
        this.next = null;
        if (n !== null) this.push(n);
      });
  }
  get pending(): boolean {
    return this.busy || this.next !== null;
  }
}
