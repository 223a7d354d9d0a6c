// The Batches panel: the batch runs and tuning studies in the batches folder (`touchline batch`,
// `touchline tune`; server/batch_view.py), newest first, with their progress (polled every 2 s while
// any runs). Click one to expand it: a batch shows its summary (mean ± 95 % CI per metric, win rate,
// failures) and a table of its tasks (seed, status, score and metrics, wall time, worker, error) with an
// Open button per game task, which loads that game (its seed and parameters) into the dashboard and
// shows the Game panel; a study shows its trials (value over trial number, best so far), the best
// parameters, the preset it saved and a link to its HTML report. Files being rewritten that cannot be
// read are listed with the reason.
import { useEffect, useRef, useState } from "react";
import { api } from "../../api";
import { showPanel } from "../../store";
import {
  ago, duration, figureText, gameParamsText, meanCI, metricColumns, num, paramRows, paramsText, pollInterval,
  progressParts, progressText, splitParams, trialChart, trialValue, type BatchDetail, type Entry, type Listing, type StudyDetail, type TaskRow,
} from "./batches";
import "./batches.css";

type Note = { text: string; error: boolean } | null;

export default function BatchesPanel() {
  const [listing, setListing] = useState<Listing | null>(null);
  const [error, setError] = useState("");
  const [open, setOpen] = useState<string | null>(null); // "batch:<id>" or "study:<id>"
  const [tick, setTick] = useState(0); // bumps on every poll: the open entry reloads with the list
  const [now, setNow] = useState(Date.now());
  const timer = useRef<number | undefined>(undefined);

  useEffect(() => {
    let alive = true;
    const poll = () => {
      api<Listing>("GET", "/api/batches")
        .then((l) => {
          if (!alive) return;
          setListing(l);
          setError("");
          setNow(Date.now());
          setTick((t) => t + 1);
          timer.current = window.setTimeout(poll, pollInterval(l));
        })
        .catch((e) => {
          if (!alive) return;
          setError(e.message);
          timer.current = window.setTimeout(poll, pollInterval(null));
        });
    };
    poll();
    return () => {
      alive = false;
      window.clearTimeout(timer.current);
    };
  }, []);
  const refresh = () => {
    window.clearTimeout(timer.current);
    api<Listing>("GET", "/api/batches")
      .then((l) => {
        setListing(l);
        setTick((t) => t + 1);
        setNow(Date.now());
        timer.current = window.setTimeout(refresh, pollInterval(l));
      })
      .catch((e) => setError(e.message));
  };

  const entries = listing?.entries ?? [];
  return (
    <div className="bt" data-testid="batches-panel">
      <div className="bt-bar">
        <span className="bt-title">Batches</span>
        <span className="muted bt-folder" title="[batches] dir in configs/server/dashboard.toml">
          {listing?.folder}
        </span>
        {listing?.running && <span className="bt-live" data-testid="batches-live" title="a batch or study runs: the list refreshes every 2 s">● live</span>}
        <button onClick={refresh} title="read the folder again">
          refresh
        </button>
      </div>
      {error && <div className="error bt-error">{error}</div>}
      {listing && entries.length === 0 && (
        <div className="muted bt-empty" data-testid="batches-empty">
          {listing.exists ? "no batches or studies in the folder yet" : `the folder ${listing.folder} does not exist yet`}: run
          <code> touchline batch games --n 8 </code> or <code> touchline tune walk </code>
        </div>
      )}
      <div className="bt-list">
        {entries.map((e) => {
          const key = `${e.type}:${e.id}`;
          const isOpen = open === key;
          return (
            <div key={key} className={`bt-entry${isOpen ? " open" : ""}`} data-testid="batch-entry" data-id={e.id} data-type={e.type}>
              <EntryRow e={e} open={isOpen} now={now} onClick={() => !e.unreadable && setOpen(isOpen ? null : key)} />
              {isOpen && e.type === "batch" && <BatchView id={e.id} tick={tick} />}
              {isOpen && e.type === "study" && <StudyView id={e.id} tick={tick} />}
            </div>
          );
        })}
      </div>
    </div>
  );
}

function EntryRow({ e, open, now, onClick }: { e: Entry; open: boolean; now: number; onClick: () => void }) {
  const p = progressParts(e.progress);
  if (e.unreadable)
    return (
      <div className="bt-row unreadable" data-testid="batch-unreadable" title={e.unreadable}>
        <span className="bt-caret"> </span>
        <span className={`bt-type ${e.type}`}>{e.type}</span>
        <span className="bt-id">{e.id}</span>
        <span className="bt-state s-unreadable">unreadable</span>
        <span className="bt-reason">{e.unreadable}</span>
      </div>
    );
  const state = e.stale ? `${e.state}?` : e.state;
  return (
    <div className="bt-row" onClick={onClick} data-testid="batch-row" title={open ? "click to close" : "click for the details"}>
      <span className="bt-caret">{open ? "▾" : "▸"}</span>
      <span className={`bt-type ${e.type}`} title={e.type === "study" ? `a tuning study of ${e.kind}` : `a batch of ${e.kind}`}>
        {e.type === "study" ? `${e.kind ?? ""} study` : e.kind ?? "batch"}
      </span>
      <span className="bt-id" title={e.file}>
        {e.id}
      </span>
      <span className={`bt-state s-${e.state}`} data-testid="batch-state"
            title={e.stale ? "says running, but its file has not changed for longer than a task takes: its runner may be gone" : e.state}>
        {state}
      </span>
      <span className="bt-progress" data-testid="batch-progress" title={progressText(e.progress, e.type === "study" ? "trials" : "tasks")}>
        <span className="bt-bar-track">
          <span className="bt-seg done" style={{ width: `${p.done}%` }} />
          <span className="bt-seg failed" style={{ width: `${p.failed}%` }} />
          <span className={`bt-seg running${e.state === "running" && !e.stale ? " anim" : ""}`} style={{ width: `${p.running}%` }} />
        </span>
        <span className="bt-count">{progressText(e.progress, e.type === "study" ? "trials" : "tasks")}</span>
      </span>
      <span className="bt-figs" data-testid="batch-headline" title={e.headline.map(figureText).join("\n")}>
        {e.headline.slice(0, 2).map((f) => (
          <span key={f.name} className="bt-fig">
            {figureText(f)}
          </span>
        ))}
      </span>
      <span className="bt-when muted" title={`created ${e.created ?? "?"}, updated ${e.updated ?? "?"}`}>
        {ago(e.updated, now)}
      </span>
    </div>
  );
}

function useDetail<T>(path: string, tick: number): [T | null, string] {
  const [d, setD] = useState<T | null>(null);
  const [err, setErr] = useState("");
  useEffect(() => {
    api<T>("GET", path)
      .then((x) => {
        setD(x);
        setErr("");
      })
      .catch((e) => setErr(e.message));
  }, [path, tick]);
  return [d, err];
}

function BatchView({ id, tick }: { id: string; tick: number }) {
  const [b, err] = useDetail<BatchDetail>(`/api/batches/${encodeURIComponent(id)}`, tick);
  const [note, setNote] = useState<Note>(null);
  const [busy, setBusy] = useState<string | null>(null);
  if (err && !b) return <div className="error bt-detail">{err}</div>;
  if (!b) return <div className="muted bt-detail">loading…</div>;
  const hasScores = b.tasks.some((t) => t.score !== null);
  const cols = metricColumns(b.metric_names, 4, hasScores);
  const { common, own } = splitParams(b.tasks);
  const commonText = paramsText(common);
  // a column that would say the same on every row is left out (what every task shares is said above)
  const showTask = new Set(b.tasks.map((t) => t.name)).size > 1 || own.some((o) => Object.keys(o).length > 0)
    || b.tasks.some((t) => t.kind !== "game");
  const openTask = async (t: TaskRow) => {
    setBusy(t.id);
    setNote({ text: `loading the game of seed ${t.seed}…`, error: false });
    try {
      const r = await api<{ scene: string; seed: number; ignored: string[] }>(
        "POST", `/api/batches/${encodeURIComponent(id)}/tasks/${encodeURIComponent(t.id)}/open`);
      const ignored = r.ignored.length ? ` (not taken: ${r.ignored.join(", ")})` : "";
      setNote({ text: `opened seed ${r.seed} on scene ${r.scene}${ignored}: press play to watch it`, error: false });
      showPanel("game");
    } catch (e: any) {
      setNote({ text: e.message, error: true });
    } finally {
      setBusy(null);
    }
  };
  const s = b.summary;
  return (
    <div className="bt-detail" data-testid="batch-detail">
      <div className="bt-meta muted">
        <code>{b.argv.join(" ")}</code>
        {b.workers ? ` · ${b.workers} workers on ${b.address ?? "local"}` : ""}
        {b.created ? ` · started ${b.created.replace("T", " ").replace("Z", " UTC")}` : ""}
      </div>
      <div className="bt-summary" data-testid="batch-summary">
        {s.win_rate !== null && (
          <div className="bt-big" data-testid="batch-winrate">
            <span className="bt-big-v">{num(s.win_rate * 100, 3)} %</span>
            <span className="muted">win rate</span>
          </div>
        )}
        <div className="bt-big">
          <span className={`bt-big-v${s.failures.length ? " bad" : ""}`}>{s.failures.length}</span>
          <span className="muted">failed</span>
        </div>
        <table className="bt-metrics">
          <thead>
            <tr>
              <th>metric</th>
              <th title="mean and its 95 % confidence interval">mean ± 95 % CI</th>
              <th>n</th>
            </tr>
          </thead>
          <tbody>
            {Object.entries(s.metrics).map(([name, m]) => (
              <tr key={name} data-testid="batch-metric">
                <td>{name}</td>
                <td className="num">{meanCI(m)}</td>
                <td className="num">{m.n ?? "–"}</td>
              </tr>
            ))}
          </tbody>
        </table>
      </div>
      {commonText && (
        <div className="bt-common" data-testid="batch-common" title={JSON.stringify(common)}>
          every task: {commonText}
        </div>
      )}
      {note && <div className={`bt-note${note.error ? " error" : ""}`} data-testid="batch-note">{note.text}</div>}
      <div className="bt-table-wrap">
        <table className="bt-tasks">
          <thead>
            <tr>
              <th>seed</th>
              <th />
              {showTask && <th>task</th>}
              <th>status</th>
              {hasScores && <th className="num">score</th>}
              {cols.map((c) => (
                <th key={c} className="num">
                  {c}
                </th>
              ))}
              <th className="num">wall</th>
              <th>worker</th>
              <th>error</th>
            </tr>
          </thead>
          <tbody>
            {b.tasks.map((t, i) => (
              <tr key={t.id} data-testid="batch-task" data-seed={t.seed ?? ""} className={`st-${t.status.replace("/", "-")}`}>
                <td className="num" title={t.id}>{t.seed ?? "–"}</td>
                <td>
                  {t.kind === "game" ? (
                    <button className="bt-open" data-testid="batch-open" disabled={busy !== null}
                            title={`load this game into the dashboard: seed ${t.seed}, ${gameParamsText(t.params)}`}
                            onClick={() => openTask(t)}>
                      {busy === t.id ? "…" : "Open"}
                    </button>
                  ) : (
                    <span className="muted" title={t.open_note ?? ""}>—</span>
                  )}
                </td>
                {showTask && (
                  <td title={`${t.id}\n${JSON.stringify(t.params)}`}>
                    {t.kind === "game" ? paramsText(own[i]) || t.name : `${t.name}${paramsText(own[i]) ? ` · ${paramsText(own[i])}` : ""}`}
                  </td>
                )}
                <td>
                  <span className={`bt-status ${t.status.replace("/", "-")}`}>{t.status}</span>
                  {t.attempts > 1 && <span className="muted" title="attempts (a failed task is retried once)"> ×{t.attempts}</span>}
                </td>
                {hasScores && <td className="num" title="blue : red">{t.score ?? ""}</td>}
                {cols.map((c) => (
                  <td key={c} className="num">
                    {t.metrics[c] !== undefined ? num(t.metrics[c]) : ""}
                  </td>
                ))}
                <td className="num">{t.wall_s !== null ? duration(t.wall_s) : ""}</td>
                <td className="muted">{t.worker ?? ""}</td>
                <td className="bt-err" title={t.error ?? ""}>
                  {t.error ?? ""}
                </td>
              </tr>
            ))}
          </tbody>
        </table>
      </div>
    </div>
  );
}

const CHART_W = 360;
const CHART_H = 110;

function StudyView({ id, tick }: { id: string; tick: number }) {
  const [st, err] = useDetail<StudyDetail>(`/api/batches/studies/${encodeURIComponent(id)}`, tick);
  if (err && !st) return <div className="error bt-detail">{err}</div>;
  if (!st) return <div className="muted bt-detail">loading…</div>;
  const c = st.counts;
  return (
    <div className="bt-detail" data-testid="study-detail">
      <div className="bt-meta muted">
        objective <code>{st.objective}</code> ({st.direction}) · {c.complete} complete, {c.pruned} pruned, {c.fail} failed
        {c.running ? `, ${c.running} running` : ""} of {st.n_trials ?? st.trials.length}
        {st.start_preset ? ` · from ${st.start_preset}` : ""}
      </div>
      <div className="bt-study">
        <TrialChart st={st} />
        <div className="bt-best" data-testid="study-best">
          <div className="bt-big">
            <span className="bt-big-v">{st.best ? num(st.best.value) : "–"}</span>
            <span className="muted">{st.best ? `best, trial #${st.best.number}` : "no complete trial yet"}</span>
          </div>
          {st.best && (
            <table className="bt-params">
              <tbody>
                {paramRows(st.best.params).map((r) => (
                  <tr key={r.name}>
                    <td>{r.name}</td>
                    <td className="num">{r.value}</td>
                  </tr>
                ))}
              </tbody>
            </table>
          )}
          <div className="bt-links">
            {st.preset ? (
              <span data-testid="study-preset"
                    title={st.kind === "walk" ? `${st.preset}: in the Walk tuner's presets, to load on a robot`
                                              : `${st.preset}: a behaviour parameter set (e.g. touchline game --opponent params:${st.preset})`}>
                preset <b>{st.preset_name}</b>
              </span>
            ) : (
              <span className="muted">no preset saved yet</span>
            )}
            {st.report_url ? (
              <a href={st.report_url} target="_blank" rel="noopener" data-testid="study-report">
                HTML report ↗
              </a>
            ) : (
              <span className="muted">{st.report_missing ? `report ${st.report} missing` : "no report yet"}</span>
            )}
          </div>
        </div>
      </div>
    </div>
  );
}

function TrialChart({ st }: { st: StudyDetail }) {
  const ch = trialChart(st.trials, st.direction, CHART_W, CHART_H, 6);
  const first = st.trials[0]?.number ?? 0;
  const last = st.trials[st.trials.length - 1]?.number ?? 0;
  return (
    <div className="bt-chart" data-testid="study-chart">
      <div className="bt-chart-row">
        <div className="bt-yaxis muted" title={`objective: ${st.objective} (${st.direction})`}>
          <span>{num(ch.yMax)}</span>
          <span className="bt-ylabel">value</span>
          <span>{num(ch.yMin)}</span>
        </div>
        <svg width={CHART_W} height={CHART_H} viewBox={`0 0 ${CHART_W} ${CHART_H}`}>
          <rect x={0.5} y={0.5} width={CHART_W - 1} height={CHART_H - 1} className="bt-chart-bg" />
          {ch.fails.map((f) =>
            f.trial.feasible === false ? (
              <path key={`f${f.trial.number}`} d={`M${f.x - 3},${CHART_H - 10}l6,6m0,-6l-6,6`} className="bt-infeasible">
                <title>{`trial #${f.trial.number}: infeasible (a constraint broken; value with its penalty ${num(f.trial.value)})`}</title>
              </path>
            ) : (
              <line key={`f${f.trial.number}`} x1={f.x} x2={f.x} y1={CHART_H - 12} y2={CHART_H - 2}
                    className={f.trial.state === "running" ? "bt-running" : "bt-fail"}>
                <title>{`trial #${f.trial.number}: ${f.trial.state}${f.trial.error ? `: ${f.trial.error}` : ""}`}</title>
              </line>
            ),
          )}
          <path d={ch.bestPath} className="bt-bestline" data-testid="study-bestline" />
          {ch.points.map((p) => {
            const t = p.trial;
            const best = t.number === st.best?.number;
            const what = t.state === "pruned" ? `pruned at ${num(trialValue(t))}` : num(t.value);
            const extra = t.start ? ", the start preset" : "";
            return (
              <circle key={t.number} cx={p.x} cy={p.y} r={best ? 4 : 2.6} data-testid="study-point"
                      className={`bt-pt ${t.state}${best ? " best" : ""}${t.start ? " start" : ""}`}>
                <title>{`trial #${t.number}: ${what}${extra}`}</title>
              </circle>
            );
          })}
        </svg>
      </div>
      <div className="bt-xaxis muted">
        <span>#{first}</span>
        <span>trial</span>
        <span>#{last}</span>
      </div>
      <div className="bt-legend muted">
        <i className="complete" /> complete <i className="pruned" /> pruned <i className="fail" /> failed <i className="inf">×</i> infeasible <i className="best" /> best so far
      </div>
    </div>
  );
}
