// The keyframe editor's frame editor: frame tools (add, insert, duplicate, delete, copy/paste,
// mirror, capture), the selected frame's duration, interpolation, stiffness and note, and a slider
// and a number per joint, by limb (copy/paste/mirror a limb). Values are checked here against the
// joint table's limits; a refused value is not applied and the reason shows at the field.
import type { Dispatch, SetStateAction } from "react";
import { kfApi, type Problem } from "./api";
import type { Edit } from "./history";
import {
  clone, mirrorFrame, mirrorLimbOnto, ordered, round, stiffnessFields, stiffnessFrom, STIFF_KEYS,
  type Frame, type GroupInfo, type JointTable, type Motion, type Pose,
} from "./model";

export type Clip = { kind: "frame"; frame: Frame } | { kind: "limb"; group: string; angles: Record<string, number> };
export type FieldErrors = Record<string, string>; // by `${frame}:${joint or field}`

type Props = {
  motion: Motion;
  table: JointTable;
  sel: number;
  targets: Pose[]; // each frame's full pose
  startPose: Pose;
  edit: Edit;
  fieldErrors: FieldErrors;
  setFieldErrors: Dispatch<SetStateAction<FieldErrors>>;
  problemsAt: (frame: number, joint?: string) => Problem[];
  clip: Clip | null; // the container's, so it survives opening another motion
  setClip: (c: Clip) => void;
  testRobot: string;
  showSel: () => void; // show the selected frame's pose (after changing it)
  goFrameLater: (frame: number) => void; // select a frame once the edit is rendered
  deleteFrame: () => void;
  info: (text: string) => void;
  error: (text: string) => void;
  fail: (e: unknown) => void;
};

export default function JointEditor(p: Props) {
  const { motion, table, sel, targets: tg, startPose, edit, fieldErrors, setFieldErrors, problemsAt, clip, setClip,
    testRobot, goFrameLater, info } = p;
  const nFrames = motion.frames.length;
  const selFrame = motion.frames[Math.min(sel, nFrames - 1)];
  const selTarget = tg[Math.min(sel, nFrames - 1)] ?? startPose;

  // ------------------------------------------------------------ values
  const setJoint = (joint: string, text: string): boolean => {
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
    }, key); // one key per frame and joint: one slider drag is one undo step
    p.showSel();
    return true;
  };

  const unkeyJoint = (joint: string) =>
    edit((m) => {
      delete m.frames[sel].angles_deg[joint];
    });

  const setFrameProp = (prop: "duration_s" | "interpolation" | "note", value: any) => {
    if (prop === "duration_s") {
      const v = Number(value);
      const max = table.max_duration_s ?? 60;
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

  // ------------------------------------------------------------ frames
  const fullFrame = (k: number, duration = 0.5): Frame => ({
    duration_s: duration, interpolation: "cosine", angles_deg: ordered({ ...(tg[k] ?? startPose) }, table),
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

  // ------------------------------------------------------------ clipboard, mirror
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
    if (clip?.kind !== "limb") return;
    // pasting a limb onto the other side mirrors it
    const angles = clip.group === g.id ? clip.angles
      : clip.group === g.mirror ? mirrorLimbOnto({ duration_s: 1, interpolation: "linear", angles_deg: {} },
        table.groups.find((x) => x.id === clip.group)!, clip.angles, table).angles_deg : null;
    if (!angles) return p.error(`cannot paste the ${clip.group} onto the ${g.title}`);
    edit((m) => void (m.frames[sel].angles_deg = ordered({ ...m.frames[sel].angles_deg, ...angles }, table)));
  };
  const mirrorLimb = (g: GroupInfo) => {
    if (g.mirror === g.id) return;
    edit((m) => void (m.frames[sel] = mirrorLimbOnto(m.frames[sel], g, selTarget, table)));
    info(`${g.title} mirrored onto the ${table.groups.find((x) => x.id === g.mirror)?.title}`);
  };
  const mirrorSel = () => edit((m) => void (m.frames[sel] = mirrorFrame(m.frames[sel], table)));
  const mirrorAll = () => edit((m) => void (m.frames = m.frames.map((f) => mirrorFrame(f, table))));

  // ------------------------------------------------------------ capture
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
      p.fail(e);
    }
  };

  return (
    <>
      <div className="kf-frame-tools">
        <span>Frame {sel + 1}:</span>
        <button onClick={addFrame} data-testid="kf-add" title="a new frame after this one, with its pose">+ add</button>
        <button onClick={insertFrame} title="a new frame before this one">insert</button>
        <button onClick={duplicateFrame} title="a copy of this frame after it">duplicate</button>
        <button onClick={p.deleteFrame} title="delete this frame (Delete)">delete</button>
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
            ...problemsAt(sel).filter((q) => !q.joint).map((q) => q.message)].map((msg) => <div key={msg} className="error">{msg}</div>)}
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
    </>
  );
}
