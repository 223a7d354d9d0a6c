"""Scenarios: short, placed game situations with a pass/fail verdict (issue 16 item 7).

    from sim.scenarios import list_scenarios, run_scenario, scenario
    run_scenario("penalty_kick", seed=3)      # -> ScenarioResult(passed, message, figures)

    @scenario("my_case", "what it shows", timeout_s=40.0)
    def my_case(seed: int) -> ScenarioResult:  # a module in this package: imported by itself
        with placed_game([...], ball=(x, y), seed=seed) as g:   # sim/scenarios/kit.py
            ...
            return ScenarioResult(ok, "why", {"figure": value})

Every module of this package is imported on the first `list_scenarios()` / `run_scenario()`, so a
new file with `@scenario` functions is all a new scenario needs (game.py: the referee and game
ones; team.py: team play). A scenario starts from a placed situation (sim/scenarios/kit.py), not
from initial, and runs at most `timeout_s` of simulated time. `run_scenario` never raises for a
scenario's own failure: an exception is a failed result naming it; an unknown name raises KeyError
listing the known ones. `touchline scenario NAME | --all | --list` runs them (server/cli_game.py).
"""
from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import time
import traceback
from collections.abc import Callable
from typing import Any


@dataclasses.dataclass
class ScenarioResult:
    passed: bool
    message: str
    figures: dict[str, Any] = dataclasses.field(default_factory=dict)
    name: str = ""
    seed: int = 0
    sim_s: float = 0.0      # simulated seconds the scenario ran (set by the scenario when it knows)
    wall_s: float = 0.0     # wall time of run_scenario

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    timeout_s: float
    run: Callable[[int], ScenarioResult]
    module: str


_REGISTRY: dict[str, Scenario] = {}
_loaded = False


def scenario(name: str, description: str, timeout_s: float = 60.0):
    """Register `fn(seed) -> ScenarioResult` as scenario `name` (unique; plain words and _)."""
    if not name.replace("_", "").isalnum():
        raise ValueError(f"scenario name {name!r}: letters, digits and _ only")

    def register(fn: Callable[[int], ScenarioResult]) -> Callable[[int], ScenarioResult]:
        old = _REGISTRY.get(name)
        if old is not None and old.module != fn.__module__:
            raise ValueError(f"scenario {name!r} is registered twice ({old.module} and {fn.__module__})")
        _REGISTRY[name] = Scenario(name, description, float(timeout_s), fn, fn.__module__)
        return fn

    return register


def _load() -> None:
    global _loaded
    if _loaded:
        return
    for info in pkgutil.iter_modules(__path__):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")
    _loaded = True


def list_scenarios() -> list[Scenario]:
    _load()
    return sorted(_REGISTRY.values(), key=lambda s: (s.module, s.name))


def get_scenario(name: str) -> Scenario:
    _load()
    if name not in _REGISTRY:
        raise KeyError(f"unknown scenario {name!r}; scenarios: {', '.join(s.name for s in list_scenarios())}")
    return _REGISTRY[name]


def run_scenario(name: str, seed: int = 1) -> ScenarioResult:
    """Run one scenario; its result (an exception in it is a failed result with the error)."""
    sc = get_scenario(name)
    t0 = time.perf_counter()
    try:
        result = sc.run(seed)
        if not isinstance(result, ScenarioResult):
            raise TypeError(f"scenario {name} returned {type(result).__name__}, not a ScenarioResult")
    except Exception as err:  # noqa: BLE001 - a broken scenario is a failed one, the others still run
        tb = traceback.format_exc(limit=6)
        result = ScenarioResult(False, f"raised {type(err).__name__}: {err}", {"traceback": tb})
    result.name, result.seed = name, seed
    result.wall_s = round(time.perf_counter() - t0, 2)
    return result
