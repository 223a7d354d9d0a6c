"""The 3D view's geometry (server/scene3d.py) built from a real field model."""
from pathlib import Path

import msgpack
import mujoco
import numpy as np

from server import scene3d
from sim.field import add_field, load_field

ROOT = Path(__file__).resolve().parents[2]


def _objects(model):
    """{path: (object JSON, world z of its centre)} from the set_object/set_transform commands."""
    objects, z = {}, {}
    for raw in scene3d.geometry_commands(model):
        cmd = msgpack.unpackb(raw, raw=False)
        if cmd["type"] == "set_object":
            objects[cmd["path"]] = cmd["object"]
        elif cmd["type"] == "set_transform":
            m = np.frombuffer(cmd["matrix"].data, "<f4").reshape(4, 4).T  # column-major
            z[cmd["path"]] = float(m[2, 3])
    return {p: (o, z[p]) for p, o in objects.items()}


def test_field_lines_lie_above_the_carpet_which_is_drawn_behind_them():
    """Lines and carpet shared their top face (z = 1 mm): the view z-fought them into dashes far away."""
    spec = mujoco.MjSpec()
    add_field(spec, load_field(ROOT / "configs" / "field" / "spl2020.toml"))
    objs = _objects(spec.compile())
    carpet, carpet_z = objs[f"{scene3d.ROOT}/field/carpet"]
    geo, mat = carpet["geometries"][0], carpet["materials"][0]
    carpet_top = carpet_z + geo["depth"] / 2
    assert abs(carpet_top) < 1e-6  # the drawn carpet's top face is the plane z = 0 the robots stand on
    assert mat["polygonOffset"] is True and mat["polygonOffsetFactor"] > 0 and mat["polygonOffsetUnits"] > 0
    lines = {p: o for p, o in objs.items() if p.split("/")[-1].startswith("line_")}
    assert len(lines) > 20
    for path, (obj, z) in lines.items():
        top = z + obj["geometries"][0]["depth"] / 2
        assert top - carpet_top >= 0.001 - 1e-6, path
        assert "polygonOffset" not in obj["materials"][0], path
