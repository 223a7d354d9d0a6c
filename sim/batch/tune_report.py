"""The HTML report of a tuning study (sim/batch/tune.py): one self-contained file, plots as inline
SVG drawn here (no plotting library in the dependencies), so it opens anywhere, offline.

- objective over trials: complete trials as dots (infeasible ones, whose value carries the
  constraint penalty, as crosses on the bottom edge), pruned trials as grey rings at the value they
  were pruned at, the start trial (trial 0) ringed, and the best-so-far line;
- parameter importances (Optuna's fANOVA, optuna.importance.get_param_importances) as bars;
- the best trial's parameters and metrics, and a table of every trial.

This is sim code, not robot software: it reads and writes no blackboard table.
"""
from __future__ import annotations

import html
import math
from typing import Any

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

W, H = 720, 300
PAD_L, PAD_R, PAD_T, PAD_B = 64, 16, 16, 40


def _e(x: Any) -> str:
    return html.escape(str(x))


def _ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    if hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    t = math.ceil(lo / step) * step
    out = []
    while t <= hi + 1e-12:
        out.append(round(t, 12))
        t += step
    return out


def objective_svg(trials: list[dict], direction: str, penalty: float) -> str:
    """Objective over trial number with the best-so-far line (feasible values set the scale)."""
    sign = 1.0 if direction == "maximize" else -1.0
    points = []  # (number, value, kind)
    for t in trials:
        if t["state"] == "complete" and t["value"] is not None:
            points.append((t["number"], t["value"], "ok" if t.get("feasible", True) is not False else "infeasible"))
        elif t["state"] == "pruned" and t.get("intermediate"):
            points.append((t["number"], t["intermediate"][-1], "pruned"))
    if not points:
        return "<p>No trial has finished yet.</p>"
    # penalised values (infeasible) would flatten the plot: the scale is that of the unpenalised ones
    real = [v for _, v, _ in points if abs(v) < penalty / 2] or [0.0]
    lo, hi = min(real), max(real)
    if hi - lo < 1e-9:
        lo, hi = lo - 0.5 * max(abs(lo), 1e-3), hi + 0.5 * max(abs(hi), 1e-3)
    margin = 0.08 * (hi - lo)
    lo, hi = lo - margin, hi + margin
    n_max = max(n for n, _, _ in points)
    x = lambda n: PAD_L + (W - PAD_L - PAD_R) * (n / max(1, n_max))  # noqa: E731
    y = lambda v: PAD_T + (H - PAD_T - PAD_B) * (1.0 - (min(max(v, lo), hi) - lo) / (hi - lo))  # noqa: E731
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" '
           f'font-family="sans-serif" font-size="11">',
           f'<rect x="{PAD_L}" y="{PAD_T}" width="{W - PAD_L - PAD_R}" height="{H - PAD_T - PAD_B}" fill="#fafafa" stroke="#ccc"/>']
    for t in _ticks(lo, hi):
        out.append(f'<line x1="{PAD_L}" x2="{W - PAD_R}" y1="{y(t):.1f}" y2="{y(t):.1f}" stroke="#e4e4e4"/>'
                   f'<text x="{PAD_L - 6}" y="{y(t) + 4:.1f}" text-anchor="end">{t:g}</text>')
    for t in _ticks(0, n_max, min(10, max(1, n_max))):
        if float(t).is_integer():
            out.append(f'<text x="{x(t):.1f}" y="{H - PAD_B + 16}" text-anchor="middle">{int(t)}</text>')
    out.append(f'<text x="{(PAD_L + W - PAD_R) / 2}" y="{H - 6}" text-anchor="middle">trial</text>')
    # best so far over the complete, feasible trials in trial order
    best, path = None, []
    for n, v, kind in sorted(points):
        if kind != "ok":
            continue
        if best is None or sign * v > sign * best:
            if best is not None:
                path.append(f"L{x(n):.1f},{y(best):.1f}")
            best = v
            path.append(("M" if not path else "L") + f"{x(n):.1f},{y(best):.1f}")
    if path:
        path.append(f"L{x(n_max):.1f},{y(best):.1f}")
        out.append(f'<path d="{" ".join(path)}" fill="none" stroke="#d62728" stroke-width="2"/>')
    starts = {t["number"] for t in trials if t.get("start")}
    for n, v, kind in points:
        cx, cy = x(n), y(v)
        if kind == "ok":
            out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="4" fill="#1f77b4"><title>trial {n}: {v:.4g}</title></circle>')
        elif kind == "pruned":
            out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="4" fill="none" stroke="#999" stroke-width="1.5">'
                       f'<title>trial {n}: pruned at {v:.4g}</title></circle>')
        else:
            out.append(f'<path d="M{cx - 4:.1f},{cy - 4:.1f}L{cx + 4:.1f},{cy + 4:.1f}M{cx - 4:.1f},{cy + 4:.1f}'
                       f'L{cx + 4:.1f},{cy - 4:.1f}" stroke="#ff7f0e" stroke-width="2"><title>trial {n}: infeasible '
                       f'({v:.4g} with the penalty)</title></path>')
        if n in starts:
            out.append(f'<circle cx="{cx:.1f}" cy="{cy:.1f}" r="8" fill="none" stroke="#2ca02c" stroke-width="1.5"/>')
    out.append("</svg>")
    legend = ('<p class="legend"><span style="color:#1f77b4">●</span> complete &nbsp; '
              '<span style="color:#999">○</span> pruned (value at the stage it was pruned) &nbsp; '
              '<span style="color:#ff7f0e">✕</span> infeasible (constraint broken; drawn at the edge) &nbsp; '
              '<span style="color:#2ca02c">◯</span> the start (trial 0) &nbsp; '
              '<span style="color:#d62728">━</span> best so far</p>')
    return "".join(out) + legend


def importance_svg(importances: dict[str, float]) -> str:
    if not importances:
        return ""
    items = sorted(importances.items(), key=lambda kv: -kv[1])
    row, left = 24, 200
    h = PAD_T + row * len(items) + 8
    top = max(max(v for _, v in items), 1e-9)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" '
           f'font-family="sans-serif" font-size="12">']
    for k, (name, v) in enumerate(items):
        yy = PAD_T + k * row
        w = (W - left - 80) * v / top
        out.append(f'<text x="{left - 8}" y="{yy + 15}" text-anchor="end">{_e(name)}</text>'
                   f'<rect x="{left}" y="{yy + 3}" width="{w:.1f}" height="{row - 8}" fill="#1f77b4"/>'
                   f'<text x="{left + w + 6:.1f}" y="{yy + 15}">{v:.3f}</text>')
    out.append("</svg>")
    return "".join(out)


def report_html(study: dict, importances: dict[str, float], note: str, objective, penalty: float) -> str:
    """`penalty`: how far an infeasible trial's value is moved (sim/batch/tune.py PENALTY)."""
    trials = study["trials"]
    best = study.get("best")
    counts: dict[str, int] = {}
    for t in trials:
        counts[t["state"]] = counts.get(t["state"], 0) + 1
    start = next((t for t in trials if t.get("start") and t["state"] == "complete"), None)
    summary = [f"<b>{_e(study['target'])}</b> study <b>{_e(study['id'])}</b>, objective <code>{_e(study['objective'])}</code> "
               f"({_e(study['direction'])}), start <code>{_e(study['start_preset'])}</code>",
               f"{len(trials)} trials of {study['n_trials']}: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())),
               f"state {_e(study['state'])}, created {_e(study['created'])}, updated {_e(study['updated'])}"]
    if best:
        line = f"best: trial {best['number']}, value {best['value']:.6g}"
        if start is not None and start["value"] is not None:
            line += f" (the start, trial {start['number']}: {start['value']:.6g})"
        summary.append(line)
    if study.get("preset"):
        summary.append(f"saved as <code>{_e(study['preset'])}</code>")
    cols = sorted({k for t in trials for k in t["params"]})
    mcols = sorted({k for t in trials for k in (t.get("metrics") or {})})
    rows = []
    for t in trials:
        v = t["value"] if t["value"] is not None else (t["intermediate"][-1] if t.get("intermediate") else None)
        state = t["state"] + (" (infeasible)" if t["state"] == "complete" and t.get("feasible") is False else "")
        cells = [str(t["number"]), _e(state + (" (start)" if t.get("start") else "")),
                 "" if v is None else f"{v:.5g}", "" if t.get("wall_s") is None else f"{t['wall_s']:.1f}"]
        cells += [f"{t['params'][c]:.5g}" if c in t["params"] else "" for c in cols]
        cells += [f"{(t.get('metrics') or {})[c]:.4g}" if c in (t.get("metrics") or {}) else "" for c in mcols]
        style = ' class="best"' if best and t["number"] == best["number"] else ""
        rows.append(f"<tr{style}>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    head = "".join(f"<th>{_e(c)}</th>" for c in ["trial", "state", "value", "wall s", *cols, *mcols])
    best_params = ""
    if best:
        best_params = "<table>" + "".join(f"<tr><td>{_e(k)}</td><td>{v:.6g}</td></tr>" for k, v in best["params"].items()) + "</table>"
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>Tuning study {_e(study['id'])}</title>
<style>
body {{ font-family: sans-serif; margin: 24px; color: #222; max-width: 1100px; }}
table {{ border-collapse: collapse; font-size: 12px; }} td, th {{ border: 1px solid #ddd; padding: 2px 6px; text-align: right; }}
th {{ background: #f0f0f0; }} tr.best td {{ background: #fff3c4; }} .legend {{ font-size: 12px; color: #555; }}
code {{ background: #f4f4f4; padding: 0 3px; }}
</style></head><body>
<h1>Tuning study {_e(study['id'])}</h1>
<p>{'<br>'.join(summary)}</p>
<h2>Objective over trials</h2>
{objective_svg(trials, study['direction'], penalty)}
<p class="legend">Constraints: {_e(', '.join(str(c) for c in objective.constraints) or 'none')}. An infeasible
trial's value is its metric moved {penalty:g} plus its violation the wrong way.</p>
<h2>Parameter importances</h2>
{importance_svg(importances) or f'<p>{_e(note)}</p>'}
<h2>Best parameters</h2>
{best_params or '<p>none yet</p>'}
<h2>Trials</h2>
<table><tr>{head}</tr>{''.join(rows)}</table>
</body></html>
"""
