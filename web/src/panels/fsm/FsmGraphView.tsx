// One machine drawn with React Flow at the positions ELK gave: states as boxes (the current one lit, a
// forced one not applied yet dashed, breakpoints as red dots, time in each state), edges along ELK's
// routes with their events as labels; the edge and state of a fresh transition glow for a moment.
import {
  Controls, EdgeLabelRenderer, Handle, MarkerType, Position, ReactFlow, useReactFlow, useStore as useFlowStore,
  type Edge, type EdgeProps, type Node, type NodeProps,
} from "@xyflow/react";
import "@xyflow/react/dist/style.css";
import { memo, useEffect, useMemo } from "react";
import type { Laid } from "./graph";
import { formatDuration } from "./history";

export type StateData = {
  state: string;
  current: boolean;
  pending: boolean;
  initial: boolean;
  breaks: number; // breakpoints on entering it
  time: string; // time in the state now (current) or in total
  flash: number; // > 0: entered just now (the key restarts the glow)
};

export type EdgeData = {
  path: string;
  label: { x: number; y: number; width: number; height: number; text: string };
  events: string[];
  breakEvents: string[]; // its events that have a breakpoint
  live: boolean; // leaves the current state: sending its event would take it
  flash: number; // > 0: taken just now
  menu: (x: number, y: number) => void; // a click or right-click on the label
};

type StateNode = Node<StateData, "state">;
type RoutedEdge = Edge<EdgeData, "routed">;

const StateBox = memo(function StateBox({ data }: NodeProps<StateNode>) {
  const cls = ["fsm-node", data.current && "current", data.pending && "pending", data.initial && "initial"].filter(Boolean).join(" ");
  return (
    <div className={cls} data-testid="fsm-node" data-state={data.state} data-current={data.current ? "true" : "false"}
      data-breaks={data.breaks} title={`${data.state}${data.initial ? " (initial)" : ""}: click to force it or break on entering it`}>
      <Handle type="target" position={Position.Top} className="fsm-handle" isConnectable={false} />
      {data.flash > 0 && <span key={data.flash} className="fsm-flash" />}
      <span className="fsm-node-name">{data.state}</span>
      <span className="fsm-node-time">{data.time}</span>
      {data.breaks > 0 && <span className="fsm-bp-dot" data-testid="fsm-bp-dot" title="breakpoint: pause on entering" />}
      {data.pending && <span className="fsm-node-pending">forced: next tick</span>}
      <Handle type="source" position={Position.Bottom} className="fsm-handle" isConnectable={false} />
    </div>
  );
});

function RoutedEdgeView({ id, data, markerEnd }: EdgeProps<RoutedEdge>) {
  if (!data) return null;
  const cls = ["fsm-edge", data.live && "live"].filter(Boolean).join(" ");
  return (
    <>
      <path id={id} d={data.path} className={`react-flow__edge-path ${cls}`} markerEnd={markerEnd} fill="none" />
      {data.flash > 0 && <path key={data.flash} d={data.path} className="fsm-edge-flash" fill="none" />}
      <path d={data.path} className="react-flow__edge-interaction" fill="none" strokeOpacity={0} strokeWidth={14} />
      <EdgeLabelRenderer>
        <div
          className={`fsm-edge-label nodrag nopan ${data.live ? "live" : ""} ${data.flash > 0 ? "flash" : ""}`}
          style={{ transform: `translate(${data.label.x}px, ${data.label.y}px)`, minWidth: data.label.width, height: data.label.height }}
          data-testid="fsm-edge-label"
          data-edge={id}
          onContextMenu={(ev) => {
            ev.preventDefault();
            data.menu(ev.clientX, ev.clientY);
          }}
          onClick={(ev) => data.menu(ev.clientX, ev.clientY)}
        >
          {data.events.map((e, i) => (
            <span key={e} className={data.breakEvents.includes(e) ? "bp" : undefined}>
              {i > 0 ? ", " : ""}
              {e}
            </span>
          ))}
        </div>
      </EdgeLabelRenderer>
    </>
  );
}

/** Fit the whole machine in view once the pane has its size, and again when the dock resizes it. */
function FitToPane({ laid }: { laid: Laid }) {
  const { fitView } = useReactFlow();
  const width = useFlowStore((s) => s.width);
  const height = useFlowStore((s) => s.height);
  useEffect(() => {
    if (width > 0 && height > 0) fitView({ padding: 0.06, maxZoom: 1.3 });
  }, [laid, width, height, fitView]);
  return null;
}

const NODE_TYPES = { state: StateBox };
const EDGE_TYPES = { routed: RoutedEdgeView };

export type Live = {
  current: string;
  pending: string | null;
  initial: string;
  timeInState: number;
  timeIn: Record<string, number>;
  breakStates: Map<string, number>;
  breakEvents: Set<string>;
  flashNode: Map<string, number>;
  flashEdge: Map<string, number>;
};

export function FsmGraphView({ laid, live, onNodeMenu, onEdgeMenu }: {
  laid: Laid;
  live: Live;
  onNodeMenu: (state: string, x: number, y: number) => void;
  onEdgeMenu: (edge: { from: string; to: string; events: string[] }, x: number, y: number) => void;
}) {
  const nodes: StateNode[] = useMemo(
    () =>
      laid.nodes.map((n) => ({
        id: n.id,
        type: "state",
        position: { x: n.x, y: n.y },
        width: n.width,
        height: n.height,
        // the sizes and handles known up front: the nodes are new objects every frame, and React Flow
        // would otherwise forget what it measured and draw no edges until it measures again
        measured: { width: n.width, height: n.height },
        handles: [
          { id: null, type: "target" as const, position: Position.Top, x: n.width / 2, y: 0, width: 1, height: 1 },
          { id: null, type: "source" as const, position: Position.Bottom, x: n.width / 2, y: n.height, width: 1, height: 1 },
        ],
        draggable: false,
        selectable: false,
        connectable: false,
        data: {
          state: n.id,
          current: n.id === live.current,
          pending: n.id === live.pending,
          initial: n.id === live.initial,
          breaks: live.breakStates.get(n.id) ?? 0,
          time: n.id === live.current ? formatDuration(live.timeInState) : live.timeIn[n.id] ? `Σ ${formatDuration(live.timeIn[n.id])}` : "",
          flash: live.flashNode.get(n.id) ?? 0,
        },
      })),
    [laid, live],
  );
  const edges: RoutedEdge[] = useMemo(
    () =>
      laid.edges.map((e) => {
        const isLive = e.from === live.current;
        const flash = live.flashEdge.get(e.id) ?? 0;
        return {
          id: e.id,
          type: "routed",
          source: e.from,
          target: e.to,
          selectable: false,
          markerEnd: { type: MarkerType.ArrowClosed, width: 14, height: 14, color: flash ? "#ffd54a" : isLive ? "#9fd0ff" : "#6b7380" },
          zIndex: isLive || flash ? 1 : 0,
          data: {
            path: e.path,
            label: e.label,
            events: e.events,
            breakEvents: e.events.filter((ev) => live.breakEvents.has(ev)),
            live: isLive,
            flash,
            menu: (x: number, y: number) => onEdgeMenu({ from: e.from, to: e.to, events: e.events }, x, y),
          },
        };
      }),
    [laid, live, onEdgeMenu],
  );
  return (
    <ReactFlow
      nodes={nodes}
      edges={edges}
      nodeTypes={NODE_TYPES}
      edgeTypes={EDGE_TYPES}
      colorMode="dark"
      minZoom={0.2}
      maxZoom={2.5}
      nodesDraggable={false}
      nodesConnectable={false}
      elementsSelectable={false}
      proOptions={{ hideAttribution: true }}
      // a click or a right-click opens a state's menu (a handler also makes React Flow give the
      // non-draggable, non-selectable nodes pointer events at all)
      onNodeClick={(ev, n) => onNodeMenu(n.id, ev.clientX, ev.clientY)}
      onNodeContextMenu={(ev, n) => {
        ev.preventDefault();
        onNodeMenu(n.id, ev.clientX, ev.clientY);
      }}
      onEdgeClick={(ev, e) => onEdgeMenu({ from: e.source, to: e.target, events: (e.data as EdgeData).events }, ev.clientX, ev.clientY)}
      onEdgeContextMenu={(ev, e) => {
        ev.preventDefault();
        const d = e.data as EdgeData;
        onEdgeMenu({ from: e.source, to: e.target, events: d.events }, ev.clientX, ev.clientY);
      }}
    >
      <FitToPane laid={laid} />
      <Controls showInteractive={false} position="bottom-left" />
    </ReactFlow>
  );
}
