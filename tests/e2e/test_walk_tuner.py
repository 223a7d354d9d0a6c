"""The walk tuner in a real browser against a real server: blue1 walks in MuJoCo while we tune it.

Presets written here use unique names in configs/walk/ and are removed afterwards.
"""
import json
import tomllib
import urllib.request
import uuid
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e
ROOT = Path(__file__).resolve().parents[2]
WALK_DIR = ROOT / "configs" / "walk"


def api(url, path, body=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"}, method="GET" if body is None else "POST")
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def shm_walk(url, field):
    return api(url, "/api/shm/blue1/mcm.walk")["values"][field]


def wait_for(page, predicate, what, timeout_s=30.0):
    deadline = page.evaluate("Date.now()") + timeout_s * 1000
    while page.evaluate("Date.now()") < deadline:
        if predicate():
            return
        page.wait_for_timeout(200)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def page(open_dashboard, server_url):
    page, errors = open_dashboard(server_url)
    page.evaluate("localStorage.removeItem('touchline.selected')")
    page.click(".flexlayout__tab_button_content:has-text('Walk tuner')")
    page.wait_for_selector("[data-testid=walk-panel] [data-param='timing.tStep']", timeout=20_000)
    page.dblclick(".flexlayout__tab_button--selected:has-text('Walk tuner')")  # maximise
    api(server_url, "/api/sim/speed", {"factor": "max"})
    api(server_url, "/api/sim/play", {})
    yield page
    api(server_url, "/api/walk/blue1/stop", {})
    api(server_url, "/api/walk/blue1/load", {"name": "default"})
    api(server_url, "/api/sim/pause", {})
    api(server_url, "/api/sim/speed", {"factor": 1})
    assert not errors, errors
    page.close()


@pytest.fixture
def cleanup():
    paths = []
    yield paths
    for p in paths:
        for f in (p, p.with_name(p.name + ".bak")):
            f.unlink(missing_ok=True)


def test_driving_starts_the_walk_and_plots_receive_data(page, server_url):
    page.click("[data-testid=walk-panel] .walk-head")  # keys drive while focus is in the walk tuner (web/src/keys.ts)
    page.keyboard.down("w")
    wait_for(page, lambda: page.inner_text("[data-testid=drive-command]").split()[1] not in ("0.00", "-0.00"),
             "W to command forward")
    wait_for(page, lambda: api(server_url, "/api/walk/blue1/metrics")["walking"], "blue1 to step")
    for plot in ("com-x", "com-y", "lift", "torso", "gyro", "vel", "turn"):
        wait_for(page, lambda: int(page.get_attribute(f"[data-plot={plot}]", "data-points")) > 50, f"plot {plot} data")
    m = api(server_url, "/api/walk/blue1/metrics")
    assert m["command"][0] > 0.05
    page.keyboard.up("w")


def test_a_changed_parameter_reaches_shared_memory_and_is_marked(page, server_url):
    row = "[data-param='geometry.stepHeight']"
    page.fill(f"{row} [data-testid=param-input]", "0.031")
    page.press(f"{row} [data-testid=param-input]", "Enter")
    wait_for(page, lambda: abs(shm_walk(server_url, "stepHeight") - 0.031) < 1e-9, "stepHeight 0.031 in mcm.walk")
    page.wait_for_selector(f"{row}.changed")
    markers = api(server_url, "/api/walk/blue1/samples")["markers"]
    assert any("stepHeight=0.031" in m["text"] for m in markers), markers


def test_an_out_of_range_value_is_refused_with_a_message(page, server_url):
    row = "[data-param='timing.tStep']"
    before = shm_walk(server_url, "tStep")
    page.fill(f"{row} [data-testid=param-input]", "3")
    page.press(f"{row} [data-testid=param-input]", "Enter")
    page.wait_for_selector(f"{row} [data-testid=param-error]:has-text('allowed range [0.15, 1.0]')")
    assert "timing.tStep" in page.inner_text("[data-testid=walk-message]")
    assert shm_walk(server_url, "tStep") == before
    assert api(server_url, "/api/walk/blue1/metrics")["walking"], "a refused value must not stop the robot"


def test_saving_a_preset_writes_the_file(page, server_url, cleanup):
    name = f"e2e-{uuid.uuid4().hex[:6]}"
    path = WALK_DIR / f"{name}.toml"
    cleanup.append(path)
    page.fill("[data-testid=preset-name]", name)
    page.click("[data-testid=preset-save-as]")
    page.wait_for_selector(f"[data-testid=preset-source]:has-text('{name}.toml')")
    saved = tomllib.loads(path.read_text())
    assert saved["geometry"]["stepHeight"] == 0.031
    assert not (WALK_DIR.parent / f"{name}.toml").exists()


def test_the_ab_switch_swaps_the_active_parameters(page, server_url, cleanup):
    b = f"e2e-b-{uuid.uuid4().hex[:6]}"
    path = WALK_DIR / f"{b}.toml"
    cleanup.append(path)
    path.write_text((WALK_DIR / "default.toml").read_text().replace("stepHeight = 0.022", "stepHeight = 0.036"))
    page.focus("[data-testid=ab-b]")
    page.wait_for_selector(f"[data-testid=ab-b] option[value='{b}']", state="attached")
    page.select_option("[data-testid=ab-a]", "default")
    page.select_option("[data-testid=ab-b]", b)
    page.click("[data-testid=ab-switch]")  # first switch: A
    page.wait_for_selector("[data-testid=ab-active]:has-text('A = default')")
    wait_for(page, lambda: abs(shm_walk(server_url, "stepHeight") - 0.022) < 1e-9, "A's stepHeight in mcm.walk")
    page.click("[data-testid=ab-switch]")
    page.wait_for_selector(f"[data-testid=ab-active]:has-text('B = {b}')")
    wait_for(page, lambda: abs(shm_walk(server_url, "stepHeight") - 0.036) < 1e-9, "B's stepHeight in mcm.walk")
    assert page.input_value("[data-param='geometry.stepHeight'] [data-testid=param-input]") == "0.036"
