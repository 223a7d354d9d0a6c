import { describe, expect, it } from "vitest";
import { eyeAt, fieldToView, frameEye, viewToField } from "./camera";
import { DRAG_FULL_M, planPush, type Limits } from "./push";

const limits: Limits = { ball_max_n_s: 0.45, robot_max_n_s: 6, over_limit: "clamp", ball_mass_kg: 0.055, robot_mass_kg: 5.3 };

describe("planPush", () => {
  it("scales a drag so that DRAG_FULL_M asks for the limit", () => {
    const p = planPush(DRAG_FULL_M / 2, 0, "ball", limits);
    expect(p.size).toBeCloseTo(0.225);
    expect(p.over).toBe(false);
    expect(p.text).toBe("ball: 0.23 N·s · leaves at ≈4.1 m/s");
    expect(planPush(0, -DRAG_FULL_M, "blue2", limits).requested).toEqual([0, -6, 0]);
  });
  it("says a longer drag is clamped, and to what speed", () => {
    const p = planPush(3, 4, "ball", limits); // 5 m: 2.5x the limit
    expect(p.over).toBe(true);
    expect(p.applied).toBe(0.45);
    expect(p.text).toContain("→ clamped to 0.45 N·s (limit)");
    expect(p.text).toContain("≈8.2 m/s");
  });
  it("says a longer drag is refused when the server refuses", () => {
    const p = planPush(0, 3, "red3", { ...limits, over_limit: "refuse" });
    expect(p.applied).toBe(0);
    expect(p.text).toBe("red3: 9.00 N·s — over the limit of 6 N·s: will be refused");
  });
});

describe("camera maths", () => {
  it("converts field and view coordinates both ways", () => {
    expect(fieldToView([1, 2, 3])).toEqual([1, 3, -2]);
    expect(viewToField(fieldToView([1, 2, 3]))).toEqual([1, 2, 3]);
  });
  it("puts the eye at the distance that fits the sphere", () => {
    const e = frameEye([0, 0, 0], 1, 90, 1, [1, 0], 0);
    expect(e[0]).toBeCloseTo(Math.SQRT2);
    const wide = frameEye([0, 0, 0], 1, 90, 0.5, [0, 1], 0); // narrow pane: the width limits
    expect(wide[2]).toBeGreaterThan(Math.SQRT2);
    const up = eyeAt([1, 0, 1], 2, [0, -3], 30);
    expect(up[1]).toBeCloseTo(1);
    expect(up[2]).toBeCloseTo(1 - Math.sqrt(3));
  });
});
