"""Colour labels: one bit each, as in UPenn's colortables (shared/reference/upenn-runtime.md §9).

A colortable entry and a label-image pixel are a bitwise OR of these bits (0 = no colour).
ORANGE..WHITE are UPenn's C code values; ROBOT_BLUE and PINK are the ones their MATLAB
colortable tool adds. `NAMES` are the names used in files (colortable side files, configs).
"""
from __future__ import annotations

import enum

import numpy as np


class Label(enum.IntFlag):
    ORANGE = 1        # ball
    YELLOW = 2        # goals (both goals are yellow in 2013)
    CYAN = 4          # old goal / landmark colour
    FIELD = 8         # field green
    WHITE = 16        # lines
    ROBOT_BLUE = 32   # team markers
    PINK = 64         # team markers


ORANGE, YELLOW, CYAN, FIELD, WHITE, ROBOT_BLUE, PINK = (Label.ORANGE, Label.YELLOW, Label.CYAN, Label.FIELD,
                                                        Label.WHITE, Label.ROBOT_BLUE, Label.PINK)
LABELS: tuple[Label, ...] = tuple(Label)  # single bits, lowest first

NAMES: dict[Label, str] = {lb: lb.name.lower() for lb in LABELS}  # Label.ROBOT_BLUE -> "robot_blue"
BY_NAME: dict[str, Label] = {name: lb for lb, name in NAMES.items()}

# RGB for showing each label (label images, the dashboard). 0 (no colour) is black.
COLORS: dict[Label, tuple[int, int, int]] = {
    ORANGE: (255, 128, 0),
    YELLOW: (255, 230, 0),
    CYAN: (0, 220, 255),
    FIELD: (0, 150, 0),
    WHITE: (255, 255, 255),
    ROBOT_BLUE: (30, 60, 255),
    PINK: (255, 80, 200),
}
MIXED_COLOR = (128, 128, 128)  # an entry with several bits set (a colortable conflict)


def label_by_name(name: str) -> Label:
    """The Label of a file name ("robot_blue"); ValueError naming the allowed names otherwise."""
    try:
        return BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown label {name!r}; labels: {', '.join(BY_NAME)}") from None


def names_of(value: int) -> list[str]:
    """The names of the bits set in a label value (13 -> ['orange', 'field'])."""
    return [NAMES[lb] for lb in LABELS if value & lb]


def _palette() -> np.ndarray:
    pal = np.zeros((256, 3), np.uint8)
    for value in range(1, 256):
        bits = [lb for lb in LABELS if value & lb]
        pal[value] = COLORS[bits[0]] if len(bits) == 1 else MIXED_COLOR
    return pal


PALETTE: np.ndarray = _palette()  # (256, 3) uint8: the display colour of every label byte


def label_to_rgb(label: np.ndarray) -> np.ndarray:
    """A label image (H, W) uint8 -> (H, W, 3) uint8 RGB for showing it."""
    return PALETTE[np.asarray(label, np.uint8)]
