// Live plots (uPlot) of the walk: COM and ZMP against the support foot, foot lift, torso attitude,
// gyro, commanded vs achieved velocity; a dashed marker at every parameter change. Rolling window
// while live; pause to zoom (drag on a plot; double-click to zoom out).
import { useEffect, useRef, useState } from "react";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { Rolling } from "./series";
import { walkApi } from "./walkApi";

type SeriesDef = [field: string, label: string, color: string, dash?: boolean];
type PlotDef = { id: string; title: string; series: SeriesDef[] };

export const PLOTS: PlotDef[] = [
  { id: "com-x", title: "x in the support foot (m): COM, ZMP, ZMP target", series: [
    ["comX", "COM", "#3ba7f0"], ["zmpX", "ZMP", "#f0a03b"], ["supportX", "target", "#9aa0a6", true]] },
  { id: "com-y", title: "y in the support foot (m): COM, ZMP, ZMP target", series: [
    ["comY", "COM", "#3ba7f0"], ["zmpY", "ZMP", "#f0a03b"], ["supportY", "target", "#9aa0a6", true]] },
  { id: "lift", title: "foot lift (m)", series: [["zLeft", "left", "#5fd35f"], ["zRight", "right", "#f05aa8"]] },
  { id: "torso", title: "torso attitude, ground truth (deg)", series: [["roll", "roll", "#e0d050"], ["pitch", "pitch", "#b07cf0"]] },
  { id: "gyro", title: "gyro in the support foot frame (deg/s)", series: [["gyroRoll", "roll rate", "#e0d050"], ["gyroPitch", "pitch rate", "#b07cf0"]] },
  { id: "vel", title: "velocity (m/s): command, step, achieved (ground truth)", series: [
    ["cmdX", "cmd x", "#3ba7f0", true], ["stepX", "step x", "#7fc4f5"], ["achX", "achieved x", "#1f6fd0"],
    ["cmdY", "cmd y", "#f0a03b", true], ["achY", "achieved y", "#c0701b"]] },
  { id: "turn", title: "turn rate (deg/s): command, achieved", series: [
    ["cmdA", "cmd", "#5fd35f", true], ["achA", "achieved", "#2f9d2f"]] },
];

type Marker = { t: number; text: string };
// lower plots in a narrower slot, so more of them are in view beside the parameters
const plotHeight = (width: number) => (width < 700 ? 100 : 130);

function markerPlugin(markers: { current: Marker[] }): uPlot.Plugin {
  return {
    hooks: {
      draw: (u) => {
        const ctx = u.ctx;
        const { left, top, width, height } = u.bbox;
        ctx.save();
        ctx.strokeStyle = "#ff6b6b";
        ctx.fillStyle = "#ff9b9b";
        ctx.setLineDash([4, 3]);
        ctx.lineWidth = 1;
        ctx.font = `${10 * devicePixelRatio}px system-ui`;
        ctx.textAlign = "left";
        ctx.textBaseline = "alphabetic";
        for (const m of markers.current) {
          const x = u.valToPos(m.t, "x", true);
          if (x < left || x > left + width) continue;
          ctx.beginPath();
          ctx.moveTo(x, top);
          ctx.lineTo(x, top + height);
          ctx.stroke();
          ctx.fillText(m.text.length > 40 ? m.text.slice(0, 39) + "…" : m.text, x + 3, top + 11 * devicePixelRatio);
        }
        ctx.restore();
      },
    },
  };
}

function Plot({ def, buf, markers, live, windowS, version }: {
  def: PlotDef; buf: Rolling; markers: { current: Marker[] }; live: boolean; windowS: number; version: number;
}) {
  const el = useRef<HTMLDivElement>(null);
  const plot = useRef<uPlot | null>(null);
  useEffect(() => {
    const div = el.current!;
    const opts: uPlot.Options = {
      width: Math.max(200, div.clientWidth),
      height: plotHeight(div.clientWidth),
      title: def.title,
      cursor: { sync: { key: "walk" }, drag: { x: true, y: false } },
      legend: { show: true, live: true },
      scales: { x: { time: false } },
      axes: [
        { stroke: "#8a919c", grid: { stroke: "#2a2e36" }, ticks: { stroke: "#2a2e36" }, size: 28 },
        { stroke: "#8a919c", grid: { stroke: "#2a2e36" }, ticks: { stroke: "#2a2e36" }, size: 50 },
      ],
      series: [
        { label: "t (s)", value: (_u, v) => (v == null ? "—" : v.toFixed(2)) },
        ...def.series.map(([, label, color, dash]) => ({
          label, stroke: color, width: 1.4, dash: dash ? [5, 4] : undefined,
          value: (_u: uPlot, v: number | null) => (v == null ? "—" : Number(v.toPrecision(3)).toString()),
        })),
      ],
      plugins: [markerPlugin(markers)],
    };
    const u = new uPlot(opts, [[], ...def.series.map(() => [])], div);
    plot.current = u;
    const ro = new ResizeObserver(() => u.setSize({ width: Math.max(200, div.clientWidth), height: plotHeight(div.clientWidth) }));
    ro.observe(div);
    return () => {
      ro.disconnect();
      u.destroy();
      plot.current = null;
    };
  }, [def]);
  useEffect(() => {
    const u = plot.current;
    if (!u || !live) return;
    const t = buf.column("t");
    // copies: the buffer keeps growing, a paused plot must keep what it shows
    u.setData([t.slice(), ...def.series.map(([f]) => buf.column(f).slice())] as uPlot.AlignedData, false);
    const end = t.length ? t[t.length - 1] : 0;
    u.setScale("x", { min: end - windowS, max: end });
    el.current!.dataset.points = String(t.length);
  }, [version, live, windowS]);
  return <div ref={el} className="walk-plot" data-plot={def.id} data-points="0" />;
}

export default function Plots({ robot, running }: { robot: string; running: boolean }) {
  const buf = useRef(new Rolling(60));
  const markers = useRef<Marker[]>([]);
  const [version, setVersion] = useState(0);
  const [live, setLive] = useState(true);
  const [windowS, setWindowS] = useState(10);
  const [error, setError] = useState("");
  useEffect(() => {
    buf.current.clear();
    markers.current = [];
    let stop = false;
    let timer = 0;
    const poll = async () => {
      try {
        const s = await walkApi.samples(robot, buf.current.lastTick);
        if (stop) return;
        if (s.restart) buf.current.clear();
        buf.current.append(s.columns);
        buf.current.lastTick = s.last_tick;
        markers.current = s.markers;
        setError("");
        if (s.columns.t?.length || s.restart) setVersion((x) => x + 1);
      } catch (e: any) {
        setError(e.message);
      }
      if (!stop) timer = window.setTimeout(poll, 100);
    };
    poll();
    return () => {
      stop = true;
      clearTimeout(timer);
    };
  }, [robot]);
  return (
    <div className="walk-plots" data-testid="walk-plots" data-samples={buf.current.length}>
      <div className="walk-row">
        <button data-testid="plots-pause" onClick={() => setLive(!live)} title="pause the plots to zoom (drag); double-click zooms out">
          {live ? "❚❚ pause plots" : "▶ live"}
        </button>
        <select value={windowS} onChange={(e) => setWindowS(Number(e.target.value))} title="rolling window">
          {[5, 10, 20, 60].map((w) => (
            <option key={w} value={w}>
              last {w} s
            </option>
          ))}
        </select>
        <span className="muted">
          {buf.current.length} samples{!running ? " · simulation paused" : ""}
          {!live ? " · paused: drag to zoom, double-click to zoom out" : ""}
        </span>
        {error && <span className="error">{error}</span>}
      </div>
      {PLOTS.map((p) => (
        <Plot key={p.id} def={p} buf={buf.current} markers={markers} live={live} windowS={windowS} version={version} />
      ))}
    </div>
  );
}
