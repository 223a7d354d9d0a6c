"""The walk tuner's status line shows a whole message: a long error (a preset with three values out
of range) wraps inside the panel instead of being cut off with an ellipsis."""
import uuid
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e
WALK_DIR = Path(__file__).resolve().parents[2] / "configs" / "walk"


def test_a_long_error_wraps_and_every_line_of_it_can_be_read(open_dashboard, server_url):
    name = f"e2e_broken_{uuid.uuid4().hex[:6]}"
    path = WALK_DIR / f"{name}.toml"
    text = (WALK_DIR / "default.toml").read_text()
    for key, bad in (("tStep", "9.0"), ("stepHeight", "-5"), ("bodyHeight", "3")):
        text = text.replace(f"{key} = ", f"{key} = {bad} #", 1)
    path.write_text(text)
    page, errors = open_dashboard(server_url)
    try:
        page.evaluate("localStorage.removeItem('touchline.selected')")
        page.click(".flexlayout__tab_button_content:has-text('Walk tuner')")
        page.wait_for_selector("[data-testid=walk-panel] [data-param='timing.tStep']", timeout=20_000)
        page.focus("[data-testid=preset-select]")  # the list is read on focus
        page.wait_for_selector(f"[data-testid=preset-select] option[value={name}]", state="attached")
        page.select_option("[data-testid=preset-select]", name)
        page.click("[data-testid=preset-load]")
        msg = page.locator("[data-testid=walk-message].error")
        msg.wait_for(timeout=10_000)
        assert all(k in msg.inner_text() for k in ("timing.tStep", "geometry.bodyHeight", "geometry.stepHeight"))
        width, client_width, height, client_height, overflow_y = msg.evaluate(
            "e => [e.scrollWidth, e.clientWidth, e.scrollHeight, e.clientHeight, getComputedStyle(e).overflowY]")
        assert width <= client_width, f"the message is cut: {width} px wide in {client_width} px"
        assert height > 2 * 16  # wrapped over several lines
        assert height <= client_height or overflow_y in ("auto", "scroll")  # the rest scrolls into view
    finally:
        path.unlink(missing_ok=True)
        page.close()
    assert errors == []
