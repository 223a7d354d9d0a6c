import { describe, expect, it } from "vitest";
import { formatDuration, formatValues, mergeHistory, missing } from "./history";
import type { Taken } from "./types";

const tr = (seq: number): Taken => ({ seq, time: seq * 0.5, from: `s${seq - 1}`, event: "e", to: `s${seq}`, values: {} });
const range = (a: number, b: number) => Array.from({ length: b - a + 1 }, (_, i) => tr(a + i));

describe("history merge by sequence number", () => {
  it("appends what is new, once, in order, even when frames overlap", () => {
    let h = mergeHistory([], range(1, 5)).history;
    const m = mergeHistory(h, [tr(7), tr(4), tr(5), tr(6)]); // overlapping, out of order
    h = m.history;
    expect(h.map((t) => t.seq)).toEqual([1, 2, 3, 4, 5, 6, 7]);
    expect(m.added.map((t) => t.seq)).toEqual([6, 7]);
    expect(m.gapAfter).toBeNull();
    expect(mergeHistory(h, range(3, 7)).added).toEqual([]); // a frame with nothing new
  });

  it("notices a gap between what it had and the next frame, and a GET fills it in place", () => {
    const h = mergeHistory([], range(1, 3)).history;
    const m = mergeHistory(h, range(10, 12)); // 4..9 fell between two frames (latest-wins)
    expect(m.gapAfter).toBe(3);
    expect(missing(m.history)).toBe(6);
    const filled = mergeHistory(m.history, range(4, 12)); // GET ?since=3
    expect(filled.history.map((t) => t.seq)).toEqual(range(1, 12).map((t) => t.seq));
    expect(missing(filled.history)).toBe(0);
    expect(filled.gapAfter).toBeNull();
  });

  it("a first frame is no gap, and duplicates within one frame count once", () => {
    expect(mergeHistory([], range(40, 45)).gapAfter).toBeNull();
    expect(mergeHistory([], [tr(2), tr(2), tr(3)]).history.map((t) => t.seq)).toEqual([2, 3]);
  });

  it("keeps the newest `keep`", () => {
    const h = mergeHistory([], range(1, 30), 10).history;
    expect(h.map((t) => t.seq)).toEqual(range(21, 30).map((t) => t.seq));
  });
});

describe("formatting", () => {
  it("shows trigger values short, a non-finite one as ∞", () => {
    expect(formatValues({ ball_x: 0.16012, ball_age: null })).toBe("ball_x=0.16 ball_age=∞");
    expect(formatValues({})).toBe("");
  });
  it("shows durations", () => {
    expect(formatDuration(1.234)).toBe("1.2 s");
    expect(formatDuration(75.2)).toBe("75 s");
    expect(formatDuration(300)).toBe("5.0 min");
    expect(formatDuration(-1)).toBe("—");
  });
});
