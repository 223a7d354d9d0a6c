// The keyframe editor's test in physics: plays the edited motion (saved or not) on a robot of the
// scene from a start state, live (POST /api/keyframes/trial), polls its progress and shows the
// verdict of sim.motion_trial. "Run again" replays the current edits from the same world snapshot;
// "stop" gives the robot back to its software and keeps the readout (the verdict, if there was one).
// The server leaves the simulation paused or playing as the trial found it. useTrial keeps the state in the container, so a
// trial's readout outlives closing the motion.
import { useEffect, useState } from "react";
import { ApiError, kfApi, type Problem } from "./api";
import type { Motion } from "./model";

type TrialStatus = {
  robot: string; start: string; motion: string; state: string; run: number; elapsed_s: number; total_s: number;
  max_tilt_deg: number; can_rerun: boolean; verdict: any;
  released?: boolean; // stopped here: the robot runs its own software again
};
export type TrialControl = ReturnType<typeof useTrial>;

export function useTrial(onProblems: (p: Problem[]) => void, info: (text: string) => void, fail: (e: unknown) => void) {
  const [start, setStart] = useState("standing");
  const [trial, setTrial] = useState<TrialStatus | null>(null);

  const run = async (motion: Motion, robot: string, again: boolean) => {
    try {
      const r = again
        ? await kfApi("POST", "/api/keyframes/trial/rerun", { motion })
        : await kfApi("POST", "/api/keyframes/trial", { robot, start, motion });
      setTrial(r);
    } catch (e) {
      if (e instanceof ApiError && e.problems.length) onProblems(e.problems);
      fail(e);
    }
  };
  const stop = async (robot: string) => {
    try {
      const r = await kfApi("POST", "/api/keyframes/trial/stop");
      // the readout stays: the verdict of a finished trial, or how far a stopped one got
      setTrial((t) => {
        const last = (r.trial as TrialStatus | null) ?? t;
        return last ? { ...last, can_rerun: false, released: true } : null;
      });
      info(`${robot} runs its software again`);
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

  return { start, setStart, trial, run, stop };
}

type Props = {
  control: TrialControl;
  motion: Motion;
  robots: string[];
  testRobot: string;
  setRobot: (r: string) => void;
  starts: string[];
};

export default function Trial({ control: c, motion, robots, testRobot, setRobot, starts }: Props) {
  return (
    <div className="kf-test">
      <strong>Test in physics</strong>
      <label>robot <select value={testRobot} onChange={(e) => setRobot(e.target.value)}>{robots.map((r) => <option key={r}>{r}</option>)}</select></label>
      <label>start <select value={c.start} onChange={(e) => c.setStart(e.target.value)} data-testid="kf-start">
        {starts.map((s) => <option key={s} value={s}>{s === "front" ? "lying on the front" : s === "back" ? "lying on the back" : s}</option>)}</select></label>
      <button onClick={() => c.run(motion, testRobot, false)} data-testid="kf-test" title="play the edited motion on the robot, from the start state">▶ test</button>
      <button onClick={() => c.run(motion, testRobot, true)} disabled={!c.trial?.can_rerun} data-testid="kf-rerun" title="again, from exactly the same start (with the current edits)">↻ run again</button>
      <button onClick={() => c.stop(testRobot)} disabled={!c.trial || c.trial.released} data-testid="kf-stop" title="end the test; the robot runs its own software again (the verdict stays)">stop</button>
      <TrialReadout trial={c.trial} />
    </div>
  );
}

function TrialReadout({ trial }: { trial: TrialStatus | null }) {
  if (!trial) return <span className="muted">not tested yet</span>;
  const v = trial.verdict;
  const back = trial.released ? <span className="muted"> · {trial.robot} runs its software again</span> : null;
  if (!v)
    return <span data-testid="kf-trial-state">{trial.state} {trial.elapsed_s.toFixed(1)} / {trial.total_s.toFixed(1)} s · max tilt {trial.max_tilt_deg.toFixed(0)}° (run {trial.run}){back}</span>;
  const ok = v.upright_end && !v.fell;
  return (
    <span className={`kf-verdict ${ok ? "ok" : "bad"}`} data-testid="kf-verdict">
      {v.upright_end ? "upright at the end" : "down at the end"}{v.fell ? " · fell" : ""} · max tilt {v.max_tilt_deg.toFixed(1)}°
      {v.time_to_upright_s !== null ? ` · upright after ${v.time_to_upright_s.toFixed(2)} s` : ""} · {v.duration_s.toFixed(2)} s motion (run {trial.run}, {trial.start})
      {v.faults?.length ? ` · faults: ${v.faults.join("; ")}` : ""}
      {back}
    </span>
  );
}
