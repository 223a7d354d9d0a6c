// The keyframe editor's undo history as a pure reducer (Keyframes.tsx uses it with useReducer).
// Every edit is one undo step, except that edits with the same coalesceKey less than a second
// apart (one slider drag, one resize drag, typing a note) are one step. The time comes with the
// action, so the reducer stays pure. State null: no motion open. The history survives a reload
// (Keyframes.tsx keeps `persistable(h)` in localStorage, bounded in size, and restores it).
import { clone, type Motion } from "./model";

export type History = { past: Motion[]; present: Motion; future: Motion[]; key: string; at: number };
export type EditState = History | null;
/** A change of the motion: the next motion, or a function that changes a copy of the present one. */
export type Change = Motion | ((draft: Motion) => Motion | void);
export type EditAction =
  | { type: "load"; motion: Motion | null } // open a motion with a fresh history (null: close it)
  | { type: "edit"; motion: Change; coalesceKey?: string; at: number } // at: ms, e.g. Date.now()
  | { type: "restore"; past: Motion[]; present: Motion; future: Motion[] } // after a reload
  | { type: "undo" }
  | { type: "redo" };
/** How the components edit: `key` as the reducer's coalesceKey. */
export type Edit = (fn: (draft: Motion) => Motion | void, key?: string) => void;

export const COALESCE_MS = 1000;
export const MAX_UNDO = 200;
/** At most this many characters of JSON of undo/redo steps are kept across a reload. */
export const PERSIST_MAX_CHARS = 1_000_000;

/** The undo and redo steps to keep across a reload: the nearest ones to the present whose JSON
 * fits in `maxChars` (the oldest undo steps and the farthest redo steps go first). */
export function persistable(h: History, maxChars = PERSIST_MAX_CHARS): { past: Motion[]; future: Motion[] } {
  const size = (m: Motion) => JSON.stringify(m).length + 1;
  let budget = maxChars - size(h.present);
  const past: Motion[] = [];
  const future: Motion[] = [];
  // nearest first, alternating between undo and redo steps
  for (let i = 0; i < Math.max(h.past.length, h.future.length); i++) {
    const p = h.past[h.past.length - 1 - i];
    if (p && (budget -= size(p)) >= 0) past.unshift(p);
    const f = h.future[i];
    if (f && (budget -= size(f)) >= 0) future.push(f);
    if (budget < 0) break;
  }
  return { past, future };
}

export const history = (m: Motion): History => ({ past: [], present: m, future: [], key: "", at: 0 });

/** A new present; the same non-empty `key` within COALESCE_MS of the last edit replaces it instead. */
export function push(h: History, next: Motion, key = "", now = 0): History {
  if (key && key === h.key && now - h.at < COALESCE_MS && h.past.length)
    return { ...h, present: next, future: [], at: now };
  return { past: [...h.past, h.present].slice(-MAX_UNDO), present: next, future: [], key, at: now };
}

export function undo(h: History): History {
  if (!h.past.length) return h;
  return { past: h.past.slice(0, -1), present: h.past[h.past.length - 1], future: [h.present, ...h.future], key: "", at: 0 };
}

export function redo(h: History): History {
  if (!h.future.length) return h;
  return { past: [...h.past, h.present], present: h.future[0], future: h.future.slice(1), key: "", at: 0 };
}

export function editReducer(state: EditState, action: EditAction): EditState {
  if (action.type === "load") return action.motion ? history(action.motion) : null;
  if (action.type === "restore")
    return { past: action.past.slice(-MAX_UNDO), present: action.present, future: action.future, key: "", at: 0 };
  if (!state) return state;
  switch (action.type) {
    case "edit": {
      let next: Motion;
      if (typeof action.motion === "function") {
        const draft = clone(state.present); // the function may change its argument in place
        next = action.motion(draft) ?? draft;
      } else next = action.motion;
      return push(state, next, action.coalesceKey ?? "", action.at);
    }
    case "undo":
      return undo(state);
    case "redo":
      return redo(state);
  }
}
