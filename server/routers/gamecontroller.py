"""/api/gamecontroller: the built-in GameController's buttons, as on the real one.

Every command runs on the simulation thread between two ticks and answers the new status. A command
the game does not allow now (a goal in initial, set from initial, a second timeout) is 409 with the
reason and what is possible; an unknown penalty code is 422 listing the codes of the protocol in use,
an unknown team 422 (blue, red), an unknown robot 404 listing the robots. With `--gamecontroller
external` or `none` every command is 409 (the game is not ours to run). Live: websocket channel
`gamecontroller` (server/streams.py).
"""
from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Depends, HTTPException
from pydantic import BaseModel, ConfigDict, Field

from server.routers.deps import session
from server.session import Session

router = APIRouter(prefix="/api/gamecontroller", tags=["gamecontroller"])

Team = Literal["blue", "red"]
StateName = Literal["initial", "ready", "set", "playing", "finished"]


class Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class StateRequest(Body):
    state: StateName = Field(..., description="the state button pressed")


class TeamRequest(Body):
    team: Team = Field(..., description="blue (cyan) or red (magenta)")


class PenaltyRequest(Body):
    code: int = Field(..., ge=0, le=255, description="penalty code of the protocol in use (see the status's "
                                                     "penalty_codes: 2013 v7 1-8, 14, 15; v18 1-11, 14, 15)")


class Heard(BaseModel):
    age_s: float = Field(description="simulated seconds since the robot's last return packet")
    version: int = Field(description="return packet version: 1 (2013) or 4 (current)")
    message: str = Field(description="v1: manual penalise, manual unpenalise or alive; v4: alive")
    fallen: bool | None = Field(description="v4 only: the robot says it has fallen")
    pose: list[float] | None = Field(description="v4 only: x (mm), y (mm), heading (rad) the robot believes")
    ball_age_s: float | None = Field(description="v4 only: seconds since it saw the ball (-1 never)")
    ball: list[float] | None = Field(description="v4 only: ball x, y (mm) relative to the robot")
    count: int = Field(description="return packets heard from it")
    address: list[str | int] | None = Field(description="sender host and port")


class GcRobot(BaseModel):
    robot: str
    player: int
    penalty: int = Field(description="penalty code (0 none)")
    penalty_name: str
    secs_till_unpenalised: int = Field(description="as in the packet (0 for untimed penalties)")
    penalty_left_s: float | None = Field(description="exact time left (s); null when not penalised or untimed")
    heard: Heard | None = Field(description="its last return packet; null if never heard")


class GcTeam(BaseModel):
    team: Team
    number: int = Field(description="SPL team number (scene [teams])")
    colour: int = Field(description="colour code: 0 blue, 1 red")
    score: int
    timeouts_left: int
    robots: list[GcRobot]


class PenaltyCode(BaseModel):
    code: int
    name: str
    timed: bool
    duration_s: float | None


class Timeout(BaseModel):
    team: Team
    secs_left: int


class Allowed(BaseModel):
    states: list[StateName] = Field(description="state buttons that may be pressed now")
    goal: bool
    kick_off: bool
    drop_ball: bool
    drop_in: bool
    timeout: dict[Team, bool]
    end_timeout: bool
    next_half: bool
    penalise: bool


class Game(BaseModel):
    time_s: float = Field(description="simulated time of the last tick")
    state: StateName
    state_code: int = Field(description="as in the packet: 0 initial ... 4 finished")
    half: int = Field(description="1 or 2")
    first_half: bool
    secs_remaining: int = Field(description="game clock as in the packet (s, rounded up); runs in playing")
    clock_s: float = Field(description="game clock (s), exact")
    half_s: float
    secondary_label: str | None = Field(description="what secondary_s counts: ready, until playing, timeout, "
                                                    "half-time, or null")
    secondary_s: int | None
    kick_off: Team | None = Field(description="the kicking team; null: dropped ball")
    drop_ball: bool
    drop_in_team: Team | None
    drop_in_secs: int | None = Field(description="seconds since the last drop-in (null before the first)")
    timeout: Timeout | None
    packet_number: int
    packets_sent: int
    packet_period_s: float
    send_errors: int
    returns_heard: int
    returns_ignored: int
    last_return_error: str | None
    ready_to_set: Literal["auto", "operator"]
    auto_unpenalise: bool
    teams: list[GcTeam]
    penalty_codes: list[PenaltyCode]
    allowed: Allowed


class GcStatus(BaseModel):
    mode: Literal["builtin", "external", "none"]
    protocol: int | None = Field(description="protocol the built-in GameController sends (7 or 18)")
    port: int | None = Field(description="UDP port the robots hear the GameController on (the hub's)")
    port_asked: int = Field(description="--gc-port (port differs when it was busy)")
    bind: str
    return_port: int | None = Field(description="UDP port the built-in GameController hears return packets on")
    message: str | None
    game: Game | None = Field(description="the built-in GameController's game; null in external or none mode")


def _gc(s: Session):
    if s.gc is None:
        mode = s.gc_options.mode
        raise HTTPException(409, f"the GameController is {mode}, not built in: start the server with "
                                 f"--gamecontroller builtin to run the game from here")
    return s.gc


def _run(s: Session, fn) -> dict:
    """Run a GameController command on the simulation thread; its errors as HTTP answers."""
    from sim.gamecontroller import GcInvalid, GcRefused, GcUnknownRobot

    gc = _gc(s)

    def go(world):
        fn(gc)
        s._publish_frame()  # robots may have been moved: the views show it while paused
        return s.gc_status()
    try:
        return s.call(go)
    except GcUnknownRobot as err:
        raise HTTPException(404, str(err)) from None
    except GcRefused as err:
        raise HTTPException(409, str(err)) from None
    except GcInvalid as err:
        raise HTTPException(422, str(err)) from None


@router.get("", response_model=GcStatus, summary="Mode, ports and the game: state, clock, score, penalties, "
                                                 "robots heard")
def status(s: Session = Depends(session)):
    return s.gc_status()


@router.post("/state", response_model=GcStatus, summary="Press a state button (initial, ready, set, playing, finished)")
def set_state(req: StateRequest, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.set_state(req.state))


@router.post("/goal", response_model=GcStatus, summary="A goal for a team (playing only): then ready, kick-off to "
                                                       "the other team")
def goal(req: TeamRequest, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.goal(req.team))


@router.post("/goal/undo", response_model=GcStatus, summary="Take back a team's last goal")
def undo_goal(req: TeamRequest, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.undo_goal(req.team))


@router.post("/kick-off", response_model=GcStatus, summary="Choose the kick-off team (initial, ready or set)")
def kick_off(req: TeamRequest, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.kick_off(req.team))


@router.post("/robots/{robot_id}/penalise", response_model=GcStatus,
             summary="Penalise a robot with a code: it is lifted off the field, its countdown starts")
def penalise(robot_id: str, req: PenaltyRequest, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.penalise(robot_id, req.code))


@router.post("/robots/{robot_id}/unpenalise", response_model=GcStatus,
             summary="End a robot's penalty now: it comes back on the sideline of its own half")
def unpenalise(robot_id: str, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.unpenalise(robot_id))


@router.post("/timeout", response_model=GcStatus, summary="A team timeout (initial, ready or set; one per team)")
def timeout(req: TeamRequest, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.timeout(req.team))


@router.post("/timeout/end", response_model=GcStatus, summary="End the running timeout now")
def end_timeout(s: Session = Depends(session)):
    return _run(s, lambda gc: gc.end_timeout())


@router.post("/drop-ball", response_model=GcStatus, summary="Dropped ball (playing only): ready, no kick-off team")
def drop_ball(s: Session = Depends(session)):
    return _run(s, lambda gc: gc.drop_ball())


@router.post("/drop-in", response_model=GcStatus, summary="Ball out by a team (playing only): dropInTeam, dropInTime")
def drop_in(req: TeamRequest, s: Session = Depends(session)):
    return _run(s, lambda gc: gc.drop_in(req.team))


@router.post("/next-half", response_model=GcStatus, summary="Start the second half (from finished or initial of "
                                                            "the first)")
def next_half(s: Session = Depends(session)):
    return _run(s, lambda gc: gc.next_half())


@router.post("/reset", response_model=GcStatus, summary="A new game: initial, first half, 0:0, no penalties")
def reset(s: Session = Depends(session)):
    return _run(s, lambda gc: gc.reset())
