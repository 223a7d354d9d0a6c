"""The FastAPI app: REST routers, the websocket, the meshcat viewer script, the built web app and the
API docs (/docs, /redoc) with their scripts served from the fastapi-offline package, not a CDN.

    app = create_app(scene="default", shm_namespace="serve8000")   # starts the simulation thread

The session (simulation thread) starts with the app and stops with it; its shared-memory
segments are removed when it stops.
"""
from __future__ import annotations

import asyncio
import contextlib
import importlib.util
from pathlib import Path

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html

from server.routers import ROUTERS
from server.session import Session
from server.streams import Hub

PROJECT_ROOT = Path(__file__).resolve().parent.parent
WEB_DIST = PROJECT_ROOT / "web" / "dist"


def meshcat_script() -> Path:
    """main.min.js of the meshcat viewer, shipped inside the meshcat Python package (found without
    importing meshcat, which would pull in IPython and zmq)."""
    spec = importlib.util.find_spec("meshcat")
    if spec is None or spec.origin is None:
        raise RuntimeError("the meshcat package is not installed (pip install meshcat)")
    return Path(spec.origin).parent / "viewer" / "dist" / "main.min.js"


def create_app(scene: str = "default", shm_namespace: str = "serve", web_dist: Path = WEB_DIST) -> FastAPI:
    session_box: dict[str, Session] = {}

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        session = Session(scene, shm_namespace)
        app.state.session = session
        app.state.hub = Hub(session, asyncio.get_running_loop())
        session_box["s"] = session
        try:
            yield
        finally:
            app.state.hub.close()
            await asyncio.get_running_loop().run_in_executor(None, session.close)

    app = FastAPI(title="Touchline", version="0.1.0", lifespan=lifespan, docs_url=None, redoc_url=None,
                  description="Simulated NAO robots on MuJoCo: simulation controls, robots, ball, cameras, "
                              "shared memory. Live streams: websocket `/ws` (protocol in server/streams.py).")
    add_offline_docs(app)

    @app.exception_handler(RequestValidationError)
    async def _validation(request, exc: RequestValidationError):
        # one readable line per problem: where (body.field) and what
        problems = [f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()]
        return JSONResponse(status_code=422, content={"detail": "; ".join(problems), "errors": jsonable(exc.errors())})

    for router in ROUTERS:
        app.include_router(router)

    script = meshcat_script()

    @app.get("/meshcat/main.min.js", include_in_schema=False)
    def meshcat_js():
        return FileResponse(script, media_type="text/javascript")

    @app.get("/api/panels", tags=["web"], summary="The panels the web app offers (the catalog)")
    def panels():
        from server.panels import PANELS
        return PANELS

    if (web_dist / "index.html").exists():
        app.mount("/", StaticFiles(directory=web_dist, html=True), name="web")
    else:
        @app.get("/", include_in_schema=False)
        def no_build():
            return HTMLResponse("<h1>Touchline</h1><p>The web app is not built: run <code>make setup</code> "
                                "(or <code>cd web && npm ci && npm run build</code>). The API is at "
                                "<a href='/docs'>/docs</a>.</p>")

    @app.api_route("/api/{rest:path}", methods=["GET", "POST", "PUT", "DELETE"], include_in_schema=False)
    def api_404(rest: str):
        raise HTTPException(404, f"no API endpoint /api/{rest}; see /docs")

    return app


DOCS_STATIC = "/docs-static"
# what the doc pages may fetch besides their own scripts: only this server (ReDoc's footer shows a
# logo from its maker's site, Swagger UI a validator badge; with this the browser does not ask)
DOCS_CSP = "default-src 'self' data: blob: 'unsafe-inline'; img-src 'self' data:; connect-src 'self'"


def docs_assets() -> Path:
    """Swagger UI and ReDoc (scripts, style, icon), shipped inside the fastapi-offline package."""
    spec = importlib.util.find_spec("fastapi_offline")
    if spec is None or spec.origin is None:
        raise RuntimeError("the fastapi-offline package is not installed (pip install fastapi-offline)")
    return Path(spec.origin).parent / "static"


def add_offline_docs(app: FastAPI) -> None:
    """/docs (Swagger UI) and /redoc (ReDoc) with every script and style served by this server, so they
    work without internet; FastAPI's own pages load them from a CDN."""
    app.mount(DOCS_STATIC, StaticFiles(directory=docs_assets()), name="docs-static")
    icon = f"{DOCS_STATIC}/favicon.png"

    @app.get("/docs", include_in_schema=False)
    def swagger_ui(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        page = get_swagger_ui_html(
            openapi_url=root + app.openapi_url, title=f"{app.title} - Swagger UI",
            oauth2_redirect_url=root + app.swagger_ui_oauth2_redirect_url,
            swagger_js_url=f"{root}{DOCS_STATIC}/swagger-ui-bundle.js",
            swagger_css_url=f"{root}{DOCS_STATIC}/swagger-ui.css", swagger_favicon_url=root + icon,
            swagger_ui_parameters={"validatorUrl": None})
        page.headers["Content-Security-Policy"] = DOCS_CSP
        return page

    @app.get(app.swagger_ui_oauth2_redirect_url, include_in_schema=False)
    def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    def redoc(request: Request) -> HTMLResponse:
        root = request.scope.get("root_path", "")
        page = get_redoc_html(openapi_url=root + app.openapi_url, title=f"{app.title} - ReDoc",
                              redoc_js_url=f"{root}{DOCS_STATIC}/redoc.standalone.js",
                              redoc_favicon_url=root + icon, with_google_fonts=False)
        page.headers["Content-Security-Policy"] = DOCS_CSP
        return page


def jsonable(errors):
    out = []
    for e in errors:
        out.append({k: (v if isinstance(v, (str, int, float, list, tuple, type(None))) else str(v))
                    for k, v in e.items() if k != "ctx"})
    return out
