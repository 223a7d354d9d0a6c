import { describe, expect, it } from "vitest";
import {
  DEFAULT_OPTIONS, canvasAngle, covEllipse, gaussianEllipses, fitView, frameShapes, hitRobot, particleAlpha, poseError, readout, robotToField,
  toCanvas, toField, wrapAngle, type FieldMsg, type Shape,
} from "./draw";

const FIELD = { length_m: 9, width_m: 6, border_m: 0.7 };
const close = (a: number[], b: number[], eps = 1e-9) => a.forEach((v, i) => expect(v).toBeCloseTo(b[i], -Math.log10(eps)));

function msg(): FieldMsg {
  return {
    channel: "field/blue2", tick: 10, sim_time_s: 0.1, generation: 1, ball: [0.5, 0],
    selected: "blue2",
    robots: [
      { id: "blue1", team: "blue", number: 1, pose: [-4.3, 0, 0], upright: 1 },
      {
        id: "blue2", team: "blue", number: 2, pose: [1, 2, Math.PI / 2], upright: 1,
        est: { pose: [1.3, 2.4, Math.PI / 2 + 0.1], std: [0.1, 0.1, 0.05], cov: [0.01, 0.01, 0], time: 1 },
        ball: { field: [0.6, 0.1], rel: [0, 0], p: 0.9, age: 0.2 },
        sees: { ball: [1, 0], posts: [[2, 0.5]], postType: 1, lines: [[1, -1, 1, 1]] },
      },
      {
        id: "red3", team: "red", number: 3, pose: [2, 0, Math.PI], upright: 0.1,
        est: { pose: [2, 0, Math.PI], std: [0, 0, 0], cov: [0, 0, 0], time: 1 },
        sees: { ball: [1.5, 0] },
      },
    ],
    particles: { n: 3, x: [1, 1.1, 1.2], y: [2, 2, 2], a: [0, 0, 0], w: [0, -1, -50] },
    status: { mode: "tracking", filter: "particle", ess: 0.5, agreement: 0.8, resets: 2, lastReset: "", dropped: 0, injections: 3 },
  };
}
const of = (shapes: Shape[], role: string, id?: string) => shapes.filter((s) => s.role === role && (id === undefined || ("id" in s && s.id === id)));

describe("view transform", () => {
  it("fits the carpet, centred, +x right and +y up", () => {
    const v = fitView(FIELD, 1048, 600);
    expect(v.scale).toBeCloseTo(Math.min(1040 / 10.4, 592 / 7.4));
    close(toCanvas(v, 0, 0), [524, 300]);
    const [rx, ry] = toCanvas(v, 4.5, 3);
    expect(rx).toBeGreaterThan(524);
    expect(ry).toBeLessThan(300);
    const [x0] = toCanvas(v, -5.2, 0);
    expect(x0).toBeGreaterThanOrEqual(0);
  });
  it("goes back and forth between field and canvas, also flipped", () => {
    for (const flip of [false, true]) {
      const v = fitView(FIELD, 800, 500, flip);
      const [px, py] = toCanvas(v, 1.25, -2.5);
      close(toField(v, px, py), [1.25, -2.5]);
    }
    const flipped = fitView(FIELD, 800, 500, true);
    expect(toCanvas(flipped, 4.5, 0)[0]).toBeLessThan(400); // +x to the left
  });
  it("turns headings into canvas angles (canvas y points down)", () => {
    const v = fitView(FIELD, 800, 500);
    expect(Math.cos(canvasAngle(v, 0))).toBeCloseTo(1);
    expect(Math.sin(canvasAngle(v, Math.PI / 2))).toBeCloseTo(-1); // facing +y: up on screen
    expect(Math.cos(canvasAngle(fitView(FIELD, 800, 500, true), 0))).toBeCloseTo(-1);
  });
});

describe("geometry", () => {
  it("puts robot-frame percepts on the field", () => {
    close(robotToField([1, 2, Math.PI / 2], [1, 0]), [1, 3]); // 1 m ahead of a robot facing +y
    close(robotToField([1, 2, Math.PI / 2], [0, 1]), [0, 2]); // 1 m to its left
    close(robotToField([0, 0, Math.PI], [2, 0.5]), [-2, -0.5]);
  });
  it("wraps angles and measures pose errors", () => {
    expect(wrapAngle(3 * Math.PI / 2)).toBeCloseTo(-Math.PI / 2);
    expect(wrapAngle(-3 * Math.PI / 2)).toBeCloseTo(Math.PI / 2);
    const e = poseError([0, 0, 3.1], [0.3, 0.4, -3.1]);
    expect(e.dist).toBeCloseTo(0.5);
    expect(e.heading).toBeCloseTo(2 * Math.PI - 6.2);
  });
  it("finds the ellipse of a covariance", () => {
    const e = covEllipse([0.04, 0.01, 0]);
    expect([e.a, e.b, e.angle]).toEqual([0.2, 0.1, 0]);
    const r = covEllipse([0.025, 0.025, 0.015]); // the 0.2 x 0.1 ellipse turned by 45°
    expect(r.a).toBeCloseTo(0.2);
    expect(r.b).toBeCloseTo(0.1);
    expect(r.angle).toBeCloseTo(Math.PI / 4);
  });
  it("hits the nearest robot under the pointer, within the radius only", () => {
    const v = fitView(FIELD, 1048, 600);
    const robots = msg().robots;
    const [px, py] = toCanvas(v, 1.05, 2);
    expect(hitRobot(robots, v, px, py, 10)).toBe("blue2");
    const [fx, fy] = toCanvas(v, 0, -2);
    expect(hitRobot(robots, v, fx, fy, 10)).toBeNull();
  });
  it("shows better particles more opaque", () => {
    expect(particleAlpha(0)).toBe(1);
    expect(particleAlpha(-1)).toBeCloseTo(Math.exp(-1));
    expect(particleAlpha(-50)).toBe(0.12);
    expect(particleAlpha(NaN)).toBe(0.12);
  });
});

describe("frame shapes", () => {
  it("draws truth for every robot, estimates and errors only where there is one", () => {
    const s = frameShapes(msg(), "blue2", DEFAULT_OPTIONS);
    expect(of(s, "truth").map((a) => ("id" in a ? a.id : ""))).toEqual(["blue1", "blue2", "red3"]);
    expect(of(s, "estimate").map((a) => ("id" in a ? a.id : ""))).toEqual(["blue2", "red3"]);
    const err = of(s, "error", "blue2")[0] as Extract<Shape, { k: "line" }>;
    expect([err.x1, err.y1, err.x2, err.y2]).toEqual([1, 2, 1.3, 2.4]);
    const red3 = of(s, "truth", "red3")[0] as Extract<Shape, { k: "arrow" }>;
    expect(red3.fallen).toBe(true);
    expect((of(s, "truth", "blue2")[0] as Extract<Shape, { k: "arrow" }>).selected).toBe(true);
    expect(of(s, "ball")).toHaveLength(1);
    expect(of(s, "ballEstimate", "blue2")).toHaveLength(2); // its line and its dot
  });
  it("draws the selected robot's particles, weighted, only when toggled on and for that robot", () => {
    const on = of(frameShapes(msg(), "blue2", DEFAULT_OPTIONS), "particles");
    expect(on).toHaveLength(1);
    expect((on[0] as Extract<Shape, { k: "particles" }>).alpha).toEqual([1, Math.exp(-1), 0.12]);
    expect(of(frameShapes(msg(), "blue2", { ...DEFAULT_OPTIONS, particles: false }), "particles")).toHaveLength(0);
    // a message still carrying the previous selection's particles draws none of them
    expect(of(frameShapes(msg(), "red3", DEFAULT_OPTIONS), "particles")).toHaveLength(0);
  });
  it("draws rays from the selected robot to what it sees, through its true pose or its estimate", () => {
    const s = frameShapes(msg(), "blue2", DEFAULT_OPTIONS);
    const rays = of(s, "ray") as Extract<Shape, { k: "line" }>[];
    expect(rays.map((r) => r.id)).toEqual(["blue2", "blue2"]); // ball and post; not red3's
    close([rays[0].x1, rays[0].y1, rays[0].x2, rays[0].y2], [1, 2, 1, 3]);
    close([rays[1].x2, rays[1].y2], [0.5, 4]);
    const seen = of(s, "percept").filter((p) => "what" in p && p.what === "line") as Extract<Shape, { k: "line" }>[];
    close([seen[0].x1, seen[0].y1, seen[0].x2, seen[0].y2], [2, 3, 0, 3]);
    const viaEst = of(frameShapes(msg(), "blue2", { ...DEFAULT_OPTIONS, raysFrom: "estimate" }), "ray") as Extract<Shape, { k: "line" }>[];
    close([viaEst[0].x1, viaEst[0].y1], [1.3, 2.4]);
    expect(of(frameShapes(msg(), "blue2", { ...DEFAULT_OPTIONS, allRays: true }), "ray")).toHaveLength(3);
    expect(of(frameShapes(msg(), "blue2", { ...DEFAULT_OPTIONS, rays: false }), "ray")).toHaveLength(0);
  });
  it("draws a dragged robot where it is being dragged, with a line from where it was", () => {
    const s = frameShapes(msg(), "blue2", DEFAULT_OPTIONS, { kind: "robot", id: "blue1", x: -1, y: -1, a: 1 });
    const a = of(s, "truth", "blue1")[0] as Extract<Shape, { k: "arrow" }>;
    expect([a.x, a.y, a.a]).toEqual([-1, -1, 1]);
    const d = of(s, "drag")[0] as Extract<Shape, { k: "line" }>;
    expect([d.x1, d.y1, d.x2, d.y2]).toEqual([-4.3, 0, -1, -1]);
  });
  it("sums the selected robot up in one line", () => {
    const text = readout(msg(), "blue2");
    expect(text).toContain("error 50 cm 5.7°");
    expect(text).toContain("tracking · ESS 0.50 · fit 0.80 · resets 2 · injections 3");
    expect(text).toContain("ball err 14 cm");
    expect(readout(msg(), "blue1")).toContain("no world model");
  });
});

describe("zoom and pan", () => {
  it("keeps the field point under the pointer while zooming, and zooms out to the fitted view", async () => {
    const { zoomAbout, zoomedView, NO_ZOOM } = await import("./draw");
    for (const flip of [false, true]) {
      const base = fitView(FIELD, 1000, 700, flip);
      const [px, py] = toCanvas(base, 2, 1);
      const z = zoomAbout(base, NO_ZOOM, 2, px, py);
      expect(z.zoom).toBe(2);
      close(toField(zoomedView(base, z), px, py), [2, 1], 1e-6);
      expect(zoomedView(base, z).scale).toBeCloseTo(2 * base.scale);
      expect(zoomAbout(base, z, 0.1, px, py)).toEqual(NO_ZOOM);
      expect(zoomedView(base, NO_ZOOM)).toEqual(base);
    }
  });
});

describe("trail", () => {
  it("keeps the selected robot's last 10 s of truth and estimate, and starts again for another robot or a reset", async () => {
    const { extendTrail, emptyTrail, TRAIL_S } = await import("./draw");
    let t = emptyTrail();
    for (let k = 0; k <= 30; k++) {
      const m = msg();
      m.sim_time_s = k * 0.5;
      m.robots[1].pose = [k * 0.1, 0, 0];
      if (k % 10 === 5) delete m.robots[1].est; // no estimate then
      t = extendTrail(t, m, "blue2");
    }
    expect(t.t[0]).toBeGreaterThanOrEqual(15 - TRAIL_S);
    expect(t.t).toHaveLength(21);
    expect(t.truth.slice(-2)).toEqual([3, 0]);
    expect(t.est.filter(Number.isNaN)).toHaveLength(4); // k = 15 and 25
    const shapes = frameShapes(msg(), "blue2", DEFAULT_OPTIONS, null, t).filter((s) => s.role === "trail");
    expect(shapes).toHaveLength(2);
    expect(frameShapes(msg(), "red3", DEFAULT_OPTIONS, null, t).filter((s) => s.role === "trail")).toHaveLength(0);
    const jump = msg();
    jump.sim_time_s = 15.5;
    jump.robots[1].pose = [-3, 0, 0]; // kidnapped: 6 m in one message
    const j = extendTrail(t, jump, "blue2");
    expect(j.truth.slice(-4)).toEqual([NaN, NaN, -3, 0]); // a gap, then the new place
    const back = msg();
    back.sim_time_s = 1; // a reset: time went back
    expect(extendTrail(t, back, "blue2").t).toEqual([1]);
    expect(extendTrail(t, back, "red3").robot).toBe("red3");
  });
});

describe("the paper's filter's Gaussians", () => {
  it("are 2-sigma ellipses of each hypothesis' covariance", () => {
    const g = gaussianEllipses([0.04, 0.025], [0.01, 0.025], [0, 0.015]);
    expect(g.a[0]).toBeCloseTo(0.4, 9); // 2 x 0.2 m along x
    expect(g.b[0]).toBeCloseTo(0.2, 9);
    expect(g.angle[0]).toBeCloseTo(0, 9);
    expect(g.a[1]).toBeCloseTo(0.4, 9); // the same ellipse turned by 45 deg
    expect(g.b[1]).toBeCloseTo(0.2, 9);
    expect(g.angle[1]).toBeCloseTo(Math.PI / 4, 9);
  });

  it("come with the hypotheses when the message carries covariances, not for particles", () => {
    const m = msg();
    const rb = { ...m, particles: { ...m.particles!, pxx: [0.01, 0.04, 0.09], pyy: [0.01, 0.04, 0.09], pxy: [0, 0, 0] } };
    const shape = of(frameShapes(rb, "blue2", DEFAULT_OPTIONS), "particles")[0] as Extract<Shape, { k: "particles" }>;
    expect(shape.ell!.a.map((v) => +v.toFixed(9))).toEqual([0.2, 0.4, 0.6]);
    const pf = of(frameShapes(m, "blue2", DEFAULT_OPTIONS), "particles")[0] as Extract<Shape, { k: "particles" }>;
    expect(pf.ell).toBeUndefined();
  });
});

describe("role badges", () => {
  it("tag each robot with a role, in the role's colour, on top of everything, and only when asked", () => {
    const m = msg();
    m.robots[0].role = "G";
    m.robots[1].role = "S";
    const shapes = frameShapes(m, "blue2", DEFAULT_OPTIONS);
    const badges = of(shapes, "roleBadge");
    expect(badges.map((b) => (b.k === "badge" ? [b.id, b.text] : null))).toEqual([["blue1", "G"], ["blue2", "S"]]); // red3: none sent
    expect(badges[0]).toMatchObject({ k: "badge", x: -4.3, y: 0 });
    expect("color" in badges[0] && "color" in badges[1] && badges[0].color !== badges[1].color).toBe(true);
    expect(shapes.slice(-2)).toEqual(badges);
    expect(of(frameShapes(m, "blue2", { ...DEFAULT_OPTIONS, roles: false }), "roleBadge")).toHaveLength(0);
  });
});
