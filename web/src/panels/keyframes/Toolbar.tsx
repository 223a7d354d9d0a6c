// The keyframe editor's toolbar (name, ● unsaved, save, undo/redo, play/loop and the time, the
// ghost's options, where the preview starts) and the motion's description below it.
import type { GhostBase } from "./ghost";
import type { Edit } from "./history";
import type { Motion } from "./model";

export type PreviewFrom = "stand" | "frame1";

type Props = {
  motion: Motion;
  dirty: boolean;
  onSave: () => void;
  canUndo: boolean;
  canRedo: boolean;
  onUndo: () => void;
  onRedo: () => void;
  playing: boolean;
  onPlay: () => void;
  loop: boolean;
  setLoop: (on: boolean) => void;
  t: number;
  total: number;
  playFrame: number;
  ghostOn: boolean;
  setGhostOn: (on: boolean) => void;
  ghostBase: GhostBase;
  setGhostBase: (b: GhostBase) => void;
  onView: () => void;
  previewFrom: PreviewFrom;
  setPreviewFrom: (p: PreviewFrom) => void;
  edit: Edit;
};

export default function Toolbar(p: Props) {
  const { motion, t, total } = p;
  return (
    <>
      <div className="kf-toolbar">
        <strong data-testid="kf-title">{motion.name}{p.dirty && <span className="kf-dirty" title="unsaved changes"> ●</span>}</strong>
        <button onClick={p.onSave} data-testid="kf-save" title="save (Ctrl+S)" className={p.dirty ? "primary" : ""}>Save</button>
        <button onClick={p.onUndo} disabled={!p.canUndo} title="undo (Ctrl+Z)" data-testid="kf-undo">↶</button>
        <button onClick={p.onRedo} disabled={!p.canRedo} title="redo (Ctrl+Shift+Z)">↷</button>
        <span className="sep" />
        <button onClick={p.onPlay} data-testid="kf-play" title="play / pause (space)">{p.playing ? "❚❚" : "▶"}</button>
        <label title="loop the preview"><input type="checkbox" checked={p.loop} onChange={(e) => p.setLoop(e.target.checked)} /> loop</label>
        <span className="kf-time" data-testid="kf-time">{Math.min(t, total).toFixed(2)} / {total.toFixed(2)} s · frame {p.playFrame + 1}/{motion.frames.length}</span>
        <span className="sep" />
        <label title="the kinematic ghost in the 3D view"><input type="checkbox" checked={p.ghostOn} onChange={(e) => p.setGhostOn(e.target.checked)} data-testid="kf-ghost" /> ghost</label>
        <select value={p.ghostBase} onChange={(e) => p.setGhostBase(e.target.value as GhostBase)} title="how the ghost rests on the carpet">
          <option value="feet">on its feet</option>
          <option value="front">lying on the front</option>
          <option value="back">lying on the back</option>
        </select>
        <button onClick={p.onView} title="point the 3D view at the ghost and the robot">view</button>
        <select value={p.previewFrom} onChange={(e) => p.setPreviewFrom(e.target.value as PreviewFrom)}
                title="where the preview starts (on the robot, the first frame starts from the measured joints)">
          <option value="stand">preview from the stand pose</option>
          <option value="frame1">preview from frame 1</option>
        </select>
      </div>
      <div className="kf-desc">
        <input type="text" value={motion.description} placeholder="description" data-testid="kf-description"
               onChange={(e) => p.edit((m) => void (m.description = e.target.value), "description")} />
      </div>
    </>
  );
}
