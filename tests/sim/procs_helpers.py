"""Scenes and checks for the process-mode tests (tests/sim/test_procs*.py)."""
from __future__ import annotations

from runtime.shm import list_segments
from sim.scene import SceneConfig, load_scene


def scene(name: str, robots: list[str], mode: str = "process", **info) -> SceneConfig:
    """Scene `name` with only the robots named (ids like blue1) and `robots = mode`."""
    cfg = load_scene(name)
    keep = [r for r in cfg.robots if f"{r.team}{r.number}" in robots]
    return cfg.model_copy(update={"robots": keep, "scene": cfg.scene.model_copy(update={"robots": mode, **info})})


def alive(pid: int) -> bool:
    """The process runs (a zombie or a missing pid does not)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            state = f.read().rsplit(b")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in (b"Z", b"X")


def leftovers(namespace: str, pids) -> tuple[list[str], list[int]]:
    """Segments still in /dev/shm for the namespace, and which of `pids` still run."""
    return [s.name for s in list_segments(namespace)], [p for p in pids if alive(p)]
