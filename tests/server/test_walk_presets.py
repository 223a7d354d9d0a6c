"""Walk presets on disk (server/walk_tuner/presets.py): saving over a file edits it with tomlkit,
so its comments, key order and layout survive and only the edited values change."""
import re
import tomllib

import pytest

from runtime.motion.walk_params import DEFAULT_WALK_CONFIG, GROUPS, WalkParams, apply_changes, load_walk_params
from server.walk_tuner.presets import HEADER, PresetError, Presets

EDITS = {"timing.tStep": 0.3, "geometry.stepHeight": 0.03, "imu.standImuFeedback": False}


def commented(text: str) -> str:
    """The default preset with more comments and layout to keep: inline comments, a block comment
    inside a table, odd spacing, and an integer literal in a float field."""
    text = text.replace("tStep = 0.34", "tStep = 0.34   # step period: the first thing to tune")
    text = text.replace("tZmp = 0.161", "tZmp=0.161")
    text = text.replace("[geometry]", "[geometry]  # where the feet and the torso go\n# heights in metres")
    text = text.replace("stepHeight = 0.022", "stepHeight = 0.022 # lifted this high")
    text = text.replace("bodyTilt = 0.0", "bodyTilt = 0")
    text = text.replace("standImuFeedback = true", "standImuFeedback = true  # off on carpet?")
    return text


def keys_in_order(text: str) -> list[tuple[str, list[str]]]:
    return [(g, list(t)) for g, t in tomllib.loads(text).items()]


def comments(text: str) -> list[str]:
    return [line[line.index("#"):] for line in text.splitlines() if "#" in line]


@pytest.fixture
def presets(tmp_path):
    (tmp_path / "tuned.toml").write_text(commented(DEFAULT_WALK_CONFIG.read_text()))
    return Presets(tmp_path)


def test_saving_over_a_preset_keeps_every_comment_and_the_key_order_and_changes_only_the_edited_values(presets):
    path = presets.folder / "tuned.toml"
    before = path.read_text()
    assert "# step period" in before and "# heights in metres" in before and "bodyTilt = 0\n" in before
    params = apply_changes(presets.load("tuned"), EDITS)

    presets.save("tuned", params, overwrite=True, note="from blue1")

    after = path.read_text()
    assert comments(after) == comments(before)  # block, table and inline comments, in order
    assert keys_in_order(after) == keys_in_order(before)
    old_lines, new_lines = before.splitlines(), after.splitlines()
    assert len(new_lines) == len(old_lines)
    changed = [(o, n) for o, n in zip(old_lines, new_lines) if o != n]
    assert changed == [("tStep = 0.34   # step period: the first thing to tune", "tStep = 0.3   # step period: the first thing to tune"),
                       ("stepHeight = 0.022 # lifted this high", "stepHeight = 0.03 # lifted this high"),
                       ("standImuFeedback = true  # off on carpet?", "standImuFeedback = false  # off on carpet?")]
    assert "tZmp=0.161\n" in after and "bodyTilt = 0\n" in after  # untouched values keep their spelling
    assert load_walk_params(path) == params  # loads through the schema and holds what was asked
    assert (presets.folder / "tuned.toml.bak").read_text() == before  # the previous version


def test_saving_the_same_values_over_a_preset_leaves_its_text_alone(presets):
    path = presets.folder / "tuned.toml"
    before = path.read_text()
    presets.save("tuned", presets.load("tuned"), overwrite=True)
    assert path.read_text() == before


def test_a_float_field_given_as_an_integer_is_written_as_a_float_and_loads(presets):
    base = presets.load("tuned")
    # model_copy(update=...) does not validate: phSingle2 holds the int 1, as tomlkit would write it
    params = base.model_copy(update={"timing": base.timing.model_copy(update={"phSingle2": 1})})
    assert type(params.model_dump()["timing"]["phSingle2"]) is int
    for name, overwrite in (("tuned", True), ("fresh", False)):  # over a file, and a new one
        presets.save(name, params, overwrite=overwrite)
        text = (presets.folder / f"{name}.toml").read_text()
        assert re.search(r"^phSingle2 = 1\.0$", text, re.M), name
        loaded = load_walk_params(presets.folder / f"{name}.toml")
        assert loaded.timing.phSingle2 == 1.0 and isinstance(loaded.timing.phSingle2, float)
        assert loaded == WalkParams.model_validate(params.model_dump())


def test_save_as_writes_a_header_comment_and_the_groups_in_schema_order(presets):
    params = apply_changes(presets.load("tuned"), EDITS)
    presets.save("carpet", params, overwrite=False, note="from blue1 at t=12.0 s")
    text = (presets.folder / "carpet.toml").read_text()
    assert text.startswith(f"# {HEADER} from blue1 at t=12.0 s.\n\n[timing]\n")
    schema_order = [(g, list(WalkParams.model_fields[g].annotation.model_fields)) for g in GROUPS]
    assert keys_in_order(text) == schema_order
    assert load_walk_params(presets.folder / "carpet.toml") == params
    assert not (presets.folder / "carpet.toml.bak").exists()
    with pytest.raises(PresetError) as err:  # it exists now: only with overwrite
        presets.save("carpet", params, overwrite=False)
    assert err.value.status == 409


def test_a_file_with_keys_missing_or_unknown_to_the_schema_is_mended_in_place(presets):
    path = presets.folder / "tuned.toml"
    text = path.read_text()
    text = text.replace("tZmp=0.161\n", "")  # a key the file lacks
    text = text.replace("footY = 0.05\n", "footY = 0.05\noldKnob = 3.0  # gone from the schema\n")
    text = text[:text.index("[compensation]")]  # a group the file lacks
    path.write_text(text)
    params = apply_changes(load_walk_params(DEFAULT_WALK_CONFIG), EDITS)

    presets.save("tuned", params, overwrite=True)

    after = path.read_text()
    assert "oldKnob" not in after and "# gone from the schema" not in after
    assert comments(after) == [c for c in comments(text) if c != "# gone from the schema"]
    assert re.search(r"^tZmp = 0\.161$", after, re.M) and "\n[compensation]\n" in after
    assert load_walk_params(path) == params


def test_a_file_that_is_not_toml_is_written_afresh_and_kept_as_backup(presets):
    path = presets.folder / "tuned.toml"
    path.write_text("[timing\ntStep = = 0.3\n")
    params = load_walk_params(DEFAULT_WALK_CONFIG)
    presets.save("tuned", params, overwrite=True)
    assert path.read_text().startswith(f"# {HEADER}.\n\n[timing]\n")
    assert load_walk_params(path) == params
    assert (presets.folder / "tuned.toml.bak").read_text() == "[timing\ntStep = = 0.3\n"
