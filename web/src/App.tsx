// The dock: panels from the catalog in a flexlayout layout that is saved to localStorage.
import { Actions, DockLocation, Layout, Model, TabNode, type IJsonModel } from "flexlayout-react";
import { useEffect, useMemo, useRef, useState } from "react";
import ControlsBar from "./panels/controls/ControlsBar";
import TimelineBar from "./panels/timeline/TimelineBar";
import ReplayBar from "./panels/replay/ReplayBar";
import { PANELS, PANEL_BY_ID } from "./panels";
import { SHOW_PANEL_EVENT, useStore } from "./store";

const LAYOUT_KEY = "touchline.layout.v1";

const DEFAULT_LAYOUT: IJsonModel = {
  global: { tabEnableClose: true, tabSetEnableMaximize: true },
  layout: {
    type: "row",
    children: [
      { type: "tabset", weight: 15, children: [{ type: "tab", name: "Robots", component: "robots" }] },
      {
        type: "row",
        weight: 55,
        children: [
          { type: "tabset", weight: 34, children: [{ type: "tab", name: "3D view", component: "scene3d" }] },
          {
            type: "tabset",
            weight: 66,
            selected: 1,
            children: [
              { type: "tab", name: "Events", component: "events" },
              { type: "tab", name: "Keyframes", component: "keyframes" },
              // the widest slot: driving, metrics and plots beside the parameters without scrolling
              { type: "tab", name: "Walk tuner", component: "walk" },
              { type: "tab", name: "Field view", component: "field" },
              { type: "tab", name: "Game", component: "game" },
              { type: "tab", name: "Batches", component: "batches" },
            ],
          },
        ],
      },
      {
        type: "row",
        weight: 30,
        children: [
          { type: "tabset", weight: 45, children: [{ type: "tab", name: "Cameras", component: "cameras" }] },
          {
            type: "tabset",
            weight: 55,
            children: [
              { type: "tab", name: "Shared memory", component: "shm" },
              { type: "tab", name: "GameController", component: "gamecontroller" },
            ],
          },
        ],
      },
    ],
  },
};

function loadModel(): Model {
  const saved = localStorage.getItem(LAYOUT_KEY);
  if (saved) {
    try {
      return Model.fromJson(JSON.parse(saved));
    } catch {
      localStorage.removeItem(LAYOUT_KEY);
    }
  }
  return Model.fromJson(DEFAULT_LAYOUT);
}

export default function App() {
  // a replay (server/replay.py) takes the bottom bar: its scrub bar instead of the live game's timeline
  const replaying = useStore((s) => !!s.status?.replay);
  const [model, setModel] = useState(loadModel);
  const layout = useRef<any>(null);
  const factory = useMemo(
    () => (node: TabNode) => {
      const def = PANEL_BY_ID[node.getComponent() ?? ""];
      if (!def) return <div className="muted">unknown panel {node.getComponent()}</div>;
      const C = def.component;
      return <C />;
    },
    [],
  );
  // "+ panel": focus the panel if it is open, else add it to the active tabset, or to the first one
  // when none is active (closing a tab can leave no active tabset; adding then did nothing).
  const add = (id: string) => {
    const def = PANEL_BY_ID[id];
    let open: TabNode | undefined;
    model.visitNodes((n) => {
      if (!open && n instanceof TabNode && n.getComponent() === id) open = n;
    });
    if (open) {
      model.doAction(Actions.selectTab(open.getId()));
      return;
    }
    const json = { type: "tab", name: def.title, component: id };
    const tabset = model.getActiveTabset() ?? model.getFirstTabSet();
    const target = tabset?.getId() ?? model.getRootRow()?.getId();
    if (target) model.doAction(Actions.addTab(json, target, DockLocation.CENTER, -1, true));
  };
  const addRef = useRef(add);
  addRef.current = add;
  useEffect(() => {
    const show = (e: Event) => {
      const id = (e as CustomEvent<string>).detail;
      if (PANEL_BY_ID[id]) addRef.current(id);
    };
    window.addEventListener(SHOW_PANEL_EVENT, show);
    return () => window.removeEventListener(SHOW_PANEL_EVENT, show);
  }, []);
  const resetLayout = () => {
    localStorage.removeItem(LAYOUT_KEY);
    setModel(Model.fromJson(DEFAULT_LAYOUT));
  };
  return (
    <div className="app">
      <ControlsBar />
      <div className="panel-menu">
        <select value="" onChange={(e) => e.target.value && add(e.target.value)} title="add a panel">
          <option value="">+ panel</option>
          {PANELS.map((p) => (
            <option key={p.id} value={p.id}>
              {p.title}
            </option>
          ))}
        </select>
        <button onClick={resetLayout} title="back to the default layout">
          reset layout
        </button>
      </div>
      <div className="dock">
        <Layout
          ref={layout}
          model={model}
          factory={factory}
          onModelChange={(m) => localStorage.setItem(LAYOUT_KEY, JSON.stringify(m.toJson()))}
        />
      </div>
      {replaying ? <ReplayBar /> : <TimelineBar />}
    </div>
  );
}
