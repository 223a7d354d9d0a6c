// The robots of the scene by team; click to select.
import { useEffect, useState } from "react";
import { api } from "../../api";
import { selectRobot, useStore } from "../../store";
import "./robots.css";

type Robot = { id: string; team: string; number: number; x_m: number; y_m: number; yaw_deg: number; upright: number };

export default function Robots() {
  const selected = useStore((s) => s.selected);
  const generation = useStore((s) => s.status?.generation);
  const tick = useStore((s) => s.status?.tick);
  const [robots, setRobots] = useState<Robot[]>([]);
  useEffect(() => {
    api<Robot[]>("GET", "/api/robots").then(setRobots).catch(() => {});
  }, [generation, Math.floor((tick ?? 0) / 50)]);
  return (
    <div className="robots">
      {["blue", "red"].map((team) => (
        <div key={team} className={`team ${team}`}>
          <h3>{team}</h3>
          {robots
            .filter((r) => r.team === team)
            .map((r) => (
              <button
                key={r.id}
                className={r.id === selected ? "robot selected" : "robot"}
                onClick={() => selectRobot(r.id)}
                data-robot={r.id}
                title={`(${r.x_m.toFixed(2)}, ${r.y_m.toFixed(2)}) m, ${r.yaw_deg.toFixed(0)}°`}
              >
                <span className="num">{r.number}</span> {r.number === 1 ? "goalkeeper" : "player"}
                {r.upright < 0.5 && <span className="fallen"> fallen</span>}
              </button>
            ))}
        </div>
      ))}
    </div>
  );
}
