// Driving the selected robot: an on-screen joystick (forward/sideways) with a turn slider, the
// keyboard (W/S forward/back, A/D left/right, Q/E turn, X stop), scripted patterns, a push
// with a chosen impulse and direction, and reset to standing.
import { useEffect, useRef, useState, type RefObject } from "react";
import { useDialog } from "../../dialog";
import { claim, inField, usePanelKeys } from "../../keys";
import { walkApi, type ParamsView } from "./walkApi";

type Props = {
  root: RefObject<HTMLDivElement | null>; // the walk tuner's root: keys only while focus is inside it
  robot: string;
  view: ParamsView | null;
  act: (what: string, fn: () => Promise<unknown>) => Promise<boolean>;
};

const KEYS: Record<string, [number, number, number]> = {
  w: [1, 0, 0], s: [-1, 0, 0], a: [0, 1, 0], d: [0, -1, 0], q: [0, 0, 1], e: [0, 0, -1],
};
const PATTERNS = ["forward", "backward", "sideways", "turn", "random"];
// What the default walk survives, from `touchline bench walk` (walking at the forward limit): pushes
// of 0.50 N·s from behind or in front, 0.75 N·s from the side, only 0.25 N·s at 45°; more when slower.
export const DEFAULT_PUSH_N_S = 0.5;
export const PUSH_HINT =
  "the default walk survives about 0.5 N·s from behind at full speed, 0.75 N·s from the side, 0.25 N·s at 45° (bench walk); more when walking slower";

export default function Drive({ root, robot, view, act }: Props) {
  const [scale, setScale] = useState(0.7);
  const [keys, setKeys] = useState(true);
  const [stick, setStick] = useState<[number, number]>([0, 0]); // fractions: forward, left
  const [turn, setTurn] = useState(0);
  const [cmd, setCmd] = useState<number[]>([0, 0, 0]);
  const [pattern, setPattern] = useState("forward");
  const [seconds, setSeconds] = useState(10);
  const [impulse, setImpulse] = useState(DEFAULT_PUSH_N_S);
  const [dialog, ask] = useDialog();
  const held = useRef(new Set<string>());
  const last = useRef("");
  const pad = useRef<HTMLDivElement>(null);
  const v = view?.values ?? {};
  const lim = {
    fwd: Number(v["limits.velLimitXFwd"] ?? 0.2),
    back: -Number(v["limits.velLimitXBack"] ?? 0.15),
    side: Number(v["limits.velLimitY"] ?? 0.1),
    turn: Number(v["limits.velLimitA"] ?? 1),
  };
  // fractions of the limits -> m/s, m/s, rad/s
  const send = (fx: number, fy: number, fa: number) => {
    const vx = (fx >= 0 ? lim.fwd : lim.back) * fx * scale;
    const vy = lim.side * fy * scale;
    const va = lim.turn * fa * scale;
    const key = [vx, vy, va].map((x) => x.toFixed(3)).join(",");
    if (key === last.current) return;
    last.current = key;
    walkApi.drive(robot, vx, vy, va).then((r) => setCmd(r.command)).catch(() => {});
  };
  const fromKeys = () => {
    const f = [0, 0, 0];
    for (const k of held.current) KEYS[k].forEach((x, i) => (f[i] += x));
    return f;
  };
  // W A S D Q E X while focus is in the walk tuner (web/src/keys.ts); a release counts anywhere
  const release = (e: KeyboardEvent) => {
    if (held.current.delete(e.key.toLowerCase())) {
      const [fx, fy, fa] = fromKeys();
      send(fx, fy, fa);
    }
  };
  usePanelKeys(root, (e) => {
    if (!keys || inField(e.target) || e.ctrlKey || e.metaKey || e.altKey) return;
    const k = e.key.toLowerCase();
    if (k in KEYS) {
      claim(e);
      if (!held.current.has(k)) {
        held.current.add(k);
        const [fx, fy, fa] = fromKeys();
        send(fx, fy, fa);
      }
    } else if (k === "x") {
      claim(e);
      held.current.clear();
      last.current = "";
      act("stop", () => walkApi.stop(robot));
    }
  });
  const releaseRef = useRef(release);
  releaseRef.current = release;
  useEffect(() => {
    const up = (e: KeyboardEvent) => releaseRef.current(e);
    window.addEventListener("keyup", up);
    return () => window.removeEventListener("keyup", up);
  }, []);

  // a pattern whose path walks into another robot: ask first (move to free space, run anyway, cancel)
  const runPattern = async () => {
    const what = `pattern ${pattern}`;
    let r: unknown;
    try {
      r = await walkApi.pattern(robot, pattern, seconds, scale);
    } catch (e: any) {
      const w = e.status === 409 ? e.detail : null;
      if (!w?.robot) return act(what, () => Promise.reject(e));
      const options = w.free_pose ? [`Move ${robot} to x ${w.free_pose[0]}, y ${w.free_pose[1]} m and run`, "Run anyway"] : ["Run anyway"];
      const k = await ask.choose(`${w.message[0].toUpperCase()}${w.message.slice(1)}.`, options);
      if (k === null) return act(what, () => Promise.resolve({ message: `not run: ${w.message}` }));
      const opts = w.free_pose && k === 0 ? { start_at: w.free_pose } : { force: true };
      return act(what, () => walkApi.pattern(robot, pattern, seconds, scale, opts));
    }
    return act(what, () => Promise.resolve(r));
  };

  const stickAt = (e: React.PointerEvent) => {
    const r = pad.current!.getBoundingClientRect();
    let x = ((e.clientX - r.left) / r.width) * 2 - 1; // right +
    let y = ((e.clientY - r.top) / r.height) * 2 - 1; // down +
    const n = Math.hypot(x, y);
    if (n > 1) {
      x /= n;
      y /= n;
    }
    const s: [number, number] = [-y, -x]; // forward, left
    setStick(s);
    send(s[0], s[1], turn);
  };
  return (
    <div className="walk-drive" data-testid="walk-drive">
      {dialog}
      <div className="drive-main">
        <div
          ref={pad}
          className="joystick"
          data-testid="joystick"
          title="drag: forward/back and sideways; release: stop in place"
          onPointerDown={(e) => {
            (e.target as HTMLElement).setPointerCapture(e.pointerId);
            stickAt(e);
          }}
          onPointerMove={(e) => e.buttons && stickAt(e)}
          onPointerUp={() => {
            setStick([0, 0]);
            send(0, 0, turn);
          }}
        >
          <div className="knob" style={{ left: `${50 - stick[1] * 50}%`, top: `${50 - stick[0] * 50}%` }} />
        </div>
        <div className="drive-side">
          <label title="turn: release to go straight">
            turn
            <input type="range" min={-1} max={1} step={0.05} value={turn} data-testid="turn"
              onChange={(e) => {
                setTurn(Number(e.target.value));
                send(stick[0], stick[1], Number(e.target.value));
              }}
              onPointerUp={() => {
                setTurn(0);
                send(stick[0], stick[1], 0);
              }} />
          </label>
          <label title="fraction of the velocity limits for the joystick and keys">
            speed {Math.round(scale * 100)}%
            <input type="range" min={0.1} max={1} step={0.05} value={scale} onChange={(e) => setScale(Number(e.target.value))} />
          </label>
          <label title="W/S forward/back, A/D left/right, Q/E turn, X stop">
            <input type="checkbox" checked={keys} onChange={(e) => setKeys(e.target.checked)} /> keys W A S D Q E, X stop
          </label>
          <div className="readout" data-testid="drive-command">
            cmd {cmd[0].toFixed(2)} m/s, {cmd[1].toFixed(2)} m/s, {((cmd[2] * 180) / Math.PI).toFixed(0)}°/s
          </div>
          <div className="walk-row">
            <button data-testid="drive-walk" onClick={() => act("walk", () => walkApi.drive(robot, 0, 0, 0))}
              title="start stepping in place">
              Walk
            </button>
            <button data-testid="drive-stop" className="stop" onClick={() => {
              last.current = "";
              act("stop", () => walkApi.stop(robot));
            }} title="zero velocity, end the pattern, stand (X)">
              ■ Stop
            </button>
          </div>
        </div>
      </div>
      <div className="walk-row">
        <select data-testid="pattern-select" value={pattern} onChange={(e) => setPattern(e.target.value)}>
          {PATTERNS.map((p) => (
            <option key={p} value={p}>
              {p === "random" ? "random (walk benchmark)" : p}
            </option>
          ))}
        </select>
        <input type="number" min={1} max={600} value={seconds} onChange={(e) => setSeconds(Number(e.target.value))}
          title="duration (s)" style={{ width: 52 }} />
        <span className="muted">s</span>
        <button data-testid="pattern-run" onClick={runPattern}
          title="run on the simulation thread at the speed fraction above (warns first if the path walks into another robot)">
          ▶ Run
        </button>
      </div>
      <div className="walk-row">
        <span>push</span>
        <input type="number" min={0} max={20} step={0.5} value={impulse} onChange={(e) => setImpulse(Number(e.target.value))}
          style={{ width: 52 }} title={`impulse (N·s): ${PUSH_HINT}`} data-testid="push-impulse" />
        <span className="muted" title={PUSH_HINT}>N·s</span>
        {[
          ["↑", 0, "towards its front"],
          ["←", 90, "towards its left"],
          ["→", -90, "towards its right"],
          ["↓", 180, "towards its back"],
        ].map(([label, dir, what]) => (
          <button key={String(dir)} data-testid={`push-${dir}`} title={`push the torso ${what}`}
            onClick={() => act(`push ${impulse} N·s ${what}`, () => walkApi.push(robot, impulse, Number(dir)))}>
            {label}
          </button>
        ))}
        <span className="sep" />
        <button data-testid="reset-standing" onClick={() => act("reset", () => walkApi.reset(robot, false))}
          title="stand it up here (tuned parameters kept)">
          Reset standing
        </button>
        <button onClick={() => act("reset to start", () => walkApi.reset(robot, true))} title="stand it up at its scene start">
          at start
        </button>
      </div>
      <div className="muted push-hint" title={PUSH_HINT} data-testid="push-hint">
        default walk survives ≈0.5 N·s from behind at full speed (bench walk)
      </div>
    </div>
  );
}
