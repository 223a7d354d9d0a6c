"""The 3D view in a real browser: Shift+drag shows the push arrow and its impulse (clamped to the
server's limit, and the ball's speed after the largest push is bounded); focus and follow keep the
camera on the selected robot; the keyframe editor's "view" frames the robot and its ghost wherever
the robot is. Screenshots go to $TOUCHLINE_SCREENSHOTS (if set)."""
import json
import math
import os
import urllib.request
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e
SHOTS = os.environ.get("TOUCHLINE_SCREENSHOTS")
ROBOT = "blue4"


def api(url, path, body=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"}, method="GET" if body is None else "POST")
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def shot(page, name):
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(SHOTS) / f"{name}.png"))


@pytest.fixture(scope="module")
def page(browser, server_url):
    api(server_url, "/api/sim/pause", {})
    api(server_url, "/api/sim/reset", {})
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(server_url + "/")
    page.evaluate(f"localStorage.clear(); localStorage.setItem('touchline.selected', '{ROBOT}')")
    page.reload()
    page.wait_for_selector("[data-testid=conn]:has-text('open')", timeout=30_000)
    page.wait_for_function("() => Number(document.querySelector('[data-testid=scene3d]')?.dataset.frames || 0) >= 1",
                           timeout=30_000)
    yield page
    api(server_url, "/api/sim/reset", {})
    assert not errors, errors
    page.close()


def to_screen(page, p):
    """Pixel position in the page of a field point (x, y, z), and whether it is inside the 3D view."""
    return page.evaluate("""(p) => {
        const v = window.touchlineViewer, T = MeshCat.THREE;
        v.camera.updateMatrixWorld();
        const q = new T.Vector3(p[0], p[2], -p[1]).project(v.camera);
        const r = document.querySelector('[data-testid=scene3d]').getBoundingClientRect();
        return [r.left + (q.x + 1) / 2 * r.width, r.top + (1 - q.y) / 2 * r.height,
                Math.abs(q.x) < 0.95 && Math.abs(q.y) < 0.95 && q.z < 1];
    }""", list(p))


def camera_target(page):
    return page.evaluate("() => window.touchlineCamera.target()")


def test_push_drag_shows_arrow_and_impulse_and_the_largest_push_is_bounded(page, server_url):
    api(server_url, "/api/ball/place", {"x_m": 0.0, "y_m": 0.0})
    page.evaluate("""() => { const v = window.touchlineViewer;   // close enough to pick the ball
        v.controls.target.set(0.6, 0, 0); v.camera.position.set(-0.4, 1.3, 0.9); v.controls.update(); v.set_dirty(); }""")
    page.wait_for_timeout(300)
    bx, by, inside = to_screen(page, (0.0, 0.0, 0.0325))
    assert inside
    page.keyboard.down("Shift")
    page.mouse.move(bx, by)
    page.mouse.down()
    page.mouse.move(bx + 60, by, steps=4)
    readout = page.locator("[data-testid=push-readout]")
    readout.wait_for(timeout=5000)
    small = readout.inner_text()
    assert small.startswith("ball: ") and "N·s" in small and "clamped" not in small and "m/s" in small
    assert page.evaluate("() => window.touchlineViewer.scene_tree.find(['touchline_ui', 'push']).object.visible")
    page.mouse.move(bx + 420, by + 10, steps=6)  # far beyond the limit's drag
    page.wait_for_function("() => document.querySelector('[data-testid=push-readout]').dataset.clamped === 'true'")
    assert "→ clamped to 0.45 N·s (limit)" in readout.inner_text()
    shot(page, "scene3d_push_drag")
    page.mouse.up()
    page.keyboard.up("Shift")
    readout.wait_for(state="detached", timeout=5000)  # the release removes it (on the next render)
    page.wait_for_selector("[data-testid=scene3d-note]:has-text('clamped to the limit of 0.45 N·s')", timeout=10_000)
    api(server_url, "/api/sim/step", {"ticks": 3})
    ball = api(server_url, "/api/ball")
    speed = math.hypot(ball["vx_m_s"], ball["vy_m_s"])
    assert 4.0 < speed <= 0.45 / 0.055 * 1.02, speed  # the largest allowed push: ~8 m/s, not 160
    assert ball["vx_m_s"] > 0  # pushed the way it was dragged (+x on the screen is +x on the field here)


def test_focus_and_follow_keep_the_camera_on_the_selected_robot(page, server_url):
    focus = page.locator("[data-testid=scene3d-focus]")
    assert ROBOT in focus.inner_text()
    focus.click()
    r = api(server_url, f"/api/robots/{ROBOT}")
    t = camera_target(page)
    assert math.dist(t[:2], (r["x_m"], r["y_m"])) < 0.05 and 0.2 < t[2] < 0.45, (t, r)
    eye = page.evaluate("() => window.touchlineCamera.eye()")
    assert 1.5 < math.dist(eye, t) < 2.1  # close enough to see the robot, not the whole field
    page.click("[data-testid=scene3d-follow]")
    assert page.get_attribute("[data-testid=scene3d-follow]", "aria-pressed") == "true"
    api(server_url, f"/api/robots/{ROBOT}/place", {"x_m": 2.5, "y_m": -2.0, "yaw_deg": 45})
    page.wait_for_function("() => { const t = window.touchlineCamera.target();"
                           " return Math.hypot(t[0] - 2.5, t[1] + 2.0) < 0.05; }", timeout=10_000)
    page.wait_for_timeout(200)
    shot(page, "scene3d_following")
    assert math.dist(page.evaluate("() => window.touchlineCamera.eye()"), camera_target(page)) == pytest.approx(
        math.dist(eye, t), abs=0.05)  # the same view, moved with the robot
    page.click("[data-testid=scene3d-follow]")
    api(server_url, f"/api/robots/{ROBOT}/place", {"x_m": -2.5, "y_m": 2.0})
    page.wait_for_timeout(500)
    assert math.dist(camera_target(page)[:2], (2.5, -2.0)) < 0.05  # not following any more


def test_keyframe_view_frames_the_robot_and_its_ghost_anywhere(page, server_url):
    page.locator(".flexlayout__tab_button", has_text="Keyframes").first.click()
    for x, y, posture in [(3.2, 2.1, "stand"), (-3.0, -2.4, "back")]:  # off the centre; lying as after a fall
        api(server_url, f"/api/robots/{ROBOT}/place", {"x_m": x, "y_m": y, "yaw_deg": 120, "posture": posture})
        updates = int(page.get_attribute("[data-testid=keyframes]", "data-ghost-updates") or 0)
        page.click("[data-motion=stand] .kf-open")
        if updates:  # the ghost is already built: ask for it again beside the robot where it is now
            page.select_option(".kf-toolbar select >> nth=0", "front")
        page.wait_for_function(f"() => Number(document.querySelector('[data-testid=keyframes]').dataset.ghostUpdates) > {updates}",
                               timeout=15_000)
        page.get_by_role("button", name="view", exact=True).click()
        page.wait_for_timeout(300)
        ghost = page.evaluate("""() => { const g = window.touchlineViewer.scene_tree.children['touchline_ghost']
            .object.children[0].children.find(c => c.name === 'torso'); return [g.position.x, g.position.y, g.position.z]; }""")
        assert math.dist(ghost[:2], (x, y)) < 1.0, ghost  # the ghost stands beside the robot
        r = api(server_url, f"/api/robots/{ROBOT}")
        for what, p in [("robot", (r["x_m"], r["y_m"], 0.1)), ("ghost", ghost)]:
            assert to_screen(page, p)[2], f"{what} at {p} is outside the 3D view after 'view' (robot at {x}, {y})"
        eye = page.evaluate("() => window.touchlineCamera.eye()")
        assert math.dist(eye[:2], (x, y)) < 3.0  # framed, not the whole field
        shot(page, f"scene3d_kf_view_{posture}")
