// The layout input from a declared machine, and the real ELK layout of UPenn's 2013 machines
// (reference upenn-runtime.md §6): readable means no state on another, no label on a state, every
// declared transition drawn once.
import ELK from "elkjs/lib/elk.bundled.js";
import { describe, expect, it } from "vitest";
import { edgeId, elkInput, groupTransitions, layoutMachine, overlaps, roundedPath, targetsFrom } from "./graph";
import type { FsmGraph } from "./types";

const t = (from: string, events: string, to: string) => events.split(" ").map((event) => ({ from, event, to }));

const BODY: FsmGraph = {
  name: "body",
  initial: "bodyIdle",
  states: ["bodyIdle", "bodyStart", "bodyStop", "bodyReady", "bodySearch", "bodyApproach", "bodyKick", "bodyOrbit",
    "bodyGotoCenter", "bodyPosition", "bodyObstacle", "bodyObstacleAvoid", "bodyWalkKick"],
  transitions: [
    ...t("bodyStart", "done", "bodyPosition"),
    ...t("bodyPosition", "timeout fall", "bodyPosition"), ...t("bodyPosition", "ballLost", "bodySearch"),
    ...t("bodyPosition", "ballAlign", "bodyOrbit"), ...t("bodyPosition", "approach", "bodyApproach"),
    ...t("bodyPosition", "obstacle", "bodyObstacle"),
    ...t("bodyObstacle", "continue", "bodyGotoCenter"), ...t("bodyObstacle", "clear timeout", "bodyPosition"),
    ...t("bodyObstacle", "avoid", "bodyObstacleAvoid"), ...t("bodyObstacleAvoid", "done", "bodyPosition"),
    ...t("bodySearch", "ball", "bodyPosition"), ...t("bodySearch", "timeout", "bodyGotoCenter"),
    ...t("bodyGotoCenter", "obstacle", "bodyObstacle"), ...t("bodyGotoCenter", "ballFound", "bodyPosition"),
    ...t("bodyGotoCenter", "done timeout", "bodySearch"),
    ...t("bodyOrbit", "timeout ballFar", "bodyPosition"), ...t("bodyOrbit", "ballLost", "bodySearch"),
    ...t("bodyOrbit", "done", "bodyApproach"),
    ...t("bodyApproach", "ballFar timeout fall", "bodyPosition"), ...t("bodyApproach", "ballAlign", "bodyOrbit"),
    ...t("bodyApproach", "ballLost", "bodySearch"), ...t("bodyApproach", "kick", "bodyKick"),
    ...t("bodyApproach", "walkKick", "bodyWalkKick"),
    ...t("bodyKick", "timeout done fall", "bodyPosition"), ...t("bodyWalkKick", "timeout done fall", "bodyPosition"),
  ],
  events: [],
};
BODY.events = [...new Set(BODY.transitions.map((x) => x.event))].sort();

const GAME_STATES = ["gameInitial", "gameReady", "gameSet", "gamePlaying", "gameFinished"];
const GAME: FsmGraph = {
  name: "game",
  initial: "gameInitial",
  states: [...GAME_STATES, "gamePenalized"],
  transitions: [
    ...GAME_STATES.flatMap((s) => GAME_STATES.filter((d) => d !== s).map((d) => ({ from: s, event: d.slice(4).toLowerCase(), to: d }))),
    ...["gameReady", "gameSet", "gamePlaying"].map((s) => ({ from: s, event: "penalized", to: "gamePenalized" })),
    { from: "gamePenalized", event: "unpenalized", to: "gamePlaying" },
  ],
  events: [],
};

describe("layout input", () => {
  it("draws one edge per state pair with all its events, and every state, also unreachable ones", () => {
    const groups = groupTransitions(BODY.transitions);
    const kick = groups.find((g) => g.id === edgeId("bodyKick", "bodyPosition"))!;
    expect(kick.events).toEqual(["timeout", "done", "fall"]);
    expect(groups.reduce((n, g) => n + g.events.length, 0)).toBe(BODY.transitions.length);
    const input = elkInput(BODY);
    expect(input.children!.map((c) => c.id).sort()).toEqual([...BODY.states].sort());
    expect(input.children![0].id).toBe("bodyIdle"); // the initial state first: it leads the model order
    const selfLoop = input.edges!.find((e) => e.id === edgeId("bodyPosition", "bodyPosition"))!;
    expect(selfLoop.labels![0].text).toBe("timeout, fall");
    expect(selfLoop.labels![0].width).toBeGreaterThan(60); // room for the text, in the layout
  });

  it("puts the initial state first even when it is declared later", () => {
    const g = { ...BODY, initial: "bodyStart" };
    expect(elkInput(g).children![0].id).toBe("bodyStart");
  });

  it("knows where each event leads from a state", () => {
    const m = targetsFrom(BODY, "bodyApproach");
    expect(m.get("kick")).toBe("bodyKick");
    expect(m.get("fall")).toBe("bodyPosition");
    expect(m.has("ball")).toBe(false);
  });

  it("rounds the corners of a route", () => {
    const d = roundedPath([{ x: 0, y: 0 }, { x: 0, y: 50 }, { x: 50, y: 50 }]);
    expect(d.startsWith("M0.0,0.0")).toBe(true);
    expect(d).toContain("Q0.0,50.0");
    expect(d.endsWith("L50.0,50.0")).toBe(true);
  });
});

describe("ELK layout of the 2013 machines", () => {
  const elk = new ELK();
  for (const graph of [BODY, GAME]) {
    for (const direction of ["DOWN", "RIGHT"] as const) {
      it(`${graph.name} (${direction}): no state on another, no label on a state, every edge routed`, async () => {
        const laid = await layoutMachine(elk, graph, direction);
        expect(laid.nodes.length).toBe(graph.states.length);
        for (let i = 0; i < laid.nodes.length; i++)
          for (let j = i + 1; j < laid.nodes.length; j++)
            expect(overlaps(laid.nodes[i], laid.nodes[j]), `${laid.nodes[i].id} on ${laid.nodes[j].id}`).toBe(false);
        for (const e of laid.edges) {
          expect(e.points.length, e.id).toBeGreaterThanOrEqual(2);
          expect(e.path.length, e.id).toBeGreaterThan(0);
          for (const n of laid.nodes) expect(overlaps(e.label, n), `label ${e.label.text} of ${e.id} on ${n.id}`).toBe(false);
        }
        for (let i = 0; i < laid.edges.length; i++)
          for (let j = i + 1; j < laid.edges.length; j++)
            expect(overlaps(laid.edges[i].label, laid.edges[j].label), `${laid.edges[i].id} / ${laid.edges[j].id}`).toBe(false);
        expect(laid.edges.length).toBe(groupTransitions(graph.transitions).length);
        // routes start and end on their states' borders
        for (const e of laid.edges) {
          const from = laid.nodes.find((n) => n.id === e.from)!;
          const p = e.points[0];
          expect(p.x >= from.x - 1 && p.x <= from.x + from.width + 1 && p.y >= from.y - 1 && p.y <= from.y + from.height + 1, e.id).toBe(true);
        }
      });
    }
  }
});
