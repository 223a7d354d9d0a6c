// One rule for keyboard shortcuts, so a key does one thing:
//  - a panel handles keys only while focus is inside it (or on the page body after the last click
//    was inside it, e.g. after a field inside it blurred itself): usePanelKeys; a key it acts on it
//    claims (claim: preventDefault);
//  - the global shortcuts (the controls bar, on window) skip claimed keys and keys typed into a
//    field (panels listen in the capture phase, so a panel always decides first);
//  - typing in a field (text, number, slider, select, checkbox, contenteditable) never triggers a
//    shortcut, and Ctrl/⌘/Alt combinations are left to the browser unless a panel claims one;
//  - while a modal dialog is open, no shortcut acts.
// A panel's root needs tabIndex={-1}, so a click anywhere in it puts the focus inside it.
import { useEffect, useRef, type RefObject } from "react";

/** Whether the key goes into a form field (typing, moving a slider, choosing an option). */
export function inField(target: EventTarget | null): boolean {
  const el = target as HTMLElement | null;
  if (!el || !el.tagName) return false;
  return ["INPUT", "TEXTAREA", "SELECT"].includes(el.tagName) || el.isContentEditable;
}

/** Mark a key as handled: nothing else acts on it (no global shortcut, no browser default). */
export function claim(e: KeyboardEvent): void {
  e.preventDefault();
}

/** Whether a global shortcut may act on this key: not claimed, not typed into a field, no modifier. */
export function globalKey(e: KeyboardEvent): boolean {
  return !e.defaultPrevented && !inField(e.target) && !inDialog(e.target) && !e.ctrlKey && !e.metaKey && !e.altKey;
}

/** Whether the key is for an open modal dialog (web/src/dialog.tsx): no shortcut acts then. */
export function inDialog(target: EventTarget | null): boolean {
  return !!(target as Element | null)?.closest?.("[aria-modal=true]");
}

// where the last click went: a panel keeps the keys when focus falls back to the body from inside it
let lastPointer: Node | null = null;
if (typeof window !== "undefined")
  window.addEventListener("pointerdown", (e) => (lastPointer = e.target as Node), true);

/** Whether a key belongs to the panel with this root element. */
export function ownsKey(root: HTMLElement, e: KeyboardEvent): boolean {
  const t = e.target as Node | null;
  if (!t || inDialog(t)) return false;
  if (root.contains(t)) return true;
  return (t === document.body || t === document.documentElement) && !!lastPointer && root.contains(lastPointer);
}

/** Keys for a panel (only while it owns them: ownsKey). The handlers may change every render;
 * the latest ones are called. */
export function usePanelKeys(
  root: RefObject<HTMLElement | null>,
  onDown: (e: KeyboardEvent) => void,
  onUp?: (e: KeyboardEvent) => void,
): void {
  const down = useRef(onDown);
  const up = useRef(onUp);
  down.current = onDown;
  up.current = onUp;
  useEffect(() => {
    const el = root.current;
    if (!el) return;
    const d = (e: KeyboardEvent) => ownsKey(el, e) && down.current(e);
    const u = (e: KeyboardEvent) => ownsKey(el, e) && up.current?.(e);
    window.addEventListener("keydown", d, true);
    window.addEventListener("keyup", u, true);
    return () => {
      window.removeEventListener("keydown", d, true);
      window.removeEventListener("keyup", u, true);
    };
  }, [root]);
}
