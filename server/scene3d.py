"""The 3D view in meshcat's command protocol, built from the MuJoCo model.

`geometry_commands(model)` gives one msgpack `set_object` per geom (boxes, spheres, cylinders,
capsules as triangle meshes, the carpet plane as a thin box whose top face is the plane) under
`/touchline/<body path>/<geom>`,
with the geom's pose in its body as the geom node's transform. `Poses` then turns the bodies'
world poses into `set_transform` commands for the bodies that moved since the last frame.
Matrices are packed as float32 (msgpack ext 0x17, which the viewer decodes to a Float32Array).

Paths: the world body's geoms live under `/touchline/field`; a robot body `blue1/torso` is
`/touchline/robots/blue1/torso`, the ball `/touchline/ball`.
"""
from __future__ import annotations

import uuid

import msgpack
import mujoco
import numpy as np

ROOT = "/touchline"
F32 = 0x17
U32 = 0x16
CAPSULE_SEGMENTS = 12
PLANE_DEPTH = 0.002  # m, thickness of the box drawn for a plane; it lies below the plane's surface
# Planes are drawn pushed back in depth (polygon offset, in depth-buffer units and slope factors), so
# the field lines' boxes (their top face 1 mm above the carpet) never z-fight with the carpet and
# break into dashes far from the camera.
PLANE_POLYGON_OFFSET = (4.0, 4.0)


def body_path(model: mujoco.MjModel, body_id: int) -> str:
    if body_id == 0:
        return f"{ROOT}/field"
    name = model.body(body_id).name or f"body{body_id}"
    if "/" in name:
        return f"{ROOT}/robots/{name}"
    return f"{ROOT}/{name}"


def pack(cmd: dict) -> bytes:
    return msgpack.packb(cmd, use_bin_type=True)


def _f32(a: np.ndarray) -> msgpack.ExtType:
    return msgpack.ExtType(F32, np.ascontiguousarray(a, dtype="<f4").tobytes())


def matrix(pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from a position and a 3x3 rotation."""
    m = np.eye(4)
    m[:3, :3] = rot
    m[:3, 3] = pos
    return m


def set_transform(path: str, m: np.ndarray) -> bytes:
    # three.js wants column-major: the transpose's row-major bytes
    return pack({"type": "set_transform", "path": path, "matrix": _f32(m.T)})


def _capsule_mesh(radius: float, half_length: float, n: int = CAPSULE_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangle indices (T, 3) of a capsule along z."""
    rings = []
    half = n // 2
    for k in range(half + 1):  # top hemisphere, pole to equator
        a = np.pi / 2 * (1 - k / half)
        rings.append((radius * np.cos(a), half_length + radius * np.sin(a)))
    for k in range(half + 1):  # bottom hemisphere, equator to pole
        a = -np.pi / 2 * k / half
        rings.append((radius * np.cos(a), -half_length + radius * np.sin(a)))
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    verts = np.array([[r * np.cos(p), r * np.sin(p), z] for r, z in rings for p in phi])
    tris = []
    for i in range(len(rings) - 1):
        for j in range(n):
            a, b = i * n + j, i * n + (j + 1) % n
            c, d = a + n, b + n
            tris += [(a, c, b), (b, c, d)]
    return verts, np.array(tris)


def _geometry(model: mujoco.MjModel, g: int) -> tuple[dict, np.ndarray, np.ndarray]:
    """(three.js geometry JSON, extra rotation of the geometry in the geom frame, its offset in the
    geom frame)."""
    t = mujoco.mjtGeom(int(model.geom_type[g]))
    size = model.geom_size[g]
    uid = str(uuid.uuid4())
    extra = np.eye(3)
    offset = np.zeros(3)
    G = mujoco.mjtGeom
    if t == G.mjGEOM_BOX:
        geo = {"uuid": uid, "type": "BoxGeometry", "width": 2 * size[0], "height": 2 * size[1], "depth": 2 * size[2]}
    elif t == G.mjGEOM_PLANE:
        sx = size[0] if size[0] > 0 else 10.0
        sy = size[1] if size[1] > 0 else 10.0
        geo = {"uuid": uid, "type": "BoxGeometry", "width": 2 * sx, "height": 2 * sy, "depth": PLANE_DEPTH}
        offset = np.array([0.0, 0.0, -PLANE_DEPTH / 2])  # top face on the plane, not 1 mm above it
    elif t == G.mjGEOM_SPHERE:
        geo = {"uuid": uid, "type": "SphereGeometry", "radius": size[0], "widthSegments": 20, "heightSegments": 12}
    elif t == G.mjGEOM_CYLINDER:
        # three.js cylinders run along y; MuJoCo's along z
        geo = {"uuid": uid, "type": "CylinderGeometry", "radiusTop": size[0], "radiusBottom": size[0],
               "height": 2 * size[1], "radialSegments": 20}
        extra = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    elif t == G.mjGEOM_CAPSULE:
        verts, tris = _capsule_mesh(size[0], size[1])
        geo = {"uuid": uid, "type": "BufferGeometry", "data": {
            "attributes": {"position": {"itemSize": 3, "type": "Float32Array", "array": _f32(verts.ravel()),
                                        "normalized": False}},
            "index": {"itemSize": 1, "type": "Uint32Array",
                      "array": msgpack.ExtType(U32, tris.astype("<u4").ravel().tobytes())}}}
    else:
        raise ValueError(f"geom type {t} not drawn")
    return geo, extra, offset


def geometry_commands(model: mujoco.MjModel) -> list[bytes]:
    """`set_object` + local `set_transform` for every visible geom (the scene is rebuilt from these)."""
    out = [pack({"type": "delete", "path": ROOT})]
    for g in range(model.ngeom):
        rgba = model.geom_rgba[g]
        if model.geom_matid[g] >= 0:
            rgba = model.mat_rgba[model.geom_matid[g]]
        if rgba[3] <= 0.0 or int(model.geom_type[g]) not in _DRAWN:
            continue
        geo, extra, offset = _geometry(model, g)
        r, gg, b = (np.clip(rgba[:3], 0, 1) * 255).astype(int)
        mat_id = str(uuid.uuid4())
        material = {"uuid": mat_id, "type": "MeshLambertMaterial", "color": int(r) << 16 | int(gg) << 8 | int(b),
                    "transparent": bool(rgba[3] < 1), "opacity": float(rgba[3]), "side": 2}
        if int(model.geom_type[g]) == mujoco.mjtGeom.mjGEOM_PLANE:
            material.update(polygonOffset=True, polygonOffsetFactor=PLANE_POLYGON_OFFSET[0],
                            polygonOffsetUnits=PLANE_POLYGON_OFFSET[1])
        obj_id = str(uuid.uuid4())
        path = f"{body_path(model, model.geom_bodyid[g])}/{model.geom(g).name or f'geom{g}'}"
        out.append(pack({"type": "set_object", "path": path, "object": {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [geo], "materials": [material],
            "object": {"uuid": obj_id, "type": "Mesh", "geometry": geo["uuid"], "material": mat_id,
                       "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}}}))
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        rot = rot.reshape(3, 3)
        out.append(set_transform(path, matrix(model.geom_pos[g] + rot @ offset, rot @ extra)))
    return out


_DRAWN = {int(g) for g in (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_SPHERE,
                           mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE)}


def moving_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Ids of bodies with geoms that can move (not welded to the world)."""
    has_geom = np.zeros(model.nbody, bool)
    has_geom[model.geom_bodyid] = True
    return np.array([b for b in range(1, model.nbody) if has_geom[b] and model.body_weldid[b] != 0], dtype=int)


class FramePack:
    """Every moving body's `set_transform`, packed once per frame and shared by all clients."""

    def __init__(self, paths: list[str], tick: int, xpos: np.ndarray, xmat: np.ndarray):
        self.tick = tick
        self.pose = np.concatenate([xpos, xmat], axis=1)  # (B, 12)
        mats = np.zeros((len(paths), 4, 4), dtype="<f4")
        mats[:, :3, :3] = xmat.reshape(-1, 3, 3)
        mats[:, :3, 3] = xpos
        mats[:, 3, 3] = 1.0
        cols = np.ascontiguousarray(mats.transpose(0, 2, 1))  # column-major per matrix
        self.commands = [pack({"type": "set_transform", "path": p, "matrix": msgpack.ExtType(F32, cols[k].tobytes())})
                         for k, p in enumerate(paths)]


class Poses:
    """Per-client memory of the body poses it was sent, to send only what moved."""

    def __init__(self, model: mujoco.MjModel, bodies: np.ndarray, tolerance: float = 1e-4):
        self.paths = [body_path(model, int(b)) for b in bodies]
        self.last: np.ndarray | None = None  # (B, 12) position + rotation
        self.tolerance = tolerance

    def select(self, frame: FramePack) -> list[bytes]:
        """The frame's commands for the bodies whose pose changed since this client's last frame."""
        now = frame.pose
        if self.last is None:
            changed = np.arange(len(self.paths))
            self.last = now.copy()
        else:
            changed = np.nonzero(np.abs(now - self.last).max(axis=1) > self.tolerance)[0]
            self.last[changed] = now[changed]
        return [frame.commands[i] for i in changed]

    def commands(self, xpos: np.ndarray, xmat: np.ndarray) -> list[bytes]:
        return self.select(FramePack(self.paths, -1, xpos, xmat))


def batch(commands: list[bytes]) -> bytes:
    """Many meshcat messages in one websocket frame: each is prefixed by its u32 length."""
    parts = []
    for c in commands:
        parts.append(len(c).to_bytes(4, "little"))
        parts.append(c)
    return b"".join(parts)
