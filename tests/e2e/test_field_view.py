"""The 2D field view in a real browser: it draws the robots and the selected robot's particles, and dragging a
robot puts it there (a kidnap test)."""
import io
import json
import math
import time
import urllib.request

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.e2e


def api(url, path, body=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"}, method="GET" if body is None else "POST")
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def test_field_view_draws_robots_and_dragging_one_places_it(start_server, open_dashboard):
    url = start_server("localize")  # its own server (this test moves a robot): four robots with world models
    api(url, "/api/sim/step", {"ticks": 60})  # the world models' first updates (the server starts paused)
    page, errors = open_dashboard(url)
    try:
        page.click(".flexlayout__tab_button_content:has-text('Field view')")
        canvas = page.locator("[data-testid=field-canvas]")
        page.wait_for_function("() => { const c = document.querySelector('[data-testid=field-canvas]');"
                               " return c && c.dataset.robots === '4' && Number(c.dataset.particles) > 0; }", timeout=30_000)
        rgb = np.asarray(Image.open(io.BytesIO(canvas.screenshot())).convert("RGB")).astype(int)
        blue = (np.abs(rgb - [0x3b, 0xa7, 0xf0]).sum(axis=2) < 40).sum()
        red = (np.abs(rgb - [0xf0, 0x5a, 0xa8]).sum(axis=2) < 40).sum()
        assert blue > 150 and red > 150, f"team-coloured robots: {blue} blue and {red} red pixels"
        assert "est (" in page.inner_text("[data-testid=fv-readout]")  # the selected robot's estimate

        view = json.loads(canvas.get_attribute("data-view"))
        box = canvas.bounding_box()

        def screen(x, y):
            return box["x"] + view["ox"] + view["scale"] * x, box["y"] + view["oy"] - view["scale"] * y

        before = api(url, "/api/robots/red3")
        page.mouse.move(*screen(before["x_m"], before["y_m"]))
        page.mouse.down()
        for k in range(1, 6):  # a drag, as a hand makes it
            f = k / 5
            page.mouse.move(*screen(before["x_m"] + f * (2.0 - before["x_m"]), before["y_m"] + f * (-2.0 - before["y_m"])))
        page.mouse.up()
        deadline = time.time() + 10
        while time.time() < deadline:
            after = api(url, "/api/robots/red3")
            if math.hypot(after["x_m"] - 2.0, after["y_m"] + 2.0) < 0.05:
                break
            time.sleep(0.2)
        assert math.hypot(after["x_m"] - 2.0, after["y_m"] + 2.0) < 0.05, after
        turned = (after["yaw_deg"] - before["yaw_deg"] + 180) % 360 - 180
        assert after["upright"] > 0.95 and abs(turned) < 2, (before, after)  # standing, heading kept
        page.wait_for_selector("[data-testid=fv-note]:has-text('red3 placed')", timeout=5_000)
        # dragging selected it, and the view shows where it now is
        page.wait_for_function("() => document.querySelector('[data-testid=fv-readout]').innerText.startsWith('red3 true')",
                               timeout=5_000)
        shown = page.inner_text("[data-testid=fv-readout]").split("(")[1].split(")")[0]
        assert [float(v) for v in shown.split(",")] == pytest.approx([2.0, -2.0], abs=0.05), shown
        assert not errors, errors
    finally:
        page.close()
