import { describe, expect, it } from "vitest";
import {
  LatestOnly, branchMarks, formatBytes, formatTime, fractionToTick, keyAction, nextSnapshot, prevSnapshot, span,
  tickToFraction, type TimelineStatus,
} from "./timeline";

function status(patch: Partial<TimelineStatus> = {}): TimelineStatus {
  return {
    enabled: true, interval_s: 1, branch: "main", keep_future: false, start_tick: 0, end_tick: 350, tick: 350,
    time_s: 3.5, in_past: false, running: false, snapshots: 4, snapshot_ticks: [0, 100, 200, 300],
    memory_bytes: 1 << 20, snapshot_ms: 120, branches: [], ...patch,
  };
}

describe("track geometry", () => {
  it("maps ticks to fractions and back inside the held range", () => {
    expect(tickToFraction(175, 100, 400)).toBeCloseTo(0.25);
    expect(tickToFraction(50, 100, 400)).toBe(0);
    expect(tickToFraction(900, 100, 400)).toBe(1);
    expect(fractionToTick(0.25, 100, 400, 400)).toBe(175);
    expect(fractionToTick(-3, 100, 400, 400)).toBe(100);
  });
  it("never seeks beyond the end of the branch", () => {
    // the bar is one interval wide on a fresh scene: its right part is future not simulated yet
    const [lo, hi] = span({ start_tick: 0, end_tick: 30, tick: 30, interval_s: 1 });
    expect([lo, hi]).toEqual([0, 100]);
    expect(fractionToTick(0.9, lo, hi, 30)).toBe(30);
  });
  it("spans the current tick when it ran past the last status", () => {
    expect(span({ start_tick: 200, end_tick: 500, tick: 620, interval_s: 1 })).toEqual([200, 620]);
  });
});

describe("snapshots", () => {
  const ticks = [0, 100, 200, 300];
  it("finds the previous and the next", () => {
    expect(prevSnapshot(ticks, 250, 0)).toBe(200);
    expect(prevSnapshot(ticks, 200, 0)).toBe(100); // strictly before: Shift+← from a snapshot goes on back
    expect(prevSnapshot(ticks, 0, 0)).toBe(0);
    expect(nextSnapshot(ticks, 100, 350)).toBe(200);
    expect(nextSnapshot(ticks, 320, 350)).toBe(350); // none after: the end
  });
});

describe("keys", () => {
  it("steps a tick and jumps by snapshots", () => {
    const st = status({ tick: 250, in_past: true });
    expect(keyAction("ArrowLeft", false, st)).toEqual({ kind: "seek", tick: 249 });
    expect(keyAction("ArrowLeft", true, st)).toEqual({ kind: "seek", tick: 200 });
    expect(keyAction("ArrowRight", false, st)).toEqual({ kind: "step", ticks: 1 });
    expect(keyAction("ArrowRight", true, st)).toEqual({ kind: "seek", tick: 300 });
    expect(keyAction("Home", false, st)).toEqual({ kind: "seek", tick: 0 });
    expect(keyAction("End", false, st)).toEqual({ kind: "seek", tick: 350 });
  });
  it("at the ends: nothing to go back to, forward plays on", () => {
    const st = status({ tick: 0 });
    expect(keyAction("ArrowLeft", false, st)).toBeNull();
    expect(keyAction("Home", false, st)).toBeNull();
    const atEnd = status();
    expect(keyAction("End", false, atEnd)).toBeNull();
    expect(keyAction("ArrowRight", true, atEnd)).toEqual({ kind: "step", ticks: 100 });
  });
  it("does nothing without a timeline", () => {
    expect(keyAction("ArrowLeft", false, null)).toBeNull();
    expect(keyAction("ArrowLeft", false, status({ enabled: false, tick: 20 }))).toBeNull();
    expect(keyAction("x", false, status())).toBeNull();
  });
});

describe("labels", () => {
  it("formats times and sizes", () => {
    expect(formatTime(83.456)).toBe("1:23.46");
    expect(formatTime(5)).toBe("0:05.00");
    expect(formatBytes(512)).toBe("512 B");
    expect(formatBytes(3 * 1024 * 1024 + 100)).toBe("3.0 MiB");
  });
  it("places branch markers at their fork", () => {
    const st = status({
      branches: [
        { name: "before push", start_tick: 0, end_tick: 900, snapshots: 9, fork_tick: 100 },
        { name: "old", start_tick: 0, end_tick: 50, snapshots: 1, fork_tick: null },
      ],
    });
    expect(branchMarks(st, 0, 400)).toEqual([
      { name: "before push", at: 0.25, end: 900 },
      { name: "old", at: null, end: 50 },
    ]);
  });
});

describe("LatestOnly", () => {
  it("keeps one request in flight and sends only the newest waiting one", async () => {
    const sent: number[] = [];
    let release: () => void = () => {};
    const q = new LatestOnly<number>((v) => {
      sent.push(v);
      return new Promise<void>((r) => (release = r));
    });
    q.push(1);
    q.push(2);
    q.push(3);
    expect(sent).toEqual([1]);
    release();
    await new Promise((r) => setTimeout(r, 0));
    expect(sent).toEqual([1, 3]);
    release();
    await new Promise((r) => setTimeout(r, 0));
    expect(q.pending).toBe(false);
  });
});
