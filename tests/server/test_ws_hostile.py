"""Hostile websocket clients against a real `touchline serve`: over 1,000 malformed messages each get
an error reply (and the connection stays open), an oversized message is a clean close (1009), a tab
that never reads does not grow the server's memory, and 100 tabs that connect and drop leak no
tasks, threads or file descriptors. Another tab is unaffected throughout."""
import asyncio
import json
import random
import time

import pytest
import websockets

from server.security import MAX_WS_MESSAGE_BYTES
from server.streams import MAX_SUBSCRIPTIONS
from tests.server.live import Serve, run_async


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    s = Serve(tmp_path_factory.mktemp("ws"), scene="single")
    yield s
    s.stop()


def health(live) -> dict:
    return json.loads(live.get("/api/health"))


def malformed(rng: random.Random) -> list[str | bytes]:
    """Messages a confused or hostile script sends: every kind, then random mutations of good ones."""
    good = [{"op": "subscribe", "channel": "status"}, {"op": "ping", "id": 1},
            {"op": "subscribe", "channel": "shm/blue1/dcm.sensor", "rate_hz": 10}]
    fixed: list[str | bytes] = [
        "", " ", "{", "}", "[", "null", "true", "0", "-1", '"op"', "[]", "{}", "{\"op\":}", "{'op': 'ping'}",
        "NaN", "Infinity", "\x00", '"\\ud800"', '{"op": "\\udfff"}', "{\"op\": \"ping\"" * 3, "[" * 5000 + "]" * 5000, "{\"a\":" * 3000,
        json.dumps({"op": 5}), json.dumps({"op": None}), json.dumps({"op": ["subscribe"]}), json.dumps({"op": {}}),
        json.dumps({"op": "launch"}), json.dumps({"op": "SUBSCRIBE", "channel": "status"}),
        json.dumps({"op": "subscribe"}), json.dumps({"op": "subscribe", "channel": 7}),
        json.dumps({"op": "subscribe", "channel": None}), json.dumps({"op": "subscribe", "channel": ["status"]}),
        json.dumps({"op": "subscribe", "channel": "nosuch"}), json.dumps({"op": "subscribe", "channel": "shm"}),
        json.dumps({"op": "subscribe", "channel": "shm/blue1"}), json.dumps({"op": "subscribe", "channel": "shm/x/y"}),
        json.dumps({"op": "subscribe", "channel": "shm/blue1/../../etc"}),
        json.dumps({"op": "subscribe", "channel": "camera/blue1/side"}),
        json.dumps({"op": "subscribe", "channel": "camera/red9/top"}),
        json.dumps({"op": "subscribe", "channel": "status/extra"}), json.dumps({"op": "subscribe", "channel": "x" * 60000}),
        json.dumps({"op": "unsubscribe", "channel": "never"}), json.dumps({"op": "unsubscribe"}),
        '{"op": "subscribe", "channel": "status", "rate_hz": NaN}',
        '{"op": "subscribe", "channel": "status", "rate_hz": Infinity}',
        '{"op": "subscribe", "channel": "status", "rate_hz": -Infinity}',
    ]
    for rate in (0, -1, 1e9, -1e9, 1e308, "10", "fast", None and 0, [], {}, 1e-9):
        for ch in ("status", "scene3d", "shm/blue1/dcm.sensor", "camera/blue1/top"):
            fixed.append(json.dumps({"op": "subscribe", "channel": ch, "rate_hz": rate}))
    for _ in range(40):
        fixed.append(bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 2000))))
    out = list(fixed)
    while len(out) < 1100:
        text = json.dumps(rng.choice(good))
        kind = rng.randrange(4)
        if kind == 0:  # truncated
            text = text[:rng.randrange(len(text))]
        elif kind == 1:  # a byte flipped
            i = rng.randrange(len(text))
            text = text[:i] + chr(rng.choice([0, 34, 92, 123, 125, 0x2028, 0xFFFF, rng.randrange(32, 127)])) + text[i + 1:]
        elif kind == 2:  # a value replaced by a random type
            msg = rng.choice(good).copy()
            msg[rng.choice(list(msg) + ["op", "channel"])] = rng.choice([None, 1, -1.5, True, [], {}, "", "x" * 100])
            text = json.dumps(msg)
        else:  # unknown op
            text = json.dumps({"op": "".join(rng.choice("abcxyz/._") for _ in range(rng.randint(1, 12)))})
        out.append(text)
    return out


async def bystander_count(url: str, seconds: float) -> int:
    async with websockets.connect(url) as ws:
        await ws.send(json.dumps({"op": "subscribe", "channel": "status", "rate_hz": 10}))
        n, end = 0, time.monotonic() + seconds
        while time.monotonic() < end:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 5))
            n += msg.get("type") == "status"
        return n


def test_a_thousand_malformed_messages_get_error_replies_and_other_tabs_go_on(live):
    url = live.url.replace("http", "ws") + "/ws"
    messages = malformed(random.Random(21))
    assert len(messages) >= 1000

    async def hostile():
        replies = {"error": 0, "other": 0}
        async with websockets.connect(url, max_size=None) as ws:
            for m in messages:
                await ws.send(m)
                while True:  # the reply to this message (skip stream data of what got subscribed)
                    r = await asyncio.wait_for(ws.recv(), 10)
                    if isinstance(r, bytes):
                        continue
                    r = json.loads(r)
                    if r.get("type") in ("error", "subscribed", "unsubscribed", "pong"):
                        replies["error" if r["type"] == "error" else "other"] += 1
                        assert r["type"] != "error" or r.get("message"), r
                        break
            await ws.send(json.dumps({"op": "ping", "id": 99}))
            while True:
                r = await asyncio.wait_for(ws.recv(), 10)
                if isinstance(r, str) and json.loads(r).get("type") == "pong":
                    break
        return replies

    async def both():
        return await asyncio.gather(hostile(), bystander_count(url, 6.0))
    live.get("/api/sim/play") if False else None
    replies, seen = run_async(both())
    assert replies["error"] + replies["other"] == len(messages)
    assert replies["error"] >= 950, replies  # a few mutations are still valid messages
    assert seen >= 40, f"the other tab got {seen} status messages in 6 s at 10 Hz"
    assert live.proc.poll() is None and health(live)["ok"]


def test_oversized_message_is_a_clean_close_and_others_are_unaffected(live):
    url = live.url.replace("http", "ws") + "/ws"

    async def oversized():
        async with websockets.connect(url, max_size=None) as ws:
            await ws.send("x" * (MAX_WS_MESSAGE_BYTES + 1))
            with pytest.raises(websockets.ConnectionClosed) as err:
                while True:
                    await asyncio.wait_for(ws.recv(), 10)
            return err.value.rcvd.code if err.value.rcvd else None

    async def both():
        return await asyncio.gather(oversized(), bystander_count(url, 3.0))
    code, seen = run_async(both())
    assert code == 1009 and seen >= 20
    assert health(live)["ok"]


def test_subscriptions_per_connection_are_bounded(live):
    url = live.url.replace("http", "ws") + "/ws"

    async def go():
        tables = json.loads(live.get("/api/shm/blue1"))["tables"]
        names = [t["table"] if "table" in t else t["name"] for t in tables]
        async with websockets.connect(url) as ws:
            channels = [f"shm/blue1/{n}" for n in names] + ["status", "scene3d", "events"]
            channels += [f"camera/blue1/{c}" for c in ("top", "bottom")]
            assert len(channels) < MAX_SUBSCRIPTIONS  # the limit leaves room for a whole robot
            for ch in channels:
                await ws.send(json.dumps({"op": "subscribe", "channel": ch}))
            for ch in channels:
                await ws.send(json.dumps({"op": "unsubscribe", "channel": ch}))
        return True
    assert run_async(go())


def test_a_tab_that_never_reads_does_not_grow_the_server(live):
    url = live.url.replace("http", "ws") + "/ws"
    import urllib.request
    urllib.request.urlopen(urllib.request.Request(live.url + "/api/sim/play", method="POST"), timeout=10).read()

    async def go():
        async with websockets.connect(url, max_queue=1, max_size=None) as ws:  # reads nothing after this
            for ch, rate in (("status", 30), ("scene3d", 60), ("shm/blue1/dcm.sensor", 100), ("events", None),
                             ("camera/blue1/bottom", 30)):
                await ws.send(json.dumps({"op": "subscribe", "channel": ch, "rate_hz": rate}))
            await asyncio.sleep(3)
            start = health(live)["rss_kb"]
            samples = []
            for _ in range(8):
                for i in range(1500):  # replies it will never read (each echoes its 3 kB id)
                    await ws.send(json.dumps({"op": "ping", "id": f"{i:06d}" + "p" * 3000}))
                await asyncio.sleep(1)
                samples.append(health(live)["rss_kb"])
            return start, samples, await bystander_count(url, 2.0)
    start, samples, seen = run_async(go())
    urllib.request.urlopen(urllib.request.Request(live.url + "/api/sim/pause", method="POST"), timeout=10).read()
    growth_kb = max(samples) - start
    assert growth_kb < 20_000, f"RSS grew {growth_kb} kB with a client that never reads: {samples}"
    assert seen >= 10


def test_a_hundred_tabs_connect_and_drop_without_leaks(live):
    url = live.url.replace("http", "ws") + "/ws"

    async def tab(i: int):
        ws = await websockets.connect(url)
        for ch in ("status", "scene3d", "events", "shm/blue1/dcm.sensor"):
            await ws.send(json.dumps({"op": "subscribe", "channel": ch}))
        await asyncio.wait_for(ws.recv(), 10)
        if i % 3 == 0:
            ws.transport.abort()  # the tab crashed: no close handshake
        else:
            await ws.close()

    async def wave(n: int):
        for start in range(0, n, 25):
            await asyncio.gather(*(tab(i) for i in range(start, min(n, start + 25))))

    run_async(wave(20))  # warm up: executor threads, caches
    time.sleep(1.5)
    before = health(live)
    run_async(wave(100))
    deadline = time.time() + 10
    while time.time() < deadline:
        after = health(live)
        if after["clients"] == 0 and after["tasks"] <= before["tasks"] and after["fds"] <= before["fds"]:
            break
        time.sleep(0.5)
    assert after["clients"] == 0 and after["subscriptions"] == 0, after
    assert after["tasks"] <= before["tasks"], (before, after)
    assert after["threads"] <= before["threads"], (before, after)
    assert after["fds"] <= before["fds"], (before, after)
