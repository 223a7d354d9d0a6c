// Presets in configs/walk/: load, save as a new file or over the current one, the difference
// from the file on disk, and an A/B switch between two presets on the running robot.
import { useEffect, useState } from "react";
import { walkApi, type Diff, type ParamsView, type Preset } from "./walkApi";

type Props = {
  robot: string;
  view: ParamsView | null;
  act: (what: string, fn: () => Promise<ParamsView | unknown>) => Promise<boolean>;
};

function fmt(v: unknown) {
  return typeof v === "number" ? String(Number(v.toPrecision(6))) : String(v);
}

export default function Presets({ robot, view, act }: Props) {
  const [presets, setPresets] = useState<Preset[]>([]);
  const [chosen, setChosen] = useState("default");
  const [name, setName] = useState("");
  const [diff, setDiff] = useState<Diff | null>(null);
  const [a, setA] = useState("default");
  const [b, setB] = useState("");
  const refresh = () => walkApi.presets().then(setPresets).catch(() => {});
  useEffect(() => {
    refresh();
  }, []);
  useEffect(() => {
    if (view?.ab.a) setA(view.ab.a);
    if (view?.ab.b) setB(view.ab.b);
  }, [view?.ab.a, view?.ab.b]);
  useEffect(() => {
    if (diff) walkApi.diff(robot, diff.file).then(setDiff).catch(() => setDiff(null));
  }, [view?.values, robot]);
  const source = view?.source ?? "";
  const options = presets.map((p) => (
    <option key={p.name} value={p.name}>
      {p.name}
    </option>
  ));
  const abActive = view?.ab.active;
  return (
    <div className="walk-presets" data-testid="walk-presets">
      <div className="walk-row">
        <span className="muted">from</span>
        <strong data-testid="preset-source">{source}.toml</strong>
        {view?.changed.length ? <span className="dot">● {view.changed.length} changed</span> : <span className="muted">unchanged</span>}
        <span className="sep" />
        <select data-testid="preset-select" value={chosen} onChange={(e) => setChosen(e.target.value)} onFocus={refresh}>
          {options}
        </select>
        <button data-testid="preset-load" onClick={() => act(`load ${chosen}`, () => walkApi.load(robot, chosen))}
          title="load this preset onto the robot (applies at its next step)">
          Load
        </button>
        <button
          data-testid="preset-diff"
          onClick={() =>
            diff ? setDiff(null) : walkApi.diff(robot, chosen).then(setDiff).catch(() => setDiff(null))
          }
          title="the robot's parameters against this file on disk"
        >
          {diff ? "Hide diff" : "Diff"}
        </button>
      </div>
      <div className="walk-row">
        <input data-testid="preset-name" placeholder="new preset name" value={name} pattern="[A-Za-z0-9][A-Za-z0-9_-]*"
          onChange={(e) => setName(e.target.value)} />
        <button
          data-testid="preset-save-as"
          disabled={!name}
          onClick={async () => {
            if (await act(`save ${name}.toml`, () => walkApi.save(robot, name, false))) {
              setName("");
              refresh();
            }
          }}
        >
          Save as
        </button>
        <button
          data-testid="preset-save-over"
          disabled={!source}
          onClick={async () => {
            if (!confirm(`Overwrite configs/walk/${source}.toml? (the previous version is kept as ${source}.toml.bak)`)) return;
            // the version this tab listed: a save by another tab (or on disk) since then is a conflict
            const base = presets.find((p) => p.name === source)?.version;
            const saved = await act(`save over ${source}.toml`, async () => {
              try {
                return await walkApi.save(robot, source, true, base);
              } catch (e: any) {
                if (e.status !== 409 || !confirm(`${e.message}. Save the robot's parameters over it anyway?`)) throw e;
                return walkApi.save(robot, source, true, base, true);
              }
            });
            if (saved) refresh();
          }}
          title="write the robot's parameters over the file they came from (keeps .bak)"
        >
          Save over {source}
        </button>
        <span className="sep" />
        <span className="ab" data-testid="ab">
          <select data-testid="ab-a" value={a} onChange={(e) => setA(e.target.value)} onFocus={refresh}>
            <option value="">A…</option>
            {options}
          </select>
          <button
            data-testid="ab-switch"
            className={abActive ? `ab-on ab-${abActive}` : ""}
            disabled={!a || !b}
            onClick={() =>
              act("A/B", async () => {
                if (view?.ab.a !== a || view?.ab.b !== b) await walkApi.setAB(robot, a, b);
                return walkApi.switchAB(robot);
              })
            }
            title="apply the other preset at the next step (key: B)"
          >
            <span className={abActive === "a" ? "on" : ""}>A</span>⇄<span className={abActive === "b" ? "on" : ""}>B</span>
          </button>
          <select data-testid="ab-b" value={b} onChange={(e) => setB(e.target.value)} onFocus={refresh}>
            <option value="">B…</option>
            {options}
          </select>
          <span data-testid="ab-active" className="muted">
            {abActive ? `${abActive.toUpperCase()} = ${view?.ab[abActive]}` : ""}
          </span>
        </span>
      </div>
      {diff && (
        <table className="walk-diff" data-testid="diff-table">
          <thead>
            <tr>
              <th>parameter</th>
              <th>robot</th>
              <th>{diff.file}.toml</th>
            </tr>
          </thead>
          <tbody>
            {diff.differences.length === 0 && (
              <tr>
                <td colSpan={3} className="muted">
                  no difference from {diff.file}.toml on disk
                </td>
              </tr>
            )}
            {diff.differences.map((d) => (
              <tr key={d.key}>
                <td>{d.key}</td>
                <td>{fmt(d.active)}</td>
                <td>{fmt(d.file)}</td>
              </tr>
            ))}
          </tbody>
        </table>
      )}
    </div>
  );
}
