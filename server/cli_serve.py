"""`touchline serve`: the dashboard server."""
from __future__ import annotations

import errno
import os
import socket

import typer


def serve(
    host: str = typer.Option("127.0.0.1", help="address to bind (127.0.0.1: this machine only)"),
    port: int = typer.Option(8000, min=1, max=65535, help="TCP port"),
    scene: str = typer.Option("default", help="scene name in configs/scenes"),
    ns: str = typer.Option("", help="shared-memory namespace of this server's robots (default serve<port>)"),
    log_level: str = typer.Option("warning", help="uvicorn log level"),
    token: str = typer.Option("", envvar="TOUCHLINE_TOKEN",
                              help="access token every request and websocket must carry; required (and generated "
                                   "if not given) when --host is not a loopback address"),
) -> None:
    """Start the dashboard: simulation, REST API (/docs), websocket streams and the web app."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    # Mesa's llvmpipe rasterises camera images on every core by default; one thread leaves the
    # other core to the physics (measured with `touchline bench stream`)
    os.environ.setdefault("LP_NUM_THREADS", "1")
    namespace = ns or f"serve{port}"
    # check the port first: a clear message instead of uvicorn's traceback
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn: TIME_WAIT is no conflict
        try:
            probe.bind((host, port))
            probe.listen(1)
        except OSError as err:
            if err.errno == errno.EADDRINUSE:
                typer.echo(f"error: port {port} on {host} is already in use (another touchline serve?); "
                           f"stop it or choose another with --port", err=True)
            else:
                typer.echo(f"error: cannot bind {host}:{port}: {err.strerror}", err=True)
            raise typer.Exit(2) from None

    import uvicorn

    from runtime.config import ConfigError
    from server.app import create_app

    from sim.scene import load_scene

    from server.limits import load_dashboard_config

    try:
        load_scene(scene)
        load_dashboard_config()  # push limits (configs/server/dashboard.toml): one clear message, not a traceback
    except ConfigError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    from server.security import Policy, is_loopback, new_token, uvicorn_options

    if not is_loopback(host) and not token:
        token = new_token()  # never open to the network without one
    app = create_app(scene=scene, shm_namespace=namespace, policy=Policy.for_bind(host, token))
    shown = f"[{host}]" if ":" in host else host
    query = f"?token={token}" if token else ""
    config = uvicorn.Config(app, host=host, port=port, log_level=log_level, ws="auto", **uvicorn_options())
    server = uvicorn.Server(config)

    started = server.startup

    async def startup(sockets=None):
        await started(sockets)
        if server.started:
            s = app.state.session
            typer.echo(f"Touchline: scene {s.scene_name!r} with {len(s.world.robot_ids)} robots, "
                       f"shared memory namespace {namespace!r}")
            if token:
                typer.echo(f"Access token required on every request and websocket (bound to {host}): {token}")
            typer.echo(f"Open http://{shown}:{port}/{query}  (API: http://{shown}:{port}/docs{query}; Ctrl-C stops)")

    server.startup = startup
    try:
        server.run()
    except ConfigError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
