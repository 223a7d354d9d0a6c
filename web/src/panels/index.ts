// The panel catalog: one entry per folder in panels/. Add a panel here and it appears in the
// "Add panel" menu; the default layout is in App.tsx.
import type { ComponentType } from "react";
import BatchesPanel from "./batches/BatchesPanel";
import Cameras from "./cameras/Cameras";
import Colortable from "./colortable/Colortable";
import Events from "./events/Events";
import FieldView from "./field/FieldView";
import GameController from "./gamecontroller/GameController";
import FsmPanel from "./fsm/FsmPanel";
import GamePanel from "./game/GamePanel";
import Keyframes from "./keyframes/Keyframes";
import Robots from "./robots/Robots";
import Scene3D from "./scene3d/Scene3D";
import ShmPanel from "./shm/ShmPanel";
import WalkPanel from "./walk/WalkPanel";
// Scene3D.tsx is worked on elsewhere; its stylesheet is loaded here (every other panel imports its own).
import "./scene3d/scene3d.css";

export type PanelDef = { id: string; title: string; component: ComponentType };

export const PANELS: PanelDef[] = [
  { id: "scene3d", title: "3D view", component: Scene3D },
  { id: "cameras", title: "Cameras", component: Cameras },
  { id: "shm", title: "Shared memory", component: ShmPanel },
  { id: "robots", title: "Robots", component: Robots },
  { id: "events", title: "Events", component: Events },
  { id: "field", title: "Field view", component: FieldView },
  { id: "keyframes", title: "Keyframes", component: Keyframes },
  { id: "walk", title: "Walk tuner", component: WalkPanel },
  { id: "gamecontroller", title: "GameController", component: GameController },
  { id: "fsm", title: "FSM graph", component: FsmPanel },
  { id: "game", title: "Game", component: GamePanel },
  { id: "colortable", title: "Colortable", component: Colortable },
  { id: "batches", title: "Batches", component: BatchesPanel },
];

export const PANEL_BY_ID = Object.fromEntries(PANELS.map((p) => [p.id, p]));
