// The FSM graph: the selected robot's Game, Body and Head machines (one tab each, with its current state
// in the tab), drawn from their declared transitions with an ELK layout. Live from `fsm/<robot>`
// (10 Hz, latest-wins): the current state lit, a fresh transition's edge and state glowing, time in
// state; the history merged by sequence number (a gap is filled from GET). Right-click a state to force
// it or to break on entering it, an edge label to send or break on its events; the side lists the
// events to send, the breakpoints, the time in each state and the history (time, from → to, event,
// trigger values). A breakpoint hit shows why the simulation paused, with Continue.
import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import { api } from "../../api";
import { selectRobot, useStore } from "../../store";
import { stream } from "../../stream";
import { breakpointsFor, findBreakpoint, fsmApi, type BreakpointSpec } from "./fsmApi";
import { FsmGraphView, type Live } from "./FsmGraphView";
import { edgeId, targetsFrom, type Direction, type Laid } from "./graph";
import { formatDuration, formatValues, mergeHistory } from "./history";
import { getElk, layout } from "./layout";
import { FORCED, type Breakpoint, type FsmFrame, type Hit, type MachineStatus, type RobotFsm, type Taken } from "./types";
import "./fsm.css";

const MACHINE_KEY = "touchline.fsm.machine";
const DIR_KEY = "touchline.fsm.direction";
const FLASH_MS = 1500;
const TITLES: Record<string, string> = { game: "Game", body: "Body", head: "Head" };

type Flash = { state: string; edge: string | null; key: number; until: number };
type Menu = { x: number; y: number } & ({ kind: "state"; state: string } | { kind: "edge"; from: string; to: string; events: string[] });
type Note = { text: string; error: boolean };

export default function FsmPanel() {
  const robot = useStore((s) => s.selected);
  const running = useStore((s) => !!s.status?.running);
  const tick = useStore((s) => s.status?.tick ?? 0);
  const generation = useStore((s) => s.status?.generation ?? 0);
  const [info, setInfo] = useState<RobotFsm | null>(null);
  const [absent, setAbsent] = useState("");
  const [frame, setFrame] = useState<FsmFrame | null>(null);
  const [histories, setHistories] = useState<Record<string, Taken[]>>({});
  const [machine, setMachineState] = useState(() => localStorage.getItem(MACHINE_KEY) ?? "body");
  const [direction, setDirection] = useState<Direction>(() => (localStorage.getItem(DIR_KEY) as Direction) || "DOWN");
  const [laid, setLaid] = useState<Laid | null>(null);
  const [menu, setMenu] = useState<Menu | null>(null);
  const [note, setNote] = useState<Note>({ text: "", error: false });
  const [allMachines, setAllMachines] = useState(false);
  const [, bump] = useState(0);
  const infoRef = useRef<RobotFsm | null>(null);
  const histRef = useRef<Record<string, Taken[]>>({});
  const flashRef = useRef<Record<string, Flash[]>>({});
  const flashKey = useRef(1);
  const hitSeen = useRef(0);
  const loading = useRef(false);
  const filling = useRef(false);
  const rootRef = useRef<HTMLDivElement>(null);

  useEffect(() => {
    getElk(); // while the graphs load
  }, []);

  const setMachine = useCallback((m: string) => {
    localStorage.setItem(MACHINE_KEY, m);
    setMachineState(m);
  }, []);

  const say = useCallback((text: string, error = false) => setNote({ text, error }), []);

  // the declared graphs, and the status and history so far (again when the behaviour is rebuilt)
  const load = useCallback(async () => {
    if (loading.current) return;
    loading.current = true;
    try {
      const r = await fsmApi.get(robot);
      if (r.robot !== robot) return;
      infoRef.current = r;
      const h: Record<string, Taken[]> = {};
      for (const m of r.order) h[m] = mergeHistory([], r.machines[m].status.history ?? []).history;
      histRef.current = h;
      flashRef.current = {};
      hitSeen.current = Math.max(hitSeen.current, r.last_hit?.n ?? 0);
      setHistories(h);
      setInfo(r);
      setAbsent("");
    } catch (e: any) {
      infoRef.current = null;
      setInfo(null);
      if (e.status === 409) setAbsent(e.message);
      else say(`FSM of ${robot}: ${e.message}`, true);
    } finally {
      loading.current = false;
    }
  }, [robot, say]);

  // a gap between two frames (more transitions than a frame carries): the missing ones from GET
  const fill = useCallback(
    async (since: number) => {
      if (filling.current) return;
      filling.current = true;
      try {
        const r = await fsmApi.get(robot, since);
        const h = { ...histRef.current };
        for (const m of r.order) h[m] = mergeHistory(h[m] ?? [], r.machines[m].status.history ?? []).history;
        histRef.current = h;
        setHistories(h);
      } catch {
        /* the next frame tries again */
      } finally {
        filling.current = false;
      }
    },
    [robot],
  );

  useEffect(() => {
    infoRef.current = null;
    histRef.current = {};
    flashRef.current = {};
    setInfo(null);
    setFrame(null);
    setHistories({});
    setAbsent("");
    setMenu(null);
    load();
  }, [robot, generation, load]);

  // the live stream
  useEffect(() => {
    const off = stream.subscribe(
      `fsm/${robot}`,
      (msg) => {
        const m = msg as unknown as FsmFrame;
        if (m.robot !== robot) return;
        if (!m.behaviour) {
          setAbsent(`${robot} runs no behaviour, so it has no state machines`);
          setFrame(m);
          return;
        }
        const known = infoRef.current;
        if (!known || known.version !== m.version) {
          load();
          setFrame(m);
          return;
        }
        const h = { ...histRef.current };
        let gap: number | null = null;
        const now = performance.now();
        for (const [name, st] of Object.entries(m.machines)) {
          const merged = mergeHistory(h[name] ?? [], st.recent ?? []);
          h[name] = merged.history;
          if (merged.gapAfter !== null) gap = gap === null ? merged.gapAfter : Math.min(gap, merged.gapAfter);
          const flashes = (flashRef.current[name] ?? []).filter((f) => f.until > now);
          for (const t of merged.added.slice(-3)) {
            flashes.push({ state: t.to, edge: t.event === FORCED ? null : edgeId(t.from, t.to), key: flashKey.current++, until: now + FLASH_MS });
          }
          flashRef.current[name] = flashes;
          if (merged.added.length) setTimeout(() => bump((x) => x + 1), FLASH_MS + 50);
        }
        histRef.current = h;
        setHistories(h);
        setFrame(m);
        if (gap !== null) fill(gap);
        const hit = m.last_hit;
        if (hit && hit.n > hitSeen.current) {
          hitSeen.current = hit.n;
          if (hit.robot === robot && m.machines[hit.machine]) setMachine(hit.machine);
        }
      },
      10,
    );
    return off;
  }, [robot, load, fill, setMachine]);

  const order = info?.order ?? [];
  const active = order.includes(machine) ? machine : order[0];
  const graph = active ? info?.machines[active]?.graph : undefined;
  const status: MachineStatus | undefined = active ? frame?.machines?.[active] ?? info?.machines[active]?.status : undefined;
  const bps: Breakpoint[] = frame?.breakpoints ?? info?.breakpoints ?? [];
  const hit: Hit | null = frame?.last_hit ?? info?.last_hit ?? null;

  useEffect(() => {
    if (!graph) {
      setLaid(null);
      return;
    }
    let live = true;
    layout(graph, direction)
      .then((l) => live && setLaid(l))
      .catch((e) => say(`layout of ${graph.name} failed: ${e.message}`, true));
    return () => {
      live = false;
    };
  }, [graph, direction, say]);

  // close the menu on a click elsewhere or Escape
  useEffect(() => {
    if (!menu) return;
    const close = (e: Event) => {
      if (e instanceof KeyboardEvent && e.key !== "Escape") return;
      if (e.type === "mousedown" && (e.target as HTMLElement).closest?.(".fsm-menu")) return;
      setMenu(null);
    };
    window.addEventListener("mousedown", close);
    window.addEventListener("keydown", close);
    return () => {
      window.removeEventListener("mousedown", close);
      window.removeEventListener("keydown", close);
    };
  }, [menu]);

  const liveView: Live | null = useMemo(() => {
    if (!status || !graph || !active) return null;
    const mine = breakpointsFor(bps, robot, active);
    const breakStates = new Map<string, number>();
    for (const b of mine) if (b.state) breakStates.set(b.state, (breakStates.get(b.state) ?? 0) + 1);
    const now = performance.now();
    const flashNode = new Map<string, number>();
    const flashEdge = new Map<string, number>();
    for (const f of flashRef.current[active] ?? []) {
      if (f.until <= now) continue;
      flashNode.set(f.state, f.key);
      if (f.edge) flashEdge.set(f.edge, f.key);
    }
    return {
      current: status.state, pending: status.pending, initial: graph.initial, timeInState: status.time_in_state,
      timeIn: status.time_in, breakStates, breakEvents: new Set(mine.filter((b) => b.event).map((b) => b.event!)), flashNode, flashEdge,
    };
  }, [status, graph, active, bps, robot, histories, frame]);

  // ---------------------------------------------------------------- actions
  const act = async (what: string, fn: () => Promise<any>) => {
    setMenu(null);
    try {
      const r = await fn();
      say(r?.message ?? `${what}: done`);
      return r;
    } catch (e: any) {
      say(`${what}: ${e.message}`, true);
    }
  };
  const force = (state: string) => act(`force ${state}`, () => fsmApi.force(robot, active!, state));
  const send = (event: string) => act(`send ${event}`, () => fsmApi.event(robot, active!, event));
  const toggleBreak = async (spec: BreakpointSpec) => {
    const have = findBreakpoint(bps, spec);
    const what = spec.state ? `break on entering ${spec.state}` : `break on ${spec.event}`;
    const r = await act(what, () => (have ? fsmApi.removeBreakpoint(have.id) : fsmApi.addBreakpoint(spec)));
    if (r) {
      const who = spec.robot === "any" ? "any robot" : spec.robot;
      say(have ? `breakpoint #${have.id} removed` : `breakpoint #${r.id}: pause when ${who} ${active} ${spec.state ? `enters ${spec.state}` : `fires ${spec.event}`}`);
      load();
    }
  };
  const removeBreak = async (b: Breakpoint) => {
    if (await act(`remove #${b.id}`, () => fsmApi.removeBreakpoint(b.id))) {
      say(`breakpoint #${b.id} removed`);
      load();
    }
  };
  const openMenu = (m: Menu) => {
    const box = rootRef.current?.getBoundingClientRect();
    // inside the panel, so a menu near the right or bottom edge stays visible
    const x = box ? Math.min(m.x, box.right - 230) : m.x;
    const y = box ? Math.min(m.y, box.bottom - 120) : m.y;
    setMenu({ ...m, x, y });
  };

  // ---------------------------------------------------------------- render
  if (absent) {
    return (
      <div className="fsm" data-testid="fsm-panel" ref={rootRef}>
        <div className="fsm-empty muted" data-testid="fsm-absent">{absent}</div>
      </div>
    );
  }
  const targets = graph && status ? targetsFrom(graph, status.state) : new Map<string, string>();
  const eventButton = (ev: string, to: string | null) => {
    const spec = { robot, machine: active!, event: ev };
    const bp = findBreakpoint(bps, spec);
    return (
      <span key={ev} className={`fsm-event ${to ? "live" : ""}`}>
        <button data-testid="fsm-send" data-event={ev} onClick={() => send(ev)}
          title={to ? `send ${ev}: ${status!.state} –${ev}→ ${to}` : `send ${ev}: no transition on it from ${status!.state}, it would be dropped`}>
          {ev}
        </button>
        {to && <span className="fsm-event-to">→ {to}</span>}
        <button className={`fsm-bp-toggle ${bp ? "on" : ""}`} data-testid="fsm-break-event" data-event={ev}
          onClick={() => toggleBreak(spec)} title={bp ? `remove the breakpoint on ${ev}` : `break: pause when ${robot} fires ${ev}`}>
          ●
        </button>
      </span>
    );
  };
  const pausedHere = !!hit && !running && hit.tick === tick;
  const history = (allMachines
    ? order.flatMap((m) => (histories[m] ?? []).map((t) => ({ ...t, machine: m })))
    : (histories[active ?? ""] ?? []).map((t) => ({ ...t, machine: active! }))
  ).sort((a, b) => b.time - a.time || b.seq - a.seq).slice(0, 300);
  const timeIn = status ? Object.entries(status.time_in).sort((a, b) => b[1] - a[1]) : [];
  const total = timeIn.reduce((s, [, v]) => s + v, 0) || 1;

  return (
    <div className="fsm" data-testid="fsm-panel" ref={rootRef}>
      <div className="fsm-head">
        <strong className="fsm-robot">{robot}</strong>
        <div className="fsm-tabs" role="tablist">
          {order.map((m) => {
            const st = frame?.machines?.[m] ?? info?.machines[m]?.status;
            return (
              <button key={m} role="tab" className={`fsm-tab ${m === active ? "active" : ""}`} data-testid={`fsm-tab-${m}`}
                onClick={() => setMachine(m)} title={`the ${m} machine`}>
                <span className="fsm-tab-name">{TITLES[m] ?? m}</span>
                <span className="fsm-chip" data-testid={`fsm-current-${m}`}>{st?.state ?? "…"}</span>
              </button>
            );
          })}
        </div>
        <span className="fsm-sep" />
        <button className="fsm-dir" onClick={() => {
          const d = direction === "DOWN" ? "RIGHT" : "DOWN";
          localStorage.setItem(DIR_KEY, d);
          setDirection(d);
        }} title="lay the graph out top-down or left-right">
          {direction === "DOWN" ? "↓ top-down" : "→ left-right"}
        </button>
      </div>
      {pausedHere && hit && (
        <div className="fsm-hit" data-testid="fsm-hit" title={hit.message}>
          <span className="fsm-hit-icon">❚❚</span>
          <span className="fsm-hit-text">
            <strong>Paused by breakpoint #{hit.breakpoint.id}</strong>
            <span className="fsm-hit-short">: {hit.transition.to}</span>
            <span className="fsm-hit-detail">
              : {hit.robot} {hit.machine} {hit.transition.from} –{hit.transition.event}→ {hit.transition.to} at {hit.time_s.toFixed(2)} s (tick {hit.tick})
              {Object.keys(hit.transition.values).length > 0 && <span className="muted"> {formatValues(hit.transition.values)}</span>}
            </span>
          </span>
          {hit.robot !== robot && <button onClick={() => selectRobot(hit.robot)}>show {hit.robot}</button>}
          <button data-testid="fsm-continue" onClick={() => act("continue", () => api("POST", "/api/sim/play"))}>▶ Continue</button>
        </div>
      )}
      {note.text && (
        <div className={`fsm-note ${note.error ? "error" : "muted"}`} data-testid="fsm-note" onClick={() => setNote({ text: "", error: false })}>
          {note.text}
        </div>
      )}
      <div className="fsm-body">
        <div className="fsm-graph" data-testid="fsm-graph" data-machine={active ?? ""}>
          <div className="fsm-narrow-hint muted">narrow: double-click the tab to maximise</div>
          {laid && liveView ? (
            <FsmGraphView
              key={`${active}|${direction}|${info?.version}`}
              laid={laid}
              live={liveView}
              onNodeMenu={(state, x, y) => openMenu({ kind: "state", state, x, y })}
              onEdgeMenu={(e, x, y) => openMenu({ kind: "edge", ...e, x, y })}
            />
          ) : (
            <div className="fsm-empty muted">{info ? "laying out…" : "loading…"}</div>
          )}
        </div>
        {status && graph && (
          <div className="fsm-side">
            <section className="fsm-now">
              <div className="fsm-now-state" data-testid="fsm-state">{status.state}</div>
              <div className="muted">
                for <span data-testid="fsm-time-in-state">{formatDuration(status.time_in_state)}</span> · {status.count} transitions
                {status.dropped_events > 0 && ` · ${status.dropped_events} events dropped`}
              </div>
              {status.pending && <div className="fsm-pending">forced {status.pending}: applies on the next tick{running ? "" : " (paused: step or play)"}</div>}
              <div className="fsm-row">
                <select data-testid="fsm-force-select" defaultValue="" onChange={(e) => {
                  if (e.target.value) force(e.target.value);
                  e.target.value = "";
                }} title="force a state (as the Game FSM forces Body and Head)">
                  <option value="">force state…</option>
                  {graph.states.map((s) => (
                    <option key={s} value={s} disabled={s === status.state}>{s}</option>
                  ))}
                </select>
              </div>
            </section>
            <section>
              <h4>Events</h4>
              {/* the events with a transition from the current state first, with where they lead */}
              <div className="fsm-events">
                {graph.events.filter((ev) => targets.has(ev)).map((ev) => eventButton(ev, targets.get(ev)!))}
              </div>
              <div className="fsm-events-other">
                {graph.events.filter((ev) => !targets.has(ev)).map((ev) => eventButton(ev, null))}
              </div>
            </section>
            <section>
              <h4>Breakpoints {bps.length > 0 && <span className="muted">({bps.length})</span>}</h4>
              {bps.length === 0 && <div className="muted">none: click a state or an edge label</div>}
              {bps.map((b) => (
                <div key={b.id} className="fsm-bp" data-testid="fsm-breakpoint">
                  <span className="fsm-bp-dot-inline">●</span>
                  <span className="fsm-bp-text">
                    #{b.id} {b.robot === "any" ? "any robot" : b.robot} {b.machine}: {b.state ? `enter ${b.state}` : `event ${b.event}`}
                    {b.hits > 0 && <span className="muted"> · {b.hits} hit{b.hits > 1 ? "s" : ""}</span>}
                  </span>
                  <button onClick={() => removeBreak(b)} title="remove">✕</button>
                </div>
              ))}
            </section>
            <details className="fsm-times" open>
              <summary>Time in each state</summary>
              <table>
                <tbody>
                  {timeIn.filter(([, v]) => v > 0).map(([s, v]) => (
                    <tr key={s} className={s === status.state ? "current" : ""}>
                      <td className="fsm-times-name">{s}</td>
                      <td className="fsm-times-bar"><span style={{ width: `${(100 * v) / total}%` }} /></td>
                      <td className="fsm-times-val">{formatDuration(v)}</td>
                    </tr>
                  ))}
                </tbody>
              </table>
            </details>
            <section className="fsm-history">
              <h4>
                History
                <label className="muted">
                  <input type="checkbox" checked={allMachines} onChange={(e) => setAllMachines(e.target.checked)} /> all machines
                </label>
              </h4>
              <table data-testid="fsm-history">
                <tbody>
                  {history.map((t) => (
                    <tr key={`${t.machine}:${t.seq}`} className={t.event === FORCED ? "forced" : ""}>
                      <td className="fsm-h-time">{t.time.toFixed(2)}</td>
                      {allMachines && <td className="fsm-h-machine">{t.machine}</td>}
                      <td className="fsm-h-move">
                        {t.from} → <strong>{t.to}</strong>
                      </td>
                      <td className="fsm-h-event">{t.event === FORCED ? "forced" : t.event}</td>
                      <td className="fsm-h-values">{formatValues(t.values)}</td>
                    </tr>
                  ))}
                </tbody>
              </table>
            </section>
          </div>
        )}
      </div>
      {menu && active && (
        <div className="fsm-menu" data-testid="fsm-menu" style={{ left: menu.x, top: menu.y }}>
          {menu.kind === "state" ? (
            <>
              <div className="fsm-menu-title">{menu.state}</div>
              <button data-testid="fsm-menu-force" disabled={menu.state === status?.state} onClick={() => force(menu.state)}>
                Force {menu.state}
              </button>
              {(["robot", "any"] as const).map((who) => {
                const spec = { robot: who === "any" ? "any" : robot, machine: active, state: menu.state };
                const have = findBreakpoint(bps, spec);
                return (
                  <button key={who} data-testid={who === "any" ? "fsm-menu-break-any" : "fsm-menu-break"} onClick={() => toggleBreak(spec)}>
                    {have ? "Remove break" : "Break"} on enter ({who === "any" ? "any robot" : robot})
                  </button>
                );
              })}
            </>
          ) : (
            <>
              <div className="fsm-menu-title">{menu.from} → {menu.to}</div>
              {menu.events.map((ev) => {
                const spec = { robot, machine: active, event: ev };
                const have = findBreakpoint(bps, spec);
                return (
                  <div key={ev} className="fsm-menu-group">
                    <button disabled={menu.from !== status?.state} onClick={() => send(ev)}
                      title={menu.from !== status?.state ? `only from ${menu.from}` : undefined}>
                      Send {ev}
                    </button>
                    <button onClick={() => toggleBreak(spec)}>{have ? "Remove break" : "Break"} on {ev} ({robot})</button>
                  </div>
                );
              })}
            </>
          )}
        </div>
      )}
    </div>
  );
}
