// The Batches panel's pure logic: progress bar parts, figures with their confidence intervals, the trial
// chart of a study (value over trial number, best so far), when to poll, and short times. The server's
// side is server/batch_view.py (GET /api/batches, /api/batches/{id}, /api/batches/studies/{id}).

export type Progress = { total: number; done: number; failed: number; running: number; pending: number };
export type Figure = {
  name: string;
  value: number;
  unit?: string | null;
  ci95_low?: number | null;
  ci95_high?: number | null;
  n?: number | null;
  trial?: number | null;
};
export type Entry = {
  id: string;
  type: "batch" | "study";
  kind: string | null;
  file: string;
  state: string;
  stale: boolean;
  progress: Progress | null;
  created: string | null;
  updated: string | null;
  modified_s: number;
  headline: Figure[];
  unreadable: string | null;
  objective?: string;
  direction?: "maximize" | "minimize";
  workers?: number | null;
  address?: string | null;
};
export type Listing = { folder: string; exists: boolean; running: boolean; entries: Entry[] };
export type MetricSummary = {
  mean: number | null;
  ci95_low: number | null;
  ci95_high: number | null;
  n: number | null;
  rate?: boolean; // a proportion (win): shown in %, its (Wilson) interval as [low, high]
};
export type TaskRow = {
  id: string;
  kind: "game" | "scenario" | "bench";
  name: string;
  seed: number | null;
  params: Record<string, unknown>;
  timeout_s: number | null;
  status: string;
  attempts: number;
  error: string | null;
  wall_s: number | null;
  worker: string | null;
  started: string | null;
  finished: string | null;
  metrics: Record<string, number>;
  score: string | null;
  openable: boolean;
  open_note: string | null;
};
export type BatchDetail = Entry & {
  argv: string[];
  metric_names: string[];
  tasks: TaskRow[];
  summary: {
    metrics: Record<string, MetricSummary>;
    win_rate: number | null;
    failures: { task: string; status: string; error: string | null; attempts: number }[];
  };
};
export type Trial = {
  number: number;
  state: "complete" | "pruned" | "fail" | "running";
  value: number | null;
  params: Record<string, unknown>;
  wall_s: number | null;
  last_intermediate?: number | null; // a pruned trial's last reported value
  feasible?: boolean | null;
  start?: boolean;
  error?: string | null;
};
export type StudyDetail = Entry & {
  objective: string;
  direction: "maximize" | "minimize";
  start_preset: string | null;
  n_trials: number | null;
  counts: Record<"complete" | "pruned" | "fail" | "running", number>;
  trials: Trial[];
  best: { number: number; value: number | null; params: Record<string, unknown> } | null;
  preset: string | null;
  preset_name: string | null;
  report: string | null;
  report_url: string | null;
  report_missing: boolean;
};

export const POLL_RUNNING_MS = 2000; // something runs: its file changes after every task
export const POLL_IDLE_MS = 15000; // nothing runs: only to see a new batch appear

/** How long until the next poll: quickly while anything listed (or open) runs. */
export function pollInterval(listing: Listing | null): number {
  return listing?.running ? POLL_RUNNING_MS : POLL_IDLE_MS;
}

/** The bar's segments as percentages of the total (done, failed, running, pending); they add up to 100. */
export function progressParts(p: Progress | null): { done: number; failed: number; running: number; pending: number } {
  if (!p || p.total <= 0) return { done: 0, failed: 0, running: 0, pending: 100 };
  const f = (x: number) => (100 * Math.max(0, x)) / p.total;
  const done = f(p.done);
  const failed = f(p.failed);
  const running = f(p.running);
  return { done, failed, running, pending: Math.max(0, 100 - done - failed - running) };
}

/** "6/8 · 1 failed · 1 running" */
export function progressText(p: Progress | null, what = "tasks"): string {
  if (!p) return "";
  const parts = [`${p.done + p.failed}/${p.total} ${what}`];
  if (p.failed) parts.push(`${p.failed} failed`);
  if (p.running) parts.push(`${p.running} running`);
  return parts.join(" · ");
}

/** A number with about 3 significant digits, no trailing zeros; "–" for none. */
export function num(v: number | null | undefined, digits = 3): string {
  if (v === null || v === undefined || !Number.isFinite(v)) return "–";
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1000) return v.toFixed(0);
  const d = Math.max(0, digits - 1 - Math.floor(Math.log10(a)));
  return String(Number(v.toFixed(Math.min(d, 6))));
}

/** "0.667 ± 0.41" when the interval is symmetric (as a t interval is), else "0.7 [0.2, 0.9]". */
export function meanCI(m: { mean?: number | null; value?: number; ci95_low?: number | null; ci95_high?: number | null; rate?: boolean }): string {
  const mean = m.mean ?? m.value ?? null;
  if (mean === null) return "–";
  if (m.rate) {
    const pc = (v: number) => num(v * 100, 3);
    const ci = m.ci95_low !== null && m.ci95_low !== undefined && m.ci95_high !== null && m.ci95_high !== undefined
      ? ` [${pc(m.ci95_low)}, ${pc(m.ci95_high)}]` : "";
    return `${pc(mean)} %${ci}`;
  }
  const lo = m.ci95_low;
  const hi = m.ci95_high;
  if (lo === null || lo === undefined || hi === null || hi === undefined) return num(mean);
  const a = mean - lo;
  const b = hi - mean;
  // symmetric to 1 % (files round their figures): a t interval, written as ± its half-width
  if (Math.abs(a - b) <= 0.01 * Math.max(Math.abs(a), Math.abs(b)) + 1e-12) return `${num(mean)} ± ${num((a + b) / 2, 2)}`;
  return `${num(mean)} [${num(lo)}, ${num(hi)}]`;
}

/** A headline figure as the list shows it: "win rate 50 %", "goal_diff 0.667 ± 1.2", "best 0.214 (#9)". */
export function figureText(f: Figure): string {
  if (f.unit === "%") return `${f.name} ${num(f.value * 100, 3)} %`;
  if (f.trial !== undefined && f.trial !== null) return `${f.name} ${num(f.value)} (#${f.trial})`;
  return `${f.name} ${meanCI(f)}`;
}

/** Wall time: "41.2 s", "3 min 5 s", "1 h 02 min". */
export function duration(s: number | null | undefined): string {
  if (s === null || s === undefined || !Number.isFinite(s)) return "–";
  if (s < 60) return `${num(s, 3)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
}

/** "12 s ago", "5 min ago", "3 h ago", else the date; `now` in ms. */
export function ago(iso: string | null | undefined, now: number): string {
  if (!iso) return "";
  const t = Date.parse(iso);
  if (!Number.isFinite(t)) return iso;
  const s = Math.max(0, (now - t) / 1000);
  if (s < 60) return `${Math.round(s)} s ago`;
  if (s < 3600) return `${Math.round(s / 60)} min ago`;
  if (s < 86400) return `${Math.round(s / 3600)} h ago`;
  return iso.slice(0, 10);
}

/** The metric columns of the task table: at most `max`, the server's order (preferred ones first); the
 * goals are left out when the score column shows them. */
export function metricColumns(names: string[], max = 4, scores = false): string[] {
  const skip = scores ? new Set(["goals_for", "goals_against", "goals_blue", "goals_red"]) : new Set<string>();
  return names.filter((n) => !skip.has(n)).slice(0, max);
}

/** The params every task shares (said once above the table) and, per task, the ones that differ. */
export function splitParams(tasks: { params: Record<string, unknown> }[]): {
  common: Record<string, unknown>;
  own: Record<string, unknown>[];
} {
  const common: Record<string, unknown> = {};
  if (tasks.length > 1) {
    for (const [k, v] of Object.entries(tasks[0].params)) {
      const j = JSON.stringify(v);
      if (tasks.every((t) => k in t.params && JSON.stringify(t.params[k]) === j)) common[k] = v;
    }
  }
  const own = tasks.map((t) => Object.fromEntries(Object.entries(t.params).filter(([k]) => !(k in common))));
  return { common, own };
}

/** Params as a short text: the game ones as gameParamsText says them, any others as key=value. */
export function paramsText(p: Record<string, unknown>): string {
  const game = new Set(["minutes", "halves", "perception", "opponent", "scene"]);
  const rest = Object.entries(p)
    .filter(([k]) => !game.has(k) || (k === "halves" && typeof p.minutes !== "number"))
    .map(([k, v]) => `${k}=${typeof v === "number" ? num(v, 4) : typeof v === "string" ? v : JSON.stringify(v)}`);
  return [gameParamsText(p), ...rest].filter(Boolean).join(" · ");
}

/** Where a trial is drawn: its value, or for a pruned one the last value it reported; null: not drawn. */
export function trialValue(t: Trial): number | null {
  if (t.feasible === false) return null; // its value carries the constraint's penalty: off the scale
  const v = t.value ?? (t.state === "pruned" ? t.last_intermediate ?? null : null);
  return v !== null && Number.isFinite(v) ? v : null;
}

/** Best value so far at each trial (complete, feasible trials only count), for maximize or minimize. */
export function bestSoFar(trials: Trial[], direction: "maximize" | "minimize"): (number | null)[] {
  let best: number | null = null;
  return [...trials]
    .sort((a, b) => a.number - b.number)
    .map((t) => {
      if (t.state === "complete" && t.feasible !== false && t.value !== null && Number.isFinite(t.value)) {
        if (best === null || (direction === "maximize" ? t.value > best : t.value < best)) best = t.value;
      }
      return best;
    });
}

export type ChartPoint = { x: number; y: number; trial: Trial };
export type Chart = {
  points: ChartPoint[]; // trials with a value (complete and pruned: a pruned one's last value)
  fails: { x: number; trial: Trial }[]; // trials drawn without a value (failed, running, infeasible): at the bottom
  bestPath: string; // SVG path of the best-so-far steps
  yMin: number;
  yMax: number;
  xTicks: number[];
};

/** The study's trial chart in a w×h box with `pad` px inside: x the trial number, y the value (higher up). */
export function trialChart(trials: Trial[], direction: "maximize" | "minimize", w: number, h: number, pad = 4): Chart {
  const sorted = [...trials].sort((a, b) => a.number - b.number);
  const values = sorted.map(trialValue).filter((v): v is number => v !== null);
  let yMin = values.length ? Math.min(...values) : 0;
  let yMax = values.length ? Math.max(...values) : 1;
  if (yMax - yMin < 1e-12) {
    yMin -= 0.5;
    yMax += 0.5;
  }
  const n0 = sorted.length ? sorted[0].number : 0;
  const n1 = sorted.length ? sorted[sorted.length - 1].number : 1;
  const span = Math.max(1, n1 - n0);
  const X = (n: number) => pad + ((n - n0) / span) * (w - 2 * pad);
  const Y = (v: number) => pad + (1 - (v - yMin) / (yMax - yMin)) * (h - 2 * pad);
  const points: ChartPoint[] = [];
  const fails: { x: number; trial: Trial }[] = [];
  for (const t of sorted) {
    const v = trialValue(t);
    if (v !== null) points.push({ x: X(t.number), y: Y(v), trial: t });
    else fails.push({ x: X(t.number), trial: t });
  }
  const best = bestSoFar(sorted, direction);
  let path = "";
  let prevY: number | null = null;
  sorted.forEach((t, i) => {
    const b = best[i];
    if (b === null) return;
    const x = X(t.number);
    const y = Y(b);
    if (prevY === null) path += `M${x.toFixed(1)},${y.toFixed(1)}`;
    else path += `H${x.toFixed(1)}` + (y !== prevY ? `V${y.toFixed(1)}` : "");
    prevY = y;
  });
  const step = Math.max(1, Math.ceil(span / 5 / 5) * 5);
  const xTicks: number[] = [];
  for (let n = Math.ceil(n0 / step) * step; n <= n1; n += step) xTicks.push(n);
  return { points, fails, bestPath: path, yMin, yMax, xTicks };
}

/** The parameters of the best trial as rows, sorted by name. */
export function paramRows(params: Record<string, unknown>): { name: string; value: string }[] {
  return Object.entries(params)
    .sort((a, b) => a[0].localeCompare(b[0]))
    .map(([name, v]) => ({ name, value: typeof v === "number" ? num(v, 4) : JSON.stringify(v) }));
}

/** What the Open button says about a game task's params: "1×2 min · oracle · vs static". */
export function gameParamsText(p: Record<string, unknown>): string {
  const out: string[] = [];
  if (typeof p.minutes === "number") out.push(`${p.halves ?? 2}×${num(p.minutes)} min`);
  if (typeof p.perception === "string") out.push(p.perception);
  if (typeof p.opponent === "string") out.push(`vs ${p.opponent}`);
  if (typeof p.scene === "string" && p.scene !== "game") out.push(`scene ${p.scene}`);
  return out.join(" · ");
}
