"""`touchline colortable show` prints the shipped table's side file and entry counts; bad files are one message."""
from typer.testing import CliRunner

from server.cli_colortable import DEFAULT_OUT, app


def test_show_prints_the_side_file_and_the_entries():
    out = CliRunner().invoke(app, ["show", str(DEFAULT_OUT)])
    assert out.exit_code == 0, out.output
    assert "trained from sim ground truth" in out.output and "orange" in out.output and "none (0)" in out.output


def test_show_names_a_truncated_file(tmp_path):
    bad = tmp_path / "short.raw"
    bad.write_bytes(b"\0" * 1000)
    out = CliRunner().invoke(app, ["show", str(bad)])
    assert out.exit_code == 2 and "1000 bytes" in out.output and "truncated" in out.output


def test_train_refuses_an_out_file_that_is_not_raw(tmp_path):
    out = CliRunner().invoke(app, ["train", "--scenes", "1", "--frames", "1", "--out", str(tmp_path / "t.lut")])
    assert out.exit_code == 2 and ".raw" in out.output
