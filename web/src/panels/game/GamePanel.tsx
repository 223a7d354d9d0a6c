// The game viewer: the scoreboard (score, state, clock, half, secondary time, kick-off), the event
// feed of the game (newest first; click an event to move the timeline to its time, where the server
// has one), the roles table of both teams (role, ETA, penalties, falls, crashes, confused) and the
// selected robot's view of its team-mates with the age of their data. Live: channel "game"
// (server/game_view.py, sent when it changes); the selection is the dashboard's.
import { useEffect, useMemo, useState } from "react";
import { api } from "../../api";
import { selectRobot, useStore } from "../../store";
import { stream } from "../../stream";
import {
  DEFAULT_GROUPS, EVENT_GROUPS, ROLE_SOURCE_TEXT, SEEK_MISSING_TIP, SEEK_PATH, ageText, clockText, etaText, feed, formatTime,
  freshness, halfText, kindLook, mateRows, robotFlags, roleColor, roleLetter, secondaryText, seekBody, seekFields, setupText, teamOf,
  type EventGroup, type GameEvent, type GameRobot, type GameState, type SeekState, type Team,
} from "./game";
import "./game.css";

const GROUPS_KEY = "touchline.game.groups";

function loadGroups(): EventGroup[] {
  try {
    const g = JSON.parse(localStorage.getItem(GROUPS_KEY) ?? "null");
    return Array.isArray(g) ? g : DEFAULT_GROUPS;
  } catch {
    return DEFAULT_GROUPS;
  }
}

export default function GamePanel() {
  const [state, setState] = useState<GameState | null>(null);
  const selected = useStore((s) => s.selected);
  const [groups, setGroups] = useState<EventGroup[]>(loadGroups);
  const [onlySelected, setOnlySelected] = useState(false);
  const [seek, setSeek] = useState<SeekState>("unknown");
  const [seekWith, setSeekWith] = useState<string[]>(["time_s"]);
  const [note, setNote] = useState<{ text: string; error: boolean } | null>(null);

  useEffect(() => stream.subscribe("game", (m) => setState(m as unknown as GameState), 5), []);
  useEffect(() => {
    api<GameState>("GET", "/api/game").then(setState).catch(() => {});
    // is there a timeline to move, and does its seek take a time or a tick? (the server's OpenAPI says)
    api("GET", "/openapi.json")
      .then((spec) => {
        const fields = seekFields(spec);
        setSeek(fields ? "available" : "missing");
        if (fields) setSeekWith(fields);
      })
      .catch(() => setSeek("unknown"));
  }, []);
  useEffect(() => localStorage.setItem(GROUPS_KEY, JSON.stringify(groups)), [groups]);

  const me = state?.robots.find((r) => r.id === selected) ?? null;
  const shown = useMemo(
    () => (state ? feed(state.events, groups, onlySelected ? selected : null, onlySelected ? me?.team ?? null : null) : []),
    [state, groups, onlySelected, selected, me?.team],
  );

  const jump = async (e: GameEvent) => {
    if (e.robot && state?.robots.some((r) => r.id === e.robot)) selectRobot(e.robot); // its robot, in every panel
    if (seek === "missing" || e.time_s === null) return;
    try {
      await api("POST", SEEK_PATH, seekBody(seekWith, e.time_s));
      setSeek("available");
      setNote({ text: `timeline at ${formatTime(e.time_s)}: ${e.message}`, error: false });
    } catch (err: any) {
      if (err.status === 404 && /not found/i.test(err.message)) {
        setSeek("missing");
        setNote({ text: SEEK_MISSING_TIP, error: false });
      } else {
        setNote({ text: `no jump to ${formatTime(e.time_s)}: ${err.message}`, error: true });
      }
    }
  };

  if (!state) return <div className="gv muted">waiting for the game…</div>;
  const toggle = (g: EventGroup) => setGroups((old) => (old.includes(g) ? old.filter((x) => x !== g) : [...old, g]));
  return (
    <div className="gv" data-testid="game-panel">
      {setupText(state.setup) && (
        <div className="gv-setup" data-testid="game-setup" title={`task ${state.setup!.origin!.task}, opened from the Batches panel; the referee runs the game (press play)`}>
          {setupText(state.setup)}
        </div>
      )}
      <Scoreboard state={state} />
      <div className="gv-body">
        <div className="gv-left">
          <RolesTable state={state} selected={selected} />
          <MateView state={state} robot={me} />
        </div>
        <div className="gv-feed" data-testid="game-feed">
          <div className="gv-feed-bar">
            <span className="gv-title">Events</span>
            <span className="muted" title={state.event_source === "game" ? "the game's events" : "the session log, sorted into kinds (the session runs no Game yet)"}>
              {state.events_total} {state.event_source === "game" ? "game events" : "log lines"}
            </span>
            <label title="only the selected robot's events (and its team's and the game's)">
              <input type="checkbox" checked={onlySelected} onChange={() => setOnlySelected((v) => !v)} /> {selected} only
            </label>
          </div>
          <div className="gv-chips">
            {EVENT_GROUPS.map((g) => (
              <button key={g.group} className={`gv-chip${groups.includes(g.group) ? " on" : ""}`} onClick={() => toggle(g.group)}
                      data-testid={`game-filter-${g.group}`}>
                {g.title}
              </button>
            ))}
          </div>
          {note && <div className={`gv-note${note.error ? " error" : ""}`} data-testid="game-note">{note.text}</div>}
          <div className="gv-events">
            {shown.length === 0 && <div className="muted">no events{groups.length < EVENT_GROUPS.length ? " of the kinds shown" : ""}</div>}
            {shown.map((e) => {
              const look = kindLook(e.kind);
              return (
                <div
                  key={`${e.seq}-${e.kind}`}
                  className={`gv-event${seek === "missing" ? "" : " seekable"}${e.team ? ` t-${e.team}` : ""}`}
                  data-testid="game-event"
                  data-kind={e.kind}
                  title={seek === "missing" ? `${SEEK_MISSING_TIP}${e.robot ? `; click selects ${e.robot}` : ""}`
                                             : `click: move the timeline to ${formatTime(e.time_s)}${e.robot ? ` and select ${e.robot}` : ""}`}
                  onClick={() => jump(e)}
                >
                  <span className="gv-time">{formatTime(e.time_s)}</span>
                  <span className="gv-kind" style={{ background: look.color }}>{look.label}</span>
                  <span className="gv-msg">{e.message.replace(/^GameController: /, "")}</span>
                </div>
              );
            })}
          </div>
        </div>
      </div>
    </div>
  );
}

function Scoreboard({ state }: { state: GameState }) {
  const b = state.scoreboard;
  const secondary = secondaryText(b);
  if (!b) {
    return (
      <div className="gv-board none" data-testid="game-board">
        <div className="muted">no scoreboard: {state.gc_mode === "none" ? "no GameController" : "no robot reports the game yet"}</div>
      </div>
    );
  }
  return (
    <div className="gv-board" data-testid="game-board">
      <TeamSide board={b} team="blue" />
      <div className="gv-centre">
        <div className={`gv-state s-${b.state}`} data-testid="game-state">{b.state}</div>
        <div className="gv-clock" data-testid="game-clock">{clockText(b)}</div>
        <div className="gv-half">
          {halfText(b)}
          {secondary && <span className="gv-secondary"> · {secondary}</span>}
        </div>
        <div className="gv-kickoff">
          {b.kick_off ? `kick-off ${b.kick_off}` : b.state === "ready" || b.state === "set" ? "dropped ball" : ""}
          {b.timeout ? ` · timeout ${b.timeout.team}` : ""}
          {b.source === "robots" ? " · as the robots see it" : ""}
        </div>
      </div>
      <TeamSide board={b} team="red" />
    </div>
  );
}

function TeamSide({ board, team }: { board: NonNullable<GameState["scoreboard"]>; team: Team }) {
  const t = teamOf(board, team);
  return (
    <div className={`gv-side ${team}`} data-testid={`game-team-${team}`}>
      <div className="gv-teamname">
        {team} {t.number !== null && <span className="gv-teamnum">{t.number}</span>}
      </div>
      <div className="gv-score" data-testid={`game-score-${team}`}>{t.score ?? "–"}</div>
      <div className="gv-pens">{t.penalised ? `${t.penalised} penalised` : "\u00a0"}</div>
    </div>
  );
}

function RoleBadge({ letter, title }: { letter: string; title?: string }) {
  return (
    <span className="gv-role" style={{ background: roleColor(letter) }} title={title}>
      {letter}
    </span>
  );
}

function RolesTable({ state, selected }: { state: GameState; selected: string }) {
  const teams: Team[] = ["blue", "red"];
  return (
    <div className="gv-roles" data-testid="game-roles">
      <div className="gv-title">
        Roles {!state.team_play && <span className="muted gv-noteam" data-testid="game-no-team-play">no team play: fixed roles by player number</span>}
      </div>
      <table>
        <thead>
          <tr>
            <th>robot</th>
            <th>role</th>
            <th title="its own time to reach the ball (wcm.team)">ETA</th>
            <th>status</th>
          </tr>
        </thead>
        {teams.map((team) => (
          <tbody key={team} className={`t-${team}`}>
            {state.robots
              .filter((r) => r.team === team)
              .map((r) => (
                <RoleRow key={r.id} r={r} selected={r.id === selected} />
              ))}
          </tbody>
        ))}
      </table>
    </div>
  );
}

function RoleRow({ r, selected }: { r: GameRobot; selected: boolean }) {
  const flags = robotFlags(r);
  return (
    <tr className={`${selected ? "sel" : ""}${r.penalty || r.crashed ? " out" : ""}`} onClick={() => selectRobot(r.id)}
        data-testid={`game-robot-${r.id}`} title="click: select (the team-mate view below, the other panels)">
      <td className="gv-rid">
        <span className={`gv-dot ${r.team}`} /> {r.id}
      </td>
      <td>
        <RoleBadge letter={r.role_letter} title={`${r.role_name}: ${ROLE_SOURCE_TEXT[r.role_source]}`} /> <span className="muted">{r.role_name}</span>
      </td>
      <td className="gv-num">{r.team_view ? etaText(r.eta) : "–"}</td>
      <td className="gv-flags">
        {flags.map((f) => (
          <span key={f} className={`gv-flag f-${f.split(" ")[0]}`}>{f}</span>
        ))}
      </td>
    </tr>
  );
}

function MateView({ state, robot }: { state: GameState; robot: GameRobot | null }) {
  if (!robot) return <div className="gv-mates muted">select a robot to see its view of its team-mates</div>;
  const rows = mateRows(state, robot.id);
  const tv = robot.team_view;
  return (
    <div className="gv-mates" data-testid="game-mates">
      <div className="gv-title">
        {robot.id}'s team-mates
        {tv && (
          <span className="muted gv-counts">
            {" "}· sent {tv.sent ?? "–"} · received {tv.received ?? "–"}
            {Object.values(tv.dropped).some((n) => n > 0) &&
              ` · dropped ${Object.entries(tv.dropped).filter(([, n]) => n > 0).map(([k, n]) => `${n} ${k}`).join(", ")}`}
            {tv.flips ? ` · ${tv.flips} flips` : ""}
            {tv.formula ? ` · ETA ${tv.formula}` : ""}
          </span>
        )}
      </div>
      {!rows ? (
        <div className="muted" data-testid="game-mates-none">no team play: {robot.id} has no wcm.team (it hears no team-mates)</div>
      ) : (
        <table>
          <thead>
            <tr>
              <th>#</th>
              <th title="the role the mate last announced">role</th>
              <th title="s since its last message">age</th>
              <th title="its pose estimate, field frame">pose (m, °)</th>
              <th title="its ball, field frame; age">ball</th>
              <th>ETA</th>
              <th />
            </tr>
          </thead>
          <tbody>
            {rows.map((m) => {
              const f = m.self ? "fresh" : freshness(m.age);
              const [x, y, a] = m.pose ?? [];
              return (
                <tr key={m.number} className={m.self ? "self" : ""} data-testid={`game-mate-${m.number}`}>
                  <td>{m.number}</td>
                  <td>{m.role !== null ? <RoleBadge letter={roleLetter(m.role)} /> : "–"}</td>
                  <td className={`gv-age ${f}`}>{m.self ? "self" : ageText(m.age)}</td>
                  <td className="gv-num">
                    {m.pose && x !== null && y !== null && a !== null ? `${x!.toFixed(2)}, ${y!.toFixed(2)}, ${Math.round((a! * 180) / Math.PI)}°` : "–"}
                  </td>
                  <td className="gv-num">
                    {m.ball && m.ball[0] !== null && m.ball_age !== null ? `${m.ball[0]!.toFixed(2)}, ${m.ball[1]!.toFixed(2)} (${ageText(m.ball_age)})` : "none"}
                  </td>
                  <td className="gv-num">{etaText(m.eta)}</td>
                  <td className="gv-flags">
                    {m.fallen && <span className="gv-flag f-fallen">fallen</span>}
                    {m.penalised && <span className="gv-flag f-penalised">penalised</span>}
                  </td>
                </tr>
              );
            })}
          </tbody>
        </table>
      )}
    </div>
  );
}
