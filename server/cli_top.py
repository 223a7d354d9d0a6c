"""`touchline top`: a live terminal view of every running simulator and its robot processes.

Finds simulators by their pcm.procs segments (sim/procs/status.py writes one per process-mode
simulator, about once a second), reads them read-only (TableReader: never slows the simulator) and
shows per robot process: pid, robots, state (ok / late / hung / crashed), CPU %, ticks answered
per second, the last answer's lag, missed ticks and cognition frames per second (per robot); per simulator:
pid, tick, tick rate, real-time factor and CPU %. `--once` prints one table and exits.
No simulator running: one line, exit 1.
"""
from __future__ import annotations

import math
import time

import typer

from runtime.shm.segment import SegmentNotFound, ShmError, TableReader, list_segments

READS = ("pcm.procs",)
WRITES = ()
STATES = {0: "ok", 1: "late", 2: "hung", 3: "crashed"}
STALE_S = 3.0   # a status older than this: the simulator is stalled (stopped, or stuck in a tick)


def simulators(namespace: str | None = None) -> list[dict]:
    """One record per running simulator: its namespace, pid, status values and process rows."""
    out = []
    for s in list_segments(namespace):
        if s.table != "pcm.procs" or not s.complete or not s.alive:
            continue
        try:
            reader = TableReader(s.name)
        except (SegmentNotFound, ShmError, ValueError):
            continue   # it ended between the listing and the attach
        try:
            v = reader.read()
        except ShmError:
            continue
        finally:
            reader.close()
        out.append({"namespace": s.namespace, "pid": s.owner_pid, "values": v, "procs": _processes(v)})
    return out


def _processes(v: dict) -> list[dict]:
    """The status rows grouped by process (a process may run several robots)."""
    n = int(v["nRobots"])
    names = [r for r in str(v["robots"]).split(",") if r][:n]
    procs: dict[int, dict] = {}
    for k, rid in enumerate(names):
        pid = int(v["pid"][k])
        key = pid if pid else -k - 1   # robots without a process each get their own row
        p = procs.setdefault(key, {"pid": pid, "robots": [], "state": 0, "cpu": float(v["cpuPct"][k]),
                                   "tps": 0.0, "fps": 0.0, "lag": 0.0, "misses": 0, "ticks": 0})
        p["robots"].append(rid)
        p["state"] = max(p["state"], int(v["state"][k]))
        p["tps"] = max(p["tps"], float(v["tps"][k]))
        p["fps"] += float(v["fps"][k])
        p["lag"] = max(p["lag"], float(v["lag"][k]))
        p["misses"] += int(v["misses"][k])
        p["ticks"] = max(p["ticks"], int(v["ticks"][k]))
    for p in procs.values():
        p["fps"] /= len(p["robots"])   # per robot: comparable with the cameras' 30 Hz
    return list(procs.values())


def _num(x: float, fmt: str) -> str:
    return fmt.format(x) if math.isfinite(x) else "-"   # nan: the process is gone


def render(sims: list[dict]):
    from rich.console import Group
    from rich.table import Table

    tables = []
    now = time.time()
    for sim in sims:
        v = sim["values"]
        age = now - float(v["time"])
        stalled = f"  [bold red]stalled {age:.0f} s[/]" if age > STALE_S else ""
        t = Table(title=f"simulator pid {sim['pid']}  ns {sim['namespace']}  tick {int(v['tick'])}  "
                        f"{float(v['tickRate']):.0f} ticks/s  rtf {float(v['rtf']):.2f}  "
                        f"cpu {float(v['cpu']):.0f}%{stalled}", title_justify="left")
        for col, justify in (("PID", "right"), ("ROBOTS", "left"), ("STATE", "left"), ("CPU%", "right"),
                             ("TICKS/S", "right"), ("LAG ms", "right"), ("MISSED", "right"),
                             ("FPS/ROBOT", "right"), ("TICKS", "right")):
            t.add_column(col, justify=justify)
        for p in sim["procs"]:
            state = STATES.get(p["state"], "?")
            style = {"ok": "green", "late": "yellow"}.get(state, "bold red")
            t.add_row(str(p["pid"]), ",".join(p["robots"]), f"[{style}]{state}[/]", _num(p["cpu"], "{:.0f}"),
                      f"{p['tps']:.0f}", f"{1000 * p['lag']:.1f}", str(p["misses"]), f"{p['fps']:.1f}",
                      str(p["ticks"]))
        tables.append(t)
    return Group(*tables)


def top(
    once: bool = typer.Option(False, "--once", help="Print one table and exit (for scripts and tests)."),
    ns: str | None = typer.Option(None, "--ns", help="Only the simulator of this namespace (default: all)."),
    interval: float = typer.Option(1.0, "--interval", min=0.1, help="Refresh period, s."),
) -> None:
    """Live view of the running simulators' robot processes: CPU, tick rate, lag, missed ticks, frames."""
    from rich.console import Console
    from rich.live import Live

    sims = simulators(ns)
    if not sims:
        where = f" in namespace {ns!r}" if ns else ""
        typer.echo(f"no simulator running{where} (no live pcm.procs segment; `touchline top` shows "
                   f"games with robots = \"process\")", err=True)
        raise typer.Exit(1)
    console = Console()
    if once:
        console.print(render(sims))
        return
    try:
        with Live(render(sims), console=console, refresh_per_second=4, screen=False) as live:
            while True:
                time.sleep(interval)
                sims = simulators(ns)
                if not sims:
                    live.update("no simulator running any more")
                    break
                live.update(render(sims))
    except KeyboardInterrupt:
        pass
