// The Keyframes panel: library, timeline with playhead, joint editor, mirror, capture, a ghost in
// the 3D view, and tests in physics. Files: keyframes/*.toml (format: runtime/motion/keyframes.py),
// through /api/keyframes (server/routers/keyframes.py). Shortcuts: space play/pause, ←/→ frames,
// Ctrl+Z undo, Ctrl+Shift+Z / Ctrl+Y redo, Ctrl+S save, Delete removes the selected frame.
// This container holds the state the parts share (the motion and its undo history, the selected
// frame, the time, problems and messages), playback, the ghost, saving and the shortcuts; the parts
// are Library, Toolbar, Timeline, JointEditor and Trial.
import { useCallback, useEffect, useMemo, useReducer, useRef, useState } from "react";
import { useStore } from "../../store";
import { ApiError, kfApi, knownVersion, rememberVersion, type Problem } from "./api";
import { useDialog } from "../../dialog";
import { Ghost, type GhostBase } from "./ghost";
import { editReducer, persistable, type Edit } from "./history";
import { frameAt, frameStarts, poseAt, targets, totalTime, type JointTable, type Motion, type Pose } from "./model";
import JointEditor, { type Clip, type FieldErrors } from "./JointEditor";
import Library, { type Opened } from "./Library";
import Timeline from "./Timeline";
import Toolbar, { type PreviewFrom } from "./Toolbar";
import Trial, { useTrial } from "./Trial";
import { claim, inField, usePanelKeys } from "../../keys";
import "./keyframes.css";

const DRAFT_KEY = "touchline.keyframes.draft";
const HISTORY_KEY = "touchline.keyframes.history"; // the draft's undo/redo steps (bounded: persistable)

export default function Keyframes() {
  const status = useStore((s) => s.status);
  const selectedRobot = useStore((s) => s.selected);
  const robots: string[] = status?.robots ?? [];
  const [table, setTable] = useState<JointTable | null>(null);
  const [stand, setStand] = useState<Pose | null>(null);
  const [libraryVersion, setLibraryVersion] = useState(0);
  const [hist, dispatch] = useReducer(editReducer, null);
  const [saved, setSaved] = useState<string>(""); // JSON of the motion as on disk ("" = never saved)
  const [isNew, setIsNew] = useState(false);
  const [sel, setSel] = useState(0);
  const [t, setT] = useState(0);
  const [playing, setPlaying] = useState(false);
  const [loop, setLoop] = useState(false);
  const [problems, setProblems] = useState<Problem[]>([]);
  const [message, setMessage] = useState<{ text: string; level: "info" | "error" } | null>(null);
  const [fieldErrors, setFieldErrors] = useState<FieldErrors>({});
  const [clip, setClip] = useState<Clip | null>(null);
  const [robot, setRobot] = useState<string>("");
  const [ghostOn, setGhostOn] = useState(true);
  const [previewFrom, setPreviewFrom] = useState<PreviewFrom>("stand");
  const [ghostBase, setGhostBase] = useState<GhostBase>("feet");
  const [ghostUpdates, setGhostUpdates] = useState(0);
  const rootRef = useRef<HTMLDivElement>(null);
  const ghost = useMemo(() => new Ghost(), []);
  const motion = hist?.present ?? null;
  const dirty = !!motion && (isNew || JSON.stringify(motion) !== saved);
  const testRobot = robot || selectedRobot || robots[0] || "blue1";

  const info = useCallback((text: string) => setMessage({ text, level: "info" }), []);
  const error = useCallback((text: string) => setMessage({ text, level: "error" }), []);
  const [dialog, ask] = useDialog(); // the save conflict's question
  const fail = useCallback((e: unknown) => setMessage({ text: String((e as Error).message ?? e), level: "error" }), []);
  const trial = useTrial(setProblems, info, fail);

  // the motion being edited survives closing the panel or reloading the page (until saved or discarded)
  useEffect(() => {
    const d = localStorage.getItem(DRAFT_KEY);
    if (!d) return;
    try {
      const { motion: m, saved: sv, isNew: n, sel: k } = JSON.parse(d);
      const h = JSON.parse(localStorage.getItem(HISTORY_KEY) ?? "null");
      if (h && h.name === m.name && Array.isArray(h.past) && Array.isArray(h.future))
        dispatch({ type: "restore", past: h.past, present: m, future: h.future });
      else dispatch({ type: "load", motion: m });
      setSaved(sv);
      setIsNew(n);
      setSel(Math.min(k ?? 0, m.frames.length - 1));
    } catch {
      localStorage.removeItem(DRAFT_KEY);
      localStorage.removeItem(HISTORY_KEY);
    }
  }, []);
  // the undo history too, shortly after an edit (one slider drag is many), and when the page goes
  const histRef = useRef(hist);
  histRef.current = hist;
  const keepHistory = useCallback(() => {
    const h = histRef.current;
    try {
      if (!h) localStorage.removeItem(HISTORY_KEY);
      else localStorage.setItem(HISTORY_KEY, JSON.stringify({ name: h.present.name, ...persistable(h) }));
    } catch {
      localStorage.removeItem(HISTORY_KEY); // storage full: the draft itself matters more
    }
  }, []);
  const restored = useRef(false);
  useEffect(() => {
    if (!restored.current) return void (restored.current = true); // not before the restore above
    const id = setTimeout(keepHistory, 400);
    return () => clearTimeout(id);
  }, [hist, keepHistory]);
  useEffect(() => {
    window.addEventListener("pagehide", keepHistory);
    return () => {
      window.removeEventListener("pagehide", keepHistory);
      keepHistory(); // the panel closes
    };
  }, [keepHistory]);
  useEffect(() => {
    if (motion) localStorage.setItem(DRAFT_KEY, JSON.stringify({ motion, saved, isNew, sel }));
    else localStorage.removeItem(DRAFT_KEY);
  }, [motion, saved, isNew, sel]);

  // ------------------------------------------------------------ loading
  useEffect(() => {
    kfApi<JointTable>("GET", "/api/keyframes/joints").then(setTable).catch(fail);
    kfApi("GET", "/api/keyframes/poses/stand").then((r) => setStand(r.angles_deg)).catch(fail);
    ghost.onUpdate = setGhostUpdates;
    return () => ghost.dispose();
  }, [ghost, fail]);

  const openMotion = ({ motion: m, saved: sv, isNew: fresh, problems: pr }: Opened) => {
    dispatch({ type: "load", motion: m });
    setSaved(sv);
    setIsNew(fresh);
    setSel(0);
    setT(m.frames[0]?.duration_s ?? 0);
    setPlaying(false);
    setFieldErrors({});
    if (pr) setProblems(pr);
  };
  const renamed = (m: Motion) => {
    dispatch({ type: "load", motion: m });
    setSaved(JSON.stringify(m));
  };

  // ------------------------------------------------------------ editing
  // the time of the edit comes with it: the reducer coalesces same-key edits less than a second apart
  const edit: Edit = useCallback((fn, key = "") => dispatch({ type: "edit", motion: fn, coalesceKey: key, at: Date.now() }), []);

  const nFrames = motion?.frames.length ?? 0;
  const starts = motion ? frameStarts(motion) : [];
  const total = motion ? totalTime(motion) : 0;
  const startPose = useMemo(() => {
    const base = stand ?? {};
    // "frame 1": the motion starts where its first frame is (e.g. a get-up that starts lying)
    return previewFrom === "frame1" && motion ? { ...base, ...motion.frames[0].angles_deg } : base;
  }, [stand, previewFrom, motion]);
  const tg = motion && table ? targets(motion, startPose) : [];
  const frameEnd = (k: number) => (motion ? starts[k] + motion.frames[k].duration_s : 0);
  const goFrame = (k: number) => {
    if (!motion) return;
    const kk = Math.max(0, Math.min(nFrames - 1, k));
    setSel(kk);
    setT(Math.max(0, frameEnd(kk) - 1e-9)); // the frame's own pose (its end)
    setPlaying(false);
  };

  // frames: deleting and moving are here for the shortcuts and the timeline; the rest in JointEditor
  const deleteFrame = () => {
    if (nFrames <= 1) return error("a motion needs at least one frame");
    edit((m) => void m.frames.splice(sel, 1));
    goFrameLater(Math.min(sel, nFrames - 2));
  };
  const moveFrame = (from: number, to: number) => {
    if (from === to) return;
    edit((m) => {
      const [f] = m.frames.splice(from, 1);
      m.frames.splice(to, 0, f);
    });
    goFrameLater(to);
  };
  // a frame made by an edit exists only after the edit is rendered: select it then
  const pendingGo = useRef<number | null>(null);
  const goFrameLater = (k: number) => (pendingGo.current = k);
  useEffect(() => {
    if (pendingGo.current !== null && motion) {
      const k = pendingGo.current;
      pendingGo.current = null;
      goFrame(k);
    }
  });

  // save
  const save = async () => {
    if (!motion) return;
    try {
      const body = { motion, create: isNew, base_version: isNew ? undefined : knownVersion(motion.name) };
      let r;
      try {
        r = await kfApi("PUT", `/api/keyframes/${motion.name}`, body);
      } catch (e) {
        // another tab (or an editor on disk) saved this motion since it was opened here
        if (!(e instanceof ApiError && e.conflict)) throw e;
        const replace = await ask.confirm(`keyframes/${motion.name}.toml changed since you opened it (another tab `
          + `or on disk). Save your version over it? (the other version stays as ${motion.name}.toml.bak)`,
          { ok: "Save over it", danger: true });
        if (!replace) return error(`not saved: keyframes/${motion.name}.toml changed since you opened it`);
        r = await kfApi("PUT", `/api/keyframes/${motion.name}`, { ...body, force: true });
      }
      rememberVersion(motion.name, r.version);
      setSaved(JSON.stringify(motion));
      setIsNew(false);
      info(`saved keyframes/${motion.name}.toml`);
      setLibraryVersion((v) => v + 1);
    } catch (e) {
      if (e instanceof ApiError && e.problems.length) setProblems(e.problems);
      fail(e);
    }
  };

  const saveRef = useRef(save);
  saveRef.current = save;

  // validation (server: the same checks as loading the file), after a pause in typing
  useEffect(() => {
    if (!motion) return;
    const id = setTimeout(() => {
      kfApi("POST", "/api/keyframes/validate", { motion }).then((r) => setProblems(r.problems)).catch(() => {});
    }, 250);
    return () => clearTimeout(id);
  }, [motion]);

  // ------------------------------------------------------------ playback and ghost
  useEffect(() => {
    if (!playing || !motion) return;
    let last = performance.now();
    let raf = 0;
    const stepFn = (now: number) => {
      const dt = (now - last) / 1000;
      last = now;
      setT((t0) => {
        let n = t0 + dt;
        if (n >= total) {
          if (loop) n = n % Math.max(total, 1e-6);
          else {
            setPlaying(false);
            n = total;
          }
        }
        return n;
      });
      raf = requestAnimationFrame(stepFn);
    };
    raf = requestAnimationFrame(stepFn);
    return () => cancelAnimationFrame(raf);
  }, [playing, loop, total, motion]);

  const preview = motion && stand ? poseAt(motion, Math.min(t, total), startPose) : null;
  useEffect(() => {
    if (preview && ghostOn) ghost.show(preview, ghostBase, testRobot);
  }, [JSON.stringify(preview), ghostOn, ghostBase, testRobot]); // eslint-disable-line
  useEffect(() => ghost.setVisible(ghostOn && !!motion), [ghostOn, motion, ghost]);

  // ------------------------------------------------------------ keyboard, leaving
  // the keys of this panel, only while focus is inside it (web/src/keys.ts): what it acts on it
  // claims, so the global shortcuts (Space play, → step the simulation) do not act on it too
  usePanelKeys(rootRef, (e: KeyboardEvent) => {
    if (!motion) return;
    const active = e.target as HTMLElement;
    const typing = active.tagName === "TEXTAREA" || active.isContentEditable ||
      (active.tagName === "INPUT" && (active as HTMLInputElement).type === "text");
    const field = inField(active) && (active as HTMLInputElement).type !== "checkbox";
    const mod = e.ctrlKey || e.metaKey;
    const k = e.key.toLowerCase();
    if (mod && k === "s") {
      claim(e);
      if (field) active.blur(); // commit the value being typed, then save what it made
      setTimeout(() => saveRef.current(), 0);
    } else if (mod && !typing && ((k === "z" && e.shiftKey) || k === "y")) {
      claim(e);
      dispatch({ type: "redo" });
    } else if (mod && !typing && k === "z") {
      claim(e);
      dispatch({ type: "undo" });
    } else if (typing || mod || e.altKey || field) {
      return;
    } else if (e.key === " ") {
      claim(e);
      if (active.tagName === "BUTTON") active.blur(); // or the key-up would click it too
      if (!playing && t >= total - 1e-6) setT(0);
      setPlaying((p) => !p);
    } else if (e.key === "ArrowRight") {
      claim(e);
      goFrame(sel + 1);
    } else if (e.key === "ArrowLeft") {
      claim(e);
      goFrame(sel - 1);
    } else if (e.key === "Delete") {
      claim(e);
      deleteFrame();
    }
  });
  useEffect(() => {
    if (!dirty) return;
    const warn = (e: BeforeUnloadEvent) => {
      e.preventDefault();
      e.returnValue = "";
    };
    window.addEventListener("beforeunload", warn);
    return () => window.removeEventListener("beforeunload", warn);
  }, [dirty]);

  // ------------------------------------------------------------ view
  const problemsAt = (frame: number, joint?: string) =>
    problems.filter((p) => p.frame === frame + 1 && (joint === undefined || p.joint === joint));
  const general = problems.filter((p) => p.frame === null);
  const playFrame = motion ? frameAt(motion, Math.min(t, total)) : 0;

  return (
    <div className="kf" ref={rootRef} tabIndex={-1} data-testid="keyframes" data-dirty={dirty ? "1" : "0"}
         data-ghost-updates={ghostUpdates} data-t={String(t)} data-playing={playing ? "1" : "0"} data-pose={preview ? JSON.stringify(preview) : ""}>
      {dialog}
      <Library current={motion} dirty={dirty} testRobot={testRobot} version={libraryVersion} onOpen={openMotion}
               onRenamed={renamed} onDeleted={() => dispatch({ type: "load", motion: null })} info={info} fail={fail} />
      {!motion || !table ? (
        <div className="kf-empty muted">Open a motion from the list, or make a new one.</div>
      ) : (
        <main className="kf-main">
          <Toolbar motion={motion} dirty={dirty} onSave={save}
                   canUndo={!!hist?.past.length} canRedo={!!hist?.future.length}
                   onUndo={() => dispatch({ type: "undo" })} onRedo={() => dispatch({ type: "redo" })}
                   playing={playing} onPlay={() => { if (t >= total - 1e-6) setT(0); setPlaying(!playing); }}
                   loop={loop} setLoop={setLoop} t={t} total={total} playFrame={playFrame}
                   ghostOn={ghostOn} setGhostOn={setGhostOn} ghostBase={ghostBase} setGhostBase={setGhostBase}
                   onView={() => ghost.focus()} previewFrom={previewFrom} setPreviewFrom={setPreviewFrom} edit={edit} />
          <Timeline motion={motion} sel={sel} t={t} maxDuration={table.max_duration_s} problemsAt={problemsAt}
                    onSelect={goFrame} onMove={moveFrame}
                    onScrub={(tt) => { setT(tt); setSel(frameAt(motion, tt)); setPlaying(false); }}
                    onResize={(k, d) => edit((m) => void (m.frames[k].duration_s = d), `${k}:duration`)} />
          <JointEditor motion={motion} table={table} sel={sel} targets={tg} startPose={startPose} edit={edit}
                       fieldErrors={fieldErrors} setFieldErrors={setFieldErrors} problemsAt={problemsAt}
                       clip={clip} setClip={setClip} testRobot={testRobot}
                       showSel={() => setT(Math.max(0, frameEnd(sel) - 1e-9))} goFrameLater={goFrameLater}
                       deleteFrame={deleteFrame} info={info} error={error} fail={fail} />
          <Trial control={trial} motion={motion} robots={robots} testRobot={testRobot} setRobot={setRobot}
                 starts={table.starts ?? []} />
          {(general.length > 0 || message) && (
            <div className="kf-messages">
              {general.map((p) => <div key={p.message} className="error">{p.message}</div>)}
              {message && <div className={message.level === "error" ? "error" : "muted"} data-testid="kf-message">{message.text}</div>}
            </div>
          )}
        </main>
      )}
    </div>
  );
}
