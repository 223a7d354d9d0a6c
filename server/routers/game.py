"""/api/game: the game viewer's state — scoreboard, roles, each robot's team-mate view, the event feed
(server/game_view.py). Live: websocket channel `game` (server/streams.py), sent when it changes."""
from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, HTTPException, Query, Request
from pydantic import BaseModel, Field

from server.game_view import EVENTS_MAX, EVENTS_SHOWN

router = APIRouter(prefix="/api/game", tags=["game"])

Team = Literal["blue", "red"]


class ScoreTeam(BaseModel):
    team: Team
    number: int | None = Field(description="SPL team number")
    score: int | None = Field(description="goals; null when no robot of the team reports it")
    penalised: int | None = Field(description="robots of the team penalised now")


class Timeout(BaseModel):
    team: Team
    secs_left: int


class Scoreboard(BaseModel):
    source: Literal["gamecontroller", "robots"] = Field(
        description="gamecontroller: the built-in one; robots: what one robot per team has in gcm.game "
                    "(external GameController or none)")
    state: str = Field(description="initial, ready, set, playing or finished")
    half: int = Field(description="1 or 2")
    secs_remaining: int | None = Field(description="game clock (s, rounded up as the GameController shows it)")
    clock_s: float | None = Field(description="game clock, exact (s)")
    half_s: float | None = Field(description="length of a half (s)")
    secondary_label: str | None = Field(description="what secondary_s counts (ready, until playing, timeout, "
                                                    "half-time) or null")
    secondary_s: int | None
    kick_off: Team | None = Field(description="the kicking team; null: dropped ball or unknown")
    timeout: Timeout | None
    drop_in_team: Team | None
    teams: list[ScoreTeam]


class Mate(BaseModel):
    number: int = Field(description="player number (the index in wcm.team's mate_* arrays + 1)")
    age: float | None = Field(description="s since that mate's last team message; null: never heard")
    role: int | None = Field(description="its role as it last said: 0 G, 1 A, 2 D, 3 S, 4 D2")
    pose: list[float | None] | None = Field(description="its pose estimate x, y (m), a (rad), field frame")
    ball: list[float | None] | None = Field(description="its ball x, y (m), field frame")
    ball_age: float | None = Field(description="s since it saw the ball; null: never")
    eta: float | None = Field(description="its time to reach the ball (s); null: infinite")
    fallen: bool | None
    penalised: bool | None


class TeamView(BaseModel):
    mates: list[Mate]
    confused: bool | None = Field(description="the robot is confused (fell near the centre): dribbles, no shots")
    confused_since: float | None = Field(description="s (robot time)")
    flips: int | None = Field(description="flip corrections done (the goalie's ball)")
    role_changes: int | None
    sent: int | None = Field(description="team messages sent")
    received: int | None = Field(description="team messages received")
    dropped: dict[str, int] = Field(description="messages dropped, by reason (size, malformed, team, own)")
    formula: int | None = Field(description="ETA formula: 2013 or 2015")


class GameRobot(BaseModel):
    id: str
    team: Team
    number: int
    role: int = Field(description="0 goalie, 1 attacker, 2 defender, 3 supporter, 4 defender two")
    role_letter: str = Field(description="G, A, D, S, D2")
    role_name: str
    role_source: Literal["team", "gcm", "number"] = Field(
        description="team: team play's gcm.team.role; gcm: a field role set in gcm.team without team play; "
                    "number: fixed by the player number (no team play)")
    penalty: int = Field(description="penalty code (0 none)")
    penalty_name: str
    penalty_left_s: float | None
    crashed: bool = Field(description="its software raised and stopped")
    fallen: bool = Field(description="ground truth: the torso leans more than 60°")
    eta: float | None = Field(description="its own ETA to the ball from wcm.team (s); null: infinite or no team play")
    team_view: TeamView | None = Field(description="its view of its team-mates (wcm.team); null: no team play")


class GameEventOut(BaseModel):
    seq: int = Field(description="position in the game's event list (session log: wall time in µs)")
    time_s: float | None = Field(description="simulated time of the event (s)")
    kind: str = Field(description="goal, goal_undone, penalty, unpenalised, state, ball_out, timeout, role, flip, "
                                  "confused, fall, crash, touch, shot, kickoff, kick_in, gamecontroller, log, "
                                  "warning, error")
    message: str
    team: Team | None
    robot: str | None
    level: str


class SetupOrigin(BaseModel):
    batch: str = Field(description="the batch's id (batches folder)")
    task: str = Field(description="the task's id in it")
    kind: str = Field(description="the task's kind (game)")
    name: str | None = None


class GameSetup(BaseModel):
    scene: str
    seed: int = Field(description="the scene's seed as the game runs it")
    opponent: str = Field(description="the red team: ours, static or params:<path>")
    halves: int
    half_s: float = Field(description="length of a half (s)")
    ready_s: float = Field(description="ready time (s)")
    perception: str = Field(description="the scene's perception (oracle, vision, off)")
    message_budget: int | None = Field(description="team messages per team and game (0: no limit)")
    referee_flow: str = Field(description="auto: the referee runs the game's flow; operator: the GameController panel")
    origin: SetupOrigin | None = Field(description="the batch task this game was opened from (Batches panel), or null")


class GameState(BaseModel):
    time_s: float | None = Field(description="simulated time (s)")
    tick: int
    generation: int = Field(description="scene generation")
    gc_mode: Literal["builtin", "external", "none"]
    scoreboard: Scoreboard | None = Field(description="null: no GameController and no robot with gcm.game")
    team_play: bool = Field(description="at least one robot has wcm.team (team play runs)")
    robots: list[GameRobot]
    events: list[GameEventOut] = Field(description="the newest events, oldest first")
    events_total: int
    event_source: Literal["game", "session"] = Field(
        description="game: the Game's events; session: the session log, sorted into kinds")
    setup: GameSetup | None = Field(None, description="how the game was made: scene, seed, opponent, ... and the "
                                                      "batch task it was opened from")


@router.get("", response_model=GameState, summary="Scoreboard, roles, team-mate views and the newest events")
def game(request: Request, events: int = Query(EVENTS_SHOWN, ge=0, le=EVENTS_MAX,
                                                description="how many of the newest events")):
    out = request.app.state.hub.game.state(events)
    if out is None:
        raise HTTPException(503, "a scene is being loaded; ask again in a moment")
    return out
