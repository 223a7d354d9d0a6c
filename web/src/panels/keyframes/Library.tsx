// The keyframe editor's library: the motions in keyframes/ (GET /api/keyframes) with open, New,
// New from pose, duplicate, rename and delete. What is open and edited is the container's
// (Keyframes.tsx); this asks (in-app dialogs, web/src/dialog.tsx) before discarding unsaved
// changes or deleting, and tells it what happened. Rename starts from the current name.
import { useEffect, useState } from "react";
import { useDialog } from "../../dialog";
import { kfApi, rememberVersion, type Problem } from "./api";
import { normalise, type Motion } from "./model";

type Summary = { name: string; description: string; frames: number; duration_s: number; problems: string[] };
/** A motion to edit: `saved` is its JSON as on disk ("" = never saved). */
export type Opened = { motion: Motion; saved: string; isNew: boolean; problems?: Problem[] };

const NAME_RE = /^[A-Za-z0-9_-]{1,64}$/;

const nameProblem = (n: string) => (NAME_RE.test(n) ? null : `"${n}" is not a motion name: use 1-64 letters, digits, _ or -`);

type Props = {
  current: Motion | null;
  dirty: boolean;
  testRobot: string;
  version: number; // changes when the list must be read again (after a save)
  onOpen: (o: Opened) => void;
  onRenamed: (m: Motion) => void; // the open motion was renamed (its edits were saved)
  onDeleted: () => void; // the open motion was deleted
  info: (text: string) => void;
  fail: (e: unknown) => void;
};

export default function Library({ current, dirty, testRobot, version, onOpen, onRenamed, onDeleted, info, fail }: Props) {
  const [library, setLibrary] = useState<Summary[]>([]);
  const [dialog, ask] = useDialog();
  const askName = (message: string, suggestion: string, ok: string) => ask.prompt(message, suggestion, nameProblem, { ok });
  const refresh = () => kfApi<Summary[]>("GET", "/api/keyframes").then(setLibrary).catch(fail);
  useEffect(() => void refresh(), [version]); // eslint-disable-line

  const confirmDiscard = async () =>
    !dirty || ask.confirm(`"${current?.name}" has unsaved changes. Discard them?`, { ok: "Discard", danger: true });

  const open = async (name: string) => {
    if (!(await confirmDiscard())) return;
    try {
      const r = await kfApi("GET", `/api/keyframes/${name}`);
      rememberVersion(name, r.version);
      // a broken file opens for fixing: what it lacks is filled in, and it counts as changed
      onOpen({ motion: normalise(r.motion, name), saved: JSON.stringify(r.motion), isNew: false, problems: r.problems });
      info(`opened ${name}`);
    } catch (e) {
      fail(e);
    }
  };

  const create = async (source: "stand" | "current") => {
    if (!(await confirmDiscard())) return;
    const name = await askName(source === "stand" ? "Name of the new motion (starts from the stand pose):"
      : `Name of the new motion (starts from ${testRobot}'s current pose):`, "new_motion", "Create");
    if (!name) return;
    try {
      const r = await kfApi("GET", `/api/keyframes/new?name=${name}&source=${source}&robot=${testRobot}`);
      onOpen({ motion: r.motion, saved: "", isNew: true });
      info(`new motion ${name}: not saved yet`);
    } catch (e) {
      fail(e);
    }
  };

  const act = async (kind: "duplicate" | "rename" | "delete", name: string) => {
    try {
      if (kind === "delete") {
        if (!(await ask.confirm(`Delete the motion "${name}"? (its last version stays as ${name}.toml.bak)`,
                                { ok: "Delete", danger: true }))) return;
        await kfApi("DELETE", `/api/keyframes/${name}`);
        if (current?.name === name) onDeleted();
        info(`deleted ${name}`);
      } else {
        if (kind === "rename" && current?.name === name && dirty) {
          await ask.alert(`"${name}" has unsaved changes: save or discard them before renaming it.`);
          return;
        }
        const n = kind === "rename"
          ? await askName(`Rename "${name}" to:`, name, "Rename")
          : await askName(`Name of the copy of "${name}":`, `${name}_copy`, "Duplicate");
        if (kind === "rename" && n === name) return;
        if (!n) return;
        await kfApi("POST", `/api/keyframes/${name}/${kind}`, { new_name: n });
        if (kind === "rename") rememberVersion(name, null);
        info(`${kind === "rename" ? "renamed" : "copied"} ${name} → ${n}`);
        if (kind === "rename" && current?.name === name) onRenamed({ ...current, name: n });
      }
      refresh();
    } catch (e) {
      fail(e);
    }
  };

  return (
    <aside className="kf-library">
      {dialog}
      <div className="kf-lib-actions">
        <button onClick={() => create("stand")} title="a new motion starting from the stand pose">New</button>
        <button onClick={() => create("current")} title={`a new motion from ${testRobot}'s current joint angles`}>New from pose</button>
      </div>
      <ul data-testid="kf-library">
        {library.map((m) => (
          <li key={m.name} className={current?.name === m.name ? "current" : ""} data-motion={m.name}>
            <button className="kf-open" onClick={() => open(m.name)} title={m.description || m.name}>
              <span className="n">{m.name}</span>
              <span className="muted"> {m.problems.length ? "⚠ invalid" : `${m.frames} fr · ${m.duration_s.toFixed(1)} s`}</span>
            </button>
            <span className="kf-lib-item-actions">
              <button title="duplicate" onClick={() => act("duplicate", m.name)}>dup</button>
              <button title="rename" onClick={() => act("rename", m.name)}>ren</button>
              <button title="delete (asks first)" onClick={() => act("delete", m.name)} className="del">del</button>
            </span>
          </li>
        ))}
      </ul>
    </aside>
  );
}
