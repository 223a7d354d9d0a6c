// The undo history reducer: edits, undo/redo, coalescing same-key edits (one slider drag is one
// step), a new edit clears redo, load starts afresh.
import { describe, expect, it } from "vitest";
import { COALESCE_MS, editReducer, MAX_UNDO, persistable, type EditAction, type EditState } from "./history";
import type { Motion } from "./model";

const m = (description: string): Motion => ({
  name: "m", description, frames: [{ duration_s: 1, interpolation: "linear", angles_deg: { HeadYaw: 0 } }],
});
const run = (state: EditState, ...actions: EditAction[]) => actions.reduce(editReducer, state);
const loaded = () => editReducer(null, { type: "load", motion: m("0") });
const edit = (d: string, at: number, coalesceKey?: string): EditAction => ({ type: "edit", motion: m(d), coalesceKey, at });
const desc = (s: EditState) => s?.present.description;

describe("editReducer", () => {
  it("load: a fresh history; load null closes", () => {
    const s = loaded();
    expect(s).toEqual({ past: [], present: m("0"), future: [], key: "", at: 0 });
    expect(editReducer(s, { type: "load", motion: null })).toBeNull();
  });
  it("nothing open: every action but load leaves it closed", () => {
    expect(run(null, edit("1", 0), { type: "undo" }, { type: "redo" })).toBeNull();
  });
  it("edit, undo, redo", () => {
    let s = run(loaded(), edit("1", 0), edit("2", 5000));
    expect(desc(s)).toBe("2");
    expect(s!.past.map((x) => x.description)).toEqual(["0", "1"]);
    s = run(s, { type: "undo" });
    expect(desc(s)).toBe("1");
    s = run(s, { type: "undo" });
    expect(desc(s)).toBe("0");
    expect(s!.future.map((x) => x.description)).toEqual(["1", "2"]);
    s = run(s, { type: "redo" });
    expect(desc(s)).toBe("1");
    s = run(s, { type: "redo" }, { type: "redo" });
    expect(desc(s)).toBe("2");
  });
  it("undo with nothing to undo, redo with nothing to redo: the same state", () => {
    const s = loaded();
    expect(editReducer(s, { type: "undo" })).toBe(s);
    const e = run(s, edit("1", 0));
    expect(editReducer(e, { type: "redo" })).toBe(e);
  });
  it("a function edit changes a copy of the present motion", () => {
    const s0 = loaded();
    const s = editReducer(s0, { type: "edit", motion: (d) => void (d.frames[0].angles_deg.HeadYaw = 30), at: 0 });
    expect(s!.present.frames[0].angles_deg.HeadYaw).toBe(30);
    expect(s0!.present.frames[0].angles_deg.HeadYaw).toBe(0);
    expect(s!.past[0]).toBe(s0!.present);
    const r = editReducer(s, { type: "edit", motion: (d) => ({ ...d, description: "returned" }), at: 0 });
    expect(desc(r)).toBe("returned");
  });
  it("one slider drag (same key, each change within a second of the last) is one undo step", () => {
    const s = run(loaded(), edit("a", 1000, "0:HeadYaw"), edit("b", 1300, "0:HeadYaw"), edit("c", 2200, "0:HeadYaw"),
      edit("d", 3100, "0:HeadYaw"));
    expect(desc(s)).toBe("d");
    expect(s!.past.map((x) => x.description)).toEqual(["0"]);
    expect(desc(run(s, { type: "undo" }))).toBe("0");
  });
  it("same key after a pause of a second or more: a new step", () => {
    const s = run(loaded(), edit("a", 1000, "k"), edit("b", 1000 + COALESCE_MS, "k"));
    expect(s!.past.map((x) => x.description)).toEqual(["0", "a"]);
  });
  it("another key, or no key: a new step", () => {
    expect(run(loaded(), edit("a", 0, "k1"), edit("b", 10, "k2"))!.past).toHaveLength(2);
    expect(run(loaded(), edit("a", 0), edit("b", 10))!.past).toHaveLength(2);
    expect(run(loaded(), edit("a", 0, ""), edit("b", 10, ""))!.past).toHaveLength(2);
  });
  it("undo ends the coalescing: the same key right after is a new step", () => {
    const s = run(loaded(), edit("a", 0, "k"), edit("b", 100, "k"), { type: "undo" }, edit("c", 200, "k"), edit("d", 300, "k"));
    expect(s!.past.map((x) => x.description)).toEqual(["0"]);
    expect(desc(s)).toBe("d");
    const t = run(loaded(), edit("x", 0), edit("a", 10, "k"), { type: "undo" }, { type: "redo" }, edit("b", 20, "k"));
    expect(t!.past.map((x) => x.description)).toEqual(["0", "x", "a"]);
  });
  it("a new edit clears redo", () => {
    const s = run(loaded(), edit("1", 0), edit("2", 5000), { type: "undo" }, { type: "undo" });
    expect(s!.future).toHaveLength(2);
    const e = run(s, edit("3", 9000));
    expect(e!.future).toEqual([]);
    expect(e!.past.map((x) => x.description)).toEqual(["0"]);
    expect(editReducer(e, { type: "redo" })).toBe(e);
  });
  it("after undo, an edit with the key of before is a new step and clears redo", () => {
    const s = run(loaded(), edit("1", 0), edit("a", 10, "k"), edit("x", 20), { type: "undo" });
    expect(s!.future).toHaveLength(1);
    const e = run(s, edit("b", 30, "k"));
    expect(e!.future).toEqual([]);
    expect(e!.past.map((x) => x.description)).toEqual(["0", "1", "a"]);
  });
  it("load drops the history", () => {
    const s = run(loaded(), edit("1", 0), edit("2", 5000), { type: "undo" }, { type: "load", motion: m("other") });
    expect(s).toEqual({ past: [], present: m("other"), future: [], key: "", at: 0 });
  });
  it(`keeps the last ${MAX_UNDO} steps`, () => {
    let s = loaded();
    for (let i = 1; i <= MAX_UNDO + 50; i++) s = editReducer(s, edit(String(i), i * 10_000));
    expect(s!.past).toHaveLength(MAX_UNDO);
    expect(s!.past[0].description).toBe("50");
    expect(desc(s)).toBe(String(MAX_UNDO + 50));
  });
});

describe("persistable (the history kept across a reload)", () => {
  const many = () => run(loaded(), ...Array.from({ length: 30 }, (_, i) => edit(String(i + 1), i * 5000)),
    ...Array.from({ length: 10 }, () => ({ type: "undo" }) as EditAction));
  it("keeps everything that fits, and restore gives the same undo and redo", () => {
    const s = many()!;
    const kept = persistable(s);
    expect(kept.past.map((x) => x.description)).toEqual(s.past.map((x) => x.description));
    expect(kept.future.map((x) => x.description)).toEqual(s.future.map((x) => x.description));
    const back = JSON.parse(JSON.stringify({ ...kept, present: s.present }));
    let r = editReducer(null, { type: "restore", ...back });
    expect(desc(r)).toBe("20");
    r = run(r, { type: "undo" });
    expect(desc(r)).toBe("19");
    r = run(r, { type: "redo" }, { type: "redo" });
    expect(desc(r)).toBe("21");
  });
  it("is bounded: the nearest steps are kept, the oldest undo and farthest redo steps dropped", () => {
    const s = many()!;
    const one = JSON.stringify(m("10")).length + 1;
    const kept = persistable(s, one * 7); // the present and six steps
    expect(JSON.stringify([...kept.past, s.present, ...kept.future]).length).toBeLessThanOrEqual(one * 7 + 2);
    expect(kept.past.map((x) => x.description)).toEqual(["17", "18", "19"]);
    expect(kept.future.map((x) => x.description)).toEqual(["21", "22", "23"]);
  });
});
