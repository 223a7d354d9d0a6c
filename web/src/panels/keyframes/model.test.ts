// The keyframe model: full targets, frame times, the pose at a time (the player's blend),
// stiffness fields, joint order, rounding and normalising a broken file.
import { describe, expect, it } from "vitest";
import {
  blend, frameAt, frameStarts, normalise, ordered, poseAt, round, stiffnessFields, stiffnessFrom, targets, totalTime,
  type JointTable, type Motion,
} from "./model";

const motion: Motion = {
  name: "m", description: "", frames: [
    { duration_s: 1.0, interpolation: "linear", angles_deg: { A: 10 } },
    { duration_s: 0.5, interpolation: "cosine", angles_deg: { B: 20 } },
    { duration_s: 0.5, interpolation: "linear", angles_deg: { A: -10 } },
  ],
};
const start = { A: 0, B: 0 };

describe("targets and times", () => {
  it("a frame holds the previous target of the joints it leaves out", () => {
    expect(targets(motion, start)).toEqual([{ A: 10, B: 0 }, { A: 10, B: 20 }, { A: -10, B: 20 }]);
  });
  it("does not change the start pose", () => {
    targets(motion, start);
    expect(start).toEqual({ A: 0, B: 0 });
  });
  it("frame starts and the total time", () => {
    expect(frameStarts(motion)).toEqual([0, 1.0, 1.5]);
    expect(totalTime(motion)).toBe(2.0);
    expect(totalTime({ ...motion, frames: [] })).toBe(0);
  });
  it("frameAt: the frame being interpolated, the last one after the end", () => {
    expect([0, 0.999, 1.0, 1.49, 1.5, 1.99, 2.0, 10].map((t) => frameAt(motion, t))).toEqual([0, 0, 1, 1, 2, 2, 2, 2]);
  });
});

describe("poseAt (the player's blend)", () => {
  it("blend: linear, cosine, clamped", () => {
    expect(blend(0.25, "linear")).toBe(0.25);
    expect(blend(0.5, "cosine")).toBeCloseTo(0.5, 12);
    expect(blend(0.25, "cosine")).toBeCloseTo(0.5 - 0.5 * Math.SQRT1_2, 12);
    expect(blend(-1, "linear")).toBe(0);
    expect(blend(2, "cosine")).toBe(1);
  });
  it("starts at the start pose", () => {
    expect(poseAt(motion, 0, start)).toEqual({ A: 0, B: 0 });
  });
  it("linear frame: straight from the start pose to the first target", () => {
    expect(poseAt(motion, 0.25, start)).toEqual({ A: 2.5, B: 0 });
    expect(poseAt(motion, 0.5, start).A).toBeCloseTo(5, 12);
  });
  it("cosine frame: slow at both ends, from the previous frame's target", () => {
    const p = poseAt(motion, 1.1, start); // h = 0.2
    expect(p.A).toBe(10);
    expect(p.B).toBeCloseTo(20 * (0.5 - 0.5 * Math.cos(0.2 * Math.PI)), 12); // 1.9098...
    expect(p.B).toBeCloseTo(1.90983, 5);
    expect(poseAt(motion, 1.25, start).B).toBeCloseTo(10, 12);
  });
  it("third frame from the second one's target", () => {
    const p = poseAt(motion, 1.75, start);
    expect(p.A).toBeCloseTo(0, 12);
    expect(p.B).toBe(20);
  });
  it("after the end: the last target", () => {
    expect(poseAt(motion, 2.0, start)).toEqual({ A: -10, B: 20 });
    expect(poseAt(motion, 99, start)).toEqual({ A: -10, B: 20 });
  });
});

describe("stiffness fields", () => {
  it("a number is `all`; blanks elsewhere", () => {
    expect(stiffnessFields(0.7)).toEqual({ all: "0.7", head: "", larm: "", lleg: "", rleg: "", rarm: "" });
    expect(stiffnessFields(undefined).all).toBe("");
  });
  it("a table fills its groups; joint keys are not fields", () => {
    const f = stiffnessFields({ larm: 0.3, rleg: 1, LShoulderRoll: 0.2 });
    expect(f).toEqual({ all: "", head: "", larm: "0.3", lleg: "", rleg: "1", rarm: "" });
  });
  it("back from the fields: nothing set is undefined, only `all` a number", () => {
    expect(stiffnessFrom(stiffnessFields(undefined), undefined)).toBeUndefined();
    expect(stiffnessFrom({ ...stiffnessFields(undefined), all: "0.5" }, undefined)).toBe(0.5);
    expect(stiffnessFrom({ ...stiffnessFields(undefined), all: "0.5", head: "0" }, 0.9)).toEqual({ all: 0.5, head: 0 });
  });
  it("keeps the old table's joint keys", () => {
    const old = { larm: 0.3, LShoulderRoll: 0.2 };
    expect(stiffnessFrom({ ...stiffnessFields(old), larm: "" }, old)).toEqual({ LShoulderRoll: 0.2 });
    expect(stiffnessFrom({ ...stiffnessFields(old), rarm: "0.4" }, old)).toEqual({ LShoulderRoll: 0.2, larm: 0.3, rarm: 0.4 });
  });
});

describe("ordered, round", () => {
  const table = {
    joints: ["HeadYaw", "LShoulderPitch", "RShoulderPitch"].map((name) => ({ name })),
  } as unknown as JointTable;
  it("ordered: the joint table's order, unknown names dropped", () => {
    const out = ordered({ RShoulderPitch: 1, Nope: 5, HeadYaw: 2 }, table);
    expect(Object.keys(out)).toEqual(["HeadYaw", "RShoulderPitch"]);
    expect(out).toEqual({ HeadYaw: 2, RShoulderPitch: 1 });
  });
  it("round: two decimals", () => {
    expect(round(12.345678)).toBe(12.35);
    expect(round(-3.14159)).toBe(-3.14);
    expect(round(60)).toBe(60);
  });
});

describe("normalise (a file that may be broken)", () => {
  it("fills in what is missing, drops non-numbers, keeps the rest", () => {
    const m = normalise({ frames: [{ angles_deg: { HeadYaw: 5, HeadPitch: "x" }, note: "n" }, { duration_s: 2, interpolation: "cosine" }] }, "broken");
    expect(m).toEqual({
      name: "broken", description: "", frames: [
        { duration_s: 1.0, interpolation: "linear", angles_deg: { HeadYaw: 5 }, note: "n" },
        { duration_s: 2, interpolation: "cosine", angles_deg: {} },
      ],
    });
  });
  it("no frames: one empty frame; not an object: an empty motion", () => {
    expect(normalise(null, "x")).toEqual({ name: "x", description: "", frames: [{ duration_s: 1.0, interpolation: "cosine", angles_deg: {} }] });
  });
  it("a valid motion comes back equal", () => {
    expect(JSON.stringify(normalise(motion, "other"))).toBe(JSON.stringify(motion));
  });
});
