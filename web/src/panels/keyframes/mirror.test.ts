// Mirroring by the joint table (as GET /api/keyframes/joints gives it: roll and yaw change sign,
// pitch keeps it, L<->R swap, the head mirrors onto itself).
import { describe, expect, it } from "vitest";
import { mirrorFrame, mirrorLimbOnto, type Frame, type GroupInfo, type JointInfo, type JointTable } from "./model";

function joint(name: string, group: string): JointInfo {
  // the server's rule (server/routers/keyframes.py mirror_joint)
  const mirror = name.startsWith("Head") ? name : (name[0] === "L" ? "R" : "L") + name.slice(1);
  const flip = (name.includes("Roll") || name.includes("Yaw")) && !name.includes("YawPitch");
  return { name, min_deg: -120, max_deg: 120, group, mirror, mirror_sign: flip ? -1 : 1 };
}
const groups: GroupInfo[] = [
  { id: "head", title: "Head", joints: ["HeadYaw", "HeadPitch"], mirror: "head" },
  { id: "larm", title: "Left arm", joints: ["LShoulderPitch", "LShoulderRoll", "LElbowYaw"], mirror: "rarm" },
  { id: "lleg", title: "Left leg", joints: ["LHipYawPitch", "LHipRoll"], mirror: "rleg" },
  { id: "rleg", title: "Right leg", joints: ["RHipYawPitch", "RHipRoll"], mirror: "lleg" },
  { id: "rarm", title: "Right arm", joints: ["RShoulderPitch", "RShoulderRoll", "RElbowYaw"], mirror: "larm" },
];
const table: JointTable = {
  joints: groups.flatMap((g) => g.joints.map((j) => joint(j, g.id))),
  groups, starts: ["standing"], bases: ["feet"], max_duration_s: 60,
};
const larm = groups[1];

describe("mirrorFrame", () => {
  const f: Frame = {
    duration_s: 0.8, interpolation: "cosine", note: "wave", stiffness: { larm: 0.5, all: 1, LShoulderRoll: 0.3 },
    angles_deg: { HeadYaw: 30, HeadPitch: -10, LShoulderPitch: 80, LShoulderRoll: 60, LElbowYaw: -40, LHipYawPitch: -20, RHipRoll: 5 },
  };
  const m = mirrorFrame(f, table);

  it("swaps left and right; roll and yaw change sign, pitch and HipYawPitch keep it", () => {
    expect(m.angles_deg).toEqual({
      HeadYaw: -30, HeadPitch: -10, LHipRoll: -5, RHipYawPitch: -20, RShoulderPitch: 80, RShoulderRoll: -60, RElbowYaw: 40,
    });
  });
  it("in the table's order", () => {
    expect(Object.keys(m.angles_deg)).toEqual(["HeadYaw", "HeadPitch", "LHipRoll", "RHipYawPitch", "RShoulderPitch", "RShoulderRoll", "RElbowYaw"]);
  });
  it("mirrors stiffness groups and joints, keeps the rest of the frame", () => {
    expect(m.stiffness).toEqual({ rarm: 0.5, all: 1, RShoulderRoll: 0.3 });
    expect([m.duration_s, m.interpolation, m.note]).toEqual([0.8, "cosine", "wave"]);
    expect(mirrorFrame({ ...f, stiffness: 0.6 }, table).stiffness).toBe(0.6);
  });
  it("zero stays +0 (no -0 in the file)", () => {
    const z = mirrorFrame({ duration_s: 1, interpolation: "linear", angles_deg: { LShoulderRoll: 0 } }, table);
    expect(Object.is(z.angles_deg.RShoulderRoll, 0)).toBe(true);
  });
  it("twice is the frame again; the original is unchanged", () => {
    expect(mirrorFrame(m, table).angles_deg).toEqual(f.angles_deg);
    expect(f.angles_deg.LShoulderRoll).toBe(60);
  });
});

describe("mirrorLimbOnto", () => {
  const f: Frame = { duration_s: 1, interpolation: "linear", angles_deg: { LShoulderRoll: 20, RShoulderRoll: -10, HeadYaw: 3 } };
  const pose = { LShoulderPitch: 90, LShoulderRoll: 60, LElbowYaw: -40, RShoulderPitch: 0, RShoulderRoll: -10, RElbowYaw: 0, HeadYaw: 3 };

  it("puts the left arm of the pose, mirrored, onto the right arm of the frame", () => {
    const out = mirrorLimbOnto(f, larm, pose, table);
    expect(out.angles_deg).toEqual({ HeadYaw: 3, LShoulderRoll: 20, RShoulderPitch: 90, RShoulderRoll: -60, RElbowYaw: 40 });
    expect(Object.keys(out.angles_deg)).toEqual(["HeadYaw", "LShoulderRoll", "RShoulderPitch", "RShoulderRoll", "RElbowYaw"]);
  });
  it("the source side is left as the frame had it (even unset)", () => {
    const out = mirrorLimbOnto(f, larm, pose, table);
    expect("LShoulderPitch" in out.angles_deg).toBe(false);
    expect(f.angles_deg).toEqual({ LShoulderRoll: 20, RShoulderRoll: -10, HeadYaw: 3 });
  });
  it("the right arm goes onto the left", () => {
    const out = mirrorLimbOnto(f, groups[4], { ...pose, RShoulderRoll: -15, RElbowYaw: 70, RShoulderPitch: 45 }, table);
    expect(out.angles_deg).toMatchObject({ LShoulderPitch: 45, LShoulderRoll: 15, LElbowYaw: -70, RShoulderRoll: -10 });
  });
});
