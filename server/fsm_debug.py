"""The robots' behaviour state machines for the dashboard: read, forced, stepped into, broken on.

    debug = FsmDebug(session)            # the session makes one: `session.fsm_debug`
    debug.add_breakpoint("any", "body", state="bodyKick")   # on the simulation thread (session.call)

The machines are those of `session.software[rid].behaviour.fsms` ({"game": Fsm, "body": Fsm,
"head": Fsm}; a robot whose software has no behaviour, or None, has none). Everything here that
touches an Fsm runs on the simulation thread: the REST router goes through `session.call`, and the
rest is called from the tick (frame listener, Fsm listeners).

Breakpoints: each Fsm gets a listener (runtime/fsm.py calls it inside the tick on every transition);
a transition that enters a breakpoint's state, or fires its event, on its robot (or any robot) and
machine, asks the session to pause at the end of that tick (`session.request_pause`), which also
emits the event that says which robot, machine and transition hit which breakpoint.

Sequence numbers: a machine's n-th transition since it was built has `seq` n (the Fsm's `count`), so
a client that missed some between two stream frames knows which, and asks GET for them.

Live snapshots (the `fsm/<robot>` stream): built on the simulation thread at the end of a tick, only
for robots someone watches and only when the last one was taken (`take`), i.e. at the stream's rate.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from runtime.fsm import Fsm, Transition

RECENT = 20   # transitions per machine in each stream frame (more between two frames: the client asks GET)
HITS_KEPT = 20


class FsmRefused(Exception):
    """A request the machines refuse: `status` (404, 409, 422), the message, and the valid values."""

    def __init__(self, status: int, message: str, valid: list[str] | None = None):
        super().__init__(message)
        self.status, self.message, self.valid = status, message, valid

    def detail(self) -> dict[str, Any] | str:
        return self.message if self.valid is None else {"message": self.message, "valid": self.valid}


def finite(v: float) -> float | None:
    """JSON has no inf/nan (a ball never seen has age inf): those become null."""
    return v if math.isfinite(v) else None


def transition_dict(t: "Transition", seq: int) -> dict[str, Any]:
    return {"seq": seq, "time": t.time, "from": t.source, "event": t.event, "to": t.target,
            "values": {k: finite(v) for k, v in t.values.items()}}


def history(fsm: "Fsm", since: int = 0, last: int | None = None) -> list[dict[str, Any]]:
    """The kept transitions with their sequence numbers (those after `since`; at most the `last` ones)."""
    h = fsm.history
    first = fsm.count - len(h) + 1  # seq of h[0]
    start = max(0, since + 1 - first)
    if last is not None:
        start = max(start, len(h) - last)
    return [transition_dict(h[i], first + i) for i in range(start, len(h))]


@dataclass
class Breakpoint:
    id: int
    robot: str            # a robot id, or "any"
    machine: str
    state: str | None     # break on entering this state ...
    event: str | None     # ... or on firing this event
    hits: int = 0

    def matches(self, robot: str, machine: str, t: "Transition") -> bool:
        if machine != self.machine or self.robot not in ("any", robot):
            return False
        return t.target == self.state if self.state is not None else t.event == self.event

    def describe(self) -> str:
        what = f"enter {self.state}" if self.state is not None else f"event {self.event}"
        return f"#{self.id} ({'any robot' if self.robot == 'any' else self.robot} {self.machine}: {what})"

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "robot": self.robot, "machine": self.machine, "state": self.state,
                "event": self.event, "hits": self.hits}


@dataclass
class _Watch:
    viewers: int = 0
    want: bool = True
    snapshot: dict[str, Any] | None = None


@dataclass
class _Hooked:
    behaviour: Any
    version: int
    fsms: dict[str, "Fsm"] = field(default_factory=dict)


class FsmDebug:
    def __init__(self, session: Any):  # server.session.Session (which makes this one: no import back)
        self.session = session
        self.breakpoints: dict[int, Breakpoint] = {}
        self.hits: deque[dict[str, Any]] = deque(maxlen=HITS_KEPT)
        self._next_bp = 1
        self._next_hit = 1
        self._hooked: dict[str, _Hooked] = {}
        self._versions = 0
        self._pending: dict[tuple[str, str], tuple[str, int]] = {}  # forced, not applied yet: (state, count then)
        self._watch: dict[str, _Watch] = {}
        session.frame_listeners.append(self._on_frame)

    # ------------------------------------------------------------ reading (simulation thread)
    def fsms(self, robot: str) -> dict[str, "Fsm"] | None:
        """The robot's machines (listeners hooked), or None when its software runs no behaviour."""
        self._sync(robot)
        hooked = self._hooked.get(robot)
        return hooked.fsms if hooked is not None else None

    def machines_or_refuse(self, robot: str) -> dict[str, "Fsm"]:
        fsms = self.fsms(robot)
        if fsms is None:
            with_one = [r for r in self._robots() if self.fsms(r) is not None]
            raise FsmRefused(409, f"{robot} runs no behaviour, so it has no state machines"
                                  + (f"; robots with one: {', '.join(with_one)}" if with_one else
                                     "; no robot of this scene runs one"), with_one)
        return fsms

    def machine_or_refuse(self, robot: str, machine: str) -> "Fsm":
        fsms = self.machines_or_refuse(robot)
        if machine not in fsms:
            raise FsmRefused(404, f"{robot} has no machine {machine!r}; machines: {', '.join(fsms)}", list(fsms))
        return fsms[machine]

    def graphs(self, robot: str, since: int = 0) -> dict[str, Any]:
        fsms = self.machines_or_refuse(robot)
        world = self.session.world
        return {"robot": robot, "tick": world.tick, "time_s": world.time_s, "version": self._hooked[robot].version,
                "order": list(fsms),
                "machines": {name: {"graph": {**fsm.graph(), "events": list(fsm.events)},
                                    "status": self._status(robot, name, fsm, history_since=since)}
                             for name, fsm in fsms.items()},
                "breakpoints": [b.to_dict() for b in self.breakpoints.values()],
                "last_hit": self.hits[-1] if self.hits else None}

    def _status(self, robot: str, name: str, fsm: "Fsm", history_since: int | None = None,
                recent: int | None = None) -> dict[str, Any]:
        now = fsm.clock()
        # time in each state: what it had, plus the current stay (Fsm.status() does this, with its history)
        time_in = fsm.time_in_states()
        out = {"state": fsm.state, "since": fsm.t_entry, "time_in_state": now - fsm.t_entry, "count": fsm.count,
               "dropped_events": fsm.dropped_events, "time_in": time_in, "pending": self._pending_state(robot, name, fsm)}
        if history_since is not None:
            out["history"] = history(fsm, history_since)
        if recent is not None:
            out["recent"] = history(fsm, last=recent)
        return out

    def _pending_state(self, robot: str, name: str, fsm: "Fsm") -> str | None:
        p = self._pending.get((robot, name))
        if p is None:
            return None
        if fsm.count > p[1]:  # applied (or overtaken by another transition)
            del self._pending[(robot, name)]
            return None
        return p[0]

    # ------------------------------------------------------------ driving (simulation thread)
    def force(self, robot: str, machine: str, state: str) -> dict[str, Any]:
        fsm = self.machine_or_refuse(robot, machine)
        if state not in fsm.states:
            raise FsmRefused(422, f"{robot} {machine}: unknown state {state!r}; states: {', '.join(fsm.states)}",
                             list(fsm.states))
        fsm.set_state(state)
        self._pending[(robot, machine)] = (state, fsm.count)
        self._refresh(robot, now=True)
        return {"robot": robot, "machine": machine, "state": fsm.state, "pending": state,
                "message": f"{robot} {machine}: {state} forced; it takes effect on the robot's next tick"}

    def send_event(self, robot: str, machine: str, event: str, values: dict[str, float]) -> dict[str, Any]:
        fsm = self.machine_or_refuse(robot, machine)
        if event not in fsm.events:
            raise FsmRefused(422, f"{robot} {machine}: unknown event {event!r}; events: {', '.join(fsm.events)}",
                             list(fsm.events))
        fsm.add_event(event, values)
        target = next((d for s, e, d in fsm.transitions if s == fsm.state and e == event), None)
        self._refresh(robot, now=True)
        return {"robot": robot, "machine": machine, "event": event, "state": fsm.state, "leads_to": target,
                "message": (f"{robot} {machine}: {event} queued; from {fsm.state} it leads to {target} on the next tick"
                            if target is not None else
                            f"{robot} {machine}: {event} queued, but {fsm.state} has no transition on it: "
                            f"it will be dropped (counted in dropped_events)")}

    # ------------------------------------------------------------ breakpoints (simulation thread)
    def add_breakpoint(self, robot: str, machine: str, state: str | None = None,
                       event: str | None = None) -> dict[str, Any]:
        if (state is None) == (event is None):
            raise FsmRefused(422, "a breakpoint needs either state (break on entering it) or event (break on firing it), "
                                 "not both and not neither")
        robots = self._robots()
        if robot != "any" and robot not in robots:
            raise FsmRefused(422, f"robot: unknown robot {robot!r}; robots: any, {', '.join(robots)}", ["any", *robots])
        if robot == "any":
            machines = {}
            for r in robots:
                for name, fsm in (self.fsms(r) or {}).items():
                    machines.setdefault(name, []).append(fsm)
            if not machines:
                raise FsmRefused(409, "no robot of this scene runs a behaviour, so there is no machine to break in")
            if machine not in machines:
                raise FsmRefused(422, f"machine: unknown machine {machine!r}; machines: {', '.join(machines)}",
                                 list(machines))
            found = machines[machine]
        else:
            found = [self.machine_or_refuse(robot, machine)] if machine in self.machines_or_refuse(robot) else None
            if found is None:
                names = list(self.fsms(robot))
                raise FsmRefused(422, f"machine: {robot} has no machine {machine!r}; machines: {', '.join(names)}", names)
        if state is not None:
            valid = list(dict.fromkeys(s for f in found for s in f.states))
            if state not in valid:
                raise FsmRefused(422, f"state: {machine} has no state {state!r}; states: {', '.join(valid)}", valid)
        else:
            valid = list(dict.fromkeys(e for f in found for e in f.events))
            if event not in valid:
                raise FsmRefused(422, f"event: {machine} has no event {event!r}; events: {', '.join(valid)}", valid)
        for bp in self.breakpoints.values():  # the same one twice is one breakpoint
            if (bp.robot, bp.machine, bp.state, bp.event) == (robot, machine, state, event):
                return bp.to_dict()
        bp = Breakpoint(self._next_bp, robot, machine, state, event)
        self._next_bp += 1
        self.breakpoints[bp.id] = bp
        self._refresh_all()
        return bp.to_dict()

    def remove_breakpoint(self, bp_id: int) -> dict[str, Any]:
        bp = self.breakpoints.pop(bp_id, None)
        if bp is None:
            ids = [str(i) for i in self.breakpoints]
            raise FsmRefused(404, f"no breakpoint {bp_id}; breakpoints: {', '.join(ids) or 'none'}", ids)
        self._refresh_all()
        return bp.to_dict()

    def clear_breakpoints(self) -> int:
        n = len(self.breakpoints)
        self.breakpoints.clear()
        self._refresh_all()
        return n

    def breakpoint_list(self) -> dict[str, Any]:
        return {"breakpoints": [b.to_dict() for b in self.breakpoints.values()],
                "hits": list(self.hits), "last_hit": self.hits[-1] if self.hits else None}

    def _on_transition(self, robot: str, machine: str, fsm: "Fsm", t: "Transition") -> None:
        if not self.breakpoints:
            return
        for bp in self.breakpoints.values():
            if not bp.matches(robot, machine, t):
                continue
            bp.hits += 1
            world = self.session.world
            tr = transition_dict(t, fsm.count)
            message = (f"breakpoint {bp.describe()} hit: {robot} {machine} {t.source} -{t.event}-> {t.target} "
                       f"at {t.time:.2f} s; paused at the end of tick {world.tick + 1}")
            hit = {"n": self._next_hit, "breakpoint": bp.to_dict(), "robot": robot, "machine": machine,
                   "transition": tr, "tick": world.tick + 1, "time_s": t.time, "message": message}
            self._next_hit += 1
            self.hits.append(hit)
            self.session.request_pause(message, robot=robot)
            for w in self._watch.values():  # the tick's end shows it, whether or not the last was taken
                w.want = True

    # ------------------------------------------------------------ the live stream
    def watch(self, robot: str, delta: int) -> None:
        """A stream of `robot` starts (+1) or stops (-1) (any thread: a dict update)."""
        w = self._watch.setdefault(robot, _Watch())
        w.viewers += delta
        if w.viewers <= 0:
            self._watch.pop(robot, None)

    def take(self, robot: str) -> dict[str, Any] | None:
        """The latest snapshot of `robot` (None before the first); asks for the next one (any thread)."""
        w = self._watch.get(robot)
        if w is None:
            return None
        w.want = True
        return w.snapshot

    def refresh(self, robot: str) -> dict[str, Any] | None:
        """Build the snapshot now (simulation thread): for a stream whose last one is older than the frame
        while the simulation stands still (a new viewer while paused; the last ticks before a pause)."""
        w = self._watch.get(robot)
        self._refresh(robot, now=True)
        return w.snapshot if w is not None else None

    def _snapshot(self, robot: str) -> dict[str, Any]:
        world = self.session.world
        fsms = self.fsms(robot)
        hooked = self._hooked.get(robot)
        msg: dict[str, Any] = {"robot": robot, "tick": world.tick, "time_s": world.time_s,
                               "generation": self.session.generation, "behaviour": fsms is not None,
                               "version": hooked.version if hooked else 0, "machines": {},
                               "breakpoints": [b.to_dict() for b in self.breakpoints.values()],
                               "last_hit": self.hits[-1] if self.hits else None}
        for name, fsm in (fsms or {}).items():
            msg["machines"][name] = self._status(robot, name, fsm, recent=RECENT)
        return msg

    def _refresh(self, robot: str, now: bool = False) -> None:
        """A new snapshot if the last was taken (or `now`: after a change made between ticks)."""
        w = self._watch.get(robot)
        if w is not None and (w.want or now) and self.session.world is not None:
            w.want = False
            w.snapshot = self._snapshot(robot)

    def _refresh_all(self) -> None:
        for robot in list(self._watch):
            self._refresh(robot, now=True)

    def _on_frame(self, frame) -> None:  # simulation thread, after every tick (and placements, loads)
        world = self.session.world
        if world is None:
            return
        for robot in world.robot_ids:
            self._sync(robot)
        for robot in list(self._watch):
            self._refresh(robot)

    # ------------------------------------------------------------ inside
    def _robots(self) -> list[str]:
        w = self.session.world
        return list(w.robot_ids) if w is not None else []

    def _sync(self, robot: str) -> None:
        """Hook the breakpoint listener into a robot's machines when its behaviour is new (scene load,
        restarted software); forget the machines of one that went."""
        software = self.session.software
        sw = software.get(robot) if software is not None else None
        behaviour = getattr(sw, "behaviour", None)
        hooked = self._hooked.get(robot)
        if hooked is not None and hooked.behaviour is behaviour:
            return
        if hooked is not None:
            self._unhook(hooked)
            del self._hooked[robot]
        self._pending = {k: v for k, v in self._pending.items() if k[0] != robot}
        if behaviour is None:
            return
        self._versions += 1
        hooked = _Hooked(behaviour, self._versions, dict(behaviour.fsms))
        for name, fsm in hooked.fsms.items():
            fsm.listeners.append(_Listener(self, robot, name))
        self._hooked[robot] = hooked

    @staticmethod
    def _unhook(hooked: _Hooked) -> None:
        for fsm in hooked.fsms.values():
            fsm.listeners[:] = [f for f in fsm.listeners if not isinstance(f, _Listener)]


class _Listener:
    """The Fsm listener of one robot's machine (a class, so it can be told apart when unhooking)."""

    def __init__(self, debug: FsmDebug, robot: str, machine: str):
        self.debug, self.robot, self.machine = debug, robot, machine

    def __call__(self, fsm: "Fsm", t: "Transition") -> None:
        self.debug._on_transition(self.robot, self.machine, fsm, t)
