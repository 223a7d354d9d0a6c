"""The dashboard in a real browser: one page, driven as a user would (kept short: SwiftShader is slow)."""
import io
import json
import urllib.request

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.e2e


def api(url, path, body=None, method=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 headers={"Content-Type": "application/json"},
                                 method=method or ("GET" if body is None else "POST"))
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


@pytest.fixture(scope="module")
def page(open_dashboard, server_url):
    page, errors = open_dashboard(server_url)
    yield page
    assert not errors, errors
    page.close()


def tick(page) -> int:
    return int(page.inner_text("[data-testid=tick]").split()[-1].rstrip(")"))


def wait_tick(page, value: int):
    page.wait_for_function(f"() => document.querySelector('[data-testid=tick]').innerText.includes('tick {value})')",
                           timeout=15_000)


def test_page_loads_with_every_panel(page):
    for title in ["3D view", "Cameras", "Shared memory", "Robots", "Events"]:
        assert page.locator(".flexlayout__tab_button_content", has_text=title).count() >= 1, title
    assert page.locator("[data-robot]").count() == 10


def test_3d_view_shows_the_field(page):
    page.wait_for_function("() => Number(document.querySelector('[data-testid=scene3d]').dataset.frames || 0) >= 1",
                           timeout=20_000)
    page.wait_for_timeout(1000)
    png = page.locator("[data-testid=scene3d]").screenshot()
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    green = (rgb[..., 1] > rgb[..., 0] + 20) & (rgb[..., 1] > rgb[..., 2] + 10)  # carpet, not the blue sky
    assert green.mean() > 0.05, f"only {green.mean():.1%} of the 3D view shows the field"


def test_step_and_step_n_are_exact(page, server_url):
    api(server_url, "/api/sim/pause", method="POST")
    t0 = api(server_url, "/api/sim")["tick"]
    wait_tick(page, t0)
    time0 = float(page.inner_text("[data-testid=sim-time]"))
    page.click("[data-testid=step]")
    wait_tick(page, t0 + 1)
    assert float(page.inner_text("[data-testid=sim-time]")) == pytest.approx(time0 + 0.01, abs=1e-6)
    page.fill("[data-testid=step-n]", "25")
    page.click("[data-testid=step-n-button]")
    wait_tick(page, t0 + 26)
    assert api(server_url, "/api/sim")["tick"] == t0 + 26


def test_camera_image_arrives(page):
    page.wait_for_function("() => { const i = document.querySelector('[data-testid=camera-top]');"
                           " return i && i.naturalWidth === 640 && i.dataset.tick !== undefined; }", timeout=20_000)
    page.wait_for_function("() => document.querySelector('[data-testid=camera-bottom]').naturalWidth === 320",
                           timeout=20_000)


def test_play_changes_shared_memory_and_pause_holds_time(page, server_url):
    cell = "[data-field='dcm.sensor.time']"
    page.wait_for_selector(cell, timeout=15_000)
    before = page.inner_text(cell)
    page.click("[data-testid=play]")
    page.wait_for_function(f"() => document.querySelector(\"{cell}\").innerText !== '{before}'", timeout=15_000)
    page.click("[data-testid=play]")  # now "Pause"
    page.wait_for_selector("[data-testid=play]:has-text('Play')", timeout=10_000)
    held = api(server_url, "/api/sim")["tick"]
    page.wait_for_timeout(800)
    assert api(server_url, "/api/sim")["tick"] == held
    wait_tick(page, held)
    assert tick(page) == held


def test_layout_is_remembered_across_reloads(page):
    events_tab = page.locator(".flexlayout__tab_button", has_text="Events").first
    events_tab.click()  # select it: a tab shows its close button only while selected
    events_tab.locator(".flexlayout__tab_button_trailing").click()
    page.wait_for_function("() => !document.querySelector('.events')", timeout=10_000)
    page.reload()
    page.wait_for_selector("[data-testid=conn]:has-text('open')", timeout=30_000)
    page.wait_for_selector(".shm", timeout=15_000)
    assert page.locator(".events").count() == 0  # still closed after the reload
    assert page.locator(".flexlayout__tab_button", has_text="Events").count() == 0
    page.click("text=reset layout")
    # the default layout has the Events tab again (behind the Keyframes tab of its tabset)
    page.wait_for_selector(".flexlayout__tab_button:has-text('Events')", timeout=10_000)


def test_add_panel_adds_or_focuses_even_after_closing_one(page):
    """Closing a tab could leave no active tabset, and "+ panel" then added nothing."""
    menu = ".panel-menu select"
    for title, component, root in [("Events", "events", ".events"), ("Cameras", "cameras", ".cameras")]:
        tab = page.locator(".flexlayout__tab_button", has_text=title).first
        tab.click()
        tab.locator(".flexlayout__tab_button_trailing").click()
        page.wait_for_function(f"() => !document.querySelector('{root}')", timeout=10_000)
        page.select_option(menu, component)  # right after the close: no other tab clicked
        page.wait_for_selector(f"{root}", state="visible", timeout=10_000)
        assert page.locator(".flexlayout__tab_button", has_text=title).count() == 1
    # an open panel behind another tab is brought to the front, not added twice
    page.locator(".flexlayout__tab_button", has_text="Keyframes").first.wait_for()
    page.locator(".flexlayout__tab_button", has_text="Walk tuner").first.click()  # the same tabset
    page.wait_for_selector(".kf", state="hidden", timeout=10_000)
    page.select_option(menu, "keyframes")
    page.wait_for_selector(".kf", state="visible", timeout=10_000)
    assert page.locator(".flexlayout__tab_button", has_text="Keyframes").count() == 1
    assert page.eval_on_selector(menu, "s => s.value") == ""  # the menu is ready for the next pick


def test_shm_panel_names_joints_shows_degrees_and_finds_labels(page, server_url):
    api(server_url, "/api/sim/pause", method="POST")
    cell = "[data-field='dcm.sensor.position'] [data-element=LKneePitch]"
    page.wait_for_selector(cell, timeout=15_000)
    assert page.locator("[data-field='dcm.sensor.position'] [data-element]").count() == 22
    assert page.inner_text(f"{cell} .label") == "LKneePitch"
    rad_text = page.inner_text(f"{cell} .num")
    rad = float(rad_text)
    assert abs(rad) > 0.05  # the knees are bent in the stance
    unit = page.locator("[data-table='dcm.sensor'] tr", has=page.locator("[data-field='dcm.sensor.position']"))
    assert unit.locator("td.unit").inner_text() == "rad"
    page.check("[data-testid=shm-degrees]")
    page.wait_for_function(f"() => document.querySelector(\"{cell} .num\").innerText !== '{rad_text}'", timeout=5_000)
    assert float(page.inner_text(f"{cell} .num")) == pytest.approx(np.degrees(rad), abs=5e-3)
    assert unit.locator("td.unit").inner_text() == "deg"
    pose = page.locator("[data-table='dcm.gps'] tr", has=page.locator("[data-field='dcm.gps.pose']"))
    assert pose.locator("td.unit").inner_text() == "m, m, deg"
    page.fill("[data-testid=shm-filter]", "LKnee")
    page.wait_for_function("() => !document.querySelector(\"[data-field='dcm.sensor.imuAcc']\")", timeout=5_000)
    shown = page.locator("[data-field='dcm.sensor.position'] [data-element]")
    assert shown.count() == 1 and shown.get_attribute("data-element") == "LKneePitch"
    assert page.locator("[data-field='dcm.actuator.command'] [data-element=LKneePitch]").count() == 1
    assert page.locator("[data-field='dcm.gps.pose']").count() == 0
    page.fill("[data-testid=shm-filter]", "")
    page.uncheck("[data-testid=shm-degrees]")
    page.wait_for_function(f"() => Math.abs(Number(document.querySelector(\"{cell} .num\").innerText) - {rad}) < 1e-3",
                           timeout=5_000)


def test_cameras_clear_when_the_scene_changes(page, server_url):
    img = "[data-testid=camera-top]"
    page.wait_for_function(f"() => document.querySelector('{img}')?.dataset.tick !== undefined", timeout=20_000)
    generation = api(server_url, "/api/sim")["generation"]
    page.evaluate(f"""() => {{
        const el = document.querySelector('{img}');
        window.__srcs = [];
        new MutationObserver(() => window.__srcs.push([el.getAttribute('src'), el.dataset.generation]))
            .observe(el, {{attributes: true, attributeFilter: ['src']}});
    }}""")
    try:
        api(server_url, "/api/scenes/load", {"name": "single"})
        page.wait_for_function(f"() => document.querySelector('{img}').dataset.generation === '{generation + 1}'"
                               f" && document.querySelector('{img}').dataset.tick !== undefined", timeout=30_000)
        srcs = page.evaluate("() => window.__srcs")
        cleared = [i for i, (src, _) in enumerate(srcs) if src is None]
        assert cleared, f"the previous scene's image stayed until the next one came: {srcs}"
        assert all(src is not None for src, _ in srcs[cleared[0] + 1:])  # then only the new scene's images
    finally:
        api(server_url, "/api/scenes/load", {"name": "default"})
