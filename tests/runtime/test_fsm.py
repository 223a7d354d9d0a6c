"""runtime/fsm.py: UPenn's state-machine semantics (reference §1.4), the declared graph and the record."""
import pytest

from runtime.fsm import Fsm, FsmError, State
from runtime.shm import Blackboard


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class Log(State):
    def __init__(self, log, name, fire=None, after=None, values=None):
        self.log, self.name, self.fire, self.after, self.values = log, name, fire, after, values

    def entry(self, fsm):
        self.log.append(("entry", self.name))

    def exit(self, fsm):
        self.log.append(("exit", self.name))

    def update(self, fsm):
        if self.fire and fsm.time_in_state() >= self.after:
            return (self.fire, self.values) if self.values else self.fire
        return None


def machine(clock, log, table=None):
    states = {"a": Log(log, "a", "go", 1.0, {"r": 0.271828}), "b": Log(log, "b", "again", 0.5), "c": Log(log, "c")}
    return Fsm("body", states, [("a", "go", "b"), ("b", "again", "b"), ("b", "stop", "c"), ("c", "restart", "a")],
               "a", clock, table=table)


def step(fsm, clock, seconds, dt=0.01):
    for _ in range(round(seconds / dt)):
        clock.t += dt
        fsm.update()


def test_events_from_update_take_the_declared_transition_with_their_values():
    clock, log = Clock(), []
    fsm = machine(clock, log)
    assert log == [("entry", "a")] and fsm.state == "a"
    step(fsm, clock, 0.98)
    assert fsm.state == "a"
    step(fsm, clock, 0.03)
    assert fsm.state == "b" and log[-2:] == [("exit", "a"), ("entry", "b")]
    t = fsm.history[-1]
    assert (t.source, t.event, t.target, t.values) == ("a", "go", "b", {"r": 0.2718})
    assert t.time == pytest.approx(1.0, abs=0.011)


def test_a_transition_to_itself_re_enters_the_state():
    clock, log = Clock(), []
    fsm = machine(clock, log)
    step(fsm, clock, 1.01)
    n = fsm.count
    step(fsm, clock, 1.2)  # b fires "again" every 0.5 s
    assert fsm.state == "b" and fsm.count == n + 2
    assert log[-2:] == [("exit", "b"), ("entry", "b")]


def test_external_events_forced_states_and_refusals():
    clock, log = Clock(), []
    fsm = machine(clock, log)
    fsm.add_event("restart")  # no transition from a on restart: dropped and counted
    fsm.update()
    assert fsm.state == "a" and fsm.dropped_events == 1
    fsm.set_state("c")
    fsm.update()
    assert fsm.state == "c" and fsm.history[-1].event == "set_state"
    fsm.add_event("restart")
    fsm.update()
    assert fsm.state == "a"
    with pytest.raises(FsmError, match="unknown state 'x'; states are a, b, c"):
        fsm.set_state("x")
    with pytest.raises(FsmError, match="unknown event 'nope'; events are again, go, restart, stop"):
        fsm.add_event("nope")


def test_the_graph_is_readable_without_running_and_bad_declarations_are_refused():
    fsm = machine(Clock(), [])
    g = fsm.graph()
    assert g["initial"] == "a" and g["states"] == ["a", "b", "c"]
    assert {"from": "b", "event": "stop", "to": "c"} in g["transitions"] and len(g["transitions"]) == 4
    with pytest.raises(FsmError, match="unknown state 'z'"):
        Fsm("x", {"a": State()}, [("a", "e", "z")], "a", Clock())
    with pytest.raises(FsmError, match="leads to both"):
        Fsm("x", {"a": State(), "b": State()}, [("a", "e", "a"), ("a", "e", "b")], "a", Clock())
    with pytest.raises(FsmError, match="initial state 'q'"):
        Fsm("x", {"a": State()}, [], "q", Clock())


def test_time_in_each_state_listeners_and_shared_memory():
    clock, log = Clock(), []
    bb = Blackboard("r1", "testfsm", ("gcm.fsm",), reclaim=True)
    try:
        fsm = machine(clock, log, table=bb["gcm.fsm"])
        seen = []
        fsm.listeners.append(lambda f, t: seen.append((t.source, t.target)))
        step(fsm, clock, 1.3)
        status = fsm.status()
        assert status["time_in"]["a"] == pytest.approx(1.0, abs=0.011)
        assert status["time_in"]["b"] == pytest.approx(0.3, abs=0.011)
        assert status["state"] == "b" and status["history"][0]["event"] == "go"
        assert seen == [("a", "b")]
        row = bb["gcm.fsm"].read()
        assert row["body_state"] == "b" and row["body_count"] == 1
        assert row["body_last"] == "a -go-> b r=0.272" and row["body_since"] == pytest.approx(fsm.t_entry)
    finally:
        bb.close()
