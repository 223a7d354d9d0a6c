"""Behaviour, the first module of the main loop (the paper's Fig. 1): GameFSM → BodyFSM → HeadFSM,
then Motion ticks.

    behaviour = Behaviour("blue2", body, blackboard, motion)   # goalie if gcm.team.player_id is 1
    behaviour.tick()                                           # every 10 ms, before motion.tick()
    behaviour.fsms["body"].state                               # "bodyApproach"

The three machines share one context (`Context`, as `fsm.ctx`-style attribute of their states):
the WorldView (wcm/gcm/mcm read once per tick), the motion interface, the Body port (head joints,
LEDs, sonar), the blackboard, the parameters and a seeded RNG. The Game FSM forces the Body and
Head machines (UPenn's `set_state`); the Body machine may force the Head one (bodyKick → headKick).

Reads: what WorldView and the machines declare (wcm, gcm, vcm, mcm). Writes: gcm.fsm, and through
the machines vcm.camera.command, mcm.motion.fall_check, mcm.us; motion only through `Motion`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from runtime.behaviour.game import build_game_fsm
from runtime.behaviour.world_view import WorldView
from runtime.fsm import Fsm
from runtime.ports import Body

from runtime.behaviour import world_view as _world_view

READS = _world_view.READS + ("vcm.camera",)
WRITES = ("gcm.fsm", "vcm.camera", "mcm.motion")

Builder = Callable[["Context"], Fsm]


@dataclass
class Context:
    """What every behaviour state may use."""
    robot_id: str
    view: WorldView
    motion: Any  # runtime.motion.motion.Motion: request, set_velocity, walk_kick, set_fall_check
    body: Body  # the hardware port: head joints, LEDs, sonar, buttons
    blackboard: Any
    params: Any
    rng: np.random.Generator
    clock: Callable[[], float]
    fsm_table: Any = None
    goalie: bool = False
    head: Fsm | None = None  # the Head FSM (bodyKick → headKick)
    body_fsm: Fsm | None = None
    kickoff_time: float | None = None
    extra: dict = field(default_factory=dict)


def _default_builders(goalie: bool) -> tuple[Builder, Builder]:
    from runtime.behaviour.head import build_head_fsm
    if goalie:
        from runtime.behaviour.body_goalie import build_goalie_fsm as build_body
    else:
        from runtime.behaviour.body_player import build_player_fsm as build_body
    return build_head_fsm, build_body


class Behaviour:
    def __init__(self, robot_id: str, body: Body, blackboard, motion, params: Any = None,
                 goalie: bool | None = None, rng: np.random.Generator | None = None,
                 head_builder: Builder | None = None, body_builder: Builder | None = None):
        for table in ("gcm.fsm", "gcm.game", "gcm.team", "vcm.camera"):
            if table not in blackboard:
                blackboard.create(table)
        view = WorldView(blackboard, body.time_s)
        view.refresh()
        if goalie is None:
            goalie = view.player == 1
        ctx = Context(robot_id, view, motion, body, blackboard, params,
                      rng if rng is not None else np.random.default_rng(0), body.time_s,
                      fsm_table=blackboard["gcm.fsm"], goalie=goalie)
        if head_builder is None or body_builder is None:
            default_head, default_body = _default_builders(goalie)
            head_builder, body_builder = head_builder or default_head, body_builder or default_body
        ctx.head = head_builder(ctx)
        ctx.body_fsm = body_builder(ctx)
        self.ctx = ctx
        self.view = view
        self.game = build_game_fsm(ctx)
        self.fsms: dict[str, Fsm] = {"game": self.game, "body": ctx.body_fsm, "head": ctx.head}

    def tick(self) -> None:
        self.view.refresh()
        self.game.update()
        self.ctx.body_fsm.update()
        self.ctx.head.update()
