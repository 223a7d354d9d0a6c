// A machine's declared graph -> an ELK layered layout -> boxes and routed edges for React Flow. Pure (the
// ELK call is passed in), so it is tested with the real ELK in vitest.
//
// Why ELK (elkjs) and not dagre: state graphs are cyclic and full of self-loops (bodyPosition -timeout->
// bodyPosition) and of several events between the same two states; ELK's layered algorithm breaks cycles,
// routes self-loops, reserves room for each edge label in the layout (dagre has no self-loops and puts
// labels where edges cross) and returns the route of every edge, which we draw as it is.
import type { ElkExtendedEdge, ElkNode, ElkPoint, LayoutOptions } from "elkjs/lib/elk-api";
import type { Declared, FsmGraph } from "./types";

export const NODE_H = 40;
const CHAR_W = 7.2; // ~13px system-ui; a node is wide enough for its name
const LABEL_CHAR_W = 6.3; // ~11px
const LABEL_H = 15;

export type Direction = "DOWN" | "RIGHT";

export const ELK_OPTIONS: LayoutOptions = {
  "elk.algorithm": "layered",
  "elk.edgeRouting": "ORTHOGONAL",
  "elk.layered.spacing.nodeNodeBetweenLayers": "46",
  "elk.spacing.nodeNode": "26",
  "elk.spacing.edgeNode": "14",
  "elk.spacing.edgeEdge": "10",
  "elk.spacing.edgeLabel": "3",
  "elk.spacing.nodeSelfLoop": "14",
  "elk.spacing.componentComponent": "30",
  // the declaration order (initial first) decides which edges of a cycle point back
  "elk.layered.cycleBreaking.strategy": "MODEL_ORDER",
  "elk.layered.considerModelOrder.strategy": "NODES_AND_EDGES",
  "elk.layered.nodePlacement.strategy": "NETWORK_SIMPLEX",
  "elk.separateConnectedComponents": "true", // states only set_state reaches stand aside
  "elk.layered.edgeLabels.sideSelection": "SMART_DOWN",
};

/** One drawn edge per (from, to) pair: its events side by side ("timeout, done, fall"). */
export type EdgeGroup = { id: string; from: string; to: string; events: string[] };

export function edgeId(from: string, to: string): string {
  return `${from}->${to}`;
}

export function groupTransitions(transitions: Declared[]): EdgeGroup[] {
  const groups = new Map<string, EdgeGroup>();
  for (const t of transitions) {
    const id = edgeId(t.from, t.to);
    const g = groups.get(id) ?? { id, from: t.from, to: t.to, events: [] };
    if (!g.events.includes(t.event)) g.events.push(t.event);
    groups.set(id, g);
  }
  return [...groups.values()];
}

export function nodeWidth(state: string): number {
  return Math.max(96, Math.ceil(state.length * CHAR_W + 28));
}

export function labelText(events: string[]): string {
  return events.join(", ");
}

/** The ELK input of a machine: every state (also those without transitions), one edge per state pair. */
export function elkInput(graph: FsmGraph, direction: Direction = "DOWN"): ElkNode {
  const states = [graph.initial, ...graph.states.filter((s) => s !== graph.initial)];
  return {
    id: `machine:${graph.name}`,
    layoutOptions: { ...ELK_OPTIONS, "elk.direction": direction },
    children: states.map((s) => ({ id: s, width: nodeWidth(s), height: NODE_H })),
    edges: groupTransitions(graph.transitions).map(
      (g): ElkExtendedEdge => ({
        id: g.id,
        sources: [g.from],
        targets: [g.to],
        labels: [{ text: labelText(g.events), width: Math.ceil(labelText(g.events).length * LABEL_CHAR_W + 8), height: LABEL_H }],
      }),
    ),
  };
}

export type Box = { x: number; y: number; width: number; height: number };
export type LaidNode = Box & { id: string };
export type LaidEdge = EdgeGroup & { points: ElkPoint[]; path: string; label: Box & { text: string } };
export type Laid = { nodes: LaidNode[]; edges: LaidEdge[]; width: number; height: number };

/** ELK's answer -> boxes and edge routes (root coordinates: all nodes and edges sit in the root). */
export function fromElk(out: ElkNode, groups: EdgeGroup[]): Laid {
  const byId = new Map(groups.map((g) => [g.id, g]));
  const nodes = (out.children ?? []).map((n) => ({ id: n.id, x: n.x ?? 0, y: n.y ?? 0, width: n.width ?? 0, height: n.height ?? 0 }));
  const edges: LaidEdge[] = [];
  for (const e of (out.edges ?? []) as ElkExtendedEdge[]) {
    const g = byId.get(e.id);
    if (!g) continue;
    const points: ElkPoint[] = [];
    for (const s of e.sections ?? []) {
      if (!points.length || !same(points[points.length - 1], s.startPoint)) points.push(s.startPoint);
      points.push(...(s.bendPoints ?? []), s.endPoint);
    }
    const l = e.labels?.[0];
    const label = { x: l?.x ?? midpoint(points).x, y: l?.y ?? midpoint(points).y, width: l?.width ?? 0, height: l?.height ?? 0, text: labelText(g.events) };
    edges.push({ ...g, points, path: roundedPath(points), label });
  }
  return { nodes, edges, width: out.width ?? 0, height: out.height ?? 0 };
}

function same(a: ElkPoint, b: ElkPoint) {
  return Math.abs(a.x - b.x) < 0.01 && Math.abs(a.y - b.y) < 0.01;
}

function midpoint(points: ElkPoint[]): ElkPoint {
  if (!points.length) return { x: 0, y: 0 };
  return points[Math.floor(points.length / 2)];
}

/** An orthogonal route with its corners rounded (radius `r`, less where segments are short). */
export function roundedPath(points: ElkPoint[], r = 7): string {
  if (points.length < 2) return "";
  const f = (p: ElkPoint) => `${p.x.toFixed(1)},${p.y.toFixed(1)}`;
  let d = `M${f(points[0])}`;
  for (let i = 1; i < points.length - 1; i++) {
    const [a, b, c] = [points[i - 1], points[i], points[i + 1]];
    const d1 = Math.hypot(b.x - a.x, b.y - a.y);
    const d2 = Math.hypot(c.x - b.x, c.y - b.y);
    const k = Math.min(r, d1 / 2, d2 / 2);
    if (k < 0.5) {
      d += ` L${f(b)}`;
      continue;
    }
    const p1 = { x: b.x + ((a.x - b.x) * k) / d1, y: b.y + ((a.y - b.y) * k) / d1 };
    const p2 = { x: b.x + ((c.x - b.x) * k) / d2, y: b.y + ((c.y - b.y) * k) / d2 };
    d += ` L${f(p1)} Q${f(b)} ${f(p2)}`;
  }
  return d + ` L${f(points[points.length - 1])}`;
}

export function overlaps(a: Box, b: Box, margin = 0): boolean {
  return a.x < b.x + b.width + margin && b.x < a.x + a.width + margin && a.y < b.y + b.height + margin && b.y < a.y + a.height + margin;
}

export type ElkLike = { layout: (graph: ElkNode) => Promise<ElkNode> };

/** Lay a machine out (the ELK instance passed in: the panel's, or a test's). */
export async function layoutMachine(elk: ElkLike, graph: FsmGraph, direction: Direction = "DOWN"): Promise<Laid> {
  const input = elkInput(graph, direction);
  const out = await elk.layout(input);
  return fromElk(out, groupTransitions(graph.transitions));
}

/** The edges leaving `state`, by event: what sending each event would do now. */
export function targetsFrom(graph: FsmGraph, state: string): Map<string, string> {
  const m = new Map<string, string>();
  for (const t of graph.transitions) if (t.from === state) m.set(t.event, t.to);
  return m;
}
