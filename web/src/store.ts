// Tiny shared state for the panels: the selected robot and the latest simulation status.
import { useEffect, useState, useSyncExternalStore } from "react";
import { stream, type ConnState, type Json } from "./stream";

type Store = { selected: string; status: Json | null };
let state: Store = { selected: localStorage.getItem("touchline.selected") ?? "blue1", status: null };
const subs = new Set<() => void>();

function set(patch: Partial<Store>) {
  state = { ...state, ...patch };
  subs.forEach((f) => f());
}

export function selectRobot(id: string) {
  localStorage.setItem("touchline.selected", id);
  set({ selected: id });
}

export function useStore<T>(pick: (s: Store) => T): T {
  return useSyncExternalStore(
    (f) => {
      subs.add(f);
      return () => subs.delete(f);
    },
    () => pick(state),
  );
}

// one status subscription for the whole app
stream.subscribe("status", (msg) => {
  set({ status: msg });
  const robots: string[] = msg.robots ?? [];
  if (robots.length && !robots.includes(state.selected)) selectRobot(robots[0]);
});

export function useConnState(): ConnState {
  const [s, setS] = useState<ConnState>(stream.state);
  useEffect(() => {
    const off = stream.onState(setS);
    return () => {
      off();
    };
  }, []);
  return s;
}

// A panel asks for another to be shown (the Batches panel's Open shows the Game panel): App opens or focuses it.
export const SHOW_PANEL_EVENT = "touchline:show-panel";
export function showPanel(id: string) {
  window.dispatchEvent(new CustomEvent(SHOW_PANEL_EVENT, { detail: id }));
}
