"""Touchline's server side: the `touchline` command line and the dashboard.

The dashboard is one FastAPI app (`app.py`) around one `Session` (`session.py`: the World with
the robots' software, run on its own simulation thread, cameras rendered on another):
- REST, one router per resource in `routers/` (simulation control, scenes, robots, ball,
  cameras, shared memory, events, keyframes, walk tuner), OpenAPI at /docs;
- one websocket per browser tab (`streams.py`): status, events, shared-memory tables, camera
  JPEGs and the meshcat 3D scene (`scene3d.py`), each channel latest-wins;
- the keyframe editor's server side (`routers/keyframes.py`, `keyframe_trial.py`, `ghost.py`) and
  the walk tuner's (`routers/walk.py`, `walk_tuner`);
- the built web app (web/dist) and the meshcat viewer script.
The command line (`cli.py`): `serve`, `run`, `shm` (from runtime.shm.cli) and `bench`.
"""
