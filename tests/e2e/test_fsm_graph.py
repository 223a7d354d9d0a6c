"""The FSM graph panel in a real Chromium against a real server whose robot runs the stand-in behaviour
(tests/server/fsm_demo.py: real runtime.fsm machines, UPenn's graphs, a script on robot time): the graph
lights the state the robot is in, forcing a state from the panel moves the light, a breakpoint set from the
graph pauses the simulation and the panel says why."""
import json
import os
import subprocess
import sys
import time
import urllib.request
import uuid

import pytest

from tests.e2e.conftest import ROOT, _free_port

pytestmark = pytest.mark.e2e


def api(url, path, body=None, method=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"},
                                 method=method or ("GET" if body is None else "POST"))
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def demo_url():
    if not (ROOT / "web" / "dist" / "index.html").exists():
        pytest.fail("web/dist is not built: run `make setup` (npm ci && npm run build in web/)")
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="egl")
    proc = subprocess.Popen([sys.executable, "-c", f"from tests.server.fsm_demo import serve; "
                             f"serve({port}, 'e2efsm{uuid.uuid4().hex[:6]}')"],
                            env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 60
    while True:
        try:
            api(url, "/api/robots/blue1/fsm")
            break
        except OSError:
            if proc.poll() is not None or time.time() > deadline:
                proc.kill()
                raise RuntimeError(f"the demo server did not start: {proc.stderr.read().decode()[-2000:]}")
            time.sleep(0.2)
    yield url
    proc.terminate()
    proc.wait(timeout=30)


@pytest.fixture(scope="module")
def page(browser, demo_url):
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(demo_url + "/")
    page.wait_for_selector("[data-testid=conn]:has-text('open')", timeout=30_000)
    page.evaluate("localStorage.removeItem('touchline.fsm.machine')")
    page.select_option(".panel-menu select", "fsm")
    page.dblclick(".flexlayout__tab_button--selected:has-text('FSM graph')")  # maximise
    page.wait_for_selector("[data-testid=fsm-node]", timeout=90_000)  # ELK's worker starts slowly on a busy machine
    yield page
    api(demo_url, "/api/sim/pause", {})
    api(demo_url, "/api/fsm/breakpoints", method="DELETE")
    assert not errors, errors
    page.close()


def lit(page) -> str | None:
    """The state the graph highlights (None if none or more than one)."""
    states = page.eval_on_selector_all("[data-testid=fsm-node][data-current=true]", "ns => ns.map(n => n.dataset.state)")
    return states[0] if len(states) == 1 else None


def wait_lit(page, state, timeout_s=15.0):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if lit(page) == state:
            return
        page.wait_for_timeout(100)
    raise AssertionError(f"the graph lights {lit(page)!r}, not {state!r}")


def robot_state(url, machine):
    return api(url, "/api/robots/blue1/fsm")["machines"][machine]["status"]["state"]


def test_the_graph_lights_the_state_the_robot_is_in(page, demo_url):
    api(demo_url, "/api/sim/step", {"ticks": 360})  # the game script reaches gamePlaying at 3 s; body moves on
    body = robot_state(demo_url, "body")
    assert body == "bodyPosition"
    wait_lit(page, body)
    assert page.inner_text("[data-testid=fsm-current-game]") == "gamePlaying"
    # every declared state is drawn, with the events on the edges
    drawn = set(page.eval_on_selector_all("[data-testid=fsm-node]", "ns => ns.map(n => n.dataset.state)"))
    graph = api(demo_url, "/api/robots/blue1/fsm")["machines"]["body"]["graph"]
    assert drawn == set(graph["states"])
    labels = " ".join(page.eval_on_selector_all("[data-testid=fsm-edge-label]", "ls => ls.map(l => l.innerText)"))
    assert all(t["event"] in labels for t in graph["transitions"])
    page.click("[data-testid=fsm-tab-game]")
    wait_lit(page, "gamePlaying")
    page.click("[data-testid=fsm-tab-body]")
    wait_lit(page, body)
    assert "bodyStart" in page.inner_text("[data-testid=fsm-history]")


def test_forcing_a_state_from_the_graph_moves_the_light(page, demo_url):
    page.click("[data-testid=fsm-node][data-state=bodySearch]", button="right")
    page.click("[data-testid=fsm-menu-force]")
    page.wait_for_selector("[data-testid=fsm-node][data-state=bodySearch].pending", timeout=10_000)  # paused: next tick
    api(demo_url, "/api/sim/step", {"ticks": 1})
    wait_lit(page, "bodySearch")
    assert robot_state(demo_url, "body") == "bodySearch"
    first_row = page.inner_text("[data-testid=fsm-history] tr:first-child")
    assert "bodySearch" in first_row and "forced" in first_row


def test_a_breakpoint_set_on_the_graph_pauses_the_simulation(page, demo_url):
    page.click("[data-testid=fsm-node][data-state=bodyKick]", button="right")
    page.click("[data-testid=fsm-menu-break]")
    page.wait_for_selector("[data-testid=fsm-node][data-state=bodyKick] [data-testid=fsm-bp-dot]", timeout=10_000)
    bps = api(demo_url, "/api/fsm/breakpoints")["breakpoints"]
    assert [(b["robot"], b["machine"], b["state"]) for b in bps] == [("blue1", "body", "bodyKick")]
    page.select_option("[data-testid=fsm-force-select]", "bodyPosition")  # position -> approach -> kick (script)
    api(demo_url, "/api/sim/play", {})
    page.wait_for_selector("[data-testid=fsm-hit]", timeout=30_000)
    status = api(demo_url, "/api/sim")
    assert not status["running"]
    assert robot_state(demo_url, "body") == "bodyKick"
    wait_lit(page, "bodyKick")
    banner = page.inner_text("[data-testid=fsm-hit]")
    assert "Paused by breakpoint" in banner and "bodyKick" in banner and f"tick {status['tick']}" in banner
    page.click("[data-testid=fsm-continue]")
    deadline = time.time() + 10
    while not api(demo_url, "/api/sim")["running"] and time.time() < deadline:
        time.sleep(0.05)
    assert api(demo_url, "/api/sim")["running"]
    page.wait_for_selector("[data-testid=fsm-hit]", state="detached", timeout=10_000)
    api(demo_url, "/api/sim/pause", {})
