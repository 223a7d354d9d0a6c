"""Every parameter and motion file the project ships loads through its schema, so no shipped file
can fall behind its schema (a preset that does not load breaks A/B and diff in the walk tuner)."""
from pathlib import Path

import pytest

from runtime.behaviour.goalie_params import load_goalie_params
from runtime.behaviour.head_params import load_head_params
from runtime.behaviour.params import load_player_params
from runtime.gamecontroller.receiver import load_receiver_params
from runtime.motion.keyframes import load_motion
from runtime.motion.motion import load_motion_params
from runtime.motion.walk_params import load_walk_params
from runtime.vision.colortable import Colortable
from runtime.world.ball_filter import load_ball_filter_params
from runtime.world.params import load_localization_params
from runtime.team.params import load_team_params
from server.limits import load_dashboard_config
from sim.field import load_field
from sim.robot_config import load_robot_config
from sim.oracle import load_oracle_params
from sim.gamecontroller import load_gamecontroller_params
from sim.referee import load_referee_params
from sim.scene import load_scene


def load_vision_file(path: Path):
    """configs/vision holds several schemas: vision.toml (the cognition loop), a colortable's side
    file (<table>.toml beside <table>.raw) and one file per detector (ball.toml, ...), whose loader
    the detector's module has (runtime.vision.vision.DETECTORS)."""
    import importlib

    from runtime.vision.colortable import read_meta
    from runtime.vision.vision import DETECTORS, load_vision_params

    if path.name == "vision.toml":
        return load_vision_params(path)
    if path.with_suffix(".raw").exists():
        return read_meta(path)
    spec = DETECTORS.get(path.stem)
    assert spec is not None, f"{path}: no loader known for this file (add it to load_vision_file)"
    module = importlib.import_module(spec.module)
    loader = next(getattr(module, n) for n in spec.loaders if hasattr(module, n))
    return loader(path)


ROOT = Path(__file__).resolve().parent.parent
LOADERS = {"configs/walk": load_walk_params, "configs/motion": load_motion_params, "configs/field": load_field,
           "configs/robot": load_robot_config, "configs/scenes": load_scene, "keyframes": load_motion,
           "configs/server": load_dashboard_config, "configs/vision": load_vision_file,
           "configs/game": load_gamecontroller_params, "configs/team": load_team_params,
           # files of a folder with another schema than the folder's: by their own path
           "configs/vision/oracle.toml": load_oracle_params, "configs/world/ball.toml": load_ball_filter_params,
           "configs/world/localization.toml": load_localization_params,
           "configs/gamecontroller/receiver.toml": load_receiver_params,
           "configs/game/referee.toml": load_referee_params,
           "configs/behaviour/head.toml": load_head_params, "configs/behaviour/goalie.toml": load_goalie_params,
           "configs/behaviour/player.toml": load_player_params}


def loader(path: Path):
    """The loader of a shipped file (relative to ROOT): by its own path, else by its folder."""
    return LOADERS.get(path.as_posix()) or LOADERS.get(path.parent.as_posix())


SHIPPED = sorted(p.relative_to(ROOT) for folder in ("configs", "keyframes") for p in (ROOT / folder).glob("**/*.toml")
                 if loader(p.relative_to(ROOT)))


def test_every_config_file_is_covered():
    files = [p.relative_to(ROOT) for p in (ROOT / "configs").glob("**/*.toml")]
    missing = sorted(str(p) for p in files if not loader(p))
    assert not missing, f"no loader for {missing}: add it here"
    assert len(SHIPPED) >= 10


@pytest.mark.parametrize("path", SHIPPED, ids=str)
def test_a_shipped_file_loads_through_its_schema(path):
    loader(path)(ROOT / path)


def test_the_shipped_colortables_match_their_side_files():
    tables = sorted((ROOT / "configs").glob("**/*.raw"))
    assert tables, "the default colortable configs/vision/colortable.raw is shipped"
    for raw in tables:
        table = Colortable.read(raw)  # size and the side file's entry counts are checked
        assert table.meta is not None, f"{raw} has no side file"
