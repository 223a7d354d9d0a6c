/// <reference types="vite/client" />
// Panel styles stay in their panel: every rule of web/src/panels/<panel>/*.css sits under the root class
// that the stylesheet names in its first comment ("scope: .kf"), and that class is the className of an
// element of the panel. (A keyframe ".sep" rule once painted grey bars into the walk tuner.)
import { describe, expect, it } from "vitest";

const sheets = import.meta.glob("./*/*.css", { query: "?raw", import: "default", eager: true }) as Record<string, string>;
const sources = import.meta.glob("./*/*.tsx", { query: "?raw", import: "default", eager: true }) as Record<string, string>;

/** The selectors of every style rule, with the at-rules they sit in (nested blocks included). */
export function selectors(css: string): { selector: string; line: number }[] {
  const out: { selector: string; line: number }[] = [];
  const text = css.replace(/\/\*[\s\S]*?\*\//g, (c) => c.replace(/[^\n]/g, " "));
  let pos = 0;
  const lineAt = (i: number) => text.slice(0, i).split("\n").length;
  const block = (depth: number) => {
    while (pos < text.length) {
      const open = text.indexOf("{", pos);
      const close = text.indexOf("}", pos);
      if (close !== -1 && (open === -1 || close < open)) {
        pos = close + 1;
        if (depth > 0) return;
        continue;
      }
      if (open === -1) return;
      const head = text.slice(pos, open).trim();
      const at = text.slice(pos, open).search(/\S/) + pos;
      pos = open + 1;
      if (/^@(container|media|supports|layer)\b/.test(head)) {
        block(depth + 1); // rules inside
      } else if (head.startsWith("@")) {
        // @keyframes (frames are not selectors), @font-face: nothing to scope
        pos = head.startsWith("@keyframes") ? skipNested(text, open) : text.indexOf("}", pos) + 1;
      } else {
        for (const s of head.split(",")) out.push({ selector: s.trim(), line: lineAt(at) });
        pos = text.indexOf("}", pos) + 1;
      }
    }
  };
  block(0);
  return out;
}

function skipNested(text: string, open: number): number {
  let depth = 0;
  for (let i = open; i < text.length; i++) {
    if (text[i] === "{") depth++;
    else if (text[i] === "}" && --depth === 0) return i + 1;
  }
  return text.length;
}

export function scopeOf(css: string): string | null {
  const first = css.match(/^\s*\/\*([\s\S]*?)\*\//);
  const m = first?.[1].match(/scope:\s*(\.[A-Za-z][\w-]*)/);
  return m ? m[1] : null;
}

export function outOfScope(css: string, scope: string): string[] {
  const under = new RegExp(`^${scope.replace(/[.]/g, "\\.")}(?![\\w-])`);
  return selectors(css)
    .filter((s) => !under.test(s.selector))
    .map((s) => `line ${s.line}: "${s.selector}"`);
}

describe("panel stylesheets", () => {
  it("are found", () => {
    expect(Object.keys(sheets)).toEqual(expect.arrayContaining(["./keyframes/keyframes.css", "./walk/walk.css"]));
  });

  for (const [path, css] of Object.entries(sheets)) {
    it(`${path}: every rule is under the panel's root class`, () => {
      const scope = scopeOf(css);
      expect(scope, `${path} must begin with a comment naming its root class, e.g. /* ... scope: .kf */`).not.toBeNull();
      expect(outOfScope(css, scope!), `rules of ${path} outside ${scope}`).toEqual([]);
      const folder = path.split("/")[1];
      const own = Object.entries(sources).filter(([p]) => p.split("/")[1] === folder);
      const cls = scope!.slice(1);
      const used = own.some(([, src]) => new RegExp(`className=["{\`][^"\`]*\\b${cls}(?![\\w-])`).test(src));
      expect(used, `no element of panels/${folder} has className "${cls}"`).toBe(true);
    });
  }

  it("scopes differ between panels", () => {
    const scopes = Object.values(sheets).map(scopeOf);
    expect(new Set(scopes).size).toBe(scopes.length);
  });
});

describe("the scope check itself", () => {
  it("finds rules outside the scope, also inside @container and after a rule on the same line", () => {
    const css = `/* scope: .kf */
.kf { display: flex; }
.kf .a, .b { color: red; } .sep { width: 1px; }
.kf-x { color: blue; }
@container (max-width: 9px) { .kf .c { x: 1; } .d { x: 2; } }
@keyframes spin { from { opacity: 0; } to { opacity: 1; } }
.kf:hover, .kf.on > .e { x: 3; }`;
    expect(scopeOf(css)).toBe(".kf");
    expect(outOfScope(css, ".kf")).toEqual(['line 3: ".b"', 'line 3: ".sep"', 'line 4: ".kf-x"', 'line 5: ".d"']);
  });
});
