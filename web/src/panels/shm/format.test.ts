import { describe, expect, it } from "vitest";
import { elementUnits, matchField, shownField, shownUnit, type FieldSchema } from "./format";

const position: FieldSchema = {
  name: "position", type: "float64", shape: [3], unit: "rad", desc: "measured joint angles",
  labels: ["HeadYaw", "LKneePitch", "RKneePitch"],
};
const pose: FieldSchema = { name: "pose", type: "float64", shape: [3], unit: "m, m, rad", desc: "field pose" };

describe("units", () => {
  it("converts radians and rad/s to degrees only when asked, element by element", () => {
    expect(shownField([Math.PI, -Math.PI / 2, 0], position, true)).toEqual([180, -90, 0]);
    expect(shownField([Math.PI, 1, 2], position, false)).toEqual([Math.PI, 1, 2]);
    expect(shownField([1, 2, Math.PI], pose, true)).toEqual([1, 2, 180]);
    expect(shownField(Math.PI / 4, { ...pose, shape: [], unit: "rad/s" }, true)).toBeCloseTo(45);
    expect(shownField(3, { ...pose, shape: [], unit: "m" }, true)).toBe(3);
    expect(shownUnit("rad", true)).toBe("deg");
    expect(shownUnit("rad/s", true)).toBe("deg/s");
    expect(shownUnit("m, m, rad", true)).toBe("m, m, deg");
    expect(shownUnit("m/s, m/s, rad/s", true)).toBe("m/s, m/s, deg/s");
    expect(shownUnit("radius", true)).toBe("radius");
    expect(elementUnits("rad", 2)).toEqual(["rad", "rad"]);
  });
});

describe("filter", () => {
  it("matches element labels, and the field itself shows every element", () => {
    expect(matchField(position, "dcm.sensor", "lknee")).toEqual([1]);
    expect(matchField(position, "dcm.sensor", "Knee")).toEqual([1, 2]);
    expect(matchField(position, "dcm.sensor", "posit")).toBe("all");
    expect(matchField(position, "dcm.sensor", "dcm.sens")).toBe("all");
    expect(matchField(position, "dcm.sensor", "")).toBe("all");
    expect(matchField(position, "dcm.sensor", "ankle")).toBeNull();
    expect(matchField(pose, "wcm.robot", "LKnee")).toBeNull();
  });
});
