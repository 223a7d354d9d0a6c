"""The field as the world model needs it: landmarks and lines as plain arrays, from a field config.

    fmap = FieldMap.from_config(load_field("configs/field/spl2013.toml"))
    fmap.posts_left      # (2, 2): each goal's left post as seen from the field facing that goal
    fmap.goal_centres    # (2, 2): goal at +x first, then -x

Field frame: origin the centre spot, +x towards the +x goal, y left (runtime/field.py). The
particles may leave the lines by `margin_m` (UPenn's xMax/yMax = line + 0.2 m) before they are
penalised. Both 2013 goals are yellow, so every goal landmark comes in pairs, one per goal: the
filter matches an observation against both (UPenn's use_same_colored_goal).

Reads/writes no tables (data only).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.field import FieldConfig, field_landmarks, post_centre_x, post_centre_y

READS: tuple[str, ...] = ()
WRITES: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class FieldMap:
    half_length_m: float
    half_width_m: float
    margin_m: float
    goal_x_m: float               # |x| of the post centres
    post_y_m: float               # |y| of the post centres
    posts_left: np.ndarray        # (2, 2) goal +x, goal -x: the post on the left seen facing the goal
    posts_right: np.ndarray       # (2, 2)
    goal_centres: np.ndarray      # (2, 2)
    corners_l: np.ndarray         # (k, 2) L junctions
    corners_t: np.ndarray         # (k, 2) T junctions (and where the centre line crosses the circle)
    segments: np.ndarray          # (m, 4) straight lines x0, y0, x1, y1
    spots: np.ndarray             # (2, 2) penalty marks

    @property
    def x_max(self) -> float:
        return self.half_length_m + self.margin_m

    @property
    def y_max(self) -> float:
        return self.half_width_m + self.margin_m

    @property
    def posts(self) -> np.ndarray:
        """(4, 2) every post: left posts then right posts."""
        return np.vstack([self.posts_left, self.posts_right])

    @classmethod
    def from_config(cls, cfg: FieldConfig, margin_m: float = 0.2) -> "FieldMap":
        f = cfg.field
        hl, hw = f.length_m / 2, f.width_m / 2
        gx, py = post_centre_x(cfg), post_centre_y(cfg)
        marks = field_landmarks(cfg)
        corners_l = [m.xy for m in marks.values() if m.kind == "L"]
        corners_t = [m.xy for m in marks.values() if m.kind in ("T", "X")]
        segs = [(-hl, hw, hl, hw), (-hl, -hw, hl, -hw), (hl, -hw, hl, hw), (-hl, -hw, -hl, hw),
                (0.0, -hw, 0.0, hw)]
        boxes = [(f.penalty_area_depth_m, f.penalty_area_width_m)]
        if f.goal_area_depth_m is not None and f.goal_area_width_m is not None:
            boxes.append((f.goal_area_depth_m, f.goal_area_width_m))
        for s in (1, -1):
            for depth, width in boxes:
                xf = s * (hl - depth)
                segs += [(xf, -width / 2, xf, width / 2),
                         (s * hl, width / 2, xf, width / 2), (s * hl, -width / 2, xf, -width / 2)]
        return cls(
            half_length_m=hl, half_width_m=hw, margin_m=margin_m, goal_x_m=gx, post_y_m=py,
            # facing the +x goal, its left post is at +y; facing the -x goal, at -y
            posts_left=np.array([[gx, py], [-gx, -py]]), posts_right=np.array([[gx, -py], [-gx, py]]),
            goal_centres=np.array([[gx, 0.0], [-gx, 0.0]]),
            corners_l=np.array(corners_l, float).reshape(-1, 2), corners_t=np.array(corners_t, float).reshape(-1, 2),
            segments=np.array(segs, float),
            spots=np.array([[hl - f.penalty_mark_distance_m, 0.0], [-(hl - f.penalty_mark_distance_m), 0.0]]),
        )
