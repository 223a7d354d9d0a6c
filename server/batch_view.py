"""The Batches panel's data: the batch runs and tuning studies in the batches folder (`[batches] dir`
in configs/server/dashboard.toml), read from the files `touchline batch` and `touchline tune` write
(formats: `batches/<id>.json` "touchline-batch/1", `batches/<id>.study.json` "touchline-study/1",
with the study's `<id>.html` report next to it).

The runners rewrite their file after every task or trial (atomically, but a file may still be cut
short, hand-edited or of another format version): such a file is listed as unreadable with the
reason (file, and where in it), never breaks the listing. Ids are file names in the folder only:
`resolve_entry` refuses anything that is not a plain name or that resolves outside the folder.

This is server code: it reads and writes no blackboard table.
"""
from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

BATCH_FORMAT = "touchline-batch/1"
STUDY_FORMAT = "touchline-study/1"
COMPARE_PREFIX = "touchline-compare/"  # `touchline batch compare --json` output: not a batch, not listed
STUDY_SUFFIX = ".study.json"
MAX_FILE_BYTES = 64 << 20     # a 1,000-task batch with full game results is ~10 MB
MAX_ENTRIES = 500             # newest first beyond that
ID_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,120}")
STALE_GRACE_S = 120.0         # a "running" file not rewritten for its longest task time + this: its runner is gone?
# metrics shown first (and as headline figures), when a batch has them; then the rest by name
PREFERRED_METRICS = ("win", "goal_diff", "goals_for", "goals_against", "draw", "loss", "shots_for", "falls",
                     "passed", "fwd", "score")


class BatchError(Exception):
    """Something the API answers with `status` and this message."""

    def __init__(self, message: str, status: int = 404):
        super().__init__(message)
        self.status = status


# ---------------------------------------------------------------- the files' schemas (lenient: extra keys kept)
class _Loose(BaseModel):
    model_config = ConfigDict(extra="allow")


class TaskIn(_Loose):
    id: str = Field(min_length=1)
    kind: str = Field(min_length=1, description="game, scenario, bench (or a kind this dashboard does not open)")
    name: str = ""
    seed: int | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    timeout_s: float | None = None


class ResultIn(_Loose):
    task: str = Field(min_length=1)
    status: str = Field(min_length=1, description="ok, failed or timeout")
    attempts: int = 1
    error: str | None = None
    wall_s: float | None = None
    worker: str | None = None
    started: str | None = None
    finished: str | None = None
    metrics: dict[str, Any] = Field(default_factory=dict)
    result: Any = None


class MetricSummary(_Loose):
    mean: float | None = None
    ci95_low: float | None = None
    ci95_high: float | None = None
    n: int | None = None
    rate: bool = False  # a proportion (win): its interval is Wilson's, not symmetric


class SummaryIn(_Loose):
    total: int | None = None
    done: int | None = None
    failed: int | None = None
    running: int | None = None
    metrics: dict[str, MetricSummary] = Field(default_factory=dict)
    win_rate: float | None = None


class BatchIn(_Loose):
    format: Literal["touchline-batch/1"]
    id: str = ""
    kind: str = ""
    created: str | None = None
    updated: str | None = None
    argv: list[str] = Field(default_factory=list)
    address: str | None = None
    workers: int | None = None
    state: Literal["running", "done", "interrupted", "failed"]
    tasks: list[TaskIn]
    results: list[ResultIn] = Field(default_factory=list)
    summary: SummaryIn = Field(default_factory=SummaryIn)


class TrialIn(_Loose):
    number: int
    state: Literal["complete", "pruned", "fail", "running"]
    value: float | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    wall_s: float | None = None
    intermediate: list[float | None] = Field(default_factory=list)  # beyond the shared format (sim/batch/tune.py)
    feasible: bool | None = None
    start: bool = False
    error: str | None = None


class BestIn(_Loose):
    number: int
    value: float | None = None
    params: dict[str, Any] = Field(default_factory=dict)


class StudyIn(_Loose):
    format: Literal["touchline-study/1"]
    id: str = ""
    target: str = ""
    objective: str = ""
    direction: Literal["maximize", "minimize"] = "maximize"
    created: str | None = None
    updated: str | None = None
    state: Literal["running", "done", "interrupted", "failed"]
    n_trials: int | None = None
    start_preset: str | None = None
    trials: list[TrialIn] = Field(default_factory=list)
    best: BestIn | None = None
    preset: str | None = None
    report: str | None = None


# ---------------------------------------------------------------- the folder
def batches_dir(setting: str, root: Path) -> Path:
    p = Path(setting)
    return (p if p.is_absolute() else root / p).resolve()


def check_id(entry_id: str, what: str = "batch") -> str:
    if not ID_RE.fullmatch(entry_id) or ".." in entry_id:
        raise BatchError(f"{what} id {entry_id[:80]!r}: letters, digits and _ . + - only, starting with a letter "
                         f"or digit (the name of its file in the batches folder)", 400)
    return entry_id


def resolve_entry(folder: Path, entry_id: str, study: bool) -> Path:
    """The file of a batch (`<id>.json`) or study (`<id>.study.json`) in the folder; 400 for a name that
    is not one, 403 for one that resolves outside the folder (a symbolic link), 404 for none."""
    what = "study" if study else "batch"
    check_id(entry_id, what)
    if not study and entry_id.endswith(".study"):
        raise BatchError(f"{entry_id[:-6]!r} is a tuning study: GET /api/batches/studies/{entry_id[:-6]}")
    name = entry_id + (STUDY_SUFFIX if study else ".json")
    try:
        full = (folder / name).resolve()
    except (OSError, RuntimeError) as err:
        raise BatchError(f"{what} {entry_id!r} cannot be resolved in {folder}: {err}") from None
    if full.parent != folder:
        raise BatchError(f"{what} {entry_id!r} lies outside the batches folder {folder} (a link?): refused", 403)
    if not full.is_file():
        raise BatchError(f"no {what} {entry_id!r} in {folder} (GET /api/batches lists them)")
    return full


def _read_json(path: Path) -> Any:
    """The decoded file; ValueError with a one-line reason (where in the file) otherwise."""
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ValueError(f"{size} bytes, more than the {MAX_FILE_BYTES >> 20} MiB the dashboard reads")
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise ValueError(f"cannot be read: {err.strerror}") from None
    if not text.strip():
        raise ValueError("the file is empty (being written?)")
    try:
        return _clean(json.loads(text))
    except json.JSONDecodeError as err:
        cut = " (cut short: being written?)" if err.pos >= len(text.rstrip()) - 1 else ""
        raise ValueError(f"not JSON at line {err.lineno} column {err.colno}: {err.msg}{cut}") from None
    except RecursionError:
        raise ValueError("nested too deeply to be a batch or study file") from None


def _clean(v: Any) -> Any:
    """NaN and infinities (Python's json writes them) as None: the answers are strict JSON."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_clean(x) for x in v]
    return v


def _validation_reason(err: ValidationError) -> str:
    probs = [f"{'.'.join(str(p) for p in e['loc']) or '(top)'}: {e['msg']}" for e in err.errors()[:3]]
    more = f" (+{err.error_count() - 3} more)" if err.error_count() > 3 else ""
    return "; ".join(probs) + more


class NotListed(ValueError):
    """A JSON file of ours that is no batch (a comparison): skipped by the listing, not "unreadable"."""


def load_batch(path: Path) -> BatchIn:
    data = _read_json(path)
    if isinstance(data, dict) and str(data.get("format")).startswith(COMPARE_PREFIX):
        raise NotListed(f"{path.name} is a comparison ({data.get('format')}), not a batch")
    if isinstance(data, dict) and data.get("format") not in (None, BATCH_FORMAT):
        raise ValueError(f"format {data.get('format')!r}, this dashboard reads {BATCH_FORMAT!r}")
    try:
        return BatchIn.model_validate(data)
    except ValidationError as err:
        raise ValueError(_validation_reason(err)) from None


def load_study(path: Path) -> StudyIn:
    data = _read_json(path)
    if isinstance(data, dict) and data.get("format") not in (None, STUDY_FORMAT):
        raise ValueError(f"format {data.get('format')!r}, this dashboard reads {STUDY_FORMAT!r}")
    try:
        return StudyIn.model_validate(data)
    except ValidationError as err:
        raise ValueError(_validation_reason(err)) from None


def _finite(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)) and math.isfinite(v):
        return float(v)
    return None


def _iso(mtime: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(mtime))


# ---------------------------------------------------------------- batches
def latest_results(b: BatchIn) -> dict[str, ResultIn]:
    """Task id -> its result (the last one written, should a task appear twice)."""
    return {r.task: r for r in b.results}


def progress(b: BatchIn) -> dict[str, int]:
    res = latest_results(b)
    ids = {t.id for t in b.tasks}
    done = sum(1 for tid, r in res.items() if tid in ids and r.status == "ok")
    failed = sum(1 for tid, r in res.items() if tid in ids and r.status != "ok")
    total = len(b.tasks)
    running = 0
    if b.state == "running":
        running = max(0, min(b.summary.running or 0, total - done - failed))
    return {"total": total, "done": done, "failed": failed, "running": running,
            "pending": total - done - failed - running}


def metric_names(results: list[ResultIn]) -> list[str]:
    """The metrics of the results (numbers only), the preferred ones first."""
    seen: dict[str, None] = {}
    for r in results:
        for k, v in r.metrics.items():
            if _finite(v) is not None:
                seen.setdefault(k, None)
    rank = {k: i for i, k in enumerate(PREFERRED_METRICS)}
    return sorted(seen, key=lambda k: (rank.get(k, len(rank)), k))


def headline_batch(b: BatchIn) -> list[dict[str, Any]]:
    """Up to three figures for the list: the win rate, then the first metrics' means with their CI."""
    out: list[dict[str, Any]] = []
    if b.summary.win_rate is not None and _finite(b.summary.win_rate) is not None:
        out.append({"name": "win rate", "value": b.summary.win_rate, "unit": "%"})
    names = [n for n in metric_names(b.results) if n in b.summary.metrics and n != "win"]
    names += [n for n in b.summary.metrics if n not in names and n != "win"]
    for n in names:
        if len(out) >= 3:
            break
        m = b.summary.metrics[n]
        if m.mean is None or _finite(m.mean) is None:
            continue
        out.append({"name": n, "value": m.mean, "ci95_low": m.ci95_low, "ci95_high": m.ci95_high, "n": m.n})
    return out


def _stale(state: str, mtime: float, longest_s: float | None, now: float) -> bool:
    return state == "running" and now - mtime > (longest_s or 600.0) + STALE_GRACE_S


def batch_entry(path: Path, b: BatchIn, now: float) -> dict[str, Any]:
    mtime = path.stat().st_mtime
    longest = max((t.timeout_s or 0.0 for t in b.tasks), default=0.0) or None
    return {"id": path.name[:-len(".json")], "type": "batch", "kind": b.kind or None, "file": path.name,
            "state": b.state, "stale": _stale(b.state, mtime, longest, now), "progress": progress(b),
            "created": b.created, "updated": b.updated or _iso(mtime), "modified_s": mtime,
            "workers": b.workers, "address": b.address, "headline": headline_batch(b), "unreadable": None}


def task_rows(b: BatchIn) -> list[dict[str, Any]]:
    res = latest_results(b)
    rows = []
    for t in b.tasks:
        r = res.get(t.id)
        status = r.status if r is not None else ("running/pending" if b.state == "running" else "not run")
        openable, why = task_openable(t)
        rows.append({"id": t.id, "kind": t.kind, "name": t.name, "seed": t.seed, "params": t.params,
                     "timeout_s": t.timeout_s, "status": status, "attempts": r.attempts if r else 0,
                     "error": r.error if r else None, "wall_s": r.wall_s if r else None,
                     "worker": r.worker if r else None, "started": r.started if r else None,
                     "finished": r.finished if r else None,
                     "metrics": {k: v for k, v in (r.metrics if r else {}).items() if _finite(v) is not None},
                     "score": _score(r), "openable": openable, "open_note": why})
    return rows


def _score(r: ResultIn | None) -> str | None:
    """'2 : 1' (blue : red) of a game's metrics or result, else None."""
    if r is None:
        return None
    m = r.metrics
    for a, b in (("goals_for", "goals_against"), ("goals_blue", "goals_red")):
        if _finite(m.get(a)) is not None and _finite(m.get(b)) is not None:
            return f"{int(m[a])} : {int(m[b])}"
    res = r.result if isinstance(r.result, dict) else {}
    game = res.get("game") if isinstance(res.get("game"), dict) else res  # the runner nests Game.result()
    score = game.get("score")
    if isinstance(score, dict) and {"blue", "red"} <= score.keys():
        return f"{score['blue']} : {score['red']}"
    return None


def task_openable(t: TaskIn) -> tuple[bool, str | None]:
    if t.kind == "game":
        return True, None
    if t.kind == "scenario":
        return False, (f"scenario {t.name!r} places its robots in code (sim/scenarios): the viewer cannot load it as "
                       f"a scene; run it with `touchline scenario {t.name} --seed {t.seed}`")
    return False, f"a {t.kind} task ({t.name}) has no game to open"


def batch_detail(path: Path, now: float) -> dict[str, Any]:
    try:
        b = load_batch(path)
    except ValueError as err:
        raise BatchError(f"batch file {path.name} is unreadable: {err}", 422) from None
    out = batch_entry(path, b, now)
    results = list(latest_results(b).values())
    failures = [{"task": r.task, "status": r.status, "error": r.error, "attempts": r.attempts}
                for r in results if r.status != "ok"]
    summary = {"metrics": {k: v.model_dump(include={"mean", "ci95_low", "ci95_high", "n", "rate"})
                           for k, v in b.summary.metrics.items()},
               "win_rate": b.summary.win_rate, "failures": failures}
    out.update(argv=b.argv, metric_names=metric_names(results), tasks=task_rows(b), summary=summary)
    return out


def find_task(b: BatchIn, task_id: str) -> TaskIn:
    for t in b.tasks:
        if t.id == task_id:
            return t
    raise BatchError(f"batch {b.id or '?'} has no task {task_id!r} ({len(b.tasks)} tasks; "
                     f"GET /api/batches/<id> lists them)")


def task_detail(path: Path, task_id: str) -> dict[str, Any]:
    try:
        b = load_batch(path)
    except ValueError as err:
        raise BatchError(f"batch file {path.name} is unreadable: {err}", 422) from None
    t = find_task(b, task_id)
    r = latest_results(b).get(task_id)
    return {"task": t.model_dump(), "result": r.model_dump() if r else None}


# ---------------------------------------------------------------- studies
def trial_counts(s: StudyIn) -> dict[str, int]:
    out = {"complete": 0, "pruned": 0, "fail": 0, "running": 0}
    for t in s.trials:
        out[t.state] += 1
    return out


def study_entry(path: Path, s: StudyIn, now: float) -> dict[str, Any]:
    mtime = path.stat().st_mtime
    counts = trial_counts(s)
    finished = counts["complete"] + counts["pruned"] + counts["fail"]
    longest = max((t.wall_s or 0.0 for t in s.trials), default=0.0) * 3 or None
    head = []
    if s.best is not None and s.best.value is not None:
        head.append({"name": "best", "value": s.best.value, "trial": s.best.number})
    return {"id": path.name[:-len(STUDY_SUFFIX)], "type": "study", "kind": s.target or None, "file": path.name,
            "state": s.state, "stale": _stale(s.state, mtime, longest, now),
            "progress": {"total": max(s.n_trials or 0, len(s.trials)), "done": counts["complete"] + counts["pruned"],
                         "failed": counts["fail"], "running": counts["running"] if s.state == "running" else 0,
                         "pending": max(0, max(s.n_trials or 0, len(s.trials)) - finished - counts["running"])},
            "created": s.created, "updated": s.updated or _iso(mtime), "modified_s": mtime,
            "objective": s.objective, "direction": s.direction, "headline": head, "unreadable": None}


def report_file(folder: Path, s: StudyIn) -> Path | None:
    """The study's HTML report, if it names a plain file in the folder that exists."""
    if not s.report:
        return None
    name = Path(s.report).name  # the format gives a file name; a path is taken by its last part only
    if not ID_RE.fullmatch(name) or not name.endswith((".html", ".htm", ".png")):
        return None
    p = (folder / name).resolve()
    return p if p.parent == folder and p.is_file() else None


def study_detail(folder: Path, path: Path, now: float) -> dict[str, Any]:
    try:
        s = load_study(path)
    except ValueError as err:
        raise BatchError(f"study file {path.name} is unreadable: {err}", 422) from None
    out = study_entry(path, s, now)
    sid = out["id"]
    rep = report_file(folder, s)
    preset = s.preset
    out.update(start_preset=s.start_preset, n_trials=s.n_trials, counts=trial_counts(s),
               trials=[_trial_out(t) for t in sorted(s.trials, key=lambda t: t.number)],
               best=s.best.model_dump(include={"number", "value", "params"}) if s.best else None,
               preset=preset, preset_name=Path(preset).stem if preset else None,
               report=s.report, report_url=f"/api/batches/studies/{sid}/report" if rep else None,
               report_missing=bool(s.report) and rep is None)
    return out


def _trial_out(t: TrialIn) -> dict[str, Any]:
    out = t.model_dump(include={"number", "state", "value", "params", "wall_s", "feasible", "start", "error"})
    # a pruned trial has no value: its last intermediate one says where it stood when it was stopped
    last = next((v for v in reversed(t.intermediate) if v is not None), None)
    out["last_intermediate"] = last
    return out


# ---------------------------------------------------------------- the listing
def list_entries(folder: Path, now: float | None = None) -> dict[str, Any]:
    """Every batch and study file in the folder, newest first; unreadable ones with their reason."""
    now = time.time() if now is None else now
    entries: list[dict[str, Any]] = []
    if folder.is_dir():
        files = []
        for p in folder.glob("*.json"):
            if p.name.startswith("."):
                continue  # write_atomic's temp files (.<name>.<random>.tmp) and hidden files
            try:
                files.append((p.stat().st_mtime, p))
            except OSError:
                continue
        files.sort(key=lambda f: (-f[0], f[1].name))
        for mtime, p in files[:MAX_ENTRIES]:
            study = p.name.endswith(STUDY_SUFFIX)
            eid = p.name[:-len(STUDY_SUFFIX)] if study else p.name[:-len(".json")]
            if not ID_RE.fullmatch(eid):
                continue  # not a name the API could open: not ours
            try:
                if p.resolve().parent != folder:
                    raise ValueError("it links to a file outside the batches folder: not read")
                entries.append(study_entry(p, load_study(p), now) if study else batch_entry(p, load_batch(p), now))
            except NotListed:
                continue
            except (ValueError, OSError, RuntimeError) as err:
                entries.append({"id": eid, "type": "study" if study else "batch", "kind": None, "file": p.name,
                                "state": "unreadable", "stale": False, "progress": None, "created": None,
                                "updated": _iso(mtime), "modified_s": mtime, "headline": [],
                                "unreadable": f"{p.name}: {err}"})
    running = any(e["state"] == "running" and not e["stale"] for e in entries)
    return {"folder": str(folder), "exists": folder.is_dir(), "running": running, "entries": entries}


# ---------------------------------------------------------------- opening a game task
GAME_PARAM_KEYS = ("scene", "minutes", "halves", "perception", "opponent", "ready_s", "message_budget",
                   "half_time_s", "break_s")


class GameTaskParams(BaseModel):
    """What of a game task's params the dashboard's game takes (the `touchline game` options)."""
    model_config = ConfigDict(extra="ignore")
    scene: str = Field("game", min_length=1, max_length=120, description="scene name in configs/scenes")
    minutes: float | None = Field(None, ge=0.17, le=60.0, description="length of a half (min)")
    halves: int = Field(2, ge=1, le=2)
    # the defaults of sim/batch/tasks.py game_task (and `touchline game`)
    perception: Literal["oracle", "vision"] = "oracle"
    opponent: str = Field("ours", max_length=400)
    ready_s: float | None = Field(None, ge=5.0, le=600.0)
    message_budget: int | None = Field(None, ge=0, le=65534)
    half_time_s: float | None = Field(None, ge=0.0, le=3600.0)
    break_s: float | None = Field(None, ge=0.0, le=3600.0)


def game_options(t: TaskIn, root: Path) -> tuple[str, dict[str, Any], list[str]]:
    """(scene, Game keywords, params ignored) of a game task; BatchError(422) saying what is wrong."""
    if t.kind != "game":
        raise BatchError(task_openable(t)[1] or f"task {t.id} is not a game", 422)
    try:
        p = GameTaskParams.model_validate(t.params)
    except ValidationError as err:
        raise BatchError(f"task {t.id}: its params cannot make a game: {_validation_reason(err)}", 422) from None
    from sim.scene import list_scenes

    def repo_file(raw: str, what: str) -> Path:
        # files of this repository only: the batch file names them, the server reads them
        path = Path(raw)
        full = (path if path.is_absolute() else root / path).resolve()
        if root.resolve() not in full.parents:
            raise BatchError(f"task {t.id}: {what} {raw!r} lies outside the repository: refused", 422)
        if not full.exists():
            raise BatchError(f"task {t.id}: {what} {raw} does not exist here", 422)
        return full

    scene = p.scene
    if scene.endswith(".toml"):
        scene = str(repo_file(scene, "scene file"))
    elif scene not in list_scenes():
        raise BatchError(f"task {t.id}: scene {p.scene!r} is not in configs/scenes here ({', '.join(list_scenes())})",
                         422)
    if p.opponent.startswith("params:"):
        opponent = f"params:{repo_file(p.opponent[len('params:'):], 'opponent parameters')}"
    elif p.opponent in ("ours", "static"):
        opponent = p.opponent
    else:
        raise BatchError(f"task {t.id}: opponent must be ours, static or params:<path>, got {p.opponent!r}", 422)
    kw: dict[str, Any] = {"seed": t.seed, "opponent": opponent, "halves": p.halves}
    if p.minutes is not None:
        kw["half_s"] = p.minutes * 60.0
    kw["perception"] = p.perception
    for key in ("ready_s", "message_budget"):
        if getattr(p, key) is not None:
            kw[key] = getattr(p, key)
    brk = p.half_time_s if p.half_time_s is not None else p.break_s
    # sim/batch/tasks.py plays a game with a 10 s half-time unless its params say otherwise
    kw["half_time_s"] = brk if brk is not None else 10.0
    known = set(GAME_PARAM_KEYS)
    ignored = sorted(k for k in t.params if k not in known)
    return scene, kw, ignored
