// The colortable tool (server/colortable_tool.py, /api/colortables): freeze the selected robot's frames, pick a
// class, click a pixel to add the region grown from it (YUV threshold) or drag a rectangle; the server retrains
// the table (Gaussian mixture / Bayes) and the label preview of the frame and of a strip of other kept frames
// follows. Undo/redo, per-class counts, save under a name, load, apply to a robot or all, an A/B switch, and the
// quick score (the vision bench's ball and post precision/recall on seeded scenes).
import { useCallback, useEffect, useState } from "react";
import { api } from "../../api";
import { useStore } from "../../store";
import { stream, type Json } from "../../stream";
import FrameView, { DEFAULT_LAYERS, type Layers } from "../cameras/FrameView";
import { pixelText, LayerControls } from "../cameras/Cameras";
import { LABELS, fromMessage, fromStream, type PixelInfo, type VisionFrame } from "../cameras/visionFrame";
import "./colortable.css";

const STRIP = 6;
const CLASS_COLORS: Record<string, string> = Object.fromEntries(
  LABELS.map(([, name, [r, g, b]]) => [name, `rgb(${r},${g},${b})`]).concat([["clear", "#000"]]),
);

type Editor = { version: number; base: string | null; strokes: number; undo: number; redo: number; samples: Record<string, number>;
  entries: Record<string, number>; empty_entries: number; classes: string[]; last: string | null; saved_as: string | null };
type Score = { ball_recall: number | null; ball_precision: number | null; post_recall: number | null; post_precision: number | null;
  frames: number; scenes: number; table: string; counts: Record<string, number> };

const pct = (v: number | null | undefined) => (v === null || v === undefined ? "–" : `${(100 * v).toFixed(0)}%`);

export default function Colortable() {
  const robot = useStore((s) => s.selected);
  const generation = useStore((s) => s.status?.generation ?? 0);
  const [live, setLive] = useState<VisionFrame | null>(null);
  const [frames, setFrames] = useState<number[]>([]); // frozen frames (seq)
  const [current, setCurrent] = useState<VisionFrame | null>(null);
  const [editor, setEditor] = useState<Editor | null>(null);
  const [names, setNames] = useState<string[]>([]);
  const [robotTables, setRobotTables] = useState<Record<string, string | null>>({});
  const [label, setLabel] = useState("orange");
  const [threshold, setThreshold] = useState(12);
  const [layers, setLayers] = useState<Layers>({ ...DEFAULT_LAYERS, overlays: false });
  const [pixel, setPixel] = useState<PixelInfo | null>(null);
  const [msg, setMsg] = useState("");
  const [saveName, setSaveName] = useState("my_table");
  const [loadName, setLoadName] = useState("");
  const [target, setTarget] = useState("selected");
  const [ab, setAb] = useState<{ a: string; b: string; on: "a" | "b" | null }>({ a: "", b: "", on: null });
  const [scores, setScores] = useState<Score[]>([]);
  const [busy, setBusy] = useState("");

  const refresh = useCallback(() => {
    api<Json>("GET", "/api/colortables").then((t) => {
      setNames(t.names);
      setRobotTables(t.robots);
      setEditor(t.editor);
    }, (e) => setMsg(e.message));
  }, []);
  useEffect(refresh, [refresh, generation]);
  // a slow live view; subscribing also makes the server keep the robot's frames
  useEffect(() => {
    setLive(null);
    setCurrent(null);
    setFrames([]);
    api("GET", `/api/robots/${robot}/vision`).catch((e) => setMsg(e.message)); // e.g. "blue1 runs no vision ..."
    return stream.subscribe(`vision/${robot}/any`, (h, payload) => payload && setLive(fromStream(h, payload)), 2);
  }, [robot, generation]);

  const say = (e: any) => setMsg(String(e?.message ?? e));
  const edit = async (path: string, body?: unknown) => {
    setBusy(path);
    try {
      setEditor(await api<Editor>("POST", `/api/colortables/editor/${path}`, body));
      setMsg("");
    } catch (e) {
      say(e);
    } finally {
      setBusy("");
    }
  };
  const load = async (seq: number) => {
    const res = await fetch(`/api/robots/${robot}/vision/frames/${seq}`);
    if (!res.ok) throw new Error((await res.json()).detail);
    setCurrent(fromMessage(await res.arrayBuffer()));
  };
  const freeze = async () => {
    try {
      const kept: Json[] = await api("POST", `/api/robots/${robot}/vision/freeze`);
      const seqs = kept.map((f) => f.seq);
      setFrames(seqs);
      await load(seqs[seqs.length - 1]);
      setMsg(`${seqs.length} frames frozen; click or drag on the image`);
    } catch (e) {
      say(e);
    }
  };
  const frame = current ?? live;
  const seq: number | undefined = current?.header.seq;
  const strip = frames.filter((s) => s !== seq).slice(-STRIP);
  const v = editor?.version ?? 0;
  const preview = (s: number) => `/api/colortables/editor/preview/${robot}/${s}.png?v=${v}`;
  const apply = async (name: string) => {
    try {
      const r: Json = await api("POST", `/api/colortables/${name}/apply`, { robots: target === "all" ? "all" : [robot] });
      setMsg(Object.entries(r.robots).map(([k, m]) => `${k}: ${m}`).join(" · ") + ` (${name})`);
      refresh();
      return true;
    } catch (e) {
      say(e);
      return false;
    }
  };
  const switchAb = async () => {
    const next = ab.on === "a" ? "b" : "a";
    const name = next === "a" ? ab.a : ab.b;
    if (!name) return setMsg("choose tables A and B first");
    if (await apply(name)) setAb({ ...ab, on: next });
  };
  const score = async () => {
    setBusy("score");
    setMsg("scoring (the first time renders the scenes, ~10-20 s)…");
    try {
      const s: Score = await api("POST", "/api/colortables/score", { table: "editor" });
      setScores((old) => [s, ...old].slice(0, 5));
      setMsg("");
    } catch (e) {
      say(e);
    } finally {
      setBusy("");
    }
  };
  const classes = editor?.classes ?? [];
  return (
    <div className="ctool">
      <div className="bar">
        <button onClick={freeze} data-testid="ct-freeze" title="keep the robot's last frames and edit on them">
          freeze {robot}
        </button>
        <span className="classes">
          {classes.map((c) => (
            <button key={c} className={c === label ? "cls on" : "cls"} onClick={() => setLabel(c)} data-testid={`ct-class-${c}`}
              style={{ borderColor: CLASS_COLORS[c] }}>
              <i style={{ background: CLASS_COLORS[c] }} /> {c}
            </button>
          ))}
        </span>
        <label title="Y, U and V may each differ by this much from the clicked pixel">
          threshold <input type="range" min={0} max={40} value={threshold} data-testid="ct-threshold"
            onChange={(e) => setThreshold(Number(e.target.value))} /> {threshold}
        </label>
      </div>
      <div className="bar">
        <button onClick={() => edit("new")} data-testid="ct-new">new (empty)</button>
        <button onClick={() => edit("undo")} disabled={!editor?.undo} data-testid="ct-undo">undo</button>
        <button onClick={() => edit("redo")} disabled={!editor?.redo} data-testid="ct-redo">redo</button>
        <select value={loadName} onChange={(e) => setLoadName(e.target.value)} data-testid="ct-load-name">
          <option value="">table…</option>
          {names.map((n) => (
            <option key={n}>{n}</option>
          ))}
        </select>
        <button onClick={() => loadName && edit("load", { name: loadName })} data-testid="ct-load">load</button>
        <input value={saveName} onChange={(e) => setSaveName(e.target.value)} size={12} data-testid="ct-save-name" />
        <button onClick={() => edit("save", { name: saveName }).then(refresh)} data-testid="ct-save">save</button>
        <select value={target} onChange={(e) => setTarget(e.target.value)} data-testid="ct-target">
          <option value="selected">to {robot}</option>
          <option value="all">to all robots</option>
        </select>
        <button onClick={() => apply(editor?.saved_as ?? saveName)} data-testid="ct-apply" title="apply the saved table live">apply</button>
        <span className="ab">
          A <select value={ab.a} onChange={(e) => setAb({ ...ab, a: e.target.value })} data-testid="ct-a">
            <option value="" />
            {names.map((n) => <option key={n}>{n}</option>)}
          </select>
          B <select value={ab.b} onChange={(e) => setAb({ ...ab, b: e.target.value })} data-testid="ct-b">
            <option value="" />
            {names.map((n) => <option key={n}>{n}</option>)}
          </select>
          <button onClick={switchAb} data-testid="ct-ab">A/B{ab.on ? `: ${ab.on.toUpperCase()}` : ""}</button>
        </span>
        <button onClick={score} disabled={busy === "score"} data-testid="ct-score">quick score</button>
      </div>
      <div className="work">
        <div className="pane">
          <div className="bar small"><LayerControls layers={layers} set={setLayers} /></div>
          {frame ? (
            <FrameView frame={frame} layers={layers} onHover={setPixel} testid="ct-frame"
              onPick={(x, y) => (seq === undefined ? setMsg("freeze first: edits work on kept frames")
                : edit("region", { robot, seq, x, y, threshold, label }))}
              onRect={(box) => (seq === undefined ? setMsg("freeze first: edits work on kept frames")
                : edit("rect", { robot, seq, box, label }))} />
          ) : <div className="empty">waiting for {robot}'s vision…</div>}
          <div className="mono small" data-testid="ct-pixel">{pixelText(pixel)}</div>
        </div>
        <div className="pane">
          <div className="small muted">label preview (edited table{editor?.base ? ` on ${editor.base}` : ""}, version {v})</div>
          {seq !== undefined ? <img src={preview(seq)} data-testid="ct-preview" data-version={v} alt="label preview" /> : <div className="empty" />}
          <div className="strip" data-testid="ct-strip">
            {strip.map((s) => (
              <img key={s} src={preview(s)} title={`frame ${s}`} onClick={() => load(s).catch(say)} alt={`frame ${s}`} />
            ))}
          </div>
        </div>
        <div className="stats">
          <table data-testid="ct-counts">
            <thead>
              <tr><th>class</th><th>samples</th><th>entries</th></tr>
            </thead>
            <tbody>
              {classes.filter((c) => c !== "clear").map((c) => (
                <tr key={c} data-class={c}><td><i style={{ background: CLASS_COLORS[c] }} /> {c}</td>
                  <td>{editor?.samples[c] ?? 0}</td><td data-testid={`ct-entries-${c}`}>{editor?.entries[c] ?? 0}</td></tr>
              ))}
              <tr><td>clear</td><td>{editor?.samples.clear ?? 0}</td><td>{editor?.empty_entries ?? 0} empty</td></tr>
            </tbody>
          </table>
          <div className="scores" data-testid="ct-scores">
            {scores.length ? (
              <table>
                <thead>
                  <tr><th>score</th><th>ball P</th><th>ball R</th><th>post P</th><th>post R</th></tr>
                </thead>
                <tbody>
                  {scores.map((s, i) => (
                    <tr key={i} className={i ? "old" : ""}><td>{i ? `−${i}` : "now"}</td><td>{pct(s.ball_precision)}</td>
                      <td>{pct(s.ball_recall)}</td><td>{pct(s.post_precision)}</td><td>{pct(s.post_recall)}</td></tr>
                  ))}
                </tbody>
              </table>
            ) : <span className="muted small">quick score: ball and post precision/recall on seeded scenes</span>}
            <div className="small muted">robots: {Object.entries(robotTables).filter(([, t]) => t).map(([r, t]) => `${r} ${t}`).join(", ")}</div>
            <div className="small muted">{editor?.last ? `last: ${editor.last}` : ""}</div>
          </div>
        </div>
      </div>
      <div className="msg" data-testid="ct-message">{busy && busy !== "score" ? "…" : msg}</div>
    </div>
  );
}
