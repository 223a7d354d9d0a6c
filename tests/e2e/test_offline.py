"""Without internet: /docs, /redoc and the dashboard render with every request to another host
refused, and none of them even tries one (Swagger UI and ReDoc come from the server itself)."""
from urllib.parse import urlsplit

import pytest

pytestmark = pytest.mark.e2e


def test_docs_redoc_and_dashboard_render_offline_and_ask_no_outside_host(server_url, browser, tmp_path):
    own = urlsplit(server_url).netloc
    outside: list[str] = []

    def only_own(route):
        if urlsplit(route.request.url).netloc in (own, ""):
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    page = browser.new_page()
    page.route("**/*", only_own)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(server_url + "/docs")
        page.wait_for_selector(".opblock-summary-path[data-path='/api/sim/play']", timeout=30_000)
        assert page.locator(".opblock").count() > 20  # every endpoint is listed
        page.screenshot(path=str(tmp_path / "docs.png"))
        page.goto(server_url + "/redoc")
        page.wait_for_selector("h1:has-text('Touchline')", timeout=30_000)
        page.wait_for_selector("h2:has-text('Run at the set speed')", timeout=30_000)
        page.screenshot(path=str(tmp_path / "redoc.png"))
        page.goto(server_url + "/")
        page.wait_for_selector("[data-testid=conn]:has-text('open')", timeout=30_000)
        page.wait_for_timeout(1500)  # the 3D view and panels have loaded what they load
    finally:
        page.close()
    assert outside == []
    assert errors == []
