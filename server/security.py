"""What makes the server safe to leave running and to open from other machines: one ASGI layer in
front of every route (REST, websocket, static files), so endpoints added later are covered without
doing anything.

    app.add_middleware(Guard, policy=Policy(token="...", allowed_hosts=None))

In order, for every HTTP request and websocket handshake:

1. **Host** (DNS rebinding): a server bound to a loopback address answers only requests whose
   `Host` is a loopback name (127.0.0.1, localhost, [::1]); any port.
2. **Origin** (CORS closed, no cross-site requests): a request that changes something (POST, PUT,
   PATCH, DELETE) and every websocket handshake that carries an `Origin` header must come from
   the page's own origin (same host and port as `Host`). No CORS headers are ever sent, so other
   sites' pages cannot read answers either; preflights (OPTIONS) are refused.
3. **Token**: with a token (`touchline serve --token`, required for a non-loopback bind) every
   request and websocket must carry it: `Authorization: Bearer <token>`, `X-Touchline-Token`,
   the `touchline_token_<port>` cookie, or `?token=` (which sets that cookie, so the browser app
   needs nothing more after opening the printed URL).
4. **Names**: under /api/, every path segment and query value must be a plain name: printable
   ASCII only (no Unicode look-alikes such as `．．／` or `∕`), no NUL or control characters, no
   `..` segment, no backslash, no leading `/` in a query value, at most MAX_NAME_CHARS characters;
   the URL at most MAX_URL_CHARS. Each endpoint's own name rules (e.g. motion and preset names:
   letters, digits, `_`, `-`) still apply on top, also to names in bodies.
5. **Body size**: at most MAX_BODY_BYTES (413 beyond; a `Content-Length` over it is refused before
   reading, a chunked body as soon as it passes it).

Refusals are JSON `{"detail": "..."}` with 400, 401, 403, 413 or 414 (a websocket is closed with
1008 before it is accepted: the client sees HTTP 403). Websocket limits (message size, subscriptions,
queued replies) are in server/streams.py and uvicorn's options from `uvicorn_options()`.
"""
from __future__ import annotations

import hmac
import ipaddress
import json
import secrets
from dataclasses import dataclass
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qsl

MAX_BODY_BYTES = 1 << 20          # 1 MiB: the largest motion file is ~20 kB
MAX_URL_CHARS = 2048
MAX_NAME_CHARS = 128              # one path segment or query value
MAX_WS_MESSAGE_BYTES = 64 << 10   # one websocket message from a client (uvicorn closes with 1009 beyond)
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")
UNSAFE_METHODS = ("POST", "PUT", "PATCH", "DELETE")


def is_loopback(host: str) -> bool:
    host = host.strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(24)


def uvicorn_options() -> dict[str, Any]:
    """Options for uvicorn.Config that bound what one client can make the server hold."""
    return {"ws_max_size": MAX_WS_MESSAGE_BYTES, "ws_ping_interval": 20.0, "ws_ping_timeout": 20.0,
            "h11_max_incomplete_event_size": 64 << 10, "timeout_keep_alive": 5, "limit_concurrency": 512}


@dataclass(frozen=True)
class Policy:
    token: str | None = None
    # None: any Host (tests, a non-loopback bind behind its token); a tuple: these host names only
    allowed_hosts: tuple[str, ...] | None = None

    @classmethod
    def for_bind(cls, host: str, token: str | None) -> "Policy":
        return cls(token=token or None, allowed_hosts=LOOPBACK_NAMES if is_loopback(host) and not token else None)


class Refused(Exception):
    def __init__(self, status: int, detail: str):
        super().__init__(detail)
        self.status = status
        self.detail = detail


def _headers(scope) -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in scope.get("headers", []):
        out.setdefault(k.decode("latin-1").lower(), v.decode("latin-1"))
    return out


def _split_host(value: str) -> tuple[str, str]:
    """('host', 'port') of a Host header or an origin's authority."""
    if value.startswith("["):
        h, _, rest = value[1:].partition("]")
        return h.lower(), rest.lstrip(":")
    h, _, port = value.partition(":")
    return h.lower(), port


def check_name(value: str, where: str) -> None:
    """Refuse (400) what no file name of ours looks like; the message names the place."""
    shown = repr(value if len(value) <= 60 else value[:60] + "…")
    if len(value) > MAX_NAME_CHARS:
        raise Refused(400, f"{where} is {len(value)} characters long (at most {MAX_NAME_CHARS}): {shown}")
    bad = next((c for c in value if not " " <= c <= "~"), None)
    if bad is not None:
        what = "a NUL byte" if bad == "\0" else ("a control character" if ord(bad) < 32 or ord(bad) == 127
                                                 else f"the non-ASCII character {bad!r} (U+{ord(bad):04X})")
        raise Refused(400, f"{where} contains {what}; names are plain ASCII: {shown}")
    if "\\" in value:
        raise Refused(400, f"{where} contains a backslash; names are not paths: {shown}")
    if value in (".", "..") or value.startswith("../") or value.endswith("/..") or "/../" in value:
        raise Refused(400, f"{where} contains a '..' path component; names are not paths: {shown}")


def check_request_names(scope) -> None:
    path: str = scope.get("path", "")
    raw = scope.get("raw_path") or path.encode()
    qs: bytes = scope.get("query_string", b"")
    if len(raw) + len(qs) > MAX_URL_CHARS:
        raise Refused(414, f"the URL is {len(raw) + len(qs)} characters long (at most {MAX_URL_CHARS})")
    if not path.startswith("/api/"):
        return
    for i, seg in enumerate(path.split("/")[2:], start=1):
        check_name(seg, f"path segment {i} of {path[:80]!r}")
    try:
        pairs = parse_qsl(qs.decode("latin-1"), keep_blank_values=True, errors="strict", encoding="utf-8")
    except UnicodeDecodeError:
        raise Refused(400, "the query string is not valid UTF-8") from None
    for key, value in pairs:
        check_name(key, "a query parameter's name")
        check_name(value, f"query parameter {key!r}")
        if value.startswith("/"):
            raise Refused(400, f"query parameter {key!r} is an absolute path; names are not paths: {value[:60]!r}")


class Guard:
    """The ASGI layer described in the module docstring."""

    def __init__(self, app, policy: Policy | None = None):
        self.app = app
        self.policy = policy or Policy()

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = _headers(scope)
        set_cookie = None
        try:
            self._check_host(scope, headers)
            self._check_origin(scope, headers)
            set_cookie = self._check_token(scope, headers)
            check_request_names(scope)
            if scope["type"] == "http":
                receive = await self._bounded_body(headers, receive)
        except Refused as r:
            return await self._refuse(scope, receive, send, r)
        if set_cookie:
            send = self._with_cookie(send, set_cookie)
        return await self.app(scope, receive, send)

    # --------------------------------------------------------------- checks
    def _check_host(self, scope, headers) -> None:
        allowed = self.policy.allowed_hosts
        if allowed is None:
            return
        hosts = [v.decode("latin-1") for k, v in scope.get("headers", []) if k.lower() == b"host"] or [""]
        for value in hosts:  # every Host header, should a client send two
            if _split_host(value)[0] not in allowed:
                raise Refused(403, f"Host {value!r} is not this server's name; it answers "
                                   f"{', '.join(allowed)} only (bound to loopback)")

    def _check_origin(self, scope, headers) -> None:
        if scope["type"] == "http" and scope.get("method") == "OPTIONS":
            raise Refused(403, "cross-origin requests are not allowed (no CORS)")
        origin = headers.get("origin")
        if origin is None or (scope["type"] == "http" and scope.get("method") not in UNSAFE_METHODS):
            return
        scheme, _, authority = origin.partition("://")
        if origin == "null" or not authority or _split_host(authority) != _split_host(headers.get("host", "")):
            raise Refused(403, f"cross-origin request from {origin!r} refused: only this server's own pages "
                               f"may change things or open the websocket (no CORS)")

    def _cookie_name(self, scope) -> str:
        server = scope.get("server") or ("", 0)
        return f"touchline_token_{server[1] if server and len(server) > 1 else 0}"

    def _check_token(self, scope, headers) -> str | None:
        token = self.policy.token
        if not token:
            return None
        offered: list[str] = []
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            offered.append(auth[7:].strip())
        if "x-touchline-token" in headers:
            offered.append(headers["x-touchline-token"].strip())
        name = self._cookie_name(scope)
        if "cookie" in headers:
            try:
                jar = SimpleCookie(headers["cookie"])
                if name in jar:
                    offered.append(jar[name].value)
            except Exception:  # noqa: BLE001 - a broken cookie header is no token
                pass
        from_query = None
        for k, v in parse_qsl(scope.get("query_string", b"").decode("latin-1")):
            if k == "token":
                offered.append(v)
                from_query = v
        ok = [t for t in offered if hmac.compare_digest(t.encode("utf-8", "replace"), token.encode())]
        if not ok:
            raise Refused(401, "this server needs its access token (printed by `touchline serve` at start): "
                               "open the printed URL with ?token=..., or send 'Authorization: Bearer <token>'")
        if from_query is not None and ok and scope["type"] == "http":
            return f"{name}={token}; Path=/; HttpOnly; SameSite=Strict"
        return None

    async def _bounded_body(self, headers, receive):
        length = headers.get("content-length")
        if length is not None:
            if not length.isdigit():
                raise Refused(400, f"Content-Length {length!r} is not a number")
            if int(length) > MAX_BODY_BYTES:
                raise Refused(413, f"the request body is {int(length)} bytes (at most {MAX_BODY_BYTES})")
            if int(length) == 0:
                return receive
        # read the whole (bounded) body now, then hand it to the app as one message
        chunks: list[bytes] = []
        size = 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                async def gone():
                    return msg
                return gone
            chunk = msg.get("body", b"")
            size += len(chunk)
            if size > MAX_BODY_BYTES:
                raise Refused(413, f"the request body is over {MAX_BODY_BYTES} bytes")
            chunks.append(chunk)
            if not msg.get("more_body"):
                break
        body = b"".join(chunks)
        sent = False

        async def replay():
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()
        return replay

    # --------------------------------------------------------------- answers
    @staticmethod
    def _with_cookie(send, cookie: str):
        async def wrapped(msg):
            if msg["type"] == "http.response.start":
                msg = dict(msg, headers=list(msg.get("headers", [])) + [(b"set-cookie", cookie.encode())])
            await send(msg)
        return wrapped

    @staticmethod
    async def _refuse(scope, receive, send, r: Refused) -> None:
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008, "reason": r.detail[:120]})
            return
        body = json.dumps({"detail": r.detail}).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        if r.status == 401:
            headers.append((b"www-authenticate", b'Bearer realm="touchline"'))
        if r.status == 413:
            headers.append((b"connection", b"close"))
        await send({"type": "http.response.start", "status": r.status, "headers": headers})
        await send({"type": "http.response.body", "body": body})
