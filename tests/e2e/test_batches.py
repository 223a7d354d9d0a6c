"""The Batches panel in a real browser on fixture files in the formats `touchline batch` / `touchline tune`
write (tests/server/batch_fixtures.py): it lists a games batch with its progress, a walk study and a file
cut short (as unreadable, with the reason); a study expands to its trial chart, best parameters, preset and
report link; the batch expands to its tasks and summary; the batch's file changing on disk shows in the
list without a click (polling while it runs); Open on a game task loads that game (its seed and opponent)
and shows it in the Game panel. Screenshots go to $TOUCHLINE_SHOTS (default /tmp/touchline-shots)."""
import json
import os
import urllib.request
from pathlib import Path

import pytest

from runtime.config import write_atomic
from server.limits import DASHBOARD_CONFIG
from tests.server import batch_fixtures as fx

pytestmark = pytest.mark.e2e
SHOTS = Path(os.environ.get("TOUCHLINE_SHOTS", "/tmp/touchline-shots"))
SCENE = os.environ.get("TOUCHLINE_BATCH_SCENE", "striker")  # one robot: Open loads quickly


def test_batches_panel_lists_expands_and_opens_a_game(start_server, open_dashboard, tmp_path):
    folder = tmp_path / "batches"
    written = fx.write_all(folder, scene=SCENE)
    cfg = tmp_path / "dashboard.toml"
    cfg.write_text(DASHBOARD_CONFIG.read_text().replace('dir = "batches"', f'dir = "{folder}"'))
    url = start_server("single", TOUCHLINE_DASHBOARD_CONFIG=str(cfg))
    page, errors = open_dashboard(url)
    SHOTS.mkdir(parents=True, exist_ok=True)
    try:
        page.click(".flexlayout__tab_button_content:has-text('Batches')")
        panel = page.locator("[data-testid=batches-panel]")
        games = page.locator(f"[data-testid=batch-entry][data-id='{fx.GAMES_ID}']")
        study = page.locator(f"[data-testid=batch-entry][data-id='{fx.STUDY_ID}']")
        games.wait_for(timeout=20_000)
        assert "7/8 tasks · 1 failed · 1 running" in games.inner_text()
        assert "win rate 50 %" in games.locator("[data-testid=batch-headline]").inner_text()
        assert games.locator("[data-testid=batch-state]").inner_text() == "running"
        assert page.locator("[data-testid=batches-live]").is_visible()
        cut = page.locator("[data-testid=batch-entry][data-id='games-cut'] [data-testid=batch-unreadable]")
        assert "games-cut.json" in cut.inner_text() and "not JSON" in cut.inner_text()

        study.locator("[data-testid=batch-row]").click()
        page.wait_for_selector("[data-testid=study-detail]", timeout=10_000)
        # 16 trials: one failed (no value) and one infeasible (its penalty is off the scale) are marks at the bottom
        assert page.locator("[data-testid=study-point]").count() == 14
        best = written[fx.STUDY_ID]["best"]
        assert f"trial #{best['number']}" in page.inner_text("[data-testid=study-best]")
        assert f"tuned-{fx.STUDY_ID}" in page.inner_text("[data-testid=study-preset]")
        href = page.get_attribute("[data-testid=study-report]", "href")
        with urllib.request.urlopen(url + href, timeout=10) as r:
            assert b"walk study report" in r.read()
        panel.screenshot(path=str(SHOTS / "batches-study.png"))

        games.locator("[data-testid=batch-row]").click()  # one open at a time: the study closes
        page.wait_for_selector("[data-testid=batch-detail]", timeout=10_000)
        assert page.locator("[data-testid=study-detail]").count() == 0
        rows = page.locator("[data-testid=batch-task]")
        assert rows.count() == 8
        assert "failed" in page.inner_text("[data-testid=batch-task][data-seed='17']")
        assert "IK did not converge" in page.inner_text("[data-testid=batch-task][data-seed='17']")
        assert "2 : 0" in page.inner_text("[data-testid=batch-task][data-seed='11']")
        assert page.inner_text("[data-testid=batch-winrate]").startswith("50 %")
        panel.screenshot(path=str(SHOTS / "batches-games.png"))

        # the runner finishes the last task: the list follows without a click (it polls while running)
        done = json.loads((folder / f"{fx.GAMES_ID}.json").read_text())
        last = done["tasks"][-1]["id"]
        done["results"].append({**done["results"][0], "task": last, "metrics": {"goals_for": 1, "goals_against": 0, "win": 1}})
        done.update(state="done", summary={**done["summary"], "running": 0})
        write_atomic(folder / f"{fx.GAMES_ID}.json", json.dumps(done), keep_backup=False)
        page.wait_for_function(
            f"() => document.querySelector(\"[data-testid=batch-entry][data-id='{fx.GAMES_ID}']\").innerText.includes('8/8 tasks')",
            timeout=10_000)
        assert games.locator("[data-testid=batch-state]").inner_text() == "done"
        # the open batch's table is read again after the list (one request later)
        page.wait_for_function(
            "() => document.querySelector(\"[data-testid=batch-task][data-seed='18']\").innerText.includes('1 : 0')",
            timeout=10_000)

        page.click("[data-testid=batch-task][data-seed='14'] [data-testid=batch-open]")
        page.wait_for_selector("[data-testid=game-setup]", timeout=30_000)  # the Game panel is shown
        setup = page.inner_text("[data-testid=game-setup]")
        assert f"batch {fx.GAMES_ID}" in setup and "seed 14" in setup and "vs static" in setup
        with urllib.request.urlopen(url + "/api/game", timeout=10) as r:
            g = json.loads(r.read())
        assert (g["setup"]["seed"], g["setup"]["opponent"], g["setup"]["scene"]) == (14, "static", SCENE)
        assert page.inner_text("[data-testid=game-clock]") == "2:00"  # the task's 2-minute half
        page.locator("[data-testid=game-panel]").screenshot(path=str(SHOTS / "batches-open-game.png"))
    finally:
        page.close()
    assert errors == []
