"""/docs, /redoc and the dashboard need no internet: their pages name no outside host and every
script and style they load is served by the app itself (Swagger UI and ReDoc from the
fastapi-offline package). Real app over the ASGI client."""
import re
import uuid
from html.parser import HTMLParser

import pytest
from fastapi.testclient import TestClient

from server.app import WEB_DIST, create_app

NS = f"t{uuid.uuid4().hex[:8]}"
URL = re.compile(r"\b(?:https?:)?//[a-z0-9.-]+", re.I)  # http://host, https://host, //host


class Refs(HTMLParser):
    """The scripts, styles and icons a page loads (src of <script>, href of <link>)."""

    def __init__(self):
        super().__init__()
        self.refs: list[tuple[str, str]] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "script" and a.get("src"):
            self.refs.append((tag, a["src"]))
        elif tag == "link" and a.get("href"):
            self.refs.append((a.get("rel", "link"), a["href"]))


def refs(html: str) -> list[tuple[str, str]]:
    p = Refs()
    p.feed(html)
    return p.refs


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app("single", shm_namespace=NS)) as c:
        yield c


PAGES = ["/docs", "/redoc"] + (["/"] if (WEB_DIST / "index.html").exists() else [])


@pytest.mark.parametrize("page", PAGES)
def test_the_page_names_no_outside_host_and_everything_it_loads_is_served(client, page):
    r = client.get(page)
    assert r.status_code == 200 and "text/html" in r.headers["content-type"]
    assert URL.findall(r.text) == [], f"{page} names outside hosts"
    loaded = refs(r.text)
    assert [t for t, _ in loaded].count("script") >= 1, loaded
    for kind, src in loaded:
        assert src.startswith("/"), (page, src)  # the server's own path, no host
        got = client.get(src)
        assert got.status_code == 200 and len(got.content) > (100 if kind == "icon" else 1000), (page, src, got.status_code)
        if kind == "script":
            assert "javascript" in got.headers["content-type"], (src, got.headers["content-type"])
        if kind == "stylesheet":
            assert "text/css" in got.headers["content-type"]
            # no fonts or images fetched from elsewhere by the style sheet either
            assert [u for u in re.findall(r"url\(\s*['\"]?([^'\")]+)", got.text) if URL.match(u)] == [], src


def test_the_docs_load_swagger_ui_and_redoc_and_the_api_schema(client):
    docs, redoc = client.get("/docs").text, client.get("/redoc").text
    assert "SwaggerUIBundle" in docs and '"validatorUrl": null' in docs  # no badge fetched from elsewhere
    assert "<redoc spec-url=\"/openapi.json\">" in redoc
    assert "Redoc" in client.get(dict(refs(redoc))["script"]).text
    assert client.get("/openapi.json").json()["info"]["title"] == "Touchline"
    # and the browser is told to fetch images and data only from here (ReDoc's footer logo is remote)
    for page in ("/docs", "/redoc"):
        csp = client.get(page).headers["content-security-policy"]
        assert "img-src 'self' data:" in csp and "connect-src 'self'" in csp
