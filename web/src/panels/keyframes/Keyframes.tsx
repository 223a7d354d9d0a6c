// The Keyframes panel: library, timeline with playhead, joint editor, mirror, capture, a ghost in
// the 3D view, and tests in physics. Files: keyframes/*.toml (format: runtime/motion/keyframes.py),
// through /api/keyframes (server/routers/keyframes.py). Shortcuts: space play/pause, ←/→ frames,
// Ctrl+Z undo, Ctrl+Shift+Z / Ctrl+Y redo, Ctrl+S save, Delete removes the selected frame.
import { useCallback, useEffect, useMemo, useReducer, useRef, useState } from "react";
import { useStore } from "../../store";
import { ApiError, kfApi, type Problem } from "./api";
import { Ghost, type GhostBase } from "./ghost";
import { editReducer } from "./history";
import {
  clone, frameAt, frameStarts, mirrorFrame, mirrorLimbOnto, normalise, ordered, poseAt, round,
  stiffnessFields, stiffnessFrom, STIFF_KEYS, targets, totalTime,
  type Frame, type GroupInfo, type JointTable, type Motion, type Pose,
} from "./model";
import "./keyframes.css";

type Summary = { name: string; description: string; frames: number; duration_s: number; problems: string[] };
type Clip = { kind: "frame"; frame: Frame } | { kind: "limb"; group: string; angles: Record<string, number> };
type TrialStatus = {
  robot: string; start: string; motion: string; state: string; run: number; elapsed_s: number; total_s: number;
  max_tilt_deg: number; can_rerun: boolean; verdict: any;
};

const NAME_RE = /^[A-Za-z0-9_-]{1,64}$/;
const DRAFT_KEY = "touchline.keyframes.draft";

function askName(message: string, suggestion: string): string | null {
  const n = window.prompt(message, suggestion);
  if (n === null) return null;
  if (!NAME_RE.test(n)) {
    window.alert(`"${n}" is not a motion name: use 1-64 letters, digits, _ or -`);
    return null;
  }
  return n;
}

export default function Keyframes() {
  const status = useStore((s) => s.status);
  const selectedRobot = useStore((s) => s.selected);
  const robots: string[] = status?.robots ?? [];
  const [table, setTable] = useState<JointTable | null>(null);
  const [stand, setStand] = useState<Pose | null>(null);
  const [library, setLibrary] = useState<Summary[]>([]);
  const [hist, dispatch] = useReducer(editReducer, null);
  const [saved, setSaved] = useState<string>(""); // JSON of the motion as on disk ("" = never saved)
  const [isNew, setIsNew] = useState(false);
  const [sel, setSel] = useState(0);
  const [t, setT] = useState(0);
  const [playing, setPlaying] = useState(false);
  const [loop, setLoop] = useState(false);
  const [problems, setProblems] = useState<Problem[]>([]);
  const [message, setMessage] = useState<{ text: string; level: "info" | "error" } | null>(null);
  const [fieldErrors, setFieldErrors] = useState<Record<string, string>>({});
  const [clip, setClip] = useState<Clip | null>(null);
  const [robot, setRobot] = useState<string>("");
  const [start, setStart] = useState("standing");
  const [trial, setTrial] = useState<TrialStatus | null>(null);
  const [ghostOn, setGhostOn] = useState(true);
  const [previewFrom, setPreviewFrom] = useState<"stand" | "frame1">("stand");
  const [ghostBase, setGhostBase] = useState<GhostBase>("feet");
  const [ghostUpdates, setGhostUpdates] = useState(0);
  const [dragFrom, setDragFrom] = useState<number | null>(null);
  const rootRef = useRef<HTMLDivElement>(null);
  const ghost = useMemo(() => new Ghost(), []);
  const motion = hist?.present ?? null;
  const dirty = !!motion && (isNew || JSON.stringify(motion) !== saved);
  const testRobot = robot || selectedRobot || robots[0] || "blue1";

  // the motion being edited survives closing the panel or reloading the page (until saved or discarded)
  useEffect(() => {
    const d = localStorage.getItem(DRAFT_KEY);
    if (!d) return;
    try {
      const { motion: m, saved: sv, isNew: n, sel: k } = JSON.parse(d);
      dispatch({ type: "load", motion: m });
      setSaved(sv);
      setIsNew(n);
      setSel(Math.min(k ?? 0, m.frames.length - 1));
    } catch {
      localStorage.removeItem(DRAFT_KEY);
    }
  }, []);
  useEffect(() => {
    if (motion) localStorage.setItem(DRAFT_KEY, JSON.stringify({ motion, saved, isNew, sel }));
    else localStorage.removeItem(DRAFT_KEY);
  }, [motion, saved, isNew, sel]);

  const info = (text: string) => setMessage({ text, level: "info" });
  const fail = (e: unknown) => setMessage({ text: String((e as Error).message ?? e), level: "error" });

  // ------------------------------------------------------------ loading
  const refreshLibrary = useCallback(() => kfApi<Summary[]>("GET", "/api/keyframes").then(setLibrary).catch(fail), []);
  useEffect(() => {
    kfApi<JointTable>("GET", "/api/keyframes/joints").then(setTable).catch(fail);
    kfApi("GET", "/api/keyframes/poses/stand").then((r) => setStand(r.angles_deg)).catch(fail);
    refreshLibrary();
    ghost.onUpdate = setGhostUpdates;
    return () => ghost.dispose();
  }, [ghost, refreshLibrary]);

  const confirmDiscard = () => !dirty || window.confirm(`"${motion?.name}" has unsaved changes. Discard them?`);

  const openMotion = (m: Motion, fresh: boolean) => {
    dispatch({ type: "load", motion: m });
    setSaved(fresh ? "" : JSON.stringify(m));
    setIsNew(fresh);
    setSel(0);
    setT(m.frames[0]?.duration_s ?? 0);
    setPlaying(false);
    setFieldErrors({});
  };

  const open = async (name: string) => {
    if (!confirmDiscard()) return;
    try {
      const r = await kfApi("GET", `/api/keyframes/${name}`);
      const m = normalise(r.motion, name);
      openMotion(m, false);
      if (JSON.stringify(m) !== JSON.stringify(r.motion)) setSaved(JSON.stringify(r.motion));
      setProblems(r.problems);
      info(`opened ${name}`);
    } catch (e) {
      fail(e);
    }
  };

  const create = async (source: "stand" | "current") => {
    if (!confirmDiscard()) return;
    const name = askName(source === "stand" ? "Name of the new motion (starts from the stand pose):"
      : `Name of the new motion (starts from ${testRobot}'s current pose):`, "new_motion");
    if (!name) return;
    try {
      const r = await kfApi("GET", `/api/keyframes/new?name=${name}&source=${source}&robot=${testRobot}`);
      openMotion(r.motion, true);
      info(`new motion ${name}: not saved yet`);
    } catch (e) {
      fail(e);
    }
  };

  const libraryAction = async (kind: "duplicate" | "rename" | "delete", name: string) => {
    try {
      if (kind === "delete") {
        if (!window.confirm(`Delete the motion "${name}"? (its last version stays as ${name}.toml.bak)`)) return;
        await kfApi("DELETE", `/api/keyframes/${name}`);
        if (motion?.name === name) dispatch({ type: "load", motion: null });
        info(`deleted ${name}`);
      } else {
        if (kind === "rename" && motion?.name === name && dirty) {
          window.alert("Save or discard the changes first.");
          return;
        }
        const n = askName(kind === "rename" ? `Rename "${name}" to:` : `Name of the copy of "${name}":`, `${name}_copy`);
        if (!n) return;
        await kfApi("POST", `/api/keyframes/${name}/${kind}`, { new_name: n });
        info(`${kind === "rename" ? "renamed" : "copied"} ${name} → ${n}`);
        if (kind === "rename" && motion?.name === name) {
          const m = { ...motion, name: n };
          dispatch({ type: "load", motion: m });
          setSaved(JSON.stringify(m));
        }
      }
      refreshLibrary();
    } catch (e) {
      fail(e);
    }
  };

  // ------------------------------------------------------------ editing
  // the time of the edit comes with it: the reducer coalesces same-key edits less than a second apart
  const edit = useCallback((fn: (m: Motion) => Motion | void, key = "") =>
    dispatch({ type: "edit", motion: fn, coalesceKey: key, at: Date.now() }), []);

  const nFrames = motion?.frames.length ?? 0;
  const starts = motion ? frameStarts(motion) : [];
  const total = motion ? totalTime(motion) : 0;
  const startPose = useMemo(() => {
    const base = stand ?? {};
    // "frame 1": the motion starts where its first frame is (e.g. a get-up that starts lying)
    return previewFrom === "frame1" && motion ? { ...base, ...motion.frames[0].angles_deg } : base;
  }, [stand, previewFrom, motion]);
  const tg = motion && table ? targets(motion, startPose) : [];
  const selFrame = motion?.frames[Math.min(sel, nFrames - 1)];
  const selTarget = tg[Math.min(sel, nFrames - 1)] ?? startPose;
  const frameEnd = (k: number) => (motion ? starts[k] + motion.frames[k].duration_s : 0);
  const goFrame = (k: number) => {
    if (!motion) return;
    const kk = Math.max(0, Math.min(nFrames - 1, k));
    setSel(kk);
    setT(Math.max(0, frameEnd(kk) - 1e-9)); // the frame's own pose (its end)
    setPlaying(false);
  };

  const setJoint = (joint: string, text: string): boolean => {
    if (!table || !motion) return false;
    const j = table.joints.find((x) => x.name === joint)!;
    const v = Number(text);
    const key = `${sel}:${joint}`;
    if (text.trim() === "" || !Number.isFinite(v)) {
      setFieldErrors((e) => ({ ...e, [key]: `${joint}: "${text}" is not a number (degrees)` }));
      return false;
    }
    if (v < j.min_deg || v > j.max_deg) {
      setFieldErrors((e) => ({ ...e, [key]: `${joint}: ${v}° is outside the limits [${j.min_deg}, ${j.max_deg}]°; not applied` }));
      return false;
    }
    setFieldErrors((e) => {
      const { [key]: _, ...rest } = e;
      return rest;
    });
    // LHipYawPitch and RHipYawPitch are one motor on the NAO: editing one sets both
    const linked = joint.endsWith("HipYawPitch") ? { LHipYawPitch: round(v), RHipYawPitch: round(v) } : { [joint]: round(v) };
    edit((m) => {
      m.frames[sel].angles_deg = ordered({ ...m.frames[sel].angles_deg, ...linked }, table);
    }, key);
    setT(Math.max(0, frameEnd(sel) - 1e-9));
    return true;
  };

  const unkeyJoint = (joint: string) =>
    edit((m) => {
      delete m.frames[sel].angles_deg[joint];
    });

  const setFrameProp = (prop: "duration_s" | "interpolation" | "note", value: any) => {
    if (prop === "duration_s") {
      const v = Number(value);
      const max = table?.max_duration_s ?? 60;
      if (!(v > 0 && v <= max)) {
        setFieldErrors((e) => ({ ...e, [`${sel}:duration_s`]: `duration ${value} s must be in (0, ${max}] s; not applied` }));
        return;
      }
      setFieldErrors(({ [`${sel}:duration_s`]: _, ...rest }) => rest);
      edit((m) => void (m.frames[sel].duration_s = v), `${sel}:duration`);
      return;
    }
    edit((m) => {
      if (prop === "note" && !value) delete m.frames[sel].note;
      else (m.frames[sel] as any)[prop] = value;
    }, prop === "note" ? `${sel}:note` : "");
  };

  const setStiffness = (k: string, text: string) => {
    if (!selFrame) return;
    const key = `${sel}:stiffness:${k}`;
    const v = Number(text);
    if (text !== "" && !(v >= 0 && v <= 1)) {
      setFieldErrors((e) => ({ ...e, [key]: `stiffness ${text} must be in [0, 1] (blank: as before)` }));
      return;
    }
    setFieldErrors(({ [key]: _, ...rest }) => rest);
    const fields = { ...stiffnessFields(selFrame.stiffness), [k]: text };
    edit((m) => {
      const s = stiffnessFrom(fields, m.frames[sel].stiffness);
      if (s === undefined) delete m.frames[sel].stiffness;
      else m.frames[sel].stiffness = s;
    }, key);
  };

  // frames
  const fullFrame = (k: number, duration = 0.5): Frame => ({
    duration_s: duration, interpolation: "cosine", angles_deg: ordered({ ...(tg[k] ?? startPose) }, table!),
  });
  const addFrame = () => {
    edit((m) => void m.frames.splice(sel + 1, 0, fullFrame(sel)));
    goFrameLater(sel + 1);
  };
  const insertFrame = () => {
    edit((m) => void m.frames.splice(sel, 0, fullFrame(sel - 1)));
    goFrameLater(sel);
  };
  const duplicateFrame = () => {
    edit((m) => void m.frames.splice(sel + 1, 0, clone(m.frames[sel])));
    goFrameLater(sel + 1);
  };
  const deleteFrame = () => {
    if (nFrames <= 1) return setMessage({ text: "a motion needs at least one frame", level: "error" });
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
  const pendingGo = useRef<number | null>(null);
  const goFrameLater = (k: number) => (pendingGo.current = k);
  useEffect(() => {
    if (pendingGo.current !== null && motion) {
      const k = pendingGo.current;
      pendingGo.current = null;
      goFrame(k);
    }
  });

  // clipboard, mirror
  const copyFrame = () => selFrame && (setClip({ kind: "frame", frame: clone(selFrame) }), info(`frame ${sel + 1} copied`));
  const pasteFrame = () => {
    if (clip?.kind !== "frame") return;
    edit((m) => void (m.frames[sel] = clone(clip.frame)));
    info(`pasted onto frame ${sel + 1}`);
  };
  const copyLimb = (g: GroupInfo) => {
    const angles: Record<string, number> = {};
    for (const j of g.joints) angles[j] = selTarget[j];
    setClip({ kind: "limb", group: g.id, angles });
    info(`${g.title} of frame ${sel + 1} copied`);
  };
  const pasteLimb = (g: GroupInfo) => {
    if (clip?.kind !== "limb" || !table) return;
    // pasting a limb onto the other side mirrors it
    const angles = clip.group === g.id ? clip.angles
      : clip.group === g.mirror ? mirrorLimbOnto({ duration_s: 1, interpolation: "linear", angles_deg: {} },
        table.groups.find((x) => x.id === clip.group)!, clip.angles, table).angles_deg : null;
    if (!angles) return setMessage({ text: `cannot paste the ${clip.group} onto the ${g.title}`, level: "error" });
    edit((m) => void (m.frames[sel].angles_deg = ordered({ ...m.frames[sel].angles_deg, ...angles }, table)));
  };
  const mirrorLimb = (g: GroupInfo) => {
    if (!table || g.mirror === g.id) return;
    edit((m) => void (m.frames[sel] = mirrorLimbOnto(m.frames[sel], g, selTarget, table)));
    info(`${g.title} mirrored onto the ${table.groups.find((x) => x.id === g.mirror)?.title}`);
  };
  const mirrorSel = () => table && edit((m) => void (m.frames[sel] = mirrorFrame(m.frames[sel], table)));
  const mirrorAll = () => table && edit((m) => void (m.frames = m.frames.map((f) => mirrorFrame(f, table))));

  // capture
  const capture = async (asNew: boolean) => {
    try {
      const r = await kfApi("GET", `/api/keyframes/capture/${testRobot}`);
      edit((m) => {
        if (asNew) m.frames.splice(sel + 1, 0, { duration_s: 0.5, interpolation: "cosine", note: `captured from ${testRobot}`, angles_deg: r.angles_deg });
        else m.frames[sel].angles_deg = r.angles_deg;
      });
      if (asNew) goFrameLater(sel + 1);
      info(`captured ${testRobot}'s joints at ${r.time_s.toFixed(2)} s`);
    } catch (e) {
      fail(e);
    }
  };

  // save
  const save = async () => {
    if (!motion) return;
    try {
      await kfApi("PUT", `/api/keyframes/${motion.name}`, { motion, create: isNew });
      setSaved(JSON.stringify(motion));
      setIsNew(false);
      info(`saved keyframes/${motion.name}.toml`);
      refreshLibrary();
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

  // ------------------------------------------------------------ trials
  const runTrial = async (again: boolean) => {
    if (!motion) return;
    try {
      const r = again
        ? await kfApi("POST", "/api/keyframes/trial/rerun", { motion })
        : await kfApi("POST", "/api/keyframes/trial", { robot: testRobot, start, motion });
      setTrial(r);
    } catch (e) {
      if (e instanceof ApiError && e.problems.length) setProblems(e.problems);
      fail(e);
    }
  };
  const stopTrial = async () => {
    try {
      await kfApi("POST", "/api/keyframes/trial/stop");
      setTrial(null);
      info(`${testRobot} runs its software again`);
    } catch (e) {
      fail(e);
    }
  };
  useEffect(() => {
    if (!trial || !["settling", "playing"].includes(trial.state)) return;
    const id = setInterval(() => {
      kfApi("GET", "/api/keyframes/trial/status").then((r) => setTrial(r.trial)).catch(() => {});
    }, 250);
    return () => clearInterval(id);
  }, [trial?.state, trial?.run]);

  // ------------------------------------------------------------ keyboard, leaving
  const keyRef = useRef<(e: KeyboardEvent) => void>(() => {});
  keyRef.current = (e: KeyboardEvent) => {
    const root = rootRef.current;
    if (!root || !motion) return;
    const active = document.activeElement as HTMLElement | null;
    const inPanel = !active || active === document.body || root.contains(active);
    if (!inPanel) return;
    const typing = !!active && (active.tagName === "TEXTAREA" || (active.tagName === "INPUT" && (active as HTMLInputElement).type === "text"));
    const field = !!active && ["INPUT", "SELECT", "TEXTAREA"].includes(active.tagName) && (active as HTMLInputElement).type !== "checkbox";
    const mod = e.ctrlKey || e.metaKey;
    const k = e.key.toLowerCase();
    if (mod && k === "s") {
      e.preventDefault();
      if (field) active!.blur(); // commit the value being typed, then save what it made
      setTimeout(() => saveRef.current(), 0);
    } else if (mod && !typing && ((k === "z" && e.shiftKey) || k === "y")) {
      e.preventDefault();
      dispatch({ type: "redo" });
    } else if (mod && !typing && k === "z") {
      e.preventDefault();
      dispatch({ type: "undo" });
    } else if (typing || mod || field) {
      return;
    } else if (e.key === " ") {
      e.preventDefault();
      if (active?.tagName === "BUTTON") active.blur(); // or the key-up would click it too
      if (!playing && t >= total - 1e-6) setT(0);
      setPlaying((p) => !p);
    } else if (e.key === "ArrowRight") {
      e.preventDefault();
      goFrame(sel + 1);
    } else if (e.key === "ArrowLeft") {
      e.preventDefault();
      goFrame(sel - 1);
    } else if (e.key === "Delete") {
      deleteFrame();
    }
  };
  useEffect(() => {
    const onKey = (e: KeyboardEvent) => keyRef.current(e);
    window.addEventListener("keydown", onKey);
    return () => window.removeEventListener("keydown", onKey);
  }, []);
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
  const scale = useRef(120); // px per second of the timeline, set from its width
  const timelineRef = useRef<HTMLDivElement>(null);
  const [tlWidth, setTlWidth] = useState(600);
  useEffect(() => {
    const el = timelineRef.current;
    if (!el) return;
    const ro = new ResizeObserver(() => setTlWidth(el.clientWidth));
    ro.observe(el);
    return () => ro.disconnect();
  }, [motion !== null]);
  scale.current = Math.max(20, (tlWidth - 12) / Math.max(total, 0.5));
  const scrubTo = (clientX: number) => {
    const el = timelineRef.current;
    if (!el || !motion) return;
    const r = el.getBoundingClientRect();
    const tt = Math.min(total, Math.max(0, (clientX - r.left - 6 + el.scrollLeft) / scale.current));
    setT(tt);
    setSel(frameAt(motion, tt));
    setPlaying(false);
  };
  const resizing = useRef<{ frame: number; x0: number; d0: number } | null>(null);
  const playFrame = motion ? frameAt(motion, Math.min(t, total)) : 0;

  return (
    <div className="kf" ref={rootRef} tabIndex={-1} data-testid="keyframes" data-dirty={dirty ? "1" : "0"}
         data-ghost-updates={ghostUpdates} data-t={String(t)} data-pose={preview ? JSON.stringify(preview) : ""}>
      <aside className="kf-library">
        <div className="kf-lib-actions">
          <button onClick={() => create("stand")} title="a new motion starting from the stand pose">New</button>
          <button onClick={() => create("current")} title={`a new motion from ${testRobot}'s current joint angles`}>New from pose</button>
        </div>
        <ul data-testid="kf-library">
          {library.map((m) => (
            <li key={m.name} className={motion?.name === m.name ? "current" : ""} data-motion={m.name}>
              <button className="kf-open" onClick={() => open(m.name)} title={m.description || m.name}>
                <span className="n">{m.name}</span>
                <span className="muted"> {m.problems.length ? "⚠ invalid" : `${m.frames} fr · ${m.duration_s.toFixed(1)} s`}</span>
              </button>
              <span className="kf-lib-item-actions">
                <button title="duplicate" onClick={() => libraryAction("duplicate", m.name)}>dup</button>
                <button title="rename" onClick={() => libraryAction("rename", m.name)}>ren</button>
                <button title="delete (asks first)" onClick={() => libraryAction("delete", m.name)} className="del">del</button>
              </span>
            </li>
          ))}
        </ul>
      </aside>
      {!motion || !table ? (
        <div className="kf-empty muted">Open a motion from the list, or make a new one.</div>
      ) : (
        <main className="kf-main">
          <div className="kf-toolbar">
            <strong data-testid="kf-title">{motion.name}{dirty && <span className="kf-dirty" title="unsaved changes"> ●</span>}</strong>
            <button onClick={save} data-testid="kf-save" title="save (Ctrl+S)" className={dirty ? "primary" : ""}>Save</button>
            <button onClick={() => dispatch({ type: "undo" })} disabled={!hist?.past.length} title="undo (Ctrl+Z)" data-testid="kf-undo">↶</button>
            <button onClick={() => dispatch({ type: "redo" })} disabled={!hist?.future.length} title="redo (Ctrl+Shift+Z)">↷</button>
            <span className="sep" />
            <button onClick={() => { if (t >= total - 1e-6) setT(0); setPlaying(!playing); }} data-testid="kf-play" title="play / pause (space)">{playing ? "❚❚" : "▶"}</button>
            <label title="loop the preview"><input type="checkbox" checked={loop} onChange={(e) => setLoop(e.target.checked)} /> loop</label>
            <span className="kf-time" data-testid="kf-time">{Math.min(t, total).toFixed(2)} / {total.toFixed(2)} s · frame {playFrame + 1}/{nFrames}</span>
            <span className="sep" />
            <label title="the kinematic ghost in the 3D view"><input type="checkbox" checked={ghostOn} onChange={(e) => setGhostOn(e.target.checked)} data-testid="kf-ghost" /> ghost</label>
            <select value={ghostBase} onChange={(e) => setGhostBase(e.target.value as GhostBase)} title="how the ghost rests on the carpet">
              <option value="feet">on its feet</option>
              <option value="front">lying on the front</option>
              <option value="back">lying on the back</option>
            </select>
            <button onClick={() => ghost.focus()} title="point the 3D view at the ghost and the robot">view</button>
            <select value={previewFrom} onChange={(e) => setPreviewFrom(e.target.value as any)}
                    title="where the preview starts (on the robot, the first frame starts from the measured joints)">
              <option value="stand">preview from the stand pose</option>
              <option value="frame1">preview from frame 1</option>
            </select>
          </div>
          <div className="kf-desc">
            <input type="text" value={motion.description} placeholder="description" data-testid="kf-description"
                   onChange={(e) => edit((m) => void (m.description = e.target.value), "description")} />
          </div>
          <div className="kf-timeline" ref={timelineRef} data-testid="kf-timeline">
            <div className="kf-ruler" data-testid="kf-scrub"
                 onPointerDown={(e) => { (e.target as HTMLElement).setPointerCapture(e.pointerId); scrubTo(e.clientX); }}
                 onPointerMove={(e) => e.buttons & 1 && scrubTo(e.clientX)}
                 style={{ width: total * scale.current }}>
              {Array.from({ length: Math.floor(total / 0.5) + 1 }, (_, i) => (
                <span key={i} className="tick" style={{ left: i * 0.5 * scale.current }}>{i % 2 === 0 ? `${i / 2}s` : ""}</span>
              ))}
            </div>
            <div className="kf-blocks" style={{ width: total * scale.current }}>
              {motion.frames.map((f, k) => {
                const errs = problemsAt(k);
                return (
                  <div key={k} className={`kf-block ${k === sel ? "sel" : ""} ${errs.length ? "bad" : ""} ${dragFrom !== null && dragFrom !== k ? "droppable" : ""}`}
                       style={{ left: starts[k] * scale.current, width: Math.max(4, f.duration_s * scale.current - 2) }}
                       draggable data-frame={k + 1} title={[`frame ${k + 1}: ${f.duration_s} s, ${f.interpolation}${f.note ? ` — ${f.note}` : ""}`, ...errs.map((p) => p.message)].join("\n")}
                       onClick={() => goFrame(k)}
                       onDragStart={(e) => { if (resizing.current) return e.preventDefault(); setDragFrom(k); e.dataTransfer.setData("text/plain", String(k)); }}
                       onDragEnd={() => setDragFrom(null)}
                       onDragOver={(e) => e.preventDefault()}
                       onDrop={(e) => { e.preventDefault(); const from = Number(e.dataTransfer.getData("text/plain")); setDragFrom(null); moveFrame(from, k); }}>
                    <span className="num">{k + 1}</span>
                    <span className="dur">{f.duration_s}s</span>
                    {f.interpolation === "cosine" ? <span className="ic" title="cosine">∿</span> : <span className="ic" title="linear">⟋</span>}
                    {f.note && <span className="note">{f.note}</span>}
                    <span className="kf-resize" title="drag to change the duration" data-testid={`kf-resize-${k + 1}`}
                          onClick={(e) => e.stopPropagation()}
                          onPointerDown={(e) => {
                            e.stopPropagation();
                            e.preventDefault();
                            (e.target as HTMLElement).setPointerCapture(e.pointerId);
                            resizing.current = { frame: k, x0: e.clientX, d0: f.duration_s };
                          }}
                          onPointerMove={(e) => {
                            const r = resizing.current;
                            if (!r) return;
                            const d = Math.max(0.05, Math.round((r.d0 + (e.clientX - r.x0) / scale.current) * 20) / 20);
                            edit((m) => void (m.frames[r.frame].duration_s = Math.min(d, table.max_duration_s)), `${r.frame}:duration`);
                          }}
                          onPointerUp={() => (resizing.current = null)} />
                  </div>
                );
              })}
            </div>
            <div className="kf-playhead" style={{ left: 6 + Math.min(t, total) * scale.current }} />
          </div>
          <div className="kf-frame-tools">
            <span>Frame {sel + 1}:</span>
            <button onClick={addFrame} data-testid="kf-add" title="a new frame after this one, with its pose">+ add</button>
            <button onClick={insertFrame} title="a new frame before this one">insert</button>
            <button onClick={duplicateFrame} title="a copy of this frame after it">duplicate</button>
            <button onClick={deleteFrame} title="delete this frame (Delete)">delete</button>
            <span className="sep" />
            <button onClick={copyFrame} title="copy this frame">copy</button>
            <button onClick={pasteFrame} disabled={clip?.kind !== "frame"} title="replace this frame by the copied one">paste</button>
            <span className="sep" />
            <button onClick={mirrorSel} data-testid="kf-mirror-frame" title="swap left and right in this frame">mirror frame</button>
            <button onClick={mirrorAll} title="swap left and right in every frame">mirror motion</button>
            <span className="sep" />
            <button onClick={() => capture(true)} title={`${testRobot}'s measured joint angles as a new frame`}>capture → new</button>
            <button onClick={() => capture(false)} title={`replace this frame's angles by ${testRobot}'s`}>capture → this</button>
          </div>
          {selFrame && (
            <div className="kf-frame-props">
              <label>duration <input type="number" step="0.05" min="0.01" key={`d${sel}:${selFrame.duration_s}`} defaultValue={selFrame.duration_s}
                                     data-testid="kf-duration" onBlur={(e) => e.target.value !== String(selFrame.duration_s) && setFrameProp("duration_s", e.target.value)}
                                     onKeyDown={(e) => e.key === "Enter" && (e.target as HTMLInputElement).blur()} /> s</label>
              <label>interpolation <select value={selFrame.interpolation} onChange={(e) => setFrameProp("interpolation", e.target.value)}>
                {["linear", "cosine"].map((x) => <option key={x} value={x}>{x}</option>)}</select></label>
              <span className="kf-stiff" title="stiffness from this frame on (0..1); blank: as the frame before">stiffness
                {STIFF_KEYS.map((k) => (
                  <label key={k}>{k}<input type="number" step="0.1" min="0" max="1" key={`s${sel}:${k}:${stiffnessFields(selFrame.stiffness)[k]}`}
                                           defaultValue={stiffnessFields(selFrame.stiffness)[k]} placeholder="–"
                                           onBlur={(e) => setStiffness(k, e.target.value)} /></label>
                ))}
              </span>
              <label className="grow">note <input type="text" value={selFrame.note ?? ""} onChange={(e) => setFrameProp("note", e.target.value)} /></label>
              {[...Object.entries(fieldErrors).filter(([k]) => k.startsWith(`${sel}:duration`) || k.startsWith(`${sel}:stiffness`)).map(([, v]) => v),
                ...problemsAt(sel).filter((p) => !p.joint).map((p) => p.message)].map((msg) => <div key={msg} className="error">{msg}</div>)}
            </div>
          )}
          <div className="kf-joints">
            {table.groups.map((g) => (
              <fieldset key={g.id} className="kf-group" data-group={g.id}>
                <legend>{g.title}
                  <span className="kf-group-actions">
                    <button onClick={() => copyLimb(g)} title={`copy the ${g.title}`}>copy</button>
                    <button onClick={() => pasteLimb(g)} disabled={clip?.kind !== "limb"} title="paste a copied limb (the other side's is mirrored)">paste</button>
                    {g.mirror !== g.id && <button onClick={() => mirrorLimb(g)} data-testid={`kf-mirror-${g.id}`}
                                                  title={`put the ${g.title}, mirrored, onto the other side`}>mirror →</button>}
                  </span>
                </legend>
                {g.joints.map((name) => {
                  const j = table.joints.find((x) => x.name === name)!;
                  const keyed = !!selFrame && name in selFrame.angles_deg;
                  const v = selTarget[name] ?? 0;
                  const err = fieldErrors[`${sel}:${name}`] ?? problemsAt(sel, name)[0]?.message;
                  return (
                    <div key={name} className={`kf-joint ${keyed ? "keyed" : "inherited"} ${err ? "bad" : ""}`} data-joint={name}>
                      <span className="jn" title={keyed ? "set in this frame" : "not set in this frame: holds the previous target"}>{name}</span>
                      <input type="range" min={j.min_deg} max={j.max_deg} step={0.1} value={v}
                             onChange={(e) => setJoint(name, e.target.value)} />
                      <input type="number" step={0.5} min={j.min_deg} max={j.max_deg} key={`${sel}:${name}:${v}`} defaultValue={round(v)}
                             data-testid={`kf-joint-${name}`}
                             onBlur={(e) => {
                               // a refused value goes back to the frame's angle; the message says why
                               if (e.target.value !== String(round(v)) && !setJoint(name, e.target.value)) e.target.value = String(round(v));
                             }}
                             onKeyDown={(e) => e.key === "Enter" && (e.target as HTMLInputElement).blur()} />
                      <span className="lim">{j.min_deg.toFixed(0)}…{j.max_deg.toFixed(0)}°</span>
                      {keyed ? <button className="unkey" title="unset: hold the previous target" onClick={() => unkeyJoint(name)}>×</button> : <span className="unkey" />}
                      {err && <div className="error jerr" data-testid={`kf-error-${name}`}>{err}</div>}
                    </div>
                  );
                })}
              </fieldset>
            ))}
          </div>
          <div className="kf-test">
            <strong>Test in physics</strong>
            <label>robot <select value={testRobot} onChange={(e) => setRobot(e.target.value)}>{robots.map((r) => <option key={r}>{r}</option>)}</select></label>
            <label>start <select value={start} onChange={(e) => setStart(e.target.value)} data-testid="kf-start">
              {(table.starts ?? []).map((s) => <option key={s} value={s}>{s === "front" ? "lying on the front" : s === "back" ? "lying on the back" : s}</option>)}</select></label>
            <button onClick={() => runTrial(false)} data-testid="kf-test" title="play the edited motion on the robot, from the start state">▶ test</button>
            <button onClick={() => runTrial(true)} disabled={!trial?.can_rerun} data-testid="kf-rerun" title="again, from exactly the same start (with the current edits)">↻ run again</button>
            <button onClick={stopTrial} disabled={!trial} title="end the test; the robot runs its own software again">stop</button>
            <TrialReadout trial={trial} />
          </div>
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

function TrialReadout({ trial }: { trial: TrialStatus | null }) {
  if (!trial) return <span className="muted">not tested yet</span>;
  const v = trial.verdict;
  if (!v)
    return <span data-testid="kf-trial-state">{trial.state} {trial.elapsed_s.toFixed(1)} / {trial.total_s.toFixed(1)} s · max tilt {trial.max_tilt_deg.toFixed(0)}° (run {trial.run})</span>;
  const ok = v.upright_end && !v.fell;
  return (
    <span className={`kf-verdict ${ok ? "ok" : "bad"}`} data-testid="kf-verdict">
      {v.upright_end ? "upright at the end" : "down at the end"}{v.fell ? " · fell" : ""} · max tilt {v.max_tilt_deg.toFixed(1)}°
      {v.time_to_upright_s !== null ? ` · upright after ${v.time_to_upright_s.toFixed(2)} s` : ""} · {v.duration_s.toFixed(2)} s motion (run {trial.run}, {trial.start})
      {v.faults?.length ? ` · faults: ${v.faults.join("; ")}` : ""}
    </span>
  );
}
