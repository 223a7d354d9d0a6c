"""The FSM graph on a robot that really plays: `touchline serve --scene striker` (one field player on
oracle percepts), the game driven through the built-in GameController's REST commands; the graph
lights the body state the robot is in, as its own shared memory (gcm.fsm) says."""
import json
import time
import urllib.request

import pytest


def _api(url, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url + path, data=data, method="GET" if body is None else "POST",
                                 headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def striker_url(start_server):
    return start_server("striker")


def test_the_graph_lights_the_state_the_playing_robot_is_in(browser, striker_url):
    url = striker_url
    _api(url, "/api/sim/play", {})
    for state in ("ready", "set", "playing"):
        _api(url, "/api/gamecontroller/state", {"state": state})
        time.sleep(1.0)
    page = browser.new_page()
    try:
        page.goto(url + "/")
        page.wait_for_selector("[data-testid=conn]:has-text('open')", timeout=30_000)
        page.select_option(".panel-menu select", "fsm")
        page.dblclick(".flexlayout__tab_button--selected:has-text('FSM graph')")
        page.wait_for_selector("[data-testid=fsm-node]", timeout=90_000)
        deadline = time.time() + 60
        while True:  # the robot plays on: compare while paused, so both sides see one moment
            _api(url, "/api/sim/pause", {})
            truth = _api(url, "/api/robots/blue2/fsm")["machines"]
            body = truth["body"]["status"]["state"]
            if truth["game"]["status"]["state"] == "gamePlaying" and body not in ("bodyIdle", "bodyStart"):
                break
            assert time.time() < deadline, (truth["game"]["status"]["state"], body)
            _api(url, "/api/sim/play", {})
            time.sleep(2.0)
        # paused: the stream catches up, and the Body tab (shown first) must light that state alone
        lit = "ns => ns.map(n => n.dataset.state).join(',')"
        try:
            page.wait_for_function(f"s => ({lit})([...document.querySelectorAll("
                                   f"'[data-testid=fsm-node][data-current=true]')]) === s", arg=body, timeout=20_000)
        finally:
            shown = page.eval_on_selector_all("[data-testid=fsm-node][data-current=true]", lit)
        assert shown == body
        shm = _api(url, "/api/shm/blue2/gcm.fsm")
        values = shm.get("values", shm)
        assert values["body_state"] == body
    finally:
        page.close()
