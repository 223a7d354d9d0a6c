// The game viewer's pure logic: the state's types (GET /api/game, channel "game"; server/game_view.py),
// how each event kind looks in the feed, the feed's filter and order, role badges, the freshness of a
// team-mate's data, the team-mate rows of the selected robot. No DOM here (game.test.ts).
import { formatClock } from "../gamecontroller/gc";

export type Team = "blue" | "red";

export type ScoreTeam = { team: Team; number: number | null; score: number | null; penalised: number | null };
export type Scoreboard = {
  source: "gamecontroller" | "robots";
  state: string;
  half: number;
  secs_remaining: number | null;
  clock_s: number | null;
  half_s: number | null;
  secondary_label: string | null;
  secondary_s: number | null;
  kick_off: Team | null;
  timeout: { team: Team; secs_left: number } | null;
  drop_in_team: Team | null;
  teams: ScoreTeam[];
};
export type Mate = {
  number: number;
  age: number | null;
  role: number | null;
  pose: (number | null)[] | null;
  ball: (number | null)[] | null;
  ball_age: number | null;
  eta: number | null;
  fallen: boolean | null;
  penalised: boolean | null;
};
export type TeamView = {
  mates: Mate[];
  confused: boolean | null;
  confused_since: number | null;
  flips: number | null;
  role_changes: number | null;
  sent: number | null;
  received: number | null;
  dropped: Record<string, number>;
  formula: number | null;
};
export type GameRobot = {
  id: string;
  team: Team;
  number: number;
  role: number;
  role_letter: string;
  role_name: string;
  role_source: "team" | "gcm" | "number";
  penalty: number;
  penalty_name: string;
  penalty_left_s: number | null;
  crashed: boolean;
  fallen: boolean;
  eta: number | null;
  team_view: TeamView | null;
};
export type GameEvent = {
  seq: number;
  time_s: number | null;
  kind: string;
  message: string;
  team: Team | null;
  robot: string | null;
  level: string;
};
export type GameState = {
  time_s: number | null;
  tick: number;
  generation: number;
  gc_mode: "builtin" | "external" | "none";
  scoreboard: Scoreboard | null;
  team_play: boolean;
  robots: GameRobot[];
  events: GameEvent[];
  events_total: number;
  event_source: "game" | "session";
  setup?: GameSetup | null;
};

/** How the session made its game (server/session.py `game_setup`): a batch task's, or a scene loaded by name. */
export type GameSetup = {
  scene: string;
  seed: number;
  opponent: string;
  halves: number;
  half_s: number;
  ready_s: number;
  perception: string;
  message_budget: number | null;
  referee_flow: string;
  origin: { batch: string; task: string; kind: string; name: string | null } | null;
};

/** The line above the scoreboard for a game opened from a batch: "batch X · seed 14 · 1×2:00 · vs static"; null otherwise. */
export function setupText(s: GameSetup | null | undefined): string | null {
  if (!s || !s.origin) return null;
  const half = `${Math.floor(s.half_s / 60)}:${String(Math.round(s.half_s % 60)).padStart(2, "0")}`;
  return `batch ${s.origin.batch} · seed ${s.seed} · ${s.halves}×${half} · vs ${s.opponent} · ${s.perception}`;
}

// ---------------------------------------------------------------------------------------- roles

export const ROLE_LETTERS = ["G", "A", "D", "S", "D2"];
export const ROLE_NAMES = ["goalie", "attacker", "defender", "supporter", "defender two"];
/** One colour per role, the same in the panel, the 2D field view and the 3D view. */
export const ROLE_COLORS: Record<string, string> = { G: "#f0c040", A: "#ff6b4a", D: "#4ad07a", S: "#b48cff", D2: "#2fc7c7" };

export function roleLetter(role: number | null): string {
  return role !== null && role >= 0 && role < ROLE_LETTERS.length ? ROLE_LETTERS[role] : "?";
}

export function roleColor(letter: string | undefined | null): string {
  return (letter && ROLE_COLORS[letter]) || "#8a919c";
}

export const ROLE_SOURCE_TEXT = {
  team: "from team play (gcm.team.role)",
  gcm: "set in gcm.team.role (no team play running)",
  number: "fixed by the player number (no team play)",
};

// ---------------------------------------------------------------------------------------- events

export type KindLook = { label: string; color: string; group: EventGroup };
export type EventGroup = "goals" | "penalties" | "roles" | "flips" | "falls" | "game" | "play" | "log";

export const EVENT_GROUPS: { group: EventGroup; title: string }[] = [
  { group: "goals", title: "goals" },
  { group: "penalties", title: "penalties" },
  { group: "roles", title: "roles" },
  { group: "flips", title: "flips, confused" },
  { group: "falls", title: "falls, crashes" },
  { group: "game", title: "game state" },
  { group: "play", title: "touches, shots" },
  { group: "log", title: "log lines" },
];

const KINDS: Record<string, KindLook> = {
  goal: { label: "GOAL", color: "#5fd35f", group: "goals" },
  goal_undone: { label: "NO GOAL", color: "#8a919c", group: "goals" },
  penalty: { label: "PEN", color: "#f0c040", group: "penalties" },
  unpenalised: { label: "BACK", color: "#9ad06a", group: "penalties" },
  role: { label: "ROLE", color: "#b48cff", group: "roles" },
  flip: { label: "FLIP", color: "#2fc7c7", group: "flips" },
  confused: { label: "LOST", color: "#5fb8d8", group: "flips" },
  fall: { label: "FALL", color: "#ff9a3c", group: "falls" },
  crash: { label: "CRASH", color: "#ff4a4a", group: "falls" },
  state: { label: "STATE", color: "#3ba7f0", group: "game" },
  kickoff: { label: "KICK-OFF", color: "#3ba7f0", group: "game" },
  ball_out: { label: "OUT", color: "#d0a070", group: "game" },
  kick_in: { label: "KICK-IN", color: "#d0a070", group: "game" },
  timeout: { label: "TIMEOUT", color: "#3ba7f0", group: "game" },
  gamecontroller: { label: "GC", color: "#6f8fb0", group: "game" },
  touch: { label: "TOUCH", color: "#6c7380", group: "play" },
  shot: { label: "SHOT", color: "#ff8c1a", group: "play" },
  log: { label: "LOG", color: "#555b66", group: "log" },
  warning: { label: "WARN", color: "#c0a040", group: "log" },
  error: { label: "ERROR", color: "#c04a4a", group: "log" },
};

export function kindLook(kind: string): KindLook {
  return KINDS[kind] ?? { label: kind.toUpperCase().slice(0, 8), color: "#6c7380", group: "game" };
}

/** The groups shown by default: everything a spectator names; not every touch, not the server log. */
export const DEFAULT_GROUPS: EventGroup[] = ["goals", "penalties", "roles", "flips", "falls", "game"];

/** The feed as shown: newest first, only the groups asked for, optionally only one robot's (and its
 * team's) events. */
export function feed(events: GameEvent[], groups: EventGroup[], robot: string | null = null, team: Team | null = null): GameEvent[] {
  const on = new Set(groups);
  return events
    .filter((e) => on.has(kindLook(e.kind).group))
    .filter((e) => robot === null || e.robot === robot || (e.robot === null && (e.team === null || e.team === team)))
    .sort((a, b) => (b.time_s ?? 0) - (a.time_s ?? 0) || b.seq - a.seq);
}

/** Simulated time as the feed shows it: "m:ss.s" (e.g. 83.42 -> "1:23.4"). */
export function formatTime(t: number | null): string {
  if (t === null || !Number.isFinite(t)) return "–";
  const tenths = Math.round(t * 10);
  const m = Math.floor(tenths / 600);
  const s = (tenths % 600) / 10;
  return `${m}:${s.toFixed(1).padStart(4, "0")}`;
}

// ---------------------------------------------------------------------------------------- scoreboard

export function teamOf(board: Scoreboard | null, team: Team): ScoreTeam {
  return board?.teams.find((t) => t.team === team) ?? { team, number: null, score: null, penalised: null };
}

export function clockText(board: Scoreboard | null): string {
  return board?.secs_remaining === null || board?.secs_remaining === undefined ? "–:––" : formatClock(board.secs_remaining);
}

export function secondaryText(board: Scoreboard | null): string | null {
  if (!board || board.secondary_label === null || board.secondary_s === null) return null;
  return `${board.secondary_label} ${formatClock(board.secondary_s)}`;
}

export function halfText(board: Scoreboard | null): string {
  if (!board) return "";
  return board.half === 2 ? "2nd half" : "1st half";
}

// ---------------------------------------------------------------------------------------- team-mates

export type Freshness = "fresh" | "late" | "stale" | "never";

/** How fresh a team-mate's data is: messages come at 5-10 Hz, so up to 0.5 s is on time, up to 3 s late
 * (a few drops), beyond that stale (UPenn stops counting a mate after ~3 s). */
export function freshness(age: number | null): Freshness {
  if (age === null) return "never";
  if (age <= 0.5) return "fresh";
  if (age <= 3.0) return "late";
  return "stale";
}

export function ageText(age: number | null): string {
  if (age === null) return "never";
  return age < 10 ? `${age.toFixed(1)} s` : `${Math.round(age)} s`;
}

export function etaText(eta: number | null): string {
  return eta === null ? "∞" : `${eta.toFixed(1)} s`;
}

export type MateRow = Mate & { id: string | null; self: boolean; truth: GameRobot | null };

/** The selected robot's view of its team: one row per team-mate number that exists in the game (its own
 * entry marked), with the robot id and the truth to compare against (penalised, fallen, role). */
export function mateRows(state: GameState, robotId: string): MateRow[] | null {
  const me = state.robots.find((r) => r.id === robotId);
  if (!me || !me.team_view) return null;
  const mates = state.robots.filter((r) => r.team === me.team);
  return me.team_view.mates
    .filter((m) => mates.some((r) => r.number === m.number))
    .map((m) => {
      const truth = mates.find((r) => r.number === m.number) ?? null;
      const self = m.number === me.number;
      // a mate never heard from has nothing to show (its slots hold whatever they were initialised with)
      const heard = self || m.age !== null;
      const blank = heard ? {} : { role: null, pose: null, ball: null, ball_age: null, eta: null, fallen: null, penalised: null };
      return { ...m, ...blank, id: truth?.id ?? null, self, truth };
    });
}

/** Short status words of a robot for the roles table, most important first. */
export function robotFlags(r: GameRobot, confused: boolean | null = r.team_view?.confused ?? null): string[] {
  const out: string[] = [];
  if (r.crashed) out.push("crashed");
  if (r.penalty) out.push(`penalised${r.penalty_left_s !== null ? ` ${Math.ceil(r.penalty_left_s)} s` : ""}`);
  if (r.fallen) out.push("fallen");
  if (confused) out.push("confused");
  return out;
}

/** Whether a click on an event can move the timeline: unknown until the server's OpenAPI was read. */
export type SeekState = "unknown" | "available" | "missing";

export const SEEK_PATH = "/api/timeline/seek";
export const TICK_S = 0.01;

/** How to ask the timeline for a time, from the server's OpenAPI: null when there is no seek; else the
 * request body's field names (time_s or tick: whichever the seek takes; time_s when it cannot tell). */
export function seekFields(spec: any): string[] | null {
  const op = spec?.paths?.[SEEK_PATH]?.post;
  if (!op) return null;
  let schema = op.requestBody?.content?.["application/json"]?.schema;
  const ref: string | undefined = schema?.$ref;
  if (ref?.startsWith("#/components/schemas/")) schema = spec.components?.schemas?.[ref.split("/").pop()!];
  const props = Object.keys(schema?.properties ?? {});
  const known = props.filter((p) => ["time_s", "tick"].includes(p));
  return known.length ? known : ["time_s"];
}

/** The seek request for an event's time: {time_s} or {tick} (10 ms ticks), as the server takes it. */
export function seekBody(fields: string[], time_s: number): Record<string, number> {
  if (fields.includes("time_s")) return { time_s };
  return { tick: Math.round(time_s / TICK_S) };
}

export const SEEK_MISSING_TIP = "the timeline (POST /api/timeline/seek) is not on this server: events cannot jump to their time";
