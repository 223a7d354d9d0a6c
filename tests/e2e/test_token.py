"""A server bound to all interfaces needs its token: the dashboard opened at the printed URL
(`?token=`) works (REST and websocket through the cookie it sets, also after a reload); without
the token the page is refused. Real `touchline serve --host 0.0.0.0`, real browser."""
import os
from pathlib import Path

import pytest

from tests.server.live import Serve

pytestmark = pytest.mark.e2e
SHOTS = os.environ.get("TOUCHLINE_SCREENSHOTS")


@pytest.fixture(scope="module")
def exposed(tmp_path_factory):
    s = Serve(tmp_path_factory.mktemp("token"), scene="single", host="0.0.0.0")
    yield s
    s.stop()


def test_the_printed_url_opens_a_working_dashboard(browser, exposed):
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    r = page.goto(exposed.url + "/")
    assert r.status == 401 and "access token" in page.content()
    page.goto(f"{exposed.url}/?token={exposed.token}")
    page.wait_for_selector("[data-testid=conn]:has-text('open')", timeout=30_000)
    r = page.goto(exposed.url + "/")  # the cookie, not the query, carries the token from now on
    assert r.status == 200
    page.wait_for_selector("[data-testid=conn]:has-text('open')", timeout=30_000)
    page.wait_for_function("() => Number(document.querySelector('[data-testid=scene3d]')?.dataset.frames || 0) >= 1",
                           timeout=30_000)
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(SHOTS) / "token_dashboard.png"))
    page.close()
    assert not errors, errors
