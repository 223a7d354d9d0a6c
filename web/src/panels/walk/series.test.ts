// The walk plots' rolling window: appending, trimming to the history length, gaps (nulls) where
// samples paused, latestT, clear; the slider steps of the parameters.
import { describe, expect, it } from "vitest";
import { Rolling, roundTo, stepFor } from "./series";

const ts = (t0: number, n: number, dt = 0.01) => Array.from({ length: n }, (_, i) => Math.round((t0 + i * dt) * 1000) / 1000);

describe("Rolling", () => {
  it("starts empty", () => {
    const r = new Rolling(10);
    expect(r.length).toBe(0);
    expect(r.latestT).toBeNull();
    expect(r.column("t")).toEqual([]);
  });
  it("appends batches, columns side by side", () => {
    const r = new Rolling(10);
    r.append({ t: [0, 0.01, 0.02], x: [1, 2, 3] });
    r.append({ t: [0.03, 0.04], x: [4, 5] });
    expect(r.length).toBe(5);
    expect(r.column("t")).toEqual([0, 0.01, 0.02, 0.03, 0.04]);
    expect(r.column("x")).toEqual([1, 2, 3, 4, 5]);
    expect(r.latestT).toBe(0.04);
    expect(r.column("nope")).toEqual([]);
  });
  it("an empty batch or one without t changes nothing", () => {
    const r = new Rolling(10);
    r.append({ t: [0], x: [1] });
    r.append({ t: [], x: [] });
    r.append({ x: [7] });
    expect(r.column("x")).toEqual([1]);
    expect(r.length).toBe(1);
  });
  it("a pause of more than 50 ms is a gap: one null sample one tick after the last", () => {
    const r = new Rolling(10);
    r.append({ t: [0, 0.01], x: [1, 2], y: [5, 6] });
    r.append({ t: [0.2, 0.21], x: [3, 4], y: [7, 8] });
    expect(r.column("t")).toEqual([0, 0.01, 0.02, 0.2, 0.21]);
    expect(r.column("x")).toEqual([1, 2, null, 3, 4]);
    expect(r.column("y")).toEqual([5, 6, null, 7, 8]);
    expect(r.latestT).toBe(0.21);
  });
  it("no gap for a pause of up to 50 ms", () => {
    const r = new Rolling(10);
    r.append({ t: [0, 0.01], x: [1, 2] });
    r.append({ t: [0.04], x: [3] }); // 30 ms
    expect(r.column("x")).toEqual([1, 2, 3]);
  });
  it("keeps historyS before the newest sample", () => {
    const r = new Rolling(1);
    r.append({ t: [0, 0.5, 1.0, 1.5], x: [0, 1, 2, 3] });
    expect(r.column("t")).toEqual([0.5, 1.0, 1.5]);
    r.append({ t: ts(1.51, 50), x: ts(1.51, 50) });
    expect(r.latestT).toBe(2.0);
    expect(r.column("t")[0]).toBe(1.0);
    expect(r.column("x")[0]).toBe(2);
    expect(r.length).toBe(2 + 50);
    expect(r.column("x").length).toBe(r.length);
  });
  it("trims the gap markers with the samples", () => {
    const r = new Rolling(0.5);
    r.append({ t: [0, 0.01], x: [1, 2] });
    r.append({ t: [1.0, 1.01], x: [3, 4] });
    expect(r.column("t")).toEqual([1.0, 1.01]);
    expect(r.column("x")).toEqual([3, 4]);
  });
  it("clear empties it, and the next batch is no gap", () => {
    const r = new Rolling(10);
    r.append({ t: [0, 0.01], x: [1, 2] });
    r.clear();
    expect(r.length).toBe(0);
    expect(r.latestT).toBeNull();
    expect(r.lastTick).toBe(-1);
    r.append({ t: [5, 5.01], x: [9, 8] });
    expect(r.column("x")).toEqual([9, 8]);
  });
});

describe("slider steps", () => {
  it("stepFor: about a thousandth of the range, a power of ten", () => {
    expect(stepFor(0, 1)).toBeCloseTo(0.001, 15);
    expect(stepFor(0, 0.05)).toBeCloseTo(0.00001, 15);
    expect(stepFor(-90, 90)).toBeCloseTo(0.1, 15);
  });
  it("roundTo: the step's decimals", () => {
    expect(roundTo(0.1 + 0.2, 0.01)).toBe(0.3);
    expect(roundTo(1.23456, 0.001)).toBe(1.235);
    expect(roundTo(12.7, 1)).toBe(13);
  });
});
