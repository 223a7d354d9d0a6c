// A machine's transition history on the client: what GET gave, then what every stream frame brings
// (its last RECENT transitions). Merged by sequence number, so nothing is doubled and a gap (more
// transitions between two frames than a frame carries, e.g. at 100x speed) is noticed and filled by GET.
import type { Taken } from "./types";

export const KEEP = 500; // per machine, in the browser

export type Merge = {
  history: Taken[]; // oldest first, strictly increasing seq
  added: Taken[]; // the ones that were new
  gapAfter: number | null; // seqs after this one and before the first incoming one are missing: GET ?since=gapAfter
};

/** `incoming` (sorted or not, maybe overlapping what we have) into `history`. */
export function mergeHistory(history: Taken[], incoming: Taken[], keep = KEEP): Merge {
  const last = history.length ? history[history.length - 1].seq : 0;
  const fresh = incoming.filter((t) => t.seq > last).sort((a, b) => a.seq - b.seq);
  const added: Taken[] = [];
  let seq = last;
  for (const t of fresh) {
    if (t.seq === seq) continue; // the same one twice in one frame
    added.push(t);
    seq = t.seq;
  }
  // a gap only between what we had and what came: within a frame the server sends consecutive seqs
  const gapAfter = added.length && history.length && added[0].seq > last + 1 ? last : null;
  // older ones that fill a hole (a GET answering a gap): put in their place
  const have = new Set(history.map((h) => h.seq));
  const older = incoming.filter((t) => t.seq <= last && !have.has(t.seq));
  let merged = history.concat(added);
  if (older.length) merged = merged.concat(older).sort((a, b) => a.seq - b.seq);
  if (merged.length > keep) merged = merged.slice(merged.length - keep);
  return { history: merged, added, gapAfter };
}

/** The seqs missing between the first and the last we have (what a GET did not fill: the server kept fewer). */
export function missing(history: Taken[]): number {
  if (history.length < 2) return 0;
  return history[history.length - 1].seq - history[0].seq + 1 - history.length;
}

/** "ball_x=0.16 ball_y=-0.04" */
export function formatValues(values: Record<string, number | null>): string {
  return Object.entries(values)
    .map(([k, v]) => `${k}=${v === null ? "∞" : Number(v.toPrecision(3))}`)
    .join(" ");
}

/** "1.2 s", "75 s", "12 min" */
export function formatDuration(s: number): string {
  if (!Number.isFinite(s) || s < 0) return "—";
  if (s < 10) return `${s.toFixed(1)} s`;
  if (s < 120) return `${Math.round(s)} s`;
  return `${(s / 60).toFixed(s < 600 ? 1 : 0)} min`;
}
