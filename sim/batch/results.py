"""Aggregating a batch's results and comparing two batches.

    summarize(tasks, results)      # the "summary" of a batch file (/work/batch-formats.md)
    compare(a, b)                  # per metric: B - A, its 95 % CI, a verdict
    summary_table(data), compare_table(rows)   # rich tables

Statistics (no SciPy: the t quantile comes from the regularized incomplete beta function):
- a mean: the 95 % t-interval, mean ± t(0.975, n-1) · s / √n (n = 1: the interval is the point);
- a rate (a 0/1 metric: win, draw, loss, passed, ...): the 95 % Wilson score interval;
- compare, a mean: B − A with Welch's interval, ± t(0.975, ν) · √(s²a/na + s²b/nb), ν by
  Welch–Satterthwaite; a rate: pB − pA with Newcombe's hybrid score interval (from the two Wilson
  intervals; Welch on 0/1 data says nothing when one side is all 0 or all 1).
The verdict: the interval excludes 0 → "better" or "worse" for a metric whose good direction is
known (DIRECTION: falls lower is better, goals_for higher, ...), else "higher" / "lower"; an
interval that holds 0 → "no clear difference". Only tasks with status "ok" count.

This is sim code, not robot software: it writes no blackboard table.
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import Any

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

Z95 = 1.959963984540054
RATES = frozenset({"win", "draw", "loss", "passed"})
# +1: higher is better, -1: lower is better (metrics not named here get no better/worse verdict)
DIRECTION: dict[str, int] = {
    "goals_for": 1, "goal_diff": 1, "win": 1, "shots_for": 1, "possession_pct": 1, "touches": 1,
    "passed": 1, "fwd": 1, "back": 1, "side": 1, "turn": 1, "push_x": 1, "push_y": 1, "push_min": 1,
    "track_min": 1, "kicks_ok": 1, "rtf_oracle": 1, "rtf_vision": 1, "score_pct_vs_static": 1,
    "goals_per_half": 1, "speedup": 1,
    "goals_against": -1, "loss": -1, "shots_against": -1, "falls": -1, "falls_random": -1, "penalties": -1,
    "loc_error_m": -1, "still_max_s": -1, "faults": -1, "stuck": -1, "falls_per_min": -1, "cpu_s": -1,
    "wall_s": -1, "sim_s": 0,
}
# time and speed figures follow the machine's load (other jobs, turbo, the other workers), not the
# change: compare shows their difference but gives no verdict
LOAD_DEPENDENT = frozenset({"cpu_s", "wall_s", "rtf", "rtf_oracle", "rtf_vision", "speedup", "speedup_cpu",
                            "speedup_with_init", "serial_s", "ray_s", "init_s", "serial_cpu_s", "ray_task_cpu_s",
                            "driver_cpu_s", "overhead_s_per_task", "overhead_warm_s", "dispatch_s", "queue_s"})
COMPARE_FORMAT = "touchline-compare/1"


def load_dependent(name: str) -> bool:
    return name in LOAD_DEPENDENT or name.startswith("rtf") or name.endswith("cpu_s") or name.endswith("wall_s")


# ------------------------------------------------------------------------------- distributions
def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def betainc(a: float, b: float, x: float) -> float:
    """The regularized incomplete beta function I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    ln = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(ln) * _betacf(a, b, x) / a
    return 1.0 - math.exp(ln) * _betacf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    tail = 0.5 * betainc(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p: float, df: float) -> float:
    """The p quantile of Student's t with `df` (real) degrees of freedom, by bisection."""
    if not 0.0 < p < 1.0 or df <= 0:
        raise ValueError(f"t_quantile needs 0 < p < 1 and df > 0, got p={p}, df={df}")
    if p < 0.5:
        return -t_quantile(1.0 - p, df)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, df) < p:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_cdf(mid, df) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


# ------------------------------------------------------------------------------- one sample
def _mean_var(xs: list[float]) -> tuple[float, float]:
    n = len(xs)
    m = sum(xs) / n
    v = sum((x - m) ** 2 for x in xs) / (n - 1) if n > 1 else 0.0
    return m, v


def mean_ci(xs: Iterable[float]) -> dict[str, Any]:
    """{"mean", "ci95_low", "ci95_high", "n", "sd"}: the t-interval (the point itself for n = 1)."""
    xs = [float(x) for x in xs]
    n = len(xs)
    if n == 0:
        return {"mean": None, "ci95_low": None, "ci95_high": None, "n": 0, "sd": None}
    m, v = _mean_var(xs)
    half = t_quantile(0.975, n - 1) * math.sqrt(v / n) if n > 1 else 0.0
    return {"mean": m, "ci95_low": m - half, "ci95_high": m + half, "n": n, "sd": math.sqrt(v)}


def wilson(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of k successes in n."""
    if n == 0:
        return (0.0, 1.0)
    p, z2 = k / n, Z95 * Z95
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z95 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def rate_ci(xs: Iterable[float]) -> dict[str, Any]:
    xs = [float(x) for x in xs]
    n = len(xs)
    if n == 0:
        return {"mean": None, "ci95_low": None, "ci95_high": None, "n": 0, "rate": True}
    k = int(round(sum(1 for x in xs if x >= 0.5)))
    lo, hi = wilson(k, n)
    return {"mean": k / n, "ci95_low": lo, "ci95_high": hi, "n": n, "rate": True}


def is_rate(name: str, xs: list[float]) -> bool:
    return name in RATES and all(x in (0.0, 1.0) for x in xs)


def aggregate(results: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per metric over the ok results: a rate (Wilson) or a mean (t-interval)."""
    values: dict[str, list[float]] = {}
    for r in results:
        if r.get("status") != "ok":
            continue
        for k, v in (r.get("metrics") or {}).items():
            if isinstance(v, (int, float)) and math.isfinite(v):
                values.setdefault(k, []).append(float(v))
    return {k: (rate_ci(xs) if is_rate(k, xs) else mean_ci(xs)) for k, xs in sorted(values.items())}


def summarize(tasks, results: list[dict[str, Any]], running: int = 0) -> dict[str, Any]:
    """The batch file's summary: counts, every metric aggregated, the win rate; per task label
    ("groups", Task.label) when the batch has more than one (each scenario's pass rate, each walk
    preset's figures)."""
    names = {t.label for t in tasks}
    done = [r for r in results if r.get("status") == "ok"]
    metrics = aggregate(results)
    out: dict[str, Any] = {"total": len(tasks), "done": len(done),
                           "failed": sum(1 for r in results if r.get("status") != "ok"),
                           "timeouts": sum(1 for r in results if r.get("status") == "timeout"),
                           "running": running, "metrics": metrics,
                           "win_rate": metrics["win"]["mean"] if "win" in metrics else None}
    if len(names) > 1:
        by_task = {t.id: t.label for t in tasks}
        out["groups"] = {n: aggregate([r for r in results if by_task.get(r["task"]) == n]) for n in sorted(names)}
    return out


# ------------------------------------------------------------------------------- two samples
def welch(a: list[float], b: list[float]) -> tuple[float, float, float, float]:
    """(mean b − mean a, CI low, CI high, ν) with Welch's t-interval."""
    ma, va = _mean_var(a)
    mb, vb = _mean_var(b)
    na, nb = len(a), len(b)
    d = mb - ma
    se2 = va / na + vb / nb
    if se2 == 0.0:
        return d, d, d, math.inf
    denom = ((va / na) ** 2 / (na - 1) if na > 1 else 0.0) + ((vb / nb) ** 2 / (nb - 1) if nb > 1 else 0.0)
    nu = se2 * se2 / denom if denom > 0 else math.inf
    t = Z95 if math.isinf(nu) else t_quantile(0.975, nu)
    half = t * math.sqrt(se2)
    return d, d - half, d + half, nu


def newcombe(ka: int, na: int, kb: int, nb: int) -> tuple[float, float, float]:
    """(pB − pA, CI low, CI high): Newcombe's hybrid score interval (method 10)."""
    pa, pb = ka / na, kb / nb
    la, ua = wilson(ka, na)
    lb, ub = wilson(kb, nb)
    d = pb - pa
    return d, d - math.sqrt((pb - lb) ** 2 + (ua - pa) ** 2), d + math.sqrt((ub - pb) ** 2 + (pa - la) ** 2)


def _values(data: dict[str, Any]) -> dict[str, list[float]]:
    values: dict[str, list[float]] = {}
    for r in data.get("results", []):
        if r.get("status") != "ok":
            continue
        for k, v in (r.get("metrics") or {}).items():
            if isinstance(v, (int, float)) and math.isfinite(v):
                values.setdefault(k, []).append(float(v))
    return values


def verdict(name: str, low: float, high: float) -> str:
    if low <= 0.0 <= high:
        return "no clear difference"
    up = low > 0.0
    sign = DIRECTION.get(name, 0)
    if sign == 0:
        return "higher" if up else "lower"
    return "better" if (up == (sign > 0)) else "worse"


def compare(a: dict[str, Any], b: dict[str, Any]) -> list[dict[str, Any]]:
    """Per metric both batches have: B relative to A (A the baseline). Rows of
    {metric, n_a, mean_a, n_b, mean_b, diff, ci95_low, ci95_high, method, direction, verdict, note}.
    A mean needs n >= 2 on both sides: else the verdict is "too few runs" and no interval (None)."""
    va, vb = _values(a), _values(b)
    rows = []
    for name in sorted(set(va) & set(vb)):
        xa, xb = va[name], vb[name]
        if is_rate(name, xa) and is_rate(name, xb):
            ka, kb = int(sum(xa)), int(sum(xb))
            d, lo, hi = newcombe(ka, len(xa), kb, len(xb))
            method = "newcombe"
        elif len(xa) < 2 or len(xb) < 2:
            # one run has no spread to go by: Welch would treat it as exact and call any gap a change
            d = sum(xb) / len(xb) - sum(xa) / len(xa)
            lo, hi, method = None, None, "n<2"
        else:
            d, lo, hi, _ = welch(xa, xb)
            method = "welch"
        sign = DIRECTION.get(name, 0)
        note = ""
        if load_dependent(name):
            said = "(machine load)"  # a time or speed: it follows the load, not the change
        elif lo is None:
            said, note = "too few runs", f"n={len(xa)}/{len(xb)}, a mean needs 2 runs on each side"
        else:
            said = verdict(name, lo, hi)
            if method == "newcombe" and min(len(xa), len(xb)) < 10:
                note = f"n={len(xa)}/{len(xb)}"  # Newcombe holds for small n, but say how small
        rows.append({"metric": name, "n_a": len(xa), "mean_a": sum(xa) / len(xa), "n_b": len(xb),
                     "mean_b": sum(xb) / len(xb), "diff": d, "ci95_low": lo, "ci95_high": hi, "method": method,
                     "direction": {1: "higher is better", -1: "lower is better"}.get(sign, "—"),
                     "verdict": said, "note": note})
    # the tasks that gave no result: a change that crashes games must not look better by losing them
    fa, fb = _failures(a), _failures(b)
    if fa[1] and fb[1]:
        d, lo, hi = newcombe(fa[0], fa[1], fb[0], fb[1])
        rows.append({"metric": "failed_tasks", "n_a": fa[1], "mean_a": fa[0] / fa[1], "n_b": fb[1],
                     "mean_b": fb[0] / fb[1], "diff": d, "ci95_low": lo, "ci95_high": hi, "method": "newcombe",
                     "direction": "lower is better", "verdict": verdict("faults", lo, hi),
                     "note": f"{fa[0]}/{fa[1]} vs {fb[0]}/{fb[1]}"})
    return rows


def _failures(data: dict[str, Any]) -> tuple[int, int]:
    """(tasks failed or timed out, tasks with a result)."""
    results = data.get("results", [])
    return sum(1 for r in results if r.get("status") != "ok"), len(results)


def side(data: dict[str, Any], path: str) -> dict[str, Any]:
    results = data.get("results", [])
    return {"path": str(path), "id": data.get("id"), "kind": data.get("kind"), "tasks": len(data.get("tasks", [])),
            "ok": sum(1 for r in results if r.get("status") == "ok"),
            "failed": sum(1 for r in results if r.get("status") == "failed"),
            "timeouts": sum(1 for r in results if r.get("status") == "timeout")}


def task_setups(data: dict[str, Any]) -> set[str]:
    """The tasks without their seeds: what must be the same in A and B for a fair comparison."""
    return {json.dumps({"kind": t.get("kind"), "name": t.get("name"), "params": t.get("params")}, sort_keys=True,
                       default=str) for t in data.get("tasks", [])}


def comparability(a: dict[str, Any], b: dict[str, Any]) -> tuple[str | None, list[str]]:
    """(a reason to refuse, warnings). Different kinds cannot be compared; different task
    parameters (other than the seeds) can, but the difference may be theirs, not the change's."""
    if a.get("kind") != b.get("kind"):
        return f"A is a {a.get('kind')} batch and B a {b.get('kind')} batch: only batches of one kind compare", []
    sa, sb = task_setups(a), task_setups(b)
    if sa != sb:
        only_a = sorted(sa - sb)[:1]
        only_b = sorted(sb - sa)[:1]
        return None, [f"A and B differ in their tasks' parameters (not only seeds): A has {len(sa - sb)} setup(s) "
                      f"B lacks{' e.g. ' + only_a[0] if only_a else ''}, B has {len(sb - sa)} A lacks"
                      f"{' e.g. ' + only_b[0] if only_b else ''}"]
    return None, []


# ------------------------------------------------------------------------------- progress
def eta_s(walls: list[float], queued: int, running_elapsed: list[float], workers: int) -> float | None:
    """Seconds left: the mean wall time of the finished tasks times the work still to do (each
    queued task a whole one, each running one what it has left of the mean, at least 0), shared by
    the workers that will be busy. None before any task finished (nothing to go by). Ours, not
    rich's: its speed estimate looks back 30 s only and says nothing of tasks longer than that."""
    if queued == 0 and not running_elapsed:
        return 0.0
    if not walls:
        return None
    mean = sum(walls) / len(walls)
    work = mean * queued + sum(max(0.0, mean - e) for e in running_elapsed)
    busy = max(1, min(int(workers), queued + len(running_elapsed)))
    return work / busy


# ------------------------------------------------------------------------------- tables
def _f(v: Any, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        if math.isinf(v):
            return "∞" if v > 0 else "-∞"
        return f"{v:.{digits}g}" if abs(v) >= 1000 else f"{v:.{digits}f}".rstrip("0").rstrip(".") or "0"
    return str(v)


def summary_table(data: dict[str, Any], title: str | None = None):
    from rich.markup import escape
    from rich.table import Table

    s = data["summary"]
    t = Table(title=escape(title) if title else f"{escape(str(data['id']))}: {s['done']}/{s['total']} ok, {s['failed']} failed "
              f"({s.get('timeouts', 0)} timeouts), state {data['state']}")
    for col in ("metric", "mean", "95 % CI", "n", "kind"):
        t.add_column(col, justify="left" if col in ("metric", "kind") else "right")
    groups = {"": s["metrics"], **(s.get("groups") or {})}  # all tasks, then per scenario / preset
    for group, metrics in groups.items():
        for name, m in metrics.items():
            label = f"{group}.{name}" if group else name
            kind = "rate (Wilson)" if m.get("rate") else "mean (t)"
            ci = ("n=1, no interval" if m["n"] == 1 and not m.get("rate")  # a point, not a zero-width interval
                  else f"{_f(m['ci95_low'])} .. {_f(m['ci95_high'])}")
            t.add_row(escape(label), _f(m["mean"]), ci, str(m["n"]), kind)
    return t


def failures_table(data: dict[str, Any]):
    from rich.markup import escape
    from rich.table import Table

    bad = [r for r in data["results"] if r.get("status") != "ok"]
    if not bad:
        return None
    t = Table(title="failed tasks")
    for col in ("task", "status", "attempts", "error"):
        t.add_column(col)
    for r in bad:
        t.add_row(escape(str(r["task"])), escape(str(r["status"])), str(r.get("attempts", "")),
                  escape(str(r.get("error") or "")))
    return t


def compare_table(rows: list[dict[str, Any]], a_name: str, b_name: str):
    from rich.markup import escape
    from rich.table import Table

    t = Table(title=f"{escape(str(b_name))} (B) against {escape(str(a_name))} (A): B − A with its 95 % CI")
    for col in ("metric", "A", "B", "B − A", "95 % CI", "n A/B", "better", "verdict"):
        t.add_column(col, justify="left" if col in ("metric", "better", "verdict") else "right",
                     no_wrap=col == "metric")
    colour = {"better": "green", "worse": "red", "(machine load)": "dim"}
    for r in rows:
        v = r["verdict"]
        said = escape(v + (f" ({r['note']})" if r.get("note") else ""))
        ci = "no interval" if r["ci95_low"] is None else f"{_f(r['ci95_low'])} .. {_f(r['ci95_high'])}"
        t.add_row(escape(r["metric"]), _f(r["mean_a"]), _f(r["mean_b"]), _f(r["diff"]), ci, f"{r['n_a']}/{r['n_b']}", r["direction"],
                  f"[{colour[v]}]{said}[/{colour[v]}]" if v in colour else said)
    return t
