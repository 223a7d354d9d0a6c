"""The dashboard's shm channel sends byte buffers (camera and label images) as their size, not as numbers."""
from __future__ import annotations

import json
import os
import uuid


from runtime.shm import SHM_DIR, Blackboard
from server.shm_view import ShmView


def test_shm_view_summarises_image_buffers():
    ns = f"sv{os.getpid()}-{uuid.uuid4().hex[:8]}"
    view = ShmView(ns)
    try:
        with Blackboard("blue1", ns, ["vcm.image"]) as bb:
            bb["vcm.image"].write(width=640, height=480, headAngles=(0.5, -0.25))
            bb["vcm.image"].view("yuyv")[:4] = (1, 2, 3, 4)
            body = view.read("blue1", "vcm.image")
            values = body["values"]
            assert values["yuyv"] == "<uint8[614400], 614400 bytes>"
            assert values["labelA"] == "<uint8[76800], 76800 bytes>"
            assert values["width"] == 640 and values["headAngles"] == [0.5, -0.25]
            assert len(json.dumps(body)) < 5000
            schema = view.schema("blue1", "vcm.image")
            assert {"name": "labelB", "type": "uint8", "shape": [4800], "unit": "bytes"}.items() <= \
                next(f for f in schema["fields"] if f["name"] == "labelB").items()
    finally:
        view.close()
        for f in os.listdir(SHM_DIR):
            if f.startswith(f"tl.{ns}."):
                os.unlink(os.path.join(SHM_DIR, f))
