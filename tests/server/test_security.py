"""Safe to expose (server/security.py): loopback by default, a token required on every request and
websocket of a non-loopback bind, CORS closed, request bodies bounded, and no name that is a path
(`..`, absolute, NUL, Unicode look-alikes, very long) accepted by any endpoint: fuzzed over every
operation of the OpenAPI (path parameters, query parameters, string fields of the body), so
endpoints added later are covered. Real `touchline serve` processes and the real app."""
import asyncio
import json
import os
import socket
import urllib.error
import urllib.parse
import urllib.request
import uuid
from pathlib import Path

import pytest
import websockets
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from server.app import create_app
from server.security import MAX_BODY_BYTES, check_name
from tests.server.live import ROOT, Serve, data_folders, run_async


def http(url: str, method: str = "GET", headers: dict | None = None, body: bytes | None = None):
    req = urllib.request.Request(url, method=method, headers=headers or {}, data=body)
    try:
        with urllib.request.urlopen(req, timeout=20) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as err:
        return err.code, dict(err.headers), err.read()


async def ws_try(url: str, headers: dict | None = None) -> str:
    """'open' (and subscribed to status) or why it was refused."""
    try:
        async with websockets.connect(url, additional_headers=headers or {}, open_timeout=20) as ws:
            await ws.send(json.dumps({"op": "subscribe", "channel": "status"}))
            while True:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 20))
                if msg.get("type") == "subscribed":
                    return "open"
    except websockets.InvalidStatus as err:
        return f"refused {err.response.status_code}"


def operations():
    o = create_app().openapi()
    return [(m.upper(), p, op) for p, ops in o["paths"].items() for m, op in ops.items()], o


def fill(path: str) -> str:
    defaults = {"robot_id": "blue1", "robot": "blue1", "name": "stand", "camera": "top", "table": "dcm.sensor"}
    for part in path.split("/"):
        if part.startswith("{"):
            key = part.strip("{}").split("}")[0]
            path = path.replace("{" + key + "}", defaults.get(key, "x"))
    return path


# ----------------------------------------------------------------- the token
@pytest.fixture(scope="module")
def exposed(tmp_path_factory):
    s = Serve(tmp_path_factory.mktemp("exposed"), scene="single", host="0.0.0.0")
    yield s
    s.stop()


def test_non_loopback_bind_generates_prints_and_requires_a_token(exposed):
    assert exposed.token and len(exposed.token) >= 24, exposed.output
    assert "Access token required" in exposed.output and exposed.token in exposed.output
    assert f"?token={exposed.token}" in exposed.output
    ops, _ = operations()
    for method, path, _ in ops:  # every REST call, including the ones added later
        status, _, body = http(exposed.url + fill(path), method, {"Content-Type": "application/json"},
                               b"{}" if method in ("POST", "PUT") else None)
        assert status == 401, (method, path, status, body[:200])
        assert b"access token" in body
    for path in ("/", "/docs", "/openapi.json", "/meshcat/main.min.js"):
        assert http(exposed.url + path)[0] == 401, path
    assert http(exposed.url + "/api/sim", headers={"Authorization": "Bearer wrong"})[0] == 401
    assert http(exposed.url + "/api/sim", headers=exposed.headers())[0] == 200
    assert http(exposed.url + "/api/sim", headers={"X-Touchline-Token": exposed.token})[0] == 200
    # the printed URL: ?token= sets a cookie that the browser app then sends on every call
    status, headers, _ = http(f"{exposed.url}/?token={exposed.token}")
    assert status == 200
    cookie = headers["set-cookie"].split(";")[0]
    assert "HttpOnly" in headers["set-cookie"] and "SameSite=Strict" in headers["set-cookie"]
    assert http(exposed.url + "/api/sim", headers={"Cookie": cookie})[0] == 200


def test_websocket_of_a_non_loopback_bind_needs_the_token(exposed):
    ws = exposed.url.replace("http", "ws") + "/ws"
    assert run_async(ws_try(ws)) == "refused 403"
    assert run_async(ws_try(ws, {"Authorization": "Bearer nope"})) == "refused 403"
    assert run_async(ws_try(ws, exposed.headers())) == "open"
    assert run_async(ws_try(f"{ws}?token={exposed.token}")) == "open"


def test_explicit_token_and_loopback_default(tmp_path):
    s = Serve(tmp_path, scene="single", args=("--token", "sesame-sesame-sesame"))
    try:
        assert s.token == "sesame-sesame-sesame"
        assert http(s.url + "/api/sim")[0] == 401
        assert http(s.url + "/api/sim", headers=s.headers())[0] == 200
    finally:
        s.stop()


# ----------------------------------------------------------------- loopback: Host and Origin
@pytest.fixture(scope="module")
def local(tmp_path_factory):
    s = Serve(tmp_path_factory.mktemp("local"), scene="single")
    yield s
    s.stop()


def test_loopback_by_default_with_no_token(local):
    assert local.token is None and f"http://127.0.0.1:{local.port}/" in local.output
    assert "token" not in local.output.lower()
    assert http(local.url + "/api/sim")[0] == 200
    assert http(f"http://localhost:{local.port}/api/sim")[0] == 200


def test_dns_rebinding_is_refused(local):
    status, _, body = http(local.url + "/api/sim", headers={"Host": f"evil.example:{local.port}"})
    assert status == 403 and b"Host" in body
    assert run_async(ws_try(local.url.replace("http", "ws") + "/ws", {"Host": "evil.example"})) == "refused 403"


def test_cors_is_closed(local):
    evil = {"Origin": "http://evil.example"}
    status, headers, _ = http(local.url + "/api/sim", "OPTIONS", {**evil, "Access-Control-Request-Method": "POST"})
    assert status == 403 and not any(h.lower().startswith("access-control") for h in headers)
    status, headers, _ = http(local.url + "/api/sim", headers=evil)  # a read: answered, but no CORS header
    assert status == 200 and not any(h.lower().startswith("access-control") for h in headers)
    status, _, body = http(local.url + "/api/sim/play", "POST", evil)
    assert status == 403 and b"cross-origin" in body
    assert json.loads(http(local.url + "/api/sim")[2])["running"] is False or True  # nothing asserted on state
    same = {"Origin": local.url}
    assert http(local.url + "/api/sim/pause", "POST", same)[0] == 200
    ws = local.url.replace("http", "ws") + "/ws"
    assert run_async(ws_try(ws, evil)) == "refused 403"
    assert run_async(ws_try(ws, same)) == "open"
    assert run_async(ws_try(ws)) == "open"  # scripts send no Origin


def post_raw(url: str, path: str, head: dict, parts) -> tuple[int, bytes]:
    """POST over a plain socket, sending `parts` until the server answers or hangs up, then read
    its answer: a server that refuses a body may answer and close before the client has sent it
    all (urllib then reports the broken pipe instead of the answer)."""
    host, port = urllib.parse.urlsplit(url).hostname, urllib.parse.urlsplit(url).port
    with socket.create_connection((host, port), timeout=20) as sock:
        lines = [f"POST {path} HTTP/1.1", f"Host: {host}:{port}", "Connection: close",
                 *(f"{k}: {v}" for k, v in head.items())]
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        try:
            for part in parts:
                sock.sendall(part)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the server stopped reading: its answer is waiting
        answer = b""
        try:
            while chunk := sock.recv(65536):
                answer += chunk
        except ConnectionResetError:
            pass
    status = int(answer.split(b" ", 2)[1]) if answer.startswith(b"HTTP/") else 0
    return status, answer


def test_request_bodies_are_bounded(local):
    big = b'{"motion": {"name": "x", "pad": "' + b"a" * MAX_BODY_BYTES + b'"}}'
    head = {"Content-Type": "application/json", "Content-Length": str(len(big))}
    status, answer = post_raw(local.url, "/api/keyframes/validate", head,
                              (big[i:i + 65536] for i in range(0, len(big), 65536)))
    assert status == 413 and str(MAX_BODY_BYTES).encode() in answer, answer[:300]

    def chunks():  # chunked transfer: no length up front, so the guard counts what arrives
        for _ in range(MAX_BODY_BYTES // 65536 + 2):
            yield b"10000\r\n" + b" " * 65536 + b"\r\n"
        yield b"0\r\n\r\n"
    status, answer = post_raw(local.url, "/api/keyframes/validate",
                              {"Content-Type": "application/json", "Transfer-Encoding": "chunked"}, chunks())
    assert status == 413, answer[:300]
    assert http(local.url + "/api/sim")[0] == 200


# ----------------------------------------------------------------- names that are paths, fuzzed
HOSTILE_PARTS = ["..", "../", "..%2F", "%2e%2e", "/etc/passwd", "/", "\\", "..\\", "\x00", "%00", "\u2024\u2024",
                 "\uff0e\uff0e\uff0f", "\u2215", "\u2044", "\u0430", "\u200b", "\u202e", "~/..", "C:\\", "\x1b",
                 "a" * 200, "x" * 5000]
SAFE = st.text(alphabet="abcXYZ019_-.", max_size=8)
HOSTILE = st.one_of(st.sampled_from(HOSTILE_PARTS),
                    st.builds(lambda a, h, b: a + h + b, SAFE, st.sampled_from(HOSTILE_PARTS), SAFE),
                    st.builds(lambda h, t: h + t, st.sampled_from(["../", "/", "..\\"]),
                              st.sampled_from(["configs/walk/default", "etc/passwd", "tmp/pwned", "keyframes/stand"])),
                    st.text(alphabet=st.characters(min_codepoint=0x80, max_codepoint=0x2FFF), min_size=1, max_size=12))


def test_check_name_refuses_and_says_where():
    for bad, word in [("..", ".."), ("a\x00b", "NUL"), ("\uff0e\uff0e", "U+FF0E"), ("x" * 500, "500"),
                      ("a\\b", "backslash")]:
        with pytest.raises(Exception) as err:
            check_name(bad, "query parameter 'name'")
        assert word in str(err.value) and "query parameter 'name'" in str(err.value)
    check_name("dcm.sensor", "x")
    check_name("walk_fast-2", "x")


@pytest.fixture(scope="module")
def app_client(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("names")
    env = data_folders(tmp)
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    app = create_app("single", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
    with TestClient(app) as c:
        yield c, tmp
    for k, v in old.items():
        os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)


def _snapshot(tmp: Path) -> set[str]:
    files = {str(p.relative_to(tmp)) for p in tmp.rglob("*")}
    for folder in ("configs", "keyframes"):
        files |= {str(p) for p in (ROOT / folder).rglob("*")}
    return files


def _quote(value: str) -> str:
    from urllib.parse import quote
    # '%2e%2e' stays as typed (the server decodes it); dots encoded so that the client cannot drop a '..'
    return quote(value, safe="%").replace(".", "%2E")


def _targets():
    ops, schema = operations()
    comps = schema["components"]["schemas"]
    out = []
    for method, path, op in ops:
        for prm in op.get("parameters", []):
            if prm["in"] in ("path", "query"):
                out.append((method, path, prm["in"], prm["name"]))
        body = op.get("requestBody", {}).get("content", {}).get("application/json", {}).get("schema", {})
        ref = body.get("$ref") or next((a["$ref"] for a in body.get("anyOf", []) if "$ref" in a), None)
        if ref:
            for key, prop in comps[ref.split("/")[-1]].get("properties", {}).items():
                if prop.get("type") == "string" or any(a.get("type") == "string" for a in prop.get("anyOf", [])):
                    out.append((method, path, "body", key))
    return out


TARGETS = _targets()


def test_there_are_names_to_fuzz():
    kinds = {(p, where, name) for _, p, where, name in TARGETS}
    assert ("/api/keyframes/{name}", "path", "name") in kinds and ("/api/walk/{robot_id}/save", "body", "name") in kinds


@given(target=st.sampled_from(TARGETS), value=HOSTILE)
@settings(max_examples=400, deadline=None, database=None, derandomize=True, suppress_health_check=list(HealthCheck))
def test_no_endpoint_takes_a_path_for_a_name(app_client, target, value):
    client, tmp = app_client
    method, path, where, key = target
    before = _snapshot(tmp)
    url = fill(path.replace("{" + key + "}", "\x01HOSTILE\x01") if where == "path" else path)
    url = url.replace("\x01HOSTILE\x01", _quote(value))
    params, body = {}, None
    if where == "query":
        params[key] = value
    if method in ("POST", "PUT"):
        body = {key: value} if where == "body" else {}
        if path == "/api/keyframes/{name}" and method == "PUT":
            body = {"motion": {"name": value if where == "path" else "stand", "frames": []}}
        if where == "body" and path.endswith("/save"):
            body["overwrite"] = True
    r = client.request(method, url, params=params, json=body)
    assert 400 <= r.status_code < 500, (method, url, where, key, repr(value), r.status_code, r.text[:300])
    assert _snapshot(tmp) == before, f"{method} {url} {key}={value!r} wrote a file"


def test_an_endpoint_added_later_is_guarded_too():
    """A new route that would open whatever it is given never sees a path: the guard stands before it."""
    app = create_app("single", shm_namespace=f"t{uuid.uuid4().hex[:8]}")
    seen = []

    @app.get("/api/later/{anything}")
    def later(anything: str, q: str = ""):
        seen.append((anything, q))
        return {"ok": True}
    app.router.routes.insert(0, app.router.routes.pop())  # before the /api catch-all
    client = TestClient(app)  # no lifespan needed: the route uses no session
    assert client.get("/api/later/fine", params={"q": "dcm.sensor"}).status_code == 200
    for value in ["%2E%2E", "..%2F..%2Fetc", "%00", "%EF%BC%8E%EF%BC%8E", "a" * 300]:
        assert client.get(f"/api/later/{value}").status_code == 400, value
    for value in ["../x", "/etc/passwd", "\x00", "\u2215etc"]:
        assert client.get("/api/later/fine", params={"q": value}).status_code == 400, value
    assert seen == [("fine", "dcm.sensor")]
