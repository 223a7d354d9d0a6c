"""The game viewer in a real browser on the game scene: the scoreboard shows the built-in GameController's
game, a goal scored through the GameController API appears in the score and in the event feed, a penalty
in the feed and the roles table; role badges on the robots in the 2D field view and tags above them in
the 3D view. Screenshots go to $TOUCHLINE_SHOTS (default /tmp/touchline-shots)."""
import io
import json
import os
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.e2e
SHOTS = Path(os.environ.get("TOUCHLINE_SHOTS", "/tmp/touchline-shots"))
D2_RGB = (0x2F, 0xC7, 0xC7)  # ROLE_COLORS.D2 (web/src/panels/game/game.ts): no other cyan on the field view


def api(url, path, body=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"}, method="GET" if body is None else "POST")
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read())


def text_is(page, testid, value, timeout=20_000):
    page.wait_for_function("([id, v]) => document.querySelector(`[data-testid=${id}]`)?.textContent.trim() === v",
                           arg=[testid, value], timeout=timeout)


def test_scoreboard_feed_and_roles_follow_the_game(start_server, open_dashboard):
    url = start_server("game")  # its own server: this test changes the game
    page, errors = open_dashboard(url)
    SHOTS.mkdir(parents=True, exist_ok=True)
    try:
        page.click(".flexlayout__tab_button_content:has-text('Game')")
        page.wait_for_selector("[data-testid=game-panel]", timeout=20_000)
        text_is(page, "game-state", "initial")
        assert page.inner_text("[data-testid=game-clock]") == "10:00"
        assert (page.inner_text("[data-testid=game-score-blue]"), page.inner_text("[data-testid=game-score-red]")) == ("0", "0")
        assert "25" in page.inner_text("[data-testid=game-team-blue]")
        # no team play on this server: fixed roles by number, said so
        assert page.is_visible("[data-testid=game-no-team-play]")
        assert "goalie" in page.inner_text("[data-testid=game-robot-blue1]")
        assert "defender two" in page.inner_text("[data-testid=game-robot-red5]")

        for state in ("ready", "set", "playing"):
            api(url, "/api/gamecontroller/state", {"state": state})
        api(url, "/api/sim/step", {"ticks": 20})
        text_is(page, "game-state", "playing")
        st = api(url, "/api/gamecontroller/goal", {"team": "blue"})
        assert st["game"]["teams"][0]["score"] == 1
        text_is(page, "game-score-blue", "1")
        assert page.inner_text("[data-testid=game-score-red]") == "0"
        text_is(page, "game-state", "ready")  # after a goal: ready, kick-off to the other team
        goal = page.locator("[data-testid=game-event][data-kind=goal]").first
        goal.wait_for(timeout=10_000)
        assert "goal for blue" in goal.inner_text() and "GOAL" in goal.inner_text()
        assert page.locator("[data-testid=game-event]").first.get_attribute("data-kind") == "goal"  # newest first

        api(url, "/api/gamecontroller/robots/red3/penalise", {"code": 2})
        api(url, "/api/sim/step", {"ticks": 10})
        page.wait_for_selector("[data-testid=game-event][data-kind=penalty]", timeout=10_000)
        page.wait_for_function("() => document.querySelector('[data-testid=game-robot-red3]').textContent.includes('penalised')",
                               timeout=10_000)
        assert "1 penalised" in page.inner_text("[data-testid=game-team-red]")
        # the game's REST view says the same
        g = api(url, "/api/game")
        assert [t["score"] for t in g["scoreboard"]["teams"]] == [1, 0]
        assert next(r for r in g["robots"] if r["id"] == "red3")["penalty"] == 2
        assert {e["kind"] for e in g["events"]} >= {"goal", "penalty", "state"}

        # a robot's team-mate view: none without team play
        page.click("[data-testid=game-robot-blue3]")
        page.wait_for_selector("[data-testid=game-mates-none]", timeout=10_000)
        # clicking an event moves the timeline where the server has one; here it has none: a tooltip says so
        goal.click()
        if "/api/timeline/seek" not in api(url, "/openapi.json")["paths"]:
            page.wait_for_function("() => document.querySelector('[data-testid=game-event]').title.includes('not on this server')",
                                   timeout=10_000)
        page.locator("[data-testid=game-panel]").screenshot(path=str(SHOTS / "game-panel.png"))

        # the 3D view: a role tag above each robot, where its torso is
        page.wait_for_function("() => window.touchlineRoleTags && Object.keys(window.touchlineRoleTags.snapshot()).length === 10",
                               timeout=30_000)
        tags = page.evaluate("() => window.touchlineRoleTags.snapshot()")
        robots = {r["id"]: r for r in api(url, "/api/robots")}
        assert (tags["blue1"]["text"], tags["red2"]["text"], tags["blue5"]["text"]) == ("G", "A", "D2")
        for rid in ("blue1", "red4"):
            assert abs(tags[rid]["x"] - robots[rid]["x_m"]) < 0.05 and abs(tags[rid]["y"] - robots[rid]["y_m"]) < 0.05
            assert tags[rid]["z"] > 0.5 and tags[rid]["visible"]
        page.locator("[data-testid=scene3d]").screenshot(path=str(SHOTS / "game-3d-roles.png"))

        # the 2D field view: role badges beside the robots
        page.click(".flexlayout__tab_button_content:has-text('Field view')")
        canvas = page.locator("[data-testid=field-canvas]")
        page.wait_for_function("() => Number(document.querySelector('[data-testid=field-canvas]').dataset.robots) === 10",
                               timeout=30_000)
        rgb = np.asarray(Image.open(io.BytesIO(canvas.screenshot())).convert("RGB")).astype(int)
        d2 = (np.abs(rgb - np.array(D2_RGB)).max(axis=2) < 16).sum()
        assert d2 > 40, f"{d2} pixels of the D2 badge colour: no role badges drawn"
        page.locator("[data-testid=fieldview]").screenshot(path=str(SHOTS / "game-field-roles.png"))
        page.uncheck("[data-testid=fv-roles]")
        page.wait_for_timeout(500)
        rgb = np.asarray(Image.open(io.BytesIO(canvas.screenshot())).convert("RGB")).astype(int)
        assert (np.abs(rgb - np.array(D2_RGB)).max(axis=2) < 16).sum() < 5  # the toggle hides them
        page.check("[data-testid=fv-roles]")
    finally:
        page.close()
    assert errors == []
