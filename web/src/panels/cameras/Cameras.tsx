// The selected robot's top and bottom camera, live JPEGs from the websocket. A scene change (a new
// scene generation) clears the images: nothing of the previous scene stays on screen.
import { useEffect, useRef, useState } from "react";
import { useStore } from "../../store";
import { stream } from "../../stream";
import "./cameras.css";

const WAITING = "waiting for the first image…";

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

export default function Cameras() {
  const robot = useStore((s) => s.selected);
  const generation = useStore((s) => s.status?.generation ?? 0);
  return (
    <div className="cameras">
      <CameraView robot={robot} camera="top" generation={generation} />
      <CameraView robot={robot} camera="bottom" generation={generation} />
    </div>
  );
}
