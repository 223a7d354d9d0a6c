"""State machines as on the UPenn robots (reference upenn-runtime.md §1.4), with their graph as data.

    TRANSITIONS = (("bodyStart", "done", "bodyPosition"), ("bodyPosition", "approach", "bodyApproach"))
    fsm = Fsm("body", {"bodyStart": Start(), ...}, TRANSITIONS, initial="bodyStart", clock=body.time_s)
    fsm.update()                      # once per main-loop tick
    fsm.add_event("kick")             # an external event, handled on the next update
    fsm.set_state("bodyIdle")         # forced (the Game FSM drives Body and Head this way)

A state is an object with `entry(fsm)`, `update(fsm)` and `exit(fsm)` (all optional: subclass
`State`). `update` returns nothing, an event name, or `(event, values)` where `values` is a dict of
the numbers that made it fire (e.g. `{"ball_r": 0.27}`); they are kept with the transition.

Update, as UPenn's fsm.lua: a forced state wins; otherwise the current state's `update` runs and
its event joins the queue of external ones. The first queued event that has a transition from the
current state wins and the queue is cleared (events without one are dropped, and counted); the old
state's `exit` runs, then the new state's `entry`. A transition to the state itself re-enters it
(UPenn's `timeout → bodyPosition`).

Transitions are declared as data beside the states, so the graph can be drawn without running the
machine (`graph()`), and every transition taken is recorded: `history` (the last `history_size`),
the time spent in each state, and — when a `gcm.fsm` table is given — the current state, its entry
time, the transition count and the last transition as text, for anyone reading shared memory.

Writes: `gcm.fsm.<name>_state`, `<name>_since`, `<name>_count`, `<name>_last` when a table is given.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

Values = Mapping[str, float]
FORCED = "set_state"  # the event recorded for a forced state change


class State:
    """Base class: override what the state needs. `fsm.t_entry` is the time of its entry."""

    def entry(self, fsm: "Fsm") -> None:
        pass

    def update(self, fsm: "Fsm") -> str | tuple[str, Values] | None:
        return None

    def exit(self, fsm: "Fsm") -> None:
        pass


@dataclass(frozen=True)
class Transition:
    time: float
    source: str
    event: str
    target: str
    values: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"time": self.time, "from": self.source, "event": self.event, "to": self.target,
                "values": self.values}

    def text(self) -> str:
        vals = " ".join(f"{k}={v:.3g}" for k, v in self.values.items())
        return f"{self.source} -{self.event}-> {self.target}" + (f" {vals}" if vals else "")


class FsmError(ValueError):
    pass


def _clean(values: Values | None) -> dict[str, float]:
    if not values:
        return {}
    out = {}
    for k, v in values.items():
        v = float(v)
        out[str(k)] = round(v, 4) if math.isfinite(v) else v
    return out


class Fsm:
    def __init__(self, name: str, states: Mapping[str, State], transitions: Iterable[tuple[str, str, str]],
                 initial: str, clock: Callable[[], float], table=None, history_size: int = 200):
        self.name = name
        self.states = dict(states)
        self.transitions = tuple(tuple(t) for t in transitions)
        self._table: dict[tuple[str, str], str] = {}
        for src, event, dst in self.transitions:
            for s in (src, dst):
                if s not in self.states:
                    raise FsmError(f"{name}: transition ({src}, {event}, {dst}) names unknown state {s!r}")
            if (src, event) in self._table and self._table[(src, event)] != dst:
                raise FsmError(f"{name}: ({src}, {event}) leads to both {self._table[(src, event)]} and {dst}")
            self._table[(src, event)] = dst
        if initial not in self.states:
            raise FsmError(f"{name}: initial state {initial!r} is not one of {', '.join(self.states)}")
        self.events = tuple(sorted({e for _, e, _ in self.transitions}))
        self.initial = initial
        self.clock = clock
        self.table = table
        self.history: deque[Transition] = deque(maxlen=history_size)
        self.count = 0
        self.dropped_events = 0
        self.time_in: dict[str, float] = {s: 0.0 for s in self.states}
        self.listeners: list[Callable[["Fsm", Transition], None]] = []
        self._queue: list[tuple[str, dict[str, float]]] = []
        self._forced: tuple[str, str, dict[str, float]] | None = None
        self.state = ""
        self.t_entry = 0.0
        self._t_last: float | None = None
        self._switch(initial, "start", {})
        self._t_last = self.t_entry

    # ------------------------------------------------------------------ what anyone may read
    def time_in_state(self) -> float:
        return self.clock() - self.t_entry

    @property
    def current(self) -> State:
        return self.states[self.state]

    def graph(self) -> dict[str, Any]:
        """The declared machine: states, transitions, initial state (no running needed)."""
        return {"name": self.name, "initial": self.initial, "states": list(self.states),
                "transitions": [{"from": s, "event": e, "to": d} for s, e, d in self.transitions]}

    def time_in_states(self) -> dict[str, float]:
        """Seconds spent in each state so far, the current one up to now."""
        now = self.clock()
        time_in = dict(self.time_in)
        time_in[self.state] += max(0.0, now - (self._t_last if self._t_last is not None else now))
        return time_in

    def status(self) -> dict[str, Any]:
        now = self.clock()
        return {"name": self.name, "state": self.state, "since": self.t_entry, "time_in_state": now - self.t_entry,
                "count": self.count, "dropped_events": self.dropped_events, "time_in": self.time_in_states(),
                "history": [t.to_dict() for t in self.history]}

    # ------------------------------------------------------------------ driving it
    def add_event(self, event: str, values: Values | None = None) -> None:
        """Queue an event for the next update (refused if no state has a transition on it)."""
        if event not in self.events:
            raise FsmError(f"{self.name}: unknown event {event!r}; events are {', '.join(self.events)}")
        self._queue.append((event, _clean(values)))

    def set_state(self, name: str, reason: str = FORCED, values: Values | None = None) -> None:
        """Force a state on the next update (now, if called from outside an update)."""
        if name not in self.states:
            raise FsmError(f"{self.name}: unknown state {name!r}; states are {', '.join(self.states)}")
        self._forced = (name, reason, _clean(values))

    def update(self) -> None:
        self._account()
        if self._forced is not None:
            name, reason, values = self._forced
            self._forced = None
            self._queue.clear()
            self._switch(name, reason, values)
        result = self.current.update(self)
        if result is not None:
            event, values = (result, {}) if isinstance(result, str) else (result[0], _clean(result[1]))
            self._queue.append((event, values))
        if not self._queue:
            return
        for event, values in self._queue:
            target = self._table.get((self.state, event))
            if target is not None:
                self._queue.clear()
                self._switch(target, event, values)
                return
        self.dropped_events += len(self._queue)
        self._queue.clear()

    # ------------------------------------------------------------------ inside
    def _account(self) -> None:
        now = self.clock()
        if self._t_last is not None and self.state:
            self.time_in[self.state] += now - self._t_last
        self._t_last = now

    def _switch(self, target: str, event: str, values: dict[str, float]) -> None:
        now = self.clock()
        source = self.state
        if source:
            self.current.exit(self)
        record = Transition(now, source, event, target, values)
        self.state = target
        self.t_entry = now
        if source:
            self.count += 1
            self.history.append(record)
        self.current.entry(self)
        self._publish(record)
        for listener in self.listeners:
            listener(self, record)

    def _publish(self, record: Transition) -> None:
        if self.table is None:
            return
        self.table.write(**{f"{self.name}_state": self.state, f"{self.name}_since": self.t_entry,
                            f"{self.name}_count": float(self.count), f"{self.name}_last": record.text()})
