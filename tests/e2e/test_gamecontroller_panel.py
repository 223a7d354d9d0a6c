"""The GameController panel in a real browser: pressing Ready puts the built-in GameController in ready
(the panel and the REST status show it) and the packets it sends over UDP make the robots' gcm.game.state 1;
penalising a robot from the panel's menu shows its countdown."""
import json
import os
import urllib.request
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e
SHOTS = Path(os.environ.get("TOUCHLINE_SHOTS", "/tmp/touchline-shots"))


def api(url, path, body=None, method=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"},
                                 method=method or ("GET" if body is None else "POST"))
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def test_ready_in_the_panel_reaches_the_game_and_a_penalty_counts_down(start_server, open_dashboard):
    url = start_server("default")  # its own server: this test changes the game
    page, errors = open_dashboard(url)
    try:
        page.click(".flexlayout__tab_button_content:has-text('GameController')")
        page.wait_for_selector("[data-testid=gc-panel]", timeout=20_000)
        assert page.inner_text("[data-testid=gc-state]").lower() == "initial"
        assert page.is_disabled("[data-testid=gc-state-btn-set]")  # not from initial
        assert "protocol v18" in page.inner_text("[data-testid=gc-head]")
        page.click("[data-testid=gc-state-btn-ready]")
        page.wait_for_function("() => document.querySelector('[data-testid=gc-state]').textContent.trim() === 'ready'",
                               timeout=10_000)
        assert "current" in page.get_attribute("[data-testid=gc-state-btn-ready]", "class")
        assert api(url, "/api/gamecontroller")["game"]["state"] == "ready"

        api(url, "/api/sim/step", {"ticks": 60})  # packets go out with simulation time, over UDP to the robots
        for robot in ("blue2", "red5"):
            assert api(url, f"/api/shm/{robot}/gcm.game")["values"]["state"] == 1  # their receivers: ready
            assert api(url, f"/api/shm/{robot}/gcm.control")["values"]["accepted"] > 0

        page.select_option("[data-testid=gc-penalise-red3]", "2")
        page.wait_for_selector("[data-testid=gc-pen-red3]", timeout=10_000)
        assert "player pushing 0:30" in page.inner_text("[data-testid=gc-pen-red3]")
        api(url, "/api/sim/step", {"ticks": 300})  # 3 s of ready: the penalty clock runs
        left = next(r for r in api(url, "/api/gamecontroller")["game"]["teams"][1]["robots"] if r["robot"] == "red3")
        assert left["secs_till_unpenalised"] in (27, 28)
        page.wait_for_function("s => document.querySelector('[data-testid=gc-pen-red3]').textContent.endsWith(s)",
                               arg=f"0:{left['secs_till_unpenalised']}", timeout=40_000)  # SwiftShader: a slow tab
        page.click("[data-testid=gc-goal-blue]", force=True)  # disabled: a goal only counts in playing
        assert page.inner_text("[data-testid=gc-score-blue]") == "0"
        SHOTS.mkdir(parents=True, exist_ok=True)
        page.locator("[data-testid=gc-panel]").screenshot(path=str(SHOTS / "gamecontroller-panel.png"))
    finally:
        page.close()
    assert errors == []
