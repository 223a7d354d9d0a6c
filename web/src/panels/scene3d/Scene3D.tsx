// The 3D view: meshcat's viewer fed with meshcat commands from our websocket (channel scene3d).
// Click a robot to select it; Shift+drag from a robot (or the ball) to push it: an arrow and the
// impulse (N·s, clamped to the server's limits, GET /api/limits) show while dragging. "focus" looks
// at the selected robot, "follow" keeps looking at it as it moves (camera helpers: ./camera.ts). A tag
// above each robot shows its role (./roles.ts, from the "game" channel).
import { useEffect, useRef, useState } from "react";
import { api } from "../../api";
import { selectRobot, useStore } from "../../store";
import { stream } from "../../stream";
import { cameraTestHook, focusRobot, followRobot } from "./camera";
import { planPush, type Limits, type PushPlan } from "./push";
import { RoleTags, type RoleOf } from "./roles";
import "./scene3d.css";

declare const MeshCat: any;

const DEFAULT_LIMITS: Limits = { ball_max_n_s: 0.45, robot_max_n_s: 6, over_limit: "clamp", ball_mass_kg: 0.055, robot_mass_kg: 5.3 };

function hitTarget(obj: any): string | null {
  // scene paths: /touchline/robots/<robot>/<body>/<geom>, /touchline/ball/<geom>
  const names: string[] = [];
  for (let o = obj; o; o = o.parent) names.unshift(o.name);
  const i = names.indexOf("robots");
  if (i >= 0 && names[i + 1]) return names[i + 1];
  if (names.includes("ball")) return "ball";
  return null;
}

export default function Scene3D() {
  const div = useRef<HTMLDivElement>(null);
  const selected = useStore((s) => s.selected);
  const viewerRef = useRef<any>(null);
  const selectedRef = useRef(selected);
  const placeRingRef = useRef<() => void>(() => {});
  selectedRef.current = selected;
  const [note, setNote] = useState("");
  const [readout, setReadout] = useState<{ x: number; y: number; plan: PushPlan } | null>(null);
  const [follow, setFollow] = useState(false);
  const followRef = useRef(false);
  followRef.current = follow;
  const noteTimer = useRef<number>(0);
  const flash = (text: string, ms = 6000) => {
    setNote(text);
    window.clearTimeout(noteTimer.current);
    noteTimer.current = window.setTimeout(() => setNote(""), ms);
  };

  useEffect(() => {
    const el = div.current!;
    const viewer = new MeshCat.Viewer(el);
    viewerRef.current = viewer;
    (window as any).touchlineViewer = viewer;
    (window as any).touchlineCamera = cameraTestHook;
    let limits = DEFAULT_LIMITS;
    api<Limits>("GET", "/api/limits").then((l) => (limits = l)).catch(() => {});
    const resize = viewer.set_3d_pane_size.bind(viewer);
    viewer.set_3d_pane_size = (w?: number, h?: number) => resize(w ?? el.clientWidth, h ?? el.clientHeight);
    const ro = new ResizeObserver(() => viewer.set_3d_pane_size());
    ro.observe(el);
    viewer.set_property(["Grid"], "visible", false);
    viewer.set_property(["Axes"], "visible", false);
    // looking at the field from behind the blue half (rotated frame: y up)
    viewer.camera.position.set(-1.0, 4.2, 6.0);
    viewer.controls.target.set(0, 0, 0);
    viewer.controls.update();
    viewer.gui?.close?.();
    // a gold ring on the ground under the selected robot
    const T = MeshCat.THREE;
    const ring = new T.Mesh(new T.RingGeometry(0.16, 0.22, 40), new T.MeshBasicMaterial({ color: 0xffc800, side: T.DoubleSide }));
    viewer.set_object(["touchline_ui", "selection"], ring);
    const placeRing = () => {
      try {
        // set_transform decomposes into position/quaternion; .matrix only follows at render time
        const p = viewer.scene_tree.find(["touchline", "robots", selectedRef.current, "torso"]).object.position;
        ring.position.set(p.x, p.y, 0.004);
        ring.visible = true;
      } catch {
        ring.visible = false;
      }
      viewer.set_dirty();
    };
    placeRingRef.current = placeRing;
    // role tags above the robots (the game channel; a tag is redrawn only when its role changes)
    const tags = new RoleTags(viewer, T);
    (window as any).touchlineRoleTags = tags;
    const offRoles = stream.subscribe("game", (m) => tags.update((m.robots ?? []) as RoleOf[]));
    let frames = 0;
    const off = stream.subscribe("scene3d", (_h, payload) => {
      if (!payload) return;
      const bytes = new Uint8Array(payload);
      const view = new DataView(payload);
      for (let at = 0; at < bytes.length; ) {
        const n = view.getUint32(at, true);
        try {
          viewer.handle_command_bytearray(bytes.slice(at + 4, at + 4 + n));
        } catch (e) {
          console.error("meshcat command failed:", e);
        }
        at += 4 + n;
      }
      frames++;
      el.dataset.frames = String(frames);
      placeRing();
      tags.place();
      if (followRef.current) followRobot(viewer, selectedRef.current);
    });

    // picking and pushing. The scene is rotated (field z is three.js's y): the ground plane and
    // the points on it are in field coordinates, the scene's own frame.
    const THREE = MeshCat.THREE;
    const ray = new THREE.Raycaster();
    let drag: { target: string; start: any; plan: PushPlan | null } | null = null;
    const pointer = (ev: PointerEvent) => {
      const r = el.getBoundingClientRect();
      ray.setFromCamera({ x: ((ev.clientX - r.left) / r.width) * 2 - 1, y: -((ev.clientY - r.top) / r.height) * 2 + 1 }, viewer.camera);
    };
    const groundPoint = () => {
      viewer.scene.updateMatrixWorld();
      const ground = new THREE.Plane(new THREE.Vector3(0, 0, 1), 0).applyMatrix4(viewer.scene.matrixWorld);
      const p = new THREE.Vector3();
      return ray.ray.intersectPlane(ground, p) ? viewer.scene.worldToLocal(p) : null;
    };
    const pick = () => {
      const root = viewer.scene_tree.find(["touchline"]).object;
      for (const hit of ray.intersectObject(root, true)) {
        const t = hitTarget(hit.object);
        if (t) return t;
      }
      return null;
    };
    // the push arrow on the ground: gold up to what will be applied, a thin red rod beyond (the part
    // the limit cuts off). Meshes, not lines: WebGL lines are one pixel wide.
    const Y = new THREE.Vector3(0, 1, 0);
    const gold = new THREE.MeshBasicMaterial({ color: 0xffc800 });
    const shaft = new THREE.Mesh(new THREE.CylinderGeometry(1, 1, 1, 12), gold);
    const head = new THREE.Mesh(new THREE.ConeGeometry(1, 1, 16), gold);
    const excess = new THREE.Mesh(new THREE.CylinderGeometry(1, 1, 1, 8), new THREE.MeshBasicMaterial({ color: 0xff3030 }));
    const arrowGroup = new THREE.Group();
    arrowGroup.add(shaft, head, excess);
    arrowGroup.visible = false;
    viewer.set_object(["touchline_ui", "push"], arrowGroup);
    const rod = (m: any, from: any, to: any, radius: number) => {
      const d = to.clone().sub(from);
      m.visible = d.length() > 1e-4;
      m.position.copy(from).addScaledVector(d, 0.5);
      m.scale.set(radius, Math.max(d.length(), 1e-4), radius);
      m.quaternion.setFromUnitVectors(Y, d.clone().normalize());
    };
    const showArrow = (start: any, end: any, plan: PushPlan) => {
      const d = new THREE.Vector3(end.x - start.x, end.y - start.y, 0);
      const len = d.length();
      arrowGroup.visible = len > 1e-3;
      if (!arrowGroup.visible) return viewer.set_dirty();
      const u = d.clone().normalize();
      const from = new THREE.Vector3(start.x, start.y, 0.03);
      const shown = plan.size > 0 ? len * (plan.applied / plan.size) : len;
      const tip = from.clone().addScaledVector(u, shown);
      const headLen = Math.min(0.15, 0.35 * shown);
      const base = tip.clone().addScaledVector(u, -headLen);
      rod(shaft, from, base, 0.015);
      rod(head, base, tip, 0.045);
      head.scale.set(0.045, headLen, 0.045);
      gold.color.set(plan.over ? 0xff8c00 : 0xffc800);
      rod(excess, tip, new THREE.Vector3(end.x, end.y, 0.03), 0.006);
      excess.visible = plan.over;
      viewer.set_dirty();
    };
    const hideArrow = () => {
      arrowGroup.visible = false;
      setReadout(null);
      viewer.set_dirty();
    };
    let downAt: [number, number] = [0, 0];
    const onDown = (ev: PointerEvent) => {
      downAt = [ev.clientX, ev.clientY];
      if (!ev.shiftKey) return;
      pointer(ev);
      const target = pick();
      const start = groundPoint();
      if (target && start) {
        drag = { target, start, plan: null };
        // the drag's moves and release reach the view even outside it (over another panel or the bar)
        el.setPointerCapture?.(ev.pointerId);
        viewer.controls.enabled = false;
        setNote(`pushing ${target}: drag the arrow, release to apply`);
      }
    };
    const onMove = (ev: PointerEvent) => {
      if (!drag) return;
      pointer(ev);
      const end = groundPoint();
      if (!end) return;
      const plan = planPush(end.x - drag.start.x, end.y - drag.start.y, drag.target, limits);
      drag.plan = plan;
      showArrow(drag.start, end, plan);
      const r = el.getBoundingClientRect();
      setReadout({ x: ev.clientX - r.left, y: ev.clientY - r.top, plan });
    };
    const onUp = (ev: PointerEvent) => {
      pointer(ev);
      if (el.hasPointerCapture?.(ev.pointerId)) el.releasePointerCapture(ev.pointerId);
      if (drag) {
        const end = groundPoint();
        const d = drag;
        drag = null;
        viewer.controls.enabled = true;
        hideArrow();
        setNote("");
        if (!end) return;
        const plan = planPush(end.x - d.start.x, end.y - d.start.y, d.target, limits);
        if (plan.size < 1e-4) return;
        const path = d.target === "ball" ? "/api/ball/push" : `/api/robots/${d.target}/push`;
        api("POST", path, { impulse_n_s: plan.requested })
          .then((r) => flash(r.push?.message ?? ""))
          .catch((e) => flash(String(e.message ?? e), 10000));
        return;
      }
      if (Math.hypot(ev.clientX - downAt[0], ev.clientY - downAt[1]) < 4) {
        const t = pick();
        if (t && t !== "ball") selectRobot(t);
      }
    };
    el.addEventListener("pointerdown", onDown, true);
    el.addEventListener("pointermove", onMove, true);
    el.addEventListener("pointerup", onUp, true);
    return () => {
      off();
      offRoles();
      ro.disconnect();
      window.clearTimeout(noteTimer.current);
      el.removeEventListener("pointerdown", onDown, true);
      el.removeEventListener("pointermove", onMove, true);
      el.removeEventListener("pointerup", onUp, true);
      viewer.renderer?.dispose?.();
      el.innerHTML = "";
    };
  }, []);

  useEffect(() => {
    placeRingRef.current();
    if (followRef.current && viewerRef.current) focusRobot(viewerRef.current, selected);
  }, [selected]);

  const focus = () => {
    const ok = viewerRef.current && focusRobot(viewerRef.current, selected);
    if (!ok) flash(`${selected} is not in the 3D view (yet)`);
    return !!ok;
  };
  const toggleFollow = () => {
    if (!follow && !focus()) return;
    setFollow(!follow);
  };

  return (
    <div className="scene3d">
      <div ref={div} className="scene3d-canvas" data-testid="scene3d" />
      <div className="scene3d-tools">
        <button data-testid="scene3d-focus" onClick={focus} title={`look at ${selected} (the selected robot)`}>focus {selected}</button>
        <button data-testid="scene3d-follow" className={follow ? "on" : ""} aria-pressed={follow} onClick={toggleFollow}
                title={`keep looking at ${selected} as it moves (orbit and zoom still work)`}>
          {follow ? "following" : "follow"}
        </button>
      </div>
      {readout && (
        <div className={`scene3d-readout${readout.plan.over ? " over" : ""}`} data-testid="push-readout"
             data-impulse={readout.plan.applied.toFixed(4)} data-clamped={String(readout.plan.over)}
             style={readout.x > (div.current?.clientWidth ?? 0) / 2
               ? { right: (div.current?.clientWidth ?? 0) - readout.x + 14, top: readout.y + 14 }
               : { left: readout.x + 14, top: readout.y + 14 }}>
          {readout.plan.text}
        </div>
      )}
      <div className="scene3d-hint" data-testid="scene3d-note">{note || "click a robot to select · Shift+drag a robot or the ball to push it"}</div>
    </div>
  );
}
