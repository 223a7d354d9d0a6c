"""A stand-in behaviour for the FSM tests until runtime/behaviour/ lands: real runtime.fsm.Fsm machines with
UPenn's 2013 Game, Body (NaoKickLogic) and Head graphs (reference upenn-runtime.md §6), driven by a script
on robot time instead of the world model, so what they do and when is known:

    game:  gameInitial -1 s-> gameReady -1 s-> gameSet -1 s-> gamePlaying (then stays)
           each game state forces Body and Head as the reference's table says (Playing: bodyStart, headStart)
    body:  bodyStart -0.3 s done-> bodyPosition -1.0 s approach-> bodyApproach -0.6 s kick {ball_x, ball_y}->
           bodyKick -0.8 s done-> bodyPosition -> ...
    head:  headStart -0.2 s done-> headTrack -1.5 s timeout-> headLookGoal -0.5 s timeout-> headTrack -> ...

`attach(session, robots)` gives those robots' software a `behaviour` with `.fsms` (the one attribute the
server reads) and ticks it inside the robot's main loop, i.e. inside the simulation tick, as the real one.
`serve(port, ns, scene)` runs a dashboard server with it, for the browser tests.
"""
from __future__ import annotations

from runtime.fsm import Fsm, State

GAME = ("gameInitial", "gameReady", "gameSet", "gamePlaying", "gamePenalized", "gameFinished")
GAME_EVENTS = {"gameInitial": "initial", "gameReady": "ready", "gameSet": "set", "gamePlaying": "playing",
               "gameFinished": "finished", "gamePenalized": "penalized"}
GAME_TRANSITIONS = [(s, GAME_EVENTS[d], d) for s in ("gameInitial", "gameReady", "gameSet", "gamePlaying",
                                                     "gameFinished")
                    for d in ("gameInitial", "gameReady", "gameSet", "gamePlaying", "gameFinished") if d != s]
GAME_TRANSITIONS += [(s, "penalized", "gamePenalized") for s in ("gameReady", "gameSet", "gamePlaying")]
GAME_TRANSITIONS += [("gamePenalized", "unpenalized", "gamePlaying")]
GAME_ACTIONS = {"gameInitial": ("bodyIdle", "headIdle"), "gameReady": ("bodyReady", "headReady"),
                "gameSet": ("bodyStop", "headTrack"), "gamePlaying": ("bodyStart", "headStart"),
                "gamePenalized": ("bodyIdle", "headIdle"), "gameFinished": ("bodyIdle", "headIdle")}

BODY = ("bodyIdle", "bodyStart", "bodyStop", "bodyReady", "bodySearch", "bodyApproach", "bodyKick", "bodyOrbit",
        "bodyGotoCenter", "bodyPosition", "bodyObstacle", "bodyObstacleAvoid", "bodyWalkKick")
BODY_TRANSITIONS = [
    ("bodyStart", "done", "bodyPosition"),
    ("bodyPosition", "timeout", "bodyPosition"), ("bodyPosition", "ballLost", "bodySearch"),
    ("bodyPosition", "ballAlign", "bodyOrbit"), ("bodyPosition", "approach", "bodyApproach"),
    ("bodyPosition", "obstacle", "bodyObstacle"), ("bodyPosition", "fall", "bodyPosition"),
    ("bodyObstacle", "continue", "bodyGotoCenter"), ("bodyObstacle", "clear", "bodyPosition"),
    ("bodyObstacle", "timeout", "bodyPosition"), ("bodyObstacle", "avoid", "bodyObstacleAvoid"),
    ("bodyObstacleAvoid", "done", "bodyPosition"),
    ("bodySearch", "ball", "bodyPosition"), ("bodySearch", "timeout", "bodyGotoCenter"),
    ("bodyGotoCenter", "obstacle", "bodyObstacle"), ("bodyGotoCenter", "ballFound", "bodyPosition"),
    ("bodyGotoCenter", "done", "bodySearch"), ("bodyGotoCenter", "timeout", "bodySearch"),
    ("bodyOrbit", "timeout", "bodyPosition"), ("bodyOrbit", "ballLost", "bodySearch"),
    ("bodyOrbit", "ballFar", "bodyPosition"), ("bodyOrbit", "done", "bodyApproach"),
    ("bodyApproach", "ballFar", "bodyPosition"), ("bodyApproach", "ballAlign", "bodyOrbit"),
    ("bodyApproach", "ballLost", "bodySearch"), ("bodyApproach", "timeout", "bodyPosition"),
    ("bodyApproach", "kick", "bodyKick"), ("bodyApproach", "walkKick", "bodyWalkKick"),
    ("bodyApproach", "fall", "bodyPosition"),
    ("bodyKick", "timeout", "bodyPosition"), ("bodyKick", "done", "bodyPosition"), ("bodyKick", "fall", "bodyPosition"),
    ("bodyWalkKick", "timeout", "bodyPosition"), ("bodyWalkKick", "done", "bodyPosition"),
    ("bodyWalkKick", "fall", "bodyPosition"),
]
BODY_SCRIPT = {"bodyStart": (0.3, "done"), "bodyPosition": (1.0, "approach"), "bodyApproach": (0.6, "kick"),
               "bodyKick": (0.8, "done")}

HEAD = ("headIdle", "headStart", "headReady", "headReadyLookGoal", "headScan", "headTrack", "headLookGoal",
        "headSweep", "headKickFollow", "headKick")
HEAD_TRANSITIONS = [
    ("headStart", "done", "headTrack"), ("headReady", "done", "headReadyLookGoal"),
    ("headReadyLookGoal", "timeout", "headReady"), ("headReadyLookGoal", "lost", "headReady"),
    ("headTrack", "lost", "headScan"), ("headTrack", "timeout", "headLookGoal"),
    ("headLookGoal", "timeout", "headTrack"), ("headLookGoal", "lost", "headSweep"),
    ("headSweep", "lost", "headTrack"), ("headSweep", "done", "headLookGoal"),
    ("headScan", "ball", "headTrack"), ("headScan", "timeout", "headScan"),
    ("headKickFollow", "lost", "headScan"), ("headKickFollow", "ball", "headTrack"),
]
HEAD_SCRIPT = {"headStart": (0.2, "done"), "headTrack": (1.5, "timeout"), "headLookGoal": (0.5, "timeout"),
               "headReady": (5.0, "done"), "headReadyLookGoal": (1.5, "timeout")}
GAME_SCRIPT = {"gameInitial": (1.0, "ready"), "gameReady": (1.0, "set"), "gameSet": (1.0, "playing")}


class Scripted(State):
    """Fires `event` after `after_s` in the state (with the ball where a kick would see it)."""

    def __init__(self, script: tuple[float, str] | None = None, on_entry=None):
        self.script, self.on_entry = script, on_entry

    def entry(self, fsm):
        if self.on_entry is not None:
            self.on_entry()

    def update(self, fsm):
        if self.script is not None and fsm.time_in_state() >= self.script[0] - 1e-9:
            event = self.script[1]
            return (event, {"ball_x": 0.16, "ball_y": -0.04}) if event == "kick" else event
        return None


class DemoBehaviour:
    def __init__(self, clock):
        body = Fsm("body", {s: Scripted(BODY_SCRIPT.get(s)) for s in BODY}, BODY_TRANSITIONS, "bodyIdle", clock)
        head = Fsm("head", {s: Scripted(HEAD_SCRIPT.get(s)) for s in HEAD}, HEAD_TRANSITIONS, "headIdle", clock)

        def act(state):
            def go():
                b, h = GAME_ACTIONS[state]
                body.set_state(b)
                head.set_state(h)
            return go
        game = Fsm("game", {s: Scripted(GAME_SCRIPT.get(s), act(s)) for s in GAME}, GAME_TRANSITIONS,
                   "gameInitial", clock)
        self.fsms = {"game": game, "body": body, "head": head}

    def tick(self) -> None:
        for fsm in self.fsms.values():
            fsm.update()


def attach(session, robots: list[str] | None = None) -> list[str]:
    """Give these robots (default: all) a DemoBehaviour, ticked in their main loop (simulation thread)."""
    def go(world):
        names = robots if robots is not None else list(world.robot_ids)
        for rid in names:
            sw = session.software[rid]
            behaviour = DemoBehaviour(lambda: world.time_s)
            main = sw.controller

            def controller(main=main, behaviour=behaviour):
                behaviour.tick()
                main()
            sw.behaviour = behaviour
            sw.controller = controller
            world.controllers[rid] = controller
        session._publish_frame()  # hooks the breakpoint listeners before the next tick
        return names
    return session.call(go)


def serve(port: int, ns: str, scene: str = "single") -> None:
    """A dashboard server (as `touchline serve`) whose robots run the demo behaviour."""
    import contextlib

    import uvicorn

    from server.app import create_app
    from server.security import Policy, uvicorn_options

    app = create_app(scene, shm_namespace=ns, policy=Policy.for_bind("127.0.0.1", None))
    inner = app.router.lifespan_context

    @contextlib.asynccontextmanager
    async def lifespan(a):
        async with inner(a) as state:
            attach(a.state.session)
            yield state
    app.router.lifespan_context = lifespan
    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning", **uvicorn_options())
