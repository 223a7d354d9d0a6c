/// <reference types="vite/client" />
// ELK, loaded when the first machine is laid out, running in a Web Worker (its own script, served as it
// ships: ~1.6 MB, never on the page's thread), and the layouts it made, kept per declared graph (a graph
// is laid out once; the live state only changes colours). (elk.bundled.js, ELK without a worker, never
// answered in the built app; the tests use it in node.)
import workerUrl from "elkjs/lib/elk-worker.min.js?url";
import { layoutMachine, type Direction, type ElkLike, type Laid } from "./graph";
import type { FsmGraph } from "./types";

let elk: Promise<ElkLike> | null = null;
const cache = new Map<string, Promise<Laid>>();

/** Start ELK's worker (it takes ~1 s to start, much more on a loaded machine): the panel does on mount. */
export function getElk(): Promise<ElkLike> {
  if (!elk) elk = import("elkjs/lib/elk-api.js").then((m) => new m.default({ workerUrl }));
  return elk;
}

export function layout(graph: FsmGraph, direction: Direction): Promise<Laid> {
  const key = `${direction}|${JSON.stringify(graph)}`;
  let p = cache.get(key);
  if (!p) {
    p = getElk().then((e) => layoutMachine(e, graph, direction));
    p.catch(() => cache.delete(key));
    cache.set(key, p);
  }
  return p;
}
