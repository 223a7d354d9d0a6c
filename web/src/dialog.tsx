// A small in-app modal for prompt / confirm / alert (instead of the browser's own, which block the
// page, look foreign and cannot say what is wrong with a name). `useDialog()` gives the element to
// render and promise-returning functions. Enter confirms, Escape cancels; while a dialog is open no
// shortcut acts (keys.ts skips events inside [aria-modal]).
import { useCallback, useEffect, useMemo, useRef, useState, type ReactNode } from "react";
import { createPortal } from "react-dom";

type Request = {
  kind: "prompt" | "confirm" | "alert" | "choose";
  options?: string[]; // choose: one button each
  message: string;
  value: string;
  ok: string;
  danger: boolean;
  validate?: (v: string) => string | null; // prompt: an error message, or null when the value is fine
  resolve: (v: any) => void;
};
type Options = { ok?: string; danger?: boolean };

export type DialogApi = {
  /** The text entered (validated), or null if cancelled. */
  prompt: (message: string, value: string, validate?: (v: string) => string | null, opts?: Options) => Promise<string | null>;
  confirm: (message: string, opts?: Options) => Promise<boolean>;
  alert: (message: string) => Promise<void>;
  /** The index of the option chosen, or null if cancelled. */
  choose: (message: string, options: string[]) => Promise<number | null>;
};

export function useDialog(): [ReactNode, DialogApi] {
  const [req, setReq] = useState<Request | null>(null);
  const ask = useCallback(
    (r: Omit<Request, "resolve">) => new Promise<any>((resolve) => setReq({ ...r, resolve })),
    [],
  );
  const api = useMemo<DialogApi>(() => ({
    prompt: (message, value, validate, o) =>
      ask({ kind: "prompt", message, value, validate, ok: o?.ok ?? "OK", danger: !!o?.danger }),
    confirm: (message, o) => ask({ kind: "confirm", message, value: "", ok: o?.ok ?? "OK", danger: !!o?.danger }),
    alert: (message) => ask({ kind: "alert", message, value: "", ok: "OK", danger: false }),
    choose: (message, options) => ask({ kind: "choose", message, value: "", ok: "", danger: false, options }),
  }), [ask]);
  const close = (v: unknown) => {
    req?.resolve(v);
    setReq(null);
  };
  return [req ? <Dialog key={req.message} req={req} close={close} /> : null, api];
}

function Dialog({ req, close }: { req: Request; close: (v: unknown) => void }) {
  const [value, setValue] = useState(req.value);
  const [error, setError] = useState<string | null>(null);
  const input = useRef<HTMLInputElement>(null);
  const okButton = useRef<HTMLButtonElement>(null);
  useEffect(() => {
    if (input.current) {
      input.current.focus();
      input.current.select();
    } else okButton.current?.focus();
  }, []);
  const cancel = () => close(req.kind === "confirm" ? false : req.kind === "alert" ? undefined : null);
  const ok = () => {
    if (req.kind === "choose") return close(0);
    if (req.kind !== "prompt") return close(req.kind === "confirm" ? true : undefined);
    const e = req.validate?.(value) ?? null;
    if (e) return setError(e);
    close(value);
  };
  return createPortal(
    <div className="tl-dialog-backdrop" onMouseDown={(e) => e.target === e.currentTarget && cancel()}>
      <div className="tl-dialog" role="dialog" aria-modal="true" data-testid="dialog"
           onKeyDown={(e) => {
             if (e.key === "Escape") {
               e.preventDefault();
               cancel();
             } else if (e.key === "Enter" && (e.target as HTMLElement).tagName !== "BUTTON") {
               e.preventDefault();
               ok();
             }
           }}>
        <div className="tl-dialog-message" data-testid="dialog-message">{req.message}</div>
        {req.kind === "prompt" && (
          <input ref={input} data-testid="dialog-input" value={value} spellCheck={false}
                 onChange={(e) => { setValue(e.target.value); setError(null); }} />
        )}
        {error && <div className="error" data-testid="dialog-error">{error}</div>}
        <div className="tl-dialog-buttons">
          {req.kind !== "alert" && <button onClick={cancel} data-testid="dialog-cancel">Cancel</button>}
          {req.kind === "choose" ? req.options!.map((o, i) => (
            <button key={o} ref={i === 0 ? okButton : undefined} onClick={() => close(i)} className={i === 0 ? "primary" : ""}
                    data-testid={`dialog-option-${i}`}>{o}</button>
          )) : (
            <button ref={okButton} onClick={ok} className={req.danger ? "danger" : "primary"} data-testid="dialog-ok">{req.ok}</button>
          )}
        </div>
      </div>
    </div>,
    document.body,
  );
}
