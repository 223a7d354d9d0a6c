"""Helpers of the team-play game tests (tests/sim/test_team.py): the team scenarios' own
(sim/scenarios/team.py) under the names these tests use."""
from sim.scenarios.team import place_told as _place, role as _role, table as _table, team_scene as _scene, \
    to_playing as _play

__all__ = ["_place", "_play", "_role", "_scene", "_table"]
