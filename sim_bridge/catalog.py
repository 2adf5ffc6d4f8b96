"""Real-world sizes of the detector's object classes (length x width x height, metres)."""

from __future__ import annotations

from swarm.classes import ObjectClass

# Footprint length along the object's own x axis, width along y, height.
OBJECT_SIZES_M: dict[ObjectClass, tuple[float, float, float]] = {
    ObjectClass.CRATE: (0.60, 0.40, 0.32),
    ObjectClass.BOX: (0.40, 0.30, 0.30),
    ObjectClass.PALLET: (1.20, 0.80, 0.15),
    ObjectClass.DESK: (1.40, 0.70, 0.75),
    ObjectClass.CHAIR: (0.50, 0.50, 0.90),
    ObjectClass.DRAWER: (0.50, 0.60, 1.05),
    ObjectClass.COMPUTER: (0.50, 0.20, 0.45),
    ObjectClass.WORKBENCH: (2.00, 0.80, 0.90),
    ObjectClass.CNC_MACHINE: (2.50, 1.80, 2.10),
    ObjectClass.TABLE: (1.20, 0.80, 0.75),
}

# How readily a YOLO-class detector finds each class at close range: large, distinctive objects
# are found more often than small boxes and crates that blend into clutter.
DETECTABILITY: dict[ObjectClass, float] = {
    ObjectClass.CRATE: 0.85,
    ObjectClass.BOX: 0.75,
    ObjectClass.PALLET: 0.80,
    ObjectClass.DESK: 0.92,
    ObjectClass.CHAIR: 0.88,
    ObjectClass.DRAWER: 0.85,
    ObjectClass.COMPUTER: 0.85,
    ObjectClass.WORKBENCH: 0.93,
    ObjectClass.CNC_MACHINE: 0.97,
    ObjectClass.TABLE: 0.90,
}

# Mean RGB of each class in [0, 1], what a crop's colour histogram would peak at.
OBJECT_COLORS: dict[ObjectClass, tuple[float, float, float]] = {
    ObjectClass.CRATE: (0.55, 0.40, 0.25),
    ObjectClass.BOX: (0.70, 0.55, 0.35),
    ObjectClass.PALLET: (0.60, 0.50, 0.35),
    ObjectClass.DESK: (0.45, 0.45, 0.50),
    ObjectClass.CHAIR: (0.15, 0.15, 0.20),
    ObjectClass.DRAWER: (0.60, 0.62, 0.65),
    ObjectClass.COMPUTER: (0.10, 0.10, 0.12),
    ObjectClass.WORKBENCH: (0.50, 0.40, 0.30),
    ObjectClass.CNC_MACHINE: (0.75, 0.78, 0.80),
    ObjectClass.TABLE: (0.55, 0.50, 0.45),
}

# Clothing colours; the index + 1 is the human's global id (0 is never a human id).
CLOTHING_COLORS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("yellow", (0.95, 0.85, 0.15)),
    ("red", (0.85, 0.15, 0.15)),
    ("blue", (0.15, 0.30, 0.85)),
    ("green", (0.20, 0.70, 0.25)),
    ("orange", (0.95, 0.55, 0.10)),
    ("purple", (0.55, 0.25, 0.70)),
    ("white", (0.92, 0.92, 0.92)),
    ("black", (0.12, 0.12, 0.12)),
)


def class_by_name(name: str) -> ObjectClass:
    try:
        return ObjectClass[name.upper()]
    except KeyError:
        raise ValueError(f"unknown object class {name!r}") from None
