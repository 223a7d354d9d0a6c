// Metrics of the walking robot from ground truth: achieved speed vs command, falls and time since
// the last fall, step period, odometry drift; the running pattern.
import { useEffect, useState } from "react";
import { walkApi, type Metrics as M } from "./walkApi";

const f = (v: number | null | undefined, d = 2) => (v === null || v === undefined ? "—" : v.toFixed(d));
const deg = (rad: number) => (rad * 180) / Math.PI;

export default function Metrics({ robot, tick }: { robot: string; tick: number }) {
  const [m, setM] = useState<M | null>(null);
  const [error, setError] = useState("");
  useEffect(() => {
    walkApi.metrics(robot).then((x) => {
      setM(x);
      setError("");
    }).catch((e) => setError(e.message));
  }, [robot, Math.floor(tick / 25)]);
  if (!m) return <div className="walk-metrics">{error ? <span className="error">{error}</span> : "…"}</div>;
  const o = m.odometry;
  return (
    <div className="walk-metrics" data-testid="walk-metrics">
      <table>
        <tbody>
          <tr>
            <td>state</td>
            <td data-testid="metric-state" className={m.fallen ? "error" : ""}>
              {m.state}{m.walking ? " · stepping" : ""}{m.fallen ? " · FALLEN" : ""}
            </td>
          </tr>
          <tr title={`ground truth over the last ${m.achieved_window_s} s, in the robot's frame`}>
            <td>speed x</td>
            <td data-testid="metric-speed-x">
              {f(m.achieved[0], 3)} / {f(m.command[0], 3)} m/s
              {m.speed_ratio_x !== null ? <span className="muted"> ({Math.round(m.speed_ratio_x * 100)}%)</span> : null}
            </td>
          </tr>
          <tr>
            <td>speed y</td>
            <td>{f(m.achieved[1], 3)} / {f(m.command[1], 3)} m/s</td>
          </tr>
          <tr>
            <td>turn</td>
            <td>{f(deg(m.achieved[2]), 1)} / {f(deg(m.command[2]), 1)} °/s</td>
          </tr>
          <tr>
            <td>falls</td>
            <td data-testid="metric-falls">
              {m.falls}
              <span className="muted">
                {m.since_last_fall_s !== null ? ` · last ${f(m.since_last_fall_s, 1)} s ago` : " · none"}
              </span>
            </td>
          </tr>
          <tr title="mean interval between the last step starts vs tStep in use">
            <td>step period</td>
            <td data-testid="metric-step">{m.step_period_s === null ? "—" : `${f(m.step_period_s, 3)} s`} <span className="muted">(tStep {f(m.step_period_planned_s, 3)}) · {m.steps} steps</span></td>
          </tr>
          <tr title={o.void ? `odometry drift: ${o.void}` : `walk odometry vs ground truth over the last ${f(o.since_s, 0)} s`}>
            <td>odometry drift</td>
            <td data-testid="metric-odometry">
              {o.error_m === null ? <>— <span className="muted">({o.void})</span></> : (
                <>{f(o.error_m, 3)} m{o.error_pct !== null ? ` (${f(o.error_pct, 1)}% of ${f(o.path_m, 2)} m walked)` : ""}, heading {f(o.heading_error_deg, 1)}°</>
              )}
            </td>
          </tr>
          {m.pattern && (
            <tr>
              <td>pattern</td>
              <td data-testid="metric-pattern">
                {m.pattern.name} {f(m.pattern.elapsed_s, 1)} / {m.pattern.seconds} s · falls {m.pattern.falls}
              </td>
            </tr>
          )}
        </tbody>
      </table>
      <button onClick={() => walkApi.resetMetrics(robot).then(setM)} title="falls and odometry drift from now">
        reset metrics
      </button>
    </div>
  );
}
