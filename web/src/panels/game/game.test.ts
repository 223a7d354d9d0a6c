import { describe, expect, it } from "vitest";
import {
  DEFAULT_GROUPS, ageText, clockText, etaText, feed, formatTime, freshness, kindLook, mateRows, robotFlags, roleColor,
  roleLetter, secondaryText, seekBody, seekFields, teamOf, type GameEvent, type GameRobot, type GameState, type Mate,
} from "./game";

const ev = (seq: number, time_s: number, kind: string, patch: Partial<GameEvent> = {}): GameEvent => ({
  seq, time_s, kind, message: `${kind} ${seq}`, team: null, robot: null, level: "info", ...patch,
});

const mate = (number: number, patch: Partial<Mate> = {}): Mate => ({
  number, age: 0.2, role: number - 1, pose: [0, 0, 0], ball: null, ball_age: null, eta: null, fallen: false, penalised: false, ...patch,
});

const robot = (id: string, patch: Partial<GameRobot> = {}): GameRobot => ({
  id, team: id.startsWith("blue") ? "blue" : "red", number: Number(id.slice(-1)), role: 1, role_letter: "A",
  role_name: "attacker", role_source: "number", penalty: 0, penalty_name: "none", penalty_left_s: null, crashed: false,
  fallen: false, eta: null, team_view: null, ...patch,
});

function state(robots: GameRobot[], events: GameEvent[] = []): GameState {
  return {
    time_s: 10, tick: 1000, generation: 1, gc_mode: "builtin", team_play: robots.some((r) => r.team_view), robots, events,
    events_total: events.length, event_source: "game",
    scoreboard: {
      source: "gamecontroller", state: "ready", half: 1, secs_remaining: 583, clock_s: 582.4, half_s: 600,
      secondary_label: "ready", secondary_s: 41, kick_off: "red", timeout: null, drop_in_team: null,
      teams: [{ team: "blue", number: 25, score: 2, penalised: 1 }, { team: "red", number: 26, score: 0, penalised: 0 }],
    },
  };
}

describe("the game viewer's feed", () => {
  const events = [
    ev(0, 1.0, "state"), ev(1, 5.0, "penalty", { robot: "red3", team: "red" }), ev(2, 5.0, "goal", { team: "blue" }),
    ev(3, 7.5, "touch", { robot: "blue2" }), ev(4, 8.0, "log"), ev(5, 9.0, "fall", { robot: "blue2", team: "blue" }),
  ];

  it("is newest first, equal times by sequence, and hides touches and log lines by default", () => {
    expect(feed(events, DEFAULT_GROUPS).map((e) => e.seq)).toEqual([5, 2, 1, 0]);
    expect(feed(events, [...DEFAULT_GROUPS, "play", "log"]).map((e) => e.seq)).toEqual([5, 4, 3, 2, 1, 0]);
    expect(feed(events, ["goals"]).map((e) => e.kind)).toEqual(["goal"]);
  });

  it("keeps, for one robot, its own events and those of its team and the game", () => {
    // blue2: its fall, blue's goal, the state change; not red3's penalty
    expect(feed(events, DEFAULT_GROUPS, "blue2", "blue").map((e) => e.seq)).toEqual([5, 2, 0]);
  });

  it("gives every kind a label and colour, unknown kinds a readable fallback", () => {
    expect(kindLook("goal")).toMatchObject({ label: "GOAL", group: "goals" });
    expect(kindLook("flip").group).toBe("flips");
    expect(kindLook("crash").label).toBe("CRASH");
    expect(kindLook("free_kick")).toMatchObject({ label: "FREE_KIC", group: "game" });
  });

  it("writes simulated time as m:ss.s", () => {
    expect(formatTime(0)).toBe("0:00.0");
    expect(formatTime(83.42)).toBe("1:23.4");
    expect(formatTime(59.96)).toBe("1:00.0");
    expect(formatTime(null)).toBe("–");
  });
});

describe("the scoreboard", () => {
  it("shows clock, secondary time and the teams", () => {
    const s = state([]);
    expect(clockText(s.scoreboard)).toBe("9:43");
    expect(secondaryText(s.scoreboard)).toBe("ready 0:41");
    expect(teamOf(s.scoreboard, "blue").score).toBe(2);
    expect(clockText(null)).toBe("–:––");
    expect(teamOf(null, "red")).toEqual({ team: "red", number: null, score: null, penalised: null });
  });
});

describe("roles and team-mates", () => {
  it("maps role codes to letters and colours", () => {
    expect([0, 1, 2, 3, 4].map(roleLetter)).toEqual(["G", "A", "D", "S", "D2"]);
    expect(roleLetter(null)).toBe("?");
    expect(roleLetter(7)).toBe("?");
    expect(roleColor("G")).not.toBe(roleColor("A"));
    expect(roleColor(undefined)).toBe("#8a919c");
  });

  it("rates the age of a mate's data", () => {
    expect([0.1, 0.5, 0.6, 3.0, 3.1, null].map(freshness)).toEqual(["fresh", "fresh", "late", "late", "stale", "never"]);
    expect(ageText(0.43)).toBe("0.4 s");
    expect(ageText(42.4)).toBe("42 s");
    expect(ageText(null)).toBe("never");
    expect(etaText(null)).toBe("∞");
    expect(etaText(3.14)).toBe("3.1 s");
  });

  it("lists the selected robot's view of the mates that exist, its own entry marked", () => {
    const tv = { mates: [1, 2, 3, 4, 5].map((n) => mate(n)), confused: true, confused_since: 3, flips: 1, role_changes: 2,
                 sent: 10, received: 30, dropped: {}, formula: 2013 };
    const robots = [robot("blue1"), robot("blue2", { team_view: tv }), robot("blue4"), robot("red2")];
    const rows = mateRows(state(robots), "blue2")!;
    expect(rows.map((r) => [r.number, r.id, r.self])).toEqual([[1, "blue1", false], [2, "blue2", true], [4, "blue4", false]]);
    expect(mateRows(state(robots), "blue1")).toBeNull(); // no wcm.team: no team play
    tv.mates[3] = mate(4, { age: null, pose: [1, 2, 3], eta: 4 }); // never heard: nothing of it is shown
    expect(mateRows(state(robots), "blue2")![2]).toMatchObject({ number: 4, age: null, pose: null, eta: null, role: null });
    expect(mateRows(state(robots), "nobody")).toBeNull();
  });

  it("names what is wrong with a robot, most important first", () => {
    expect(robotFlags(robot("blue3"))).toEqual([]);
    expect(robotFlags(robot("blue3", { crashed: true, penalty: 2, penalty_left_s: 12.2, fallen: true }), true))
      .toEqual(["crashed", "penalised 13 s", "fallen", "confused"]);
  });
});

describe("the timeline seek", () => {
  it("is found in the server's OpenAPI, with the field it takes", () => {
    expect(seekFields({ paths: { "/api/game": {} } })).toBeNull();
    const spec = (props: Record<string, unknown>) => ({
      paths: { "/api/timeline/seek": { post: { requestBody: { content: { "application/json": { schema: { $ref: "#/components/schemas/Seek" } } } } } } },
      components: { schemas: { Seek: { properties: props } } },
    });
    expect(seekFields(spec({ tick: {}, branch: {} }))).toEqual(["tick"]);
    expect(seekFields(spec({ time_s: {}, tick: {} }))).toEqual(["time_s", "tick"]);
    expect(seekFields(spec({ when: {} }))).toEqual(["time_s"]); // cannot tell: a time
    expect(seekBody(["tick"], 12.345)).toEqual({ tick: 1235 });
    expect(seekBody(["time_s", "tick"], 12.345)).toEqual({ time_s: 12.345 });
  });
});
