import { describe, expect, it } from "vitest";
import {
  POLL_IDLE_MS, POLL_RUNNING_MS, ago, bestSoFar, duration, figureText, gameParamsText, meanCI, metricColumns, num,
  paramsText, pollInterval, splitParams, trialValue,
  progressParts, progressText, trialChart, type Listing, type Trial,
} from "./batches";
import { setupText, type GameSetup } from "../game/game";

const trial = (number: number, value: number | null, state: Trial["state"] = "complete"): Trial => ({
  number, state, value, params: {}, wall_s: 1,
});

describe("batches panel", () => {
  it("splits the progress bar into done, failed, running and pending that add up to 100 %", () => {
    const p = progressParts({ total: 8, done: 6, failed: 1, running: 1, pending: 0 });
    expect(p).toEqual({ done: 75, failed: 12.5, running: 12.5, pending: 0 });
    const q = progressParts({ total: 40, done: 10, failed: 0, running: 2, pending: 28 });
    expect(q.done + q.failed + q.running + q.pending).toBeCloseTo(100, 9);
    expect(q.pending).toBeCloseTo(70, 9);
    expect(progressParts(null).pending).toBe(100);
    expect(progressParts({ total: 0, done: 0, failed: 0, running: 0, pending: 0 }).pending).toBe(100);
    expect(progressText({ total: 8, done: 6, failed: 1, running: 1, pending: 0 })).toBe("7/8 tasks · 1 failed · 1 running");
    expect(progressText({ total: 16, done: 16, failed: 0, running: 0, pending: 0 }, "trials")).toBe("16/16 trials");
  });

  it("polls quickly only while something runs", () => {
    const l = (running: boolean): Listing => ({ folder: "/b", exists: true, running, entries: [] });
    expect(pollInterval(l(true))).toBe(POLL_RUNNING_MS);
    expect(pollInterval(l(false))).toBe(POLL_IDLE_MS);
    expect(pollInterval(null)).toBe(POLL_IDLE_MS);
    expect(POLL_RUNNING_MS).toBeLessThan(POLL_IDLE_MS);
  });

  it("writes figures with their confidence interval", () => {
    expect(num(0.66666)).toBe("0.667");
    expect(num(41.23)).toBe("41.2");
    expect(num(1234.5)).toBe("1235");
    expect(num(null)).toBe("–");
    expect(meanCI({ mean: 0.5, ci95_low: 0.1, ci95_high: 0.9 })).toBe("0.5 ± 0.4");
    expect(meanCI({ mean: 0.5, ci95_low: 0.2, ci95_high: 0.9 })).toBe("0.5 [0.2, 0.9]");
    expect(meanCI({ mean: 2, ci95_low: null, ci95_high: null })).toBe("2");
    // a rate (the win rate's Wilson interval is not symmetric): in %
    expect(meanCI({ mean: 0.5, ci95_low: 0.1876, ci95_high: 0.8124, rate: true })).toBe("50 % [18.8, 81.2]");
    expect(figureText({ name: "win rate", value: 0.5, unit: "%" })).toBe("win rate 50 %");
    expect(figureText({ name: "best", value: 0.2143, trial: 9 })).toBe("best 0.214 (#9)");
    expect(figureText({ name: "goal_diff", value: 0.6667, ci95_low: -0.5, ci95_high: 1.8334 })).toBe("goal_diff 0.667 ± 1.2");
    expect(duration(41.2)).toBe("41.2 s");
    expect(duration(185)).toBe("3 min 5 s");
    expect(duration(3720)).toBe("1 h 02 min");
    const now = Date.parse("2026-12-22T14:20:00Z");
    expect(ago("2026-12-22T14:19:48Z", now)).toBe("12 s ago");
    expect(ago("2026-12-22T14:15:00Z", now)).toBe("5 min ago");
    expect(ago("2026-12-20T10:00:00Z", now)).toBe("2026-12-20");
    expect(gameParamsText({ minutes: 2, halves: 1, perception: "oracle", opponent: "static", scene: "game" }))
      .toBe("1×2 min · oracle · vs static");
  });

  it("keeps the best value so far over complete trials only, in the study's direction", () => {
    const ts = [trial(0, 0.2), trial(1, 0.5, "pruned"), trial(2, 0.3), trial(3, null, "fail"), trial(4, 0.25)];
    expect(bestSoFar(ts, "maximize")).toEqual([0.2, 0.2, 0.3, 0.3, 0.3]);
    expect(bestSoFar(ts, "minimize")).toEqual([0.2, 0.2, 0.2, 0.2, 0.2]);
    expect(bestSoFar([trial(0, null, "fail"), trial(1, 1)], "maximize")).toEqual([null, 1]);
    // unsorted input comes out in trial order
    expect(bestSoFar([trial(2, 3), trial(0, 1), trial(1, 2)], "maximize")).toEqual([1, 2, 3]);
  });

  it("draws a pruned trial at the last value it reported, a failed one not at all", () => {
    expect(trialValue({ ...trial(3, null, "pruned"), last_intermediate: 0.12 })).toBe(0.12);
    expect(trialValue(trial(3, null, "pruned"))).toBeNull();
    expect(trialValue({ ...trial(5, null, "fail"), last_intermediate: 0.3 })).toBeNull();
    expect(trialValue(trial(1, 0.4))).toBe(0.4);
    const c = trialChart([trial(0, 0.1), { ...trial(1, null, "pruned"), last_intermediate: 0.05 }, trial(2, null, "fail")], "maximize", 100, 50);
    expect(c.points.map((p) => p.trial.number)).toEqual([0, 1]);
    expect(c.fails.map((f) => f.trial.number)).toEqual([2]);
    expect(c.yMin).toBe(0.05);
    // an infeasible trial's value carries its constraint's penalty: off the scale, never the best
    const pen = [trial(0, 0.1), { ...trial(1, -1000), feasible: false }, trial(2, 0.2)];
    const d = trialChart(pen, "maximize", 100, 50);
    expect(d.yMin).toBe(0.1);
    expect(d.fails.map((f) => f.trial.number)).toEqual([1]);
    expect(bestSoFar([{ ...trial(0, 5), feasible: false }, trial(1, 1)], "maximize")).toEqual([null, 1]);
  });

  it("draws trials inside the chart, higher values higher up, the best line in steps", () => {
    const ts = [trial(0, 0.1), trial(1, 0.3), trial(2, null, "fail"), trial(3, 0.2)];
    const c = trialChart(ts, "maximize", 200, 100, 5);
    expect(c.points.map((p) => p.trial.number)).toEqual([0, 1, 3]);
    expect(c.fails).toHaveLength(1);
    const [a, b, d] = c.points;
    expect(a.x).toBeCloseTo(5, 9);
    expect(d.x).toBeCloseTo(195, 9);
    expect(b.y).toBeCloseTo(5, 9); // the highest value at the top
    expect(a.y).toBeCloseTo(95, 9); // the lowest at the bottom
    expect(d.y).toBeGreaterThan(b.y);
    for (const p of c.points) {
      expect(p.x).toBeGreaterThanOrEqual(5);
      expect(p.x).toBeLessThanOrEqual(195);
      expect(p.y).toBeGreaterThanOrEqual(5);
      expect(p.y).toBeLessThanOrEqual(95);
    }
    // starts at trial 0's value, steps up at trial 1, runs flat to the end
    expect(c.bestPath).toBe("M5.0,95.0H68.3V5.0H131.7H195.0");
    // one value only: a flat range around it, still inside the box
    const one = trialChart([trial(0, 2)], "minimize", 100, 50, 4);
    expect(one.yMin).toBeLessThan(2);
    expect(one.yMax).toBeGreaterThan(2);
    expect(one.points[0].y).toBeCloseTo(25, 9);
    expect(trialChart([], "maximize", 100, 50).points).toEqual([]);
  });

  it("the game viewer names the batch task it was opened from", () => {
    const s: GameSetup = {
      scene: "game", seed: 14, opponent: "static", halves: 1, half_s: 120, ready_s: 20, perception: "oracle",
      message_budget: 0, referee_flow: "auto", origin: { batch: "games-1", task: "game-s14", kind: "game", name: "game" },
    };
    expect(setupText(s)).toBe("batch games-1 · seed 14 · 1×2:00 · vs static · oracle");
    expect(setupText({ ...s, origin: null })).toBeNull();
    expect(setupText(undefined)).toBeNull();
  });
});

describe("batches panel: the task table", () => {
  it("says what every task shares once and per task only what differs", () => {
    const tasks = [
      { params: { minutes: 2, halves: 1, perception: "oracle", opponent: "static", scene: "game", ready_s: 20 } },
      { params: { minutes: 2, halves: 1, perception: "oracle", opponent: "ours", scene: "game", ready_s: 20 } },
    ];
    const { common, own } = splitParams(tasks);
    expect(common).toEqual({ minutes: 2, halves: 1, perception: "oracle", scene: "game", ready_s: 20 });
    expect(own).toEqual([{ opponent: "static" }, { opponent: "ours" }]);
    expect(paramsText(common)).toBe("1×2 min · oracle · ready_s=20");
    expect(paramsText(own[0])).toBe("vs static");
    // one task: nothing is "shared", all of it is its own
    expect(splitParams([tasks[0]]).common).toEqual({});
    expect(paramsText({ file: "configs/walk/a.toml" })).toBe("file=configs/walk/a.toml");
  });
  it("leaves the goals out of the metric columns when the score column shows them", () => {
    const names = ["win", "goal_diff", "goals_blue", "goals_red", "falls", "touches"];
    expect(metricColumns(names, 4, true)).toEqual(["win", "goal_diff", "falls", "touches"]);
    expect(metricColumns(names, 3, false)).toEqual(["win", "goal_diff", "goals_blue"]);
  });
});
