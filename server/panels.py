"""The panel catalog the web app builds its layout and "add panel" menu from.

A panel is a folder in web/src/panels/<id>/ that registers a component under the same id
(web/src/panels/index.ts). Listing it here lets the server say which panels exist
(GET /api/panels); a panel with a server side has its own router in server/routers/.
"""
PANELS = [
    {"id": "scene3d", "title": "3D view", "description": "meshcat view of the field, ball and robots"},
    {"id": "cameras", "title": "Cameras", "description": "what the selected robot's vision saw: image, label A/B, "
                                                         "detections and rejected candidates, freeze, step, pixel inspector"},
    {"id": "shm", "title": "Shared memory", "description": "every table of the selected robot, live"},
    {"id": "robots", "title": "Robots", "description": "teams, numbers, selection"},
    {"id": "events", "title": "Events", "description": "log lines, warnings and errors"},
    {"id": "field", "title": "Field view", "description": "2D field: true poses, estimates, particles, ball "
                                                         "estimates and what the selected robot sees; drag to place"},
    {"id": "keyframes", "title": "Keyframes", "description": "keyframe motion editor: timeline, joints, mirror, "
                                                          "ghost preview, tests in physics"},
    {"id": "walk", "title": "Walk tuner", "description": "walk parameters live, presets and A/B, driving, "
                                                         "plots and metrics"},
    {"id": "gamecontroller", "title": "GameController", "description": "the built-in GameController: state "
                                                                    "buttons, score, clock, kick-off, penalties "
                                                                    "with countdowns, robots heard"},
    {"id": "fsm", "title": "FSM graph", "description": "the selected robot's Game, Body and Head state machines live: "
                                                      "graph, history, time in states, force, events, breakpoints"},
]
PANELS.append({"id": "colortable", "title": "Colortable", "description": "train a colortable on frozen frames: classes, "
               "region grow and rectangles, live label preview, undo, save, apply to robots, A/B, quick score"})
PANELS.append({"id": "batches", "title": "Batches", "description": "batch runs and tuning studies: progress, "
               "per-task results, mean ± CI and win rate, trials and best parameters; open a task's game"})
