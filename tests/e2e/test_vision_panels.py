"""The colortable tool and the Cameras panel in a real Chromium against a real server whose robots run their
vision on rendered frames (scene `vision`), as a user does it: blue1 starts with an empty colortable (it sees
nothing); in the Colortable panel they freeze its frames, mark the ball and the field with two clicks, the
label preview turns the ball orange, they save the table and apply it to blue1, and its vision then detects
the ball; the Cameras panel draws the ball's circle where the ball is (pixels of the screenshot), and hovering
the ball shows the Y, U, V the server has for that pixel.

Screenshots go to $TOUCHLINE_SHOTS (a directory) when it is set (docs/ pictures)."""
import io
import json
import os
import struct
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.e2e

SHOTS = os.environ.get("TOUCHLINE_SHOTS")


def api(url, path, body=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"}, method="GET" if body is None else "POST")
    with urllib.request.urlopen(req, timeout=60) as r:
        data = r.read()
        return json.loads(data) if r.headers.get_content_type() == "application/json" else data


def frame(url, seq):
    data = api(url, f"/api/robots/blue1/vision/frames/{seq}")
    n = struct.unpack("<I", data[:4])[0]
    h = json.loads(data[4:4 + n])
    p = next(q for q in h["parts"] if q["name"] == "yuyv")
    yuyv = np.frombuffer(data[4 + n + p["offset"]:4 + n + p["offset"] + p["length"]], np.uint8)
    return h, yuyv.reshape(h["height"], 2 * h["width"])


def where(yuyv, bit):
    """Image pixel in the middle of the `bit` pixels of the shipped colortable: the test's oracle."""
    from runtime.vision.label import label_a
    from sim.colortable_training import default_colortable

    ys, xs = np.nonzero(label_a(yuyv, default_colortable()) & bit)
    assert len(xs) > 10
    i = np.argmin((xs - np.median(xs)) ** 2 + (ys - np.median(ys)) ** 2)
    return int(xs[i]) * 2 + 1, int(ys[i]) * 2 + 1


def screen(page, selector, x, y, w, h):
    box = page.locator(selector).bounding_box()
    return box["x"] + (x + 0.5) * box["width"] / w, box["y"] + (y + 0.5) * box["height"] / h


def pixels(page, selector):
    from PIL import Image

    el = page.locator(selector)
    return np.asarray(Image.open(io.BytesIO(el.screenshot())).convert("RGB")).astype(int), el.bounding_box()


def shot(page, name, selector=None):
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        (page.locator(selector) if selector else page).screenshot(path=str(Path(SHOTS) / name))


def wait_for(fn, timeout_s, what):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        v = fn()
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def url(start_server, tmp_path_factory):
    from runtime.vision.colortable import LUT_SIZE, Colortable

    d = tmp_path_factory.mktemp("colortables")
    Colortable(np.zeros(LUT_SIZE, np.uint8)).write(d / "empty.raw", source="e2e: no colour at all")
    u = start_server("vision", TOUCHLINE_COLORTABLE_DIR=str(d))
    assert api(u, "/api/colortables/empty/apply", {"robots": ["blue1"]})["robots"] == {"blue1": "ok"}
    api(u, "/api/robots/blue1/vision/camera", {"command": "bottom"})  # the ball 0.5 m ahead is in its view
    api(u, "/api/sim/play", {})
    yield u
    api(u, "/api/sim/pause", {})


@pytest.fixture(scope="module")
def dashboard(url, open_dashboard):
    """One page for both tests (a page load with the 3D view costs seconds on SwiftShader)."""
    page, errors = open_dashboard(url)
    page.set_viewport_size({"width": 1400, "height": 900})
    yield page, errors
    page.close()


def test_mark_ball_and_field_save_apply_and_the_robot_sees_the_ball(url, dashboard):
    page, errors = dashboard
    page.select_option(".panel-menu select", "colortable")
    page.dblclick(".flexlayout__tab_button--selected:has-text('Colortable')")  # maximise
    page.click("[data-testid=ct-new]")
    page.wait_for_selector("[data-testid=ct-frame]", timeout=60_000)  # blue1's live frames arrive
    page.click("[data-testid=ct-freeze]")
    page.wait_for_selector("[data-testid=ct-preview]", timeout=30_000)
    seq = int(page.get_attribute("[data-testid=ct-frame]", "data-seq"))
    h, yuyv = frame(url, seq)
    assert h["colortable"] == "empty" and h["percepts"]["ball"]["detect"] == 0  # it sees nothing yet
    w, hh = h["width"], h["height"]
    ball, field = where(yuyv, 1), where(yuyv, 8)

    page.click("[data-testid=ct-class-orange]")
    page.mouse.click(*screen(page, "[data-testid=ct-frame]", *ball, w, hh))
    wait_for(lambda: int(page.inner_text("[data-testid=ct-entries-orange]")) > 0, 20, "orange entries")
    page.click("[data-testid=ct-class-field]")
    page.mouse.click(*screen(page, "[data-testid=ct-frame]", *field, w, hh))
    wait_for(lambda: int(page.inner_text("[data-testid=ct-entries-field]")) > 0, 20, "field entries")
    assert page.inner_text("[data-testid=ct-message]").strip() in ("", "…")

    # the label preview (label A of the frozen frame through the edited table) shows the ball orange
    version = page.get_attribute("[data-testid=ct-preview]", "data-version")
    page.wait_for_function(f"() => {{ const i = document.querySelector('[data-testid=ct-preview]'); "
                           f"return i.complete && i.naturalWidth > 0 && i.dataset.version === '{version}'; }}")
    img, box = pixels(page, "[data-testid=ct-preview]")
    px, py = int(ball[0] * img.shape[1] / w), int(ball[1] * img.shape[0] / hh)
    r, g, b = img[py, px]
    assert r > 200 and 80 < g < 180 and b < 60, (r, g, b)   # orange (255, 128, 0)
    fx, fy = int(field[0] * img.shape[1] / w), int(field[1] * img.shape[0] / hh)
    assert tuple(img[fy, fx]) != tuple(img[py, px]) and img[fy, fx][1] > img[fy, fx][0]  # green, not orange
    assert len(page.query_selector_all("[data-testid=ct-strip] img")) >= 3
    shot(page, "colortable-tool.png")

    page.fill("[data-testid=ct-save-name]", "ball_and_field")
    page.click("[data-testid=ct-save]")
    page.wait_for_function("() => [...document.querySelectorAll('[data-testid=ct-load-name] option')]"
                           ".some(o => o.value === 'ball_and_field')")
    page.click("[data-testid=ct-apply]")
    page.wait_for_selector("[data-testid=ct-message]:has-text('blue1: ok')", timeout=20_000)
    # the robot's own vision now finds the ball
    wait_for(lambda: any(f["ball"] for f in api(url, "/api/robots/blue1/vision")["frames"][-5:]), 30, "blue1 sees the ball")
    assert not errors, errors


def test_cameras_panel_draws_the_ball_where_it_is_and_hover_reads_the_pixel(url, dashboard):
    page, errors = dashboard
    page.click(".panel-menu button:has-text('reset layout')")  # the other test maximised its panel
    page.dblclick(".flexlayout__tab_button:has-text('Cameras')")
    page.wait_for_selector("[data-testid=vision-frame] [data-testid=ov-ball]", timeout=60_000)
    page.select_option("[data-testid=layer-label]", "A")
    page.click("[data-testid=vision-freeze]")
    page.wait_for_selector("[data-testid=vision-freeze].on")
    assert "uses bottom" in page.inner_text("[data-testid=vision-camera-state]").replace("\n", " ")
    page.wait_for_selector("[data-testid=vision-frame] [data-testid=ov-ball]")
    seq = int(page.get_attribute("[data-testid=vision-frame]", "data-seq"))
    h, yuyv = frame(url, seq)
    ball = h["percepts"]["ball"]
    assert ball["detect"] == 1
    w, hh = h["width"], h["height"]
    cx, cy = ball["centroid"][0] * 2, ball["centroid"][1] * 2  # label A -> image pixels
    r = max(3, ball["axisMajor"])  # the drawn circle: half the major axis in label A = major axis in image px / 2
    img, box = pixels(page, "[data-testid=vision-frame]")
    sx, sy = img.shape[1] / w, img.shape[0] / hh

    def magenta(x, y):
        win = img[max(0, int(y * sy) - 3):int(y * sy) + 4, max(0, int(x * sx) - 3):int(x * sx) + 4].reshape(-1, 3)
        return any(p[0] > 200 and p[1] < 80 and p[2] > 200 for p in win)
    # the circle's ring around the detection, and its middle is the ball (orange), not the ring
    assert all(magenta(cx + dx * r, cy + dy * r) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))), "no ring at the ball"
    mid = img[int(cy * sy), int(cx * sx)]
    assert mid[0] > 180 and mid[2] < 90 and not magenta(cx, cy), mid
    assert not magenta(cx + 3 * r, cy) and not magenta(cx - 3 * r, cy)  # nothing drawn beside it
    # the ball's circle drawn at the centroid the table says
    ov = page.locator("[data-testid=vision-frame] [data-testid=ov-ball]")
    assert abs(float(ov.get_attribute("data-cx")) - cx) < 0.01 and abs(float(ov.get_attribute("data-cy")) - cy) < 0.01
    shot(page, "cameras-vision.png")

    # hover the ball: the readout is the server's Y, U, V, LUT index and label of that pixel
    x, y = int(cx), int(cy)
    page.mouse.move(*screen(page, "[data-testid=vision-frame]", x, y, w, hh))
    text = page.inner_text("[data-testid=pixel-readout]")
    p = api(url, f"/api/robots/blue1/vision/frames/{seq}/pixel?x={x}&y={y}")
    assert f"({x}, {y}) Y {p['Y']} U {p['U']} V {p['V']} · LUT {p['index']}" in text, (text, p)
    assert "label A orange" in text
    # a rejected candidate, if this frame has one, tells its failing check on hover
    rej = page.locator("[data-testid=vision-frame] [data-testid=ov-rejected]")
    if rej.count():
        rej.first.hover(force=True)
        tip = page.inner_text("[data-testid=rejected-tip]")
        assert tip == rej.first.get_attribute("data-title") and any(op in tip for op in ("<", ">", "outside", "!="))
    shot(page, "cameras-hover.png")
    # step back through the kept frames
    page.click("[data-testid=vision-prev]")
    page.wait_for_function(f"() => document.querySelector('[data-testid=vision-frame]').dataset.seq !== '{seq}'")
    assert not errors, errors
