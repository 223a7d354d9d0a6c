"""Running a batch of tasks on Ray, with a results file that is always a valid resume point.

    batch = new_batch("games", tasks, argv=sys.argv, name=None, out_dir="batches")
    with ray_session(address, workers) as info:
        run_batch(batch, info, on_update=progress)      # -> the batch, state "done"
    batch.path                                            # batches/<id>.json (+ <id>.csv)

The file format is /work/batch-formats.md ("touchline-batch/1"): the tasks, one result per
finished task, and a summary (sim/batch/results.py). It is written atomically (temp file + rename)
when the batch starts and after every task that finishes, so a crash or Ctrl-C at any moment
leaves a file that `resume` can continue.

Scheduling. Each task is one Ray task (`num_cpus=1`: one per CPU the cluster offers, each in its
own worker process, so MuJoCo, shared memory and the UDP hub are per process; a game's shm
namespace is private to its pid). Ray's own retries are off (`max_retries=0`); we keep at most
`workers` tasks in flight and retry a task once ourselves:
- a task that raises (a bad parameter, a bug) or whose worker process dies (WorkerCrashedError)
  is retried once; after the second failure it is reported "failed" with both errors;
- a task still running `timeout_s` after it started in its worker is cancelled with
  `ray.cancel(force=True)` (its worker process is killed) and retried once; then "timeout".
  The task is a Ray streaming generator that first yields a start mark, so the limit counts
  from the real start, not from the queue or a fresh worker's start-up (a task that has not
  started START_ALLOWANCE_S after its limit would have run out is over time as well). Ray Client
  (ray://) cannot stream: there the limit counts from the hand-out.
The other tasks go on in either case. Each result also gets `dispatch_s` (hand-out to result,
measured by the driver) and `queue_s` (hand-out to the start mark): Ray's overhead per task is
dispatch_s - wall_s.

Resume. `load_batch(path)` loads a results file; `run_batch` then skips every task that has an
"ok" result and runs the rest (pending ones and those that failed or timed out: a resume usually
follows a fix or a bigger time limit, so failures get a fresh pair of attempts). Tasks are matched
by their stable id (sim/batch/tasks.py), so new tasks can be added to a resumed batch.

Ctrl-C (KeyboardInterrupt) cancels the tasks in flight, marks the batch "interrupted", writes the
file and re-raises; an error of the driver itself (the cluster lost) leaves state "failed". Both
files resume. A result depends only on its task (sim/batch/tasks.py): the worker that ran
it is recorded ("host:pid") but never used.

This is sim code, not robot software: it writes no blackboard table.
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from sim.batch.tasks import Task, run_task, worker_id

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()

FORMAT = "touchline-batch/1"
STATES = ("running", "done", "interrupted", "failed")
ATTEMPTS = 2          # the first try and one retry
POLL_S = 0.2          # how often the driver looks at the tasks in flight (timeouts, progress)
START_ALLOWANCE_S = 120.0  # a task not started this long after its time limit is over time too


def utc_now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def execute(task_dict: dict[str, Any]) -> dict[str, Any]:
    """Run one task in this process: the result entry of the batch file without `attempts`.
    An exception in the task is a "failed" entry with its error (the runner decides on the retry)."""
    task = Task.from_dict(task_dict)
    started = utc_now()
    t0 = time.perf_counter()
    entry: dict[str, Any] = {"task": task.id, "status": "ok", "error": None}
    try:
        out = run_task(task)
        entry["metrics"], entry["result"] = out["metrics"], out["result"]
    except Exception as err:  # noqa: BLE001 - any failure of a task is its result, the batch goes on
        import traceback

        entry.update(status="failed", error=f"{type(err).__name__}: {err}".splitlines()[0][:500],
                     metrics={}, result={"traceback": traceback.format_exc(limit=8)})
    entry.update(wall_s=round(time.perf_counter() - t0, 3), worker=worker_id(), started=started,
                 finished=utc_now())
    return entry


_remote: dict[bool, Any] = {}


def remote_execute(streaming: bool = True):
    """`execute` as a Ray remote function: one CPU, no Ray retries (ours are counted in the file).
    Streaming: a generator that yields a start mark first (Ray Client cannot stream: there the
    plain function, and a time limit counted from the hand-out)."""
    if streaming not in _remote:
        import ray

        if streaming:
            _remote[True] = ray.remote(num_cpus=1, max_retries=0, num_returns="streaming")(execute_streaming)
        else:
            _remote[False] = ray.remote(num_cpus=1, max_retries=0)(execute)
    return _remote[streaming]


def execute_streaming(task_dict: dict[str, Any]):
    """`execute` as a generator: first a start mark, so the driver knows when the task really
    began in its worker (after any queueing and the worker's start-up), then the result entry."""
    yield {"start_mark": True, "worker": worker_id()}
    yield execute(task_dict)


@dataclass
class Batch:
    id: str
    kind: str
    path: Path
    tasks: list[Task]
    argv: list[str] = field(default_factory=list)
    created: str = field(default_factory=utc_now)
    updated: str = field(default_factory=utc_now)
    address: str = "local"
    workers: int = 1
    state: str = "running"
    results: dict[str, dict[str, Any]] = field(default_factory=dict)   # task id -> result entry
    running: set[str] = field(default_factory=set)
    running_since: dict[str, float] = field(default_factory=dict)  # task id -> its start (monotonic; for the ETA)
    code: dict[str, Any] = field(default_factory=dict)  # the code version that ran it (code_version())

    @property
    def csv_path(self) -> Path:
        return self.path.with_suffix(".csv")

    def pending(self) -> list[Task]:
        return [t for t in self.tasks if self.results.get(t.id, {}).get("status") != "ok"]

    def to_dict(self) -> dict[str, Any]:
        from sim.batch.results import summarize

        ids = {t.id for t in self.tasks}
        results = [self.results[t.id] for t in self.tasks if t.id in self.results]
        return {"format": FORMAT, "id": self.id, "kind": self.kind, "created": self.created,
                "updated": self.updated, "argv": list(self.argv), "address": self.address,
                "workers": self.workers, "state": self.state, "code": dict(self.code), "tasks": [t.to_dict() for t in self.tasks],
                "results": results,
                "summary": summarize(self.tasks, results, running=len(self.running & ids))}

    def save(self) -> None:
        from runtime.config import write_atomic

        self.updated = utc_now()
        data = self.to_dict()
        write_atomic(self.path, json.dumps(data, indent=1, default=float) + "\n", keep_backup=False)
        write_atomic(self.csv_path, results_csv(data), keep_backup=False)


def results_csv(data: dict[str, Any]) -> str:
    """One row per task (finished or not): id, kind, name, seed, status, attempts, wall_s, worker,
    then every metric any task has (sorted by name; empty where a task has none)."""
    results = {r["task"]: r for r in data["results"]}
    metric_names = sorted({k for r in data["results"] for k in (r.get("metrics") or {})})
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["task", "kind", "name", "seed", "status", "attempts", "wall_s", "worker", *metric_names])
    for t in data["tasks"]:
        r = results.get(t["id"], {})
        m = r.get("metrics") or {}
        w.writerow([t["id"], t["kind"], t["name"], t["seed"], r.get("status", "pending"), r.get("attempts", ""),
                    r.get("wall_s", ""), r.get("worker", ""), *(m.get(k, "") for k in metric_names)])
    return buf.getvalue()


def code_version(repo: str | Path | None = None) -> dict[str, Any]:
    """{"commit": git HEAD or None, "dirty": uncommitted changes to tracked files (None: unknown)}:
    which code a batch's results came from (a resume with other code mixes two versions)."""
    import subprocess

    cwd = Path(repo) if repo else Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return {"commit": None, "dirty": None}
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                                capture_output=True, text=True, timeout=10)
        dirty = bool(status.stdout.strip()) if status.returncode == 0 else None
        return {"commit": head.stdout.strip(), "dirty": dirty}
    except (OSError, subprocess.SubprocessError):  # no git here (a copied tree)
        return {"commit": None, "dirty": None}


def code_differs(recorded: dict[str, Any], now: dict[str, Any]) -> str | None:
    """A one-line warning when a batch resumed with other code than it started with, else None."""
    if not recorded or not recorded.get("commit") or not now.get("commit"):
        return None
    if recorded["commit"] != now["commit"]:
        return (f"the batch was run at commit {recorded['commit'][:12]}, the code is now at {now['commit'][:12]}: "
                f"its results will mix two code versions")
    if recorded.get("dirty") or now.get("dirty"):
        return (f"commit {now['commit'][:12]} with uncommitted changes (then or now): the results may mix two code "
                f"versions")
    return None


def batch_id(kind: str, name: str | None = None) -> str:
    if name:
        bad = set(name) - set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.")
        if bad or name.startswith("."):
            raise ValueError(f"--name {name!r}: letters, digits, '-', '_' and '.' only (it names the file)")
        return name
    return f"{kind}-{datetime.now(timezone.utc).strftime('%Y%m%d-%H%M%S')}"


def new_batch(kind: str, tasks: list[Task], *, out_dir: str | Path, name: str | None = None,
              argv: list[str] | None = None) -> Batch:
    ids = [t.id for t in tasks]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"the batch has the same task twice: {', '.join(dup[:5])} (same kind, seed and parameters)")
    bid = batch_id(kind, name)
    path = Path(out_dir) / f"{bid}.json"
    if path.exists():
        raise ValueError(f"{path} exists already: give another --name, or --resume {path}")
    return Batch(bid, kind, path, list(tasks), argv=list(argv or []), code=code_version())


def load_batch(path: str | Path) -> Batch:
    """A batch from its results file (to resume it, or to show it)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise ValueError(f"{p}: no such batch file") from None
    except json.JSONDecodeError as err:
        raise ValueError(f"{p}: not a JSON file ({err})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{p}: not a batch file (format {data.get('format') if isinstance(data, dict) else None!r}, "
                         f"want {FORMAT!r})")
    tasks = [Task.from_dict(t) for t in data["tasks"]]
    return Batch(data["id"], data["kind"], p, tasks, argv=data.get("argv", []), created=data["created"],
                 updated=data["updated"], address=data.get("address", "local"), workers=data.get("workers", 1),
                 state=data.get("state", "running"), results={r["task"]: r for r in data.get("results", [])},
                 code=dict(data.get("code") or {}))


def extend(batch: Batch, tasks: list[Task]) -> int:
    """Add the tasks the batch does not have yet (by id); how many were added."""
    have = {t.id for t in batch.tasks}
    new = [t for t in tasks if t.id not in have]
    batch.tasks.extend(new)
    return len(new)


@dataclass
class _Flight:
    task: Task
    ref: Any               # the task's ObjectRefGenerator: a start mark, then the result
    since: float           # handed to Ray (monotonic)
    attempt: int
    errors: list[str]
    key: int = 0
    started: float | None = None   # the start mark arrived (monotonic)
    worker: str | None = None      # host:pid, from the start mark

    def over_time(self, now: float) -> bool:
        if self.started is None:  # not started yet: queued or its worker starting; bounded all the same
            return now - self.since > self.task.timeout_s + START_ALLOWANCE_S
        return now - self.started > self.task.timeout_s


def run_batch(batch: Batch, info, *, workers: int | None = None,
              on_update: Callable[[Batch, dict[str, Any] | None], None] | None = None) -> Batch:
    """Run the batch's unfinished tasks on the connected Ray (`info` from ray_session); at most
    `workers` (default: the cluster's CPUs) at once. `on_update(batch, entry)` after every change
    (entry: the result that just finished, or None)."""
    import ray
    from ray.exceptions import GetTimeoutError, RayError

    cap = max(1, min(int(workers or info.workers), info.workers))
    batch.address, batch.workers, batch.state = info.address, cap, "running"
    streaming = not str(info.address).startswith("ray://")  # Ray Client has no streaming generators
    fn = remote_execute(streaming)
    queue: list[tuple[Task, int, list[str]]] = [(t, 1, []) for t in batch.pending()]
    flights: dict[int, _Flight] = {}
    keys = itertools.count()
    notify = on_update or (lambda b, e: None)

    def finish(task: Task, entry: dict[str, Any], attempt: int, errors: list[str]) -> None:
        if entry["status"] != "ok":
            errors = errors + [f"attempt {attempt}: {entry['error']}"]
            if attempt < ATTEMPTS:
                queue.insert(0, (task, attempt + 1, errors))  # the retry goes first: it is the oldest task
                return
            entry["error"] = "; ".join(errors)
        entry["attempts"] = attempt
        batch.results[task.id] = entry
        finished.append(entry)

    def lost(f: _Flight, status: str, error: str) -> dict[str, Any]:
        return {"task": f.task.id, "status": status, "error": error, "metrics": {}, "result": {},
                "wall_s": round(time.monotonic() - (f.started or f.since), 3), "worker": f.worker,
                "started": None, "finished": utc_now()}

    finished: list[dict[str, Any]] = []
    cancelled: list[Any] = []
    batch.save()
    notify(batch, None)
    try:
        while True:
            while queue and len(flights) < cap:
                task, attempt, errors = queue.pop(0)
                batch.results.pop(task.id, None)  # a failed result being retried on resume
                key = next(keys)
                f = _Flight(task, fn.remote(task.to_dict()), time.monotonic(), attempt, errors, key=key)
                if not streaming:
                    f.started = f.since  # no start mark: the limit counts from the hand-out
                flights[key] = f
                batch.running.add(task.id)
                batch.running_since[task.id] = f.since
                notify(batch, None)
            if finished:  # one write per round, after the freed workers got their next tasks ("running" is right)
                batch.save()
                for entry in finished:
                    notify(batch, entry)
                finished.clear()
            if not flights:
                break
            # a generator comes back from ray.wait as itself; a Ray Client ref as a new object of the same id
            ident = (lambda r: id(r)) if streaming else (lambda r: r.hex())
            by_ref = {ident(f.ref): f for f in flights.values()}
            ready, _ = ray.wait([f.ref for f in flights.values()], num_returns=1, timeout=POLL_S)
            for gen in ready:
                f = by_ref[ident(gen)]
                try:
                    item = ray.get(next(gen) if streaming else gen, timeout=30)
                    if streaming and isinstance(item, dict) and item.get("start_mark"):
                        f.started, f.worker = time.monotonic(), item.get("worker")
                        batch.running_since[f.task.id] = f.started
                        continue
                    entry = item
                except (RayError, GetTimeoutError, StopIteration) as err:  # the worker died (crash, OOM, node lost)
                    text = str(err).splitlines()[0][:300] if str(err) else "the task ended without a result"
                    entry = lost(f, "failed", f"{type(err).__name__}: {text}")
                flights.pop(f.key)
                batch.running.discard(f.task.id)
                # from hand-out to the result in the driver, and to its start in the worker: the task's own
                # wall_s plus Ray's overhead (scheduling, a worker's start-up, the round trip)
                entry["dispatch_s"] = round(time.monotonic() - f.since, 3)
                entry["queue_s"] = round(f.started - f.since, 3) if f.started is not None and streaming else None
                finish(f.task, entry, f.attempt, f.errors)
            now = time.monotonic()
            for key, f in list(flights.items()):
                if f.over_time(now):
                    ray.cancel(f.ref, force=True)  # kills its worker process; the others go on
                    cancelled.append(f.ref)
                    flights.pop(key)
                    batch.running.discard(f.task.id)
                    entry = lost(f, "timeout", f"timeout: still running after {f.task.timeout_s:g} s "
                                 f"(cancelled)" if f.started is not None else
                                 f"timeout: not started within {f.task.timeout_s + START_ALLOWANCE_S:g} s "
                                 f"(cancelled)")
                    finish(f.task, entry, f.attempt, f.errors)
    except KeyboardInterrupt:
        # a second Ctrl-C (people press it twice) must not cut this short: the file has to end
        # "interrupted", so further SIGINTs wait until it is written
        with _sigint_held():
            finished.clear()  # their results are in batch.results: the save below keeps them
            batch.running.clear()
            batch.state = "interrupted"
            batch.save()  # first, before the slow part
            for f in flights.values():
                ray.cancel(f.ref, force=True)
            _reclaim(info, [*cancelled, *(f.ref for f in flights.values())])
            batch.save()
        notify(batch, None)
        raise
    except Exception:
        # the driver itself broke (e.g. the connection to the cluster): the file says so and resumes
        batch.running.clear()
        batch.state = "failed"
        batch.save()
        raise
    batch.running.clear()
    _reclaim(info, cancelled)
    batch.state = "done"
    batch.save()
    notify(batch, None)
    return batch


@contextmanager
def _sigint_held() -> Iterator[None]:
    """SIGINT ignored for the block (in the main thread; elsewhere there is no handler to change)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)


def _reclaim(info, cancelled: list[Any]) -> None:
    """The blackboard segments of killed tasks, on a local Ray (a cluster node's are reclaimed by
    the next task that runs there). A cancelled task's ref resolves once its worker is dead."""
    if not cancelled or not info.local:
        return
    import ray

    from sim.batch.tasks import reclaim_private_segments

    ray.wait(cancelled, num_returns=len(cancelled), timeout=10.0)
    time.sleep(0.2)
    reclaim_private_segments()


def run_serial(tasks: list[Task]) -> list[dict[str, Any]]:
    """The same tasks one after another in this process (no Ray): the reference a batch is
    compared with, and the benchmark's serial leg."""
    return [execute(t.to_dict()) for t in tasks]
