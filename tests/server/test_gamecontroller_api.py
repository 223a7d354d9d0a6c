"""/api/gamecontroller and the websocket channel `gamecontroller` through a real `touchline serve` (its own
process, real UDP ports): the buttons, the refusals with their reasons, the port options and modes."""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import urllib.error
import urllib.request

import pytest
import websockets

from tests.server.live import ROOT, Serve, free_port, run_async


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def call(server: Serve, method: str, path: str, body: dict | None = None) -> tuple[int, dict]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(server.url + path, data=data, method=method,
                                 headers={"Content-Type": "application/json"} if data else {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    port = free_udp_port()
    s = Serve(tmp_path_factory.mktemp("gc"), scene="default", args=("--gc-port", str(port)))
    s.gc_port = port
    yield s
    s.stop()


@pytest.fixture
def game(served):
    call(served, "POST", "/api/sim/pause")
    call(served, "POST", "/api/gamecontroller/reset")
    return served


def gc(server) -> dict:
    code, body = call(server, "GET", "/api/gamecontroller")
    assert code == 200
    return body


def test_status_names_mode_protocol_ports_and_the_scene_teams(game):
    st = gc(game)
    assert (st["mode"], st["protocol"], st["port"], st["port_asked"]) == ("builtin", 18, game.gc_port, game.gc_port)
    g = st["game"]
    assert g["state"] == "initial" and g["half"] == 1 and g["secs_remaining"] == 600
    assert [(t["team"], t["number"]) for t in g["teams"]] == [("blue", 25), ("red", 26)]
    assert [r["robot"] for r in g["teams"][0]["robots"]] == [f"blue{n}" for n in range(1, 6)]
    assert "GameController: built-in" in game.output


def test_the_buttons_run_a_game_and_the_packets_go_out_with_sim_time(game):
    code, st = call(game, "POST", "/api/gamecontroller/state", {"state": "ready"})
    assert code == 200 and st["game"]["state"] == "ready" and st["game"]["secondary_s"] == 45
    before = st["game"]["packets_sent"]
    _, s = call(game, "POST", "/api/sim/step", {"ticks": 200})  # 2 s of simulated time
    g = gc(game)["game"]
    assert g["packets_sent"] - before == 4  # 2 Hz
    assert g["time_s"] == pytest.approx(s["sim_time_s"] - 0.01)  # it ticked before each of the 200 world ticks
    assert g["secondary_s"] == 44  # 45 - 1.99 s, rounded up as the GameController shows it
    # the robots' receivers got the packets over UDP, and answer with return packets (v4, 1 Hz)
    _, table = call(game, "GET", "/api/shm/blue4/gcm.game")
    assert table["values"]["state"] == 1
    heard = next(r for r in g["teams"][0]["robots"] if r["robot"] == "blue4")["heard"]
    assert g["returns_heard"] >= 10 and heard is not None and heard["version"] == 4 and heard["age_s"] <= 1.0
    assert heard["fallen"] is False and len(heard["pose"]) == 3
    for state in ("set", "playing"):
        assert call(game, "POST", "/api/gamecontroller/state", {"state": state})[0] == 200
    code, st = call(game, "POST", "/api/gamecontroller/goal", {"team": "red"})
    g = st["game"]
    assert code == 200 and g["state"] == "ready" and g["teams"][1]["score"] == 1 and g["kick_off"] == "blue"
    code, st = call(game, "POST", "/api/gamecontroller/goal/undo", {"team": "red"})
    assert code == 200 and st["game"]["teams"][1]["score"] == 0


def test_a_penalised_robot_is_lifted_off_and_counts_down(game):
    for state in ("ready", "set", "playing"):
        call(game, "POST", "/api/gamecontroller/state", {"state": state})
    code, st = call(game, "POST", "/api/gamecontroller/robots/red3/penalise", {"code": 2})
    assert code == 200
    red3 = next(r for r in st["game"]["teams"][1]["robots"] if r["robot"] == "red3")
    assert (red3["penalty"], red3["penalty_name"], red3["secs_till_unpenalised"]) == (2, "player pushing", 30)
    _, robot = call(game, "GET", "/api/robots/red3")
    assert robot["y_m"] > 3.3 and robot["x_m"] > 0  # beside red's half, off the field
    call(game, "POST", "/api/sim/step", {"ticks": 500})
    red3 = next(r for r in gc(game)["game"]["teams"][1]["robots"] if r["robot"] == "red3")
    assert red3["secs_till_unpenalised"] == 26  # 4.99 s served (the GameController ticks before each world tick)
    code, st = call(game, "POST", "/api/gamecontroller/robots/red3/unpenalise")
    assert code == 200
    _, robot = call(game, "GET", "/api/robots/red3")
    assert abs(abs(robot["y_m"]) - 3.0) < 0.05 and robot["x_m"] == pytest.approx(2.7, abs=0.05)
    _, events = call(game, "GET", "/api/events?limit=20")
    assert any("red3 penalised: 2 player pushing" in e["message"] for e in events)


@pytest.mark.parametrize("path, body, status, words", [
    ("/api/gamecontroller/goal", {"team": "blue"}, 409, "a goal counts only in playing; the game is in initial"),
    ("/api/gamecontroller/state", {"state": "set"}, 409, "from initial: ready"),
    ("/api/gamecontroller/state", {"state": "half-time"}, 422, "'initial', 'ready', 'set', 'playing' or 'finished'"),
    ("/api/gamecontroller/goal", {"team": "green"}, 422, "'blue' or 'red'"),
    ("/api/gamecontroller/kick-off", {"team": "red", "extra": 1}, 422, "extra"),
    ("/api/gamecontroller/robots/blue3/penalise", {"code": 12}, 422, "codes: 1 illegal ball contact"),
    ("/api/gamecontroller/robots/blue9/penalise", {"code": 2}, 404, "robots: blue1, blue2, blue3"),
    ("/api/gamecontroller/robots/blue2/unpenalise", None, 409, "blue2 is not penalised"),
    ("/api/gamecontroller/drop-ball", None, 409, "playing"),
    ("/api/gamecontroller/next-half", None, 200, ""),  # from initial of the first half: allowed
    ("/api/gamecontroller/next-half", None, 409, "already the second half"),
    ("/api/gamecontroller/timeout/end", None, 409, "no timeout is running"),
])
def test_refusals_say_why_and_what_is_valid(game, path, body, status, words):
    if "already the second half" in words:
        call(game, "POST", "/api/gamecontroller/next-half")
    code, answer = call(game, "POST", path, body)
    assert code == status, answer
    if words:
        assert words in answer["detail"], answer["detail"]


def test_the_api_is_in_openapi(game):
    _, spec = call(game, "GET", "/openapi.json")
    paths = spec["paths"]
    for p in ("/api/gamecontroller", "/api/gamecontroller/state", "/api/gamecontroller/goal",
              "/api/gamecontroller/robots/{robot_id}/penalise", "/api/gamecontroller/timeout",
              "/api/gamecontroller/drop-ball", "/api/gamecontroller/next-half"):
        assert p in paths
    assert "GcStatus" in spec["components"]["schemas"] and "PenaltyRequest" in spec["components"]["schemas"]


def test_the_websocket_channel_streams_the_status(game):
    call(game, "POST", "/api/gamecontroller/state", {"state": "ready"})

    async def first():
        async with websockets.connect(game.url.replace("http", "ws") + "/ws") as ws:
            await ws.send(json.dumps({"op": "subscribe", "channel": "gamecontroller", "rate_hz": 10}))
            while True:
                msg = json.loads(await ws.recv())
                if msg.get("type") == "gamecontroller":
                    return msg
    msg = run_async(first())
    assert msg["type"] == "gamecontroller" and msg["mode"] == "builtin" and msg["game"]["state"] == "ready"


def test_a_busy_port_in_builtin_mode_moves_to_a_free_one_and_says_so(tmp_path):
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.bind(("127.0.0.1", 0))
    busy = holder.getsockname()[1]
    s = Serve(tmp_path, scene="single", args=("--gc-port", str(busy), "--gc-protocol", "7"))
    try:
        st = gc(s)
        assert st["port_asked"] == busy and st["port"] not in (busy, None) and st["protocol"] == 7
        assert st["return_port"] == st["port"]  # v7: return packets to the GameController port
        assert {p["code"]: p["name"] for p in st["game"]["penalty_codes"]}[1] == "ball holding"
        _, events = call(s, "GET", "/api/events")
        assert any(f"port {busy}" in e["message"] and "busy" in e["message"] and e["level"] == "warning"
                   for e in events)
    finally:
        s.stop()
        holder.close()


def test_a_busy_port_in_external_mode_is_a_clear_error(tmp_path):
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.bind(("127.0.0.1", 0))
    busy = holder.getsockname()[1]
    try:
        out = subprocess.run([sys.executable, "-c", "from server.cli import main; main()", "serve", "--port", str(free_port()),
                              "--gamecontroller", "external", "--gc-port", str(busy)],
                             cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
                             capture_output=True, text=True, timeout=120)
    finally:
        holder.close()
    assert out.returncode == 2
    assert f"UDP port {busy} on 127.0.0.1 is already in use" in out.stderr and "--gc-port" in out.stderr


def test_bad_mode_and_protocol_are_refused():
    for args, words in ((["--gamecontroller", "referee"], "builtin, external or none"),
                        (["--gc-protocol", "9"], "7 (2013) or 18")):
        out = subprocess.run([sys.executable, "-c", "from server.cli import main; main()", "serve", "--port",
                              str(free_port()), *args], cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and words in out.stderr, out.stderr


def test_external_mode_listens_and_refuses_the_buttons(tmp_path):
    port = free_udp_port()
    s = Serve(tmp_path, scene="single", args=("--gamecontroller", "external", "--gc-port", str(port)))
    try:
        st = gc(s)
        assert st["mode"] == "external" and st["port"] == port and st["game"] is None
        assert f"127.0.0.1:{port}" in st["message"]
        code, answer = call(s, "POST", "/api/gamecontroller/state", {"state": "ready"})
        assert code == 409 and "--gamecontroller builtin" in answer["detail"]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:  # the hub holds the port
            with pytest.raises(OSError):
                probe.bind(("127.0.0.1", port))
    finally:
        s.stop()
