"""The Game FSM (UPenn GameFSM/RoboCup, reference upenn-runtime.md §6.1): follows the game state
the GameController receiver writes to gcm.game and sets the Body and Head machines and the chest
and foot LEDs for each state.

| State          | Head      | Body                              | Other                      | Chest  |
|----------------|-----------|-----------------------------------|----------------------------|--------|
| gameInitial    | headIdle  | bodyIdle (sits)                   |                            | off    |
| gameReady      | headReady | bodyReady (walks to its home)     | walk starts                | blue   |
| gameSet        | headTrack | bodyStop                          | fall check off             | yellow |
| gamePlaying    | headStart | bodyStart (bodyUnpenalized after  |                            | green  |
|                |           | a penalty)                        |                            |        |
| gamePenalized  | headIdle  | bodyIdle                          |                            | red    |
| gameFinished   | headIdle  | bodyIdle                          |                            | off    |

Every state polls gcm.game.state each tick and jumps to the matching state; ready, set and
playing go to gamePenalized while the robot's own penalty is set, and gamePenalized leaves only
when it clears (to playing by `unpenalized`, or to whatever state the game is in by then). The
trigger values of each transition are the game state and the penalty code that caused it.

Foot LEDs (as the GameController's rules ask of a NAO in initial/ready/set): left = team colour,
right = white when our team has the kick-off.

Reads: gcm.game, gcm.team (through the WorldView). Writes: gcm.fsm (game_*), the Body's LEDs,
`mcm.motion.fall_check` (through Motion).
"""
from __future__ import annotations

from runtime.fsm import Fsm, State

READS = ("gcm.game", "gcm.team")
WRITES = ("gcm.fsm", "mcm.motion")

INITIAL, READY, SET, PLAYING, FINISHED = 0, 1, 2, 3, 4
BY_STATE = {INITIAL: "gameInitial", READY: "gameReady", SET: "gameSet", PLAYING: "gamePlaying",
            FINISHED: "gameFinished"}
EVENT_OF = {INITIAL: "initial", READY: "ready", SET: "set", PLAYING: "playing", FINISHED: "finished"}
STATE_EVENTS = tuple(EVENT_OF.values())

OFF, BLUE, YELLOW, GREEN, RED, WHITE = ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0),
                                        (1.0, 0.0, 0.0), (1.0, 1.0, 1.0))
TEAM_LED = {0: BLUE, 1: RED}

PLAIN = ("gameInitial", "gameReady", "gameSet", "gamePlaying", "gameFinished")
TRANSITIONS = tuple(
    (src, EVENT_OF[code], dst) for src in PLAIN for code, dst in BY_STATE.items() if dst != src
) + tuple((src, "penalized", "gamePenalized") for src in ("gameReady", "gameSet", "gamePlaying")) + (
    ("gamePenalized", "unpenalized", "gamePlaying"),
    ("gamePenalized", "initial", "gameInitial"),
    ("gamePenalized", "ready", "gameReady"),
    ("gamePenalized", "set", "gameSet"),
    ("gamePenalized", "finished", "gameFinished"),
)


class GameState(State):
    """A game state: on entry sets the head, body, LEDs; each tick follows gcm.game."""

    head = "headIdle"
    body = "bodyIdle"
    chest = OFF
    penalisable = False

    def __init__(self, ctx):
        self.ctx = ctx

    def entry(self, fsm: Fsm) -> None:
        ctx = self.ctx
        ctx.head.set_state(self.head)
        ctx.body_fsm.set_state(self.body_state(fsm))
        ctx.body.set_leds("chest", list(self.chest))
        self.feet()

    def body_state(self, fsm: Fsm) -> str:
        return self.body

    def feet(self) -> None:
        view, dev = self.ctx.view, self.ctx.body
        dev.set_leds("foot_left", list(TEAM_LED.get(view.color, OFF)))
        dev.set_leds("foot_right", list(WHITE if view.kickoff else OFF))

    def update(self, fsm: Fsm):
        view = self.ctx.view
        values = {"state": view.game_state, "penalised": float(view.penalised)}
        if self.penalisable and view.penalised:
            return "penalized", values
        target = BY_STATE.get(view.game_state)
        if target is not None and target != fsm.state:
            return EVENT_OF[view.game_state], values
        return None


class Initial(GameState):
    def entry(self, fsm: Fsm) -> None:
        super().entry(fsm)
        self.ctx.motion.set_velocity(0.0, 0.0, 0.0)


class Ready(GameState):
    head, body, chest, penalisable = "headReady", "bodyReady", BLUE, True


class Set(GameState):
    head, body, chest, penalisable = "headTrack", "bodyStop", YELLOW, True

    def entry(self, fsm: Fsm) -> None:
        super().entry(fsm)
        self.ctx.motion.set_fall_check(False)  # robots are picked up and placed in set
        self.ctx.kickoff_time = None

    def exit(self, fsm: Fsm) -> None:
        self.ctx.motion.set_fall_check(True)
        if self.ctx.view.kickoff:
            self.ctx.kickoff_time = self.ctx.view.time  # our kick-off starts when set ends


class Playing(GameState):
    head, body, chest, penalisable = "headStart", "bodyStart", GREEN, True

    def body_state(self, fsm: Fsm) -> str:
        # back from a penalty the robot walks in from the sideline first
        last = fsm.history[-1] if fsm.history else None
        return "bodyUnpenalized" if last is not None and last.source == "gamePenalized" else "bodyStart"

    def entry(self, fsm: Fsm) -> None:
        super().entry(fsm)
        self.ctx.body.set_leds("foot_right", list(OFF))


class Penalized(GameState):
    chest = RED

    def update(self, fsm: Fsm):
        view = self.ctx.view
        if view.penalised:
            return None
        values = {"state": view.game_state, "penalised": 0.0}
        if view.game_state == PLAYING:
            return "unpenalized", values
        return EVENT_OF.get(view.game_state, "initial"), values


class Finished(GameState):
    pass


def build_game_fsm(ctx) -> Fsm:
    states = {"gameInitial": Initial(ctx), "gameReady": Ready(ctx), "gameSet": Set(ctx),
              "gamePlaying": Playing(ctx), "gamePenalized": Penalized(ctx), "gameFinished": Finished(ctx)}
    return Fsm("game", states, TRANSITIONS, "gameInitial", ctx.clock, table=ctx.fsm_table)
