// The selected robot's cameras. A robot that runs vision: what its vision saw (vision/<robot>/<camera>): the
// YUYV image, label A or B blended over it, its detections and rejected candidates, the camera it uses now;
// freeze (the simulation goes on), step through the kept frames, hover a pixel for Y, U, V, LUT index, label.
// Any other robot: its top and bottom camera as JPEGs (camera/<robot>/<camera>). A scene change (a new
// generation) clears the images: nothing of the previous scene stays on screen.
import { useCallback, useEffect, useRef, useState } from "react";
import { api } from "../../api";
import { useStore } from "../../store";
import { stream } from "../../stream";
import FrameView, { DEFAULT_LAYERS, type Layers } from "./FrameView";
import { frameRejections, fromMessage, fromStream, labelNames, type PixelInfo, type VisionFrame } from "./visionFrame";
import "./cameras.css";

const WAITING = "waiting for the first image…";
const RATES = [1, 5, 10, 30];

function CameraView({ robot, camera, generation }: { robot: string; camera: "top" | "bottom"; generation: number }) {
  const img = useRef<HTMLImageElement>(null);
  const [info, setInfo] = useState(WAITING);
  useEffect(() => {
    let url = "";
    if (img.current) {
      img.current.removeAttribute("src");
      delete img.current.dataset.tick;
    }
    img.current?.setAttribute("data-generation", String(generation));
    setInfo(WAITING);
    const off = stream.subscribe(
      `camera/${robot}/${camera}`,
      (h, payload) => {
        if (!payload || !img.current) return;
        const next = URL.createObjectURL(new Blob([payload], { type: "image/jpeg" }));
        img.current.src = next;
        if (url) URL.revokeObjectURL(url);
        url = next;
        img.current.dataset.tick = String(h.tick);
        setInfo(`${h.width}×${h.height} · t = ${h.sim_time_s.toFixed(2)} s`);
      },
      10,
    );
    return () => {
      off();
      if (url) URL.revokeObjectURL(url);
    };
  }, [robot, camera, generation]);
  return (
    <figure className="camera">
      <figcaption>
        {robot} {camera} <span className="muted">{info}</span>
      </figcaption>
      <img ref={img} alt={`${robot} ${camera} camera`} data-testid={`camera-${camera}`} />
    </figure>
  );
}

export function pixelText(p: PixelInfo | null): string {
  if (!p) return "hover the image: Y U V, LUT index, label";
  const a = labelNames(p.labelA).join("+") || "none";
  return `(${p.x}, ${p.y}) Y ${p.Y} U ${p.U} V ${p.V} · LUT ${p.index} · label A ${a} · B ${labelNames(p.labelB).join("+") || "none"}`;
}

export function LayerControls({ layers, set }: { layers: Layers; set: (l: Layers) => void }) {
  return (
    <span className="layers">
      <label>
        <input type="checkbox" checked={layers.image} data-testid="layer-image"
          onChange={(e) => set({ ...layers, image: e.target.checked })} /> image
      </label>
      <select value={layers.label} data-testid="layer-label" title="label image over the camera image"
        onChange={(e) => set({ ...layers, label: e.target.value as Layers["label"] })}>
        <option value="none">no labels</option>
        <option value="A">label A</option>
        <option value="B">label B</option>
      </select>
      <input type="range" min={0} max={1} step={0.05} value={layers.blend} title="label blend" data-testid="layer-blend"
        onChange={(e) => set({ ...layers, blend: Number(e.target.value) })} />
      <label>
        <input type="checkbox" checked={layers.overlays} data-testid="layer-overlays"
          onChange={(e) => set({ ...layers, overlays: e.target.checked })} /> detections
      </label>
      <label>
        <input type="checkbox" checked={layers.rejected} data-testid="layer-rejected"
          onChange={(e) => set({ ...layers, rejected: e.target.checked })} /> rejected
      </label>
    </span>
  );
}

function VisionView({ robot, generation }: { robot: string; generation: number }) {
  const [camera, setCamera] = useState<"any" | "top" | "bottom">("any");
  const [rate, setRate] = useState(5);
  const [layers, setLayers] = useState<Layers>(DEFAULT_LAYERS);
  const [live, setLive] = useState<VisionFrame | null>(null);
  const [shown, setShown] = useState<VisionFrame | null>(null);
  const [frozen, setFrozen] = useState<number[] | null>(null); // seq of the frozen frames
  const [pixel, setPixel] = useState<PixelInfo | null>(null);
  const [msg, setMsg] = useState("");
  useEffect(() => {
    setLive(null);
    setShown(null);
    setFrozen(null);
    return stream.subscribe(`vision/${robot}/${camera}`, (h, payload) => payload && setLive(fromStream(h, payload)), rate);
  }, [robot, camera, rate, generation]);
  const frame = frozen ? shown : live;
  const show = useCallback(
    async (seq: number) => {
      try {
        const res = await fetch(`/api/robots/${robot}/vision/frames/${seq}`);
        if (!res.ok) throw new Error((await res.json()).detail);
        setShown(fromMessage(await res.arrayBuffer()));
      } catch (e: any) {
        setMsg(String(e.message ?? e));
      }
    },
    [robot],
  );
  const freeze = async () => {
    if (frozen) {
      setFrozen(null);
      api("POST", `/api/robots/${robot}/vision/unfreeze`).catch(() => {});
      return;
    }
    try {
      const frames: any[] = await api("POST", `/api/robots/${robot}/vision/freeze`);
      const seqs = frames.filter((f) => camera === "any" || f.camera === camera).map((f) => f.seq);
      setFrozen(seqs);
      setShown(live);
      setMsg(`frozen: ${seqs.length} frames kept; the simulation goes on`);
    } catch (e: any) {
      setMsg(e.message);
    }
  };
  const step = (d: number) => {
    if (!frozen || !shown) return;
    const i = frozen.indexOf(shown.header.seq);
    const j = Math.max(0, Math.min(frozen.length - 1, (i < 0 ? frozen.length - 1 : i) + d));
    show(frozen[j]);
  };
  const setCommand = (command: string) =>
    api("POST", `/api/robots/${robot}/vision/camera`, { command }).then(() => setMsg(`${robot} uses: ${command}`), (e) => setMsg(e.message));
  const h = frame?.header;
  const whole = h ? frameRejections(h) : [];
  return (
    <div className="vision">
      <div className="bar">
        <select value={camera} onChange={(e) => setCamera(e.target.value as any)} data-testid="vision-camera" title="frames of which camera">
          <option value="any">camera: as used</option>
          <option value="top">top</option>
          <option value="bottom">bottom</option>
        </select>
        <select value={rate} onChange={(e) => setRate(Number(e.target.value))} title="stream rate (latest wins)">
          {RATES.map((r) => (
            <option key={r} value={r}>
              {r} Hz
            </option>
          ))}
        </select>
        <LayerControls layers={layers} set={setLayers} />
        <button onClick={freeze} data-testid="vision-freeze" className={frozen ? "on" : ""}>
          {frozen ? "live" : "freeze"}
        </button>
        <button onClick={() => step(-1)} disabled={!frozen} data-testid="vision-prev" title="previous kept frame">◀</button>
        <button onClick={() => step(1)} disabled={!frozen} data-testid="vision-next" title="next kept frame">▶</button>
      </div>
      <div className="bar muted" data-testid="vision-camera-state">
        {h ? (
          <>
            {robot} uses <b>{h.camera}</b> ({h.command_name === "alternate" ? `alternating every ${h.switch_freq} frames` : `${h.command_name} only`})
            <select value={h.command_name} onChange={(e) => setCommand(e.target.value)} title="vcm.camera.command">
              <option value="alternate">alternate</option>
              <option value="top">top only</option>
              <option value="bottom">bottom only</option>
            </select>
            · frame {h.seq}
            {frozen ? ` (${frozen.indexOf(h.seq) + 1}/${frozen.length} kept)` : ""} · t = {h.sim_time_s.toFixed(2)} s · table {h.colortable}
          </>
        ) : (
          WAITING
        )}
      </div>
      <div className="stage">
        {frame ? <FrameView frame={frame} layers={layers} onHover={setPixel} testid="vision-frame" fit /> : null}
      </div>
      <div className="bar mono" data-testid="pixel-readout">{pixelText(pixel)}</div>
      <div className="bar muted small" data-testid="vision-notes">
        {whole.length ? whole.join(" · ") : ""} {h?.errors?.length ? ` · errors: ${h.errors.join("; ")}` : ""} {msg ? ` · ${msg}` : ""}
      </div>
    </div>
  );
}

export default function Cameras() {
  const robot = useStore((s) => s.selected);
  const generation = useStore((s) => s.status?.generation ?? 0);
  const [hasVision, setHasVision] = useState<boolean | null>(null);
  // kept until the answer for the new robot or scene comes: the views stay mounted and clear themselves
  useEffect(() => {
    let live = true;
    api("GET", `/api/robots/${robot}/vision`).then(() => live && setHasVision(true), () => live && setHasVision(false));
    return () => {
      live = false;
    };
  }, [robot, generation]);
  if (hasVision === null) return <div className="cameras muted">…</div>;
  return (
    <div className="cameras">
      {hasVision ? (
        <VisionView robot={robot} generation={generation} />
      ) : (
        <>
          <div className="muted small">{robot} runs no vision (oracle or no perception): its cameras, without labels or detections</div>
          <CameraView robot={robot} camera="top" generation={generation} />
          <CameraView robot={robot} camera="bottom" generation={generation} />
        </>
      )}
    </div>
  );
}
