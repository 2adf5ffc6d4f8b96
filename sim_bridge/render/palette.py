"""Albedos of everything the renderer draws, and the semantic label of each kind of surface.

Object classes take their colour from ``sim_bridge.catalog.OBJECT_COLORS`` and workers from
``CLOTHING_COLORS``, so a crop's mean colour in a rendered image is near what the geometric
detector reports for the same box. The rest (floor, walls, racks, robots, skin) is chosen to
look like a factory hall while staying apart in colour from the clothing colours: a worker in
a hi-vis coverall is the most saturated thing in the hall, as on a real shop floor.

Semantic labels are what the renderer writes into its optional label map; they are the ground
truth the pixel detector's colour model is fitted to, never an input of the detector.
"""

from __future__ import annotations

from sim_bridge.catalog import CLOTHING_COLORS, OBJECT_COLORS
from swarm.classes import ObjectClass

RGB = tuple[float, float, float]

# ---- semantic labels (uint8 label map) ------------------------------------------------------
FLOOR = 0
WALL = 1
CEILING = 2
OBSTACLE = 3
ROBOT = 4
SKIN = 5
HAIR = 6
# Object class c (1..10) has label OBJECT_BASE + c.
OBJECT_BASE = 10
# Clothing colour index k (0..7, human id k + 1) has label CLOTHING_BASE + k.
CLOTHING_BASE = 30
NUM_LABELS = CLOTHING_BASE + len(CLOTHING_COLORS)


def object_label(cls: int) -> int:
    return OBJECT_BASE + int(cls)


def clothing_label(human_id: int) -> int:
    return CLOTHING_BASE + (int(human_id) - 1) % len(CLOTHING_COLORS)


def is_object_label(label: int) -> bool:
    return OBJECT_BASE < label <= OBJECT_BASE + max(int(c) for c in ObjectClass)


def is_clothing_label(label: int) -> bool:
    return CLOTHING_BASE <= label < NUM_LABELS


# ---- albedos (RGB in [0, 1]) ----------------------------------------------------------------
# Green-grey epoxy floor with slightly darker tile joints, pale green-grey walls and a dark
# green-grey roof: the background stays in one hue family that no object class shares.
FLOOR_RGB: RGB = (0.42, 0.50, 0.44)
TILE_RGB: RGB = (0.36, 0.43, 0.38)
WALL_RGB: RGB = (0.58, 0.73, 0.60)
CEILING_RGB: RGB = (0.26, 0.33, 0.30)
OBSTACLE_RGB: dict[str, RGB] = {
    "rack": (0.22, 0.30, 0.44),
    "shelf": (0.30, 0.44, 0.37),
    "partition": (0.62, 0.70, 0.66),
}
DEFAULT_OBSTACLE_RGB: RGB = (0.40, 0.40, 0.40)
ROBOT_RGB: RGB = (0.52, 0.53, 0.55)
ROBOT_TOP_RGB: RGB = (0.25, 0.26, 0.28)
SKIN_RGB: RGB = (0.95, 0.70, 0.64)
HAIR_RGB: RGB = (0.20, 0.14, 0.10)
# Safety boots are a darker shade of the coverall (a share of the clothing colour) and carry
# the coverall's label.
BOOT_SHADE = 0.55
OBJECT_RGB: dict[int, RGB] = {int(c): rgb for c, rgb in OBJECT_COLORS.items()}
CLOTHING_RGB: tuple[RGB, ...] = tuple(rgb for _, rgb in CLOTHING_COLORS)
