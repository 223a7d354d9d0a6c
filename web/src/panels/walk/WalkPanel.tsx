// The walk tuner: live parameters, presets and A/B, driving, plots and metrics for the selected robot.
import { useCallback, useEffect, useRef, useState } from "react";
import { claim, inField, usePanelKeys } from "../../keys";
import { useStore } from "../../store";
import Drive from "./Drive";
import Metrics from "./Metrics";
import Params from "./Params";
import Plots from "./Plots";
import Presets from "./Presets";
import "./walk.css";
import { walkApi, type ParamsView, type Schema, type Value } from "./walkApi";

export default function WalkPanel() {
  const robot = useStore((s) => s.selected);
  const tick = useStore((s) => s.status?.tick ?? 0);
  const running = useStore((s) => !!s.status?.running);
  const generation = useStore((s) => s.status?.generation);
  const [schema, setSchema] = useState<Schema | null>(null);
  const [view, setView] = useState<ParamsView | null>(null);
  const [message, setMessage] = useState<{ text: string; error: boolean }>({ text: "", error: false });
  useEffect(() => {
    walkApi.schema().then(setSchema).catch((e) => setMessage({ text: e.message, error: true }));
  }, []);
  const refresh = useCallback(
    () => walkApi.params(robot).then(setView).catch((e) => setMessage({ text: e.message, error: true })),
    [robot],
  );
  // pending -> applied, A/B and presets from other tabs: poll slowly
  useEffect(() => {
    refresh();
  }, [robot, generation, Math.floor(tick / 50)]);
  const act = useCallback(
    async (what: string, fn: () => Promise<unknown>) => {
      try {
        const r: any = await fn();
        if (r && r.values) setView(r as ParamsView);
        else refresh();
        setMessage({ text: r?.message ? `${what}: ${r.message}` : `${what}: ok`, error: false });
        return true;
      } catch (e: any) {
        setMessage({ text: `${what}: ${e.message}`, error: true });
        return false;
      }
    },
    [refresh],
  );
  const change = useCallback(
    async (key: string, value: Value) => {
      try {
        const r = await walkApi.change(robot, { [key]: value });
        setView(r);
        setMessage({ text: r.message, error: false });
        return null;
      } catch (e: any) {
        setMessage({ text: e.message, error: true });
        return e.message as string;
      }
    },
    [robot],
  );
  // B toggles the A/B presets (while focus is in this panel: web/src/keys.ts)
  const root = useRef<HTMLDivElement>(null);
  usePanelKeys(root, (e) => {
    if (inField(e.target) || e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.key.toLowerCase() === "b" && view?.ab.a && view?.ab.b) {
      claim(e);
      act("A/B", () => walkApi.switchAB(robot));
    }
  });
  return (
    <div className="walk" data-testid="walk-panel" ref={root} tabIndex={-1}>
      <div className="walk-head">
        <strong>{robot}</strong>
        <span className="muted">walk tuner</span>
        {view?.pending && <span className="pend" data-testid="params-pending">⏳ change applies at the next step</span>}
        <span className={message.error ? "error walk-msg" : "muted walk-msg"} data-testid="walk-message" title={message.text}>
          {message.text}
        </span>
      </div>
      <div className="walk-body">
        <div className="walk-left">
          {schema ? (
            <Params schema={schema} view={view} onChange={change} onRevert={(keys) => act(keys ? `revert ${keys[0]}` : "revert all", () => walkApi.revert(robot, keys))} />
          ) : (
            <div className="muted">loading the parameter schema…</div>
          )}
        </div>
        <div className="walk-right">
          <Presets robot={robot} view={view} act={act} />
          <div className="walk-controls">
            <Drive robot={robot} view={view} act={act} root={root} />
            <Metrics robot={robot} tick={tick} />
          </div>
          <Plots robot={robot} running={running} />
        </div>
      </div>
    </div>
  );
}
