"""Factory floor layouts as data: stations and their objects, obstacles, robot placements.

A layout is a JSON file (``sim_bridge/layouts/*.json`` or any path); see docs/world.md for the
schema. Everything is in metres and degrees in the file, metres and radians in memory.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim_bridge.catalog import OBJECT_SIZES_M, class_by_name
from swarm.classes import ACTIONS, ObjectClass

LAYOUT_DIR = Path(__file__).parent / "layouts"


@dataclass(frozen=True)
class PlacedObject:
    cls: ObjectClass
    station: int
    xy: tuple[float, float]
    yaw_rad: float
    # Height of the object's base above the floor (a computer on a desk, crates on a pallet).
    z_m: float
    size_m: tuple[float, float, float]

    def footprint(self) -> np.ndarray:
        return rect_corners(self.xy, self.size_m[:2], self.yaw_rad)

    def corners_3d(self) -> np.ndarray:
        """(8, 3) corners of the object's box in the world."""
        fp = self.footprint()
        lo = np.c_[fp, np.full(4, self.z_m)]
        hi = np.c_[fp, np.full(4, self.z_m + self.size_m[2])]
        return np.vstack([lo, hi])


@dataclass(frozen=True)
class Obstacle:
    kind: str
    xy: tuple[float, float]
    size_m: tuple[float, float]
    height_m: float

    def footprint(self) -> np.ndarray:
        return rect_corners(self.xy, self.size_m, 0.0)


@dataclass(frozen=True)
class Station:
    action: int
    name: str
    # Where a worker stands to work there; also the point the constant-velocity baseline
    # compares its extrapolation against.
    work_spot: tuple[float, float]
    # Spots a worker moves between while working at the station.
    work_points: tuple[tuple[float, float], ...]
    objects: tuple[PlacedObject, ...]


@dataclass(frozen=True)
class RobotPlacement:
    id: str
    pose: tuple[float, float, float]
    patrol: tuple[tuple[float, float], ...]
    # Where the camera of a patrolling robot points: the stations this robot is there to watch.
    watch: tuple[float, float] | None = None


@dataclass(frozen=True)
class Workflow:
    name: str
    weight: float
    # transitions[a][b]: probability that a worker leaving station a heads to station b.
    transitions: np.ndarray


@dataclass(frozen=True)
class Layout:
    name: str
    floor_m: tuple[float, float]
    stations: tuple[Station, ...]
    obstacles: tuple[Obstacle, ...]
    robots: tuple[RobotPlacement, ...]
    workflows: tuple[Workflow, ...]
    dwell_s: dict[int, tuple[float, float]]

    @property
    def objects(self) -> tuple[PlacedObject, ...]:
        return tuple(o for s in self.stations for o in s.objects)

    def station_spots(self) -> np.ndarray:
        """(4, 2) work spot of each station, in action order."""
        return np.array([s.work_spot for s in self.stations], dtype=np.float64)


def rect_corners(xy: tuple[float, float], size: tuple[float, float], yaw: float) -> np.ndarray:
    """(4, 2) corners, counter-clockwise, of a rectangle centred at xy."""
    hx, hy = size[0] / 2.0, size[1] / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(xy)


def load_layout(name_or_path: str | Path = "default") -> Layout:
    """Load a shipped layout by name ("default", "compact") or a JSON file by path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = LAYOUT_DIR / f"{name_or_path}.json"
    if not path.exists():
        shipped = sorted(p.stem for p in LAYOUT_DIR.glob("*.json"))
        raise FileNotFoundError(f"no layout {name_or_path!r}; shipped layouts: {shipped}")
    return parse_layout(json.loads(path.read_text()))


def parse_layout(raw: dict) -> Layout:
    stations = []
    for st in sorted(raw["stations"], key=lambda s: s["action"]):
        objs = []
        for o in st["objects"]:
            cls = class_by_name(o["cls"])
            objs.append(PlacedObject(
                cls=cls, station=int(st["action"]), xy=tuple(o["xy"]),
                yaw_rad=float(np.radians(o.get("yaw_deg", 0.0))), z_m=float(o.get("z_m", 0.0)),
                size_m=OBJECT_SIZES_M[cls]))
        stations.append(Station(
            action=int(st["action"]), name=st["name"], work_spot=tuple(st["work_spot"]),
            work_points=tuple(tuple(p) for p in st.get("work_points", [st["work_spot"]])),
            objects=tuple(objs)))
    if [s.action for s in stations] != list(range(len(ACTIONS))):
        raise ValueError(f"a layout needs exactly the stations 0..{len(ACTIONS) - 1}")
    workflows = tuple(
        Workflow(w["name"], float(w["weight"]), _row_normalised(w["transitions"]))
        for w in raw["workflows"])
    dwell = {next(s.action for s in stations if s.name == k): (float(v[0]), float(v[1]))
             for k, v in raw["dwell_s"].items()}
    return Layout(
        name=raw["name"], floor_m=tuple(raw["floor_m"]), stations=tuple(stations),
        obstacles=tuple(Obstacle(o["kind"], tuple(o["xy"]), tuple(o["size_m"]),
                                 float(o["height_m"])) for o in raw.get("obstacles", [])),
        robots=tuple(RobotPlacement(
            r["id"], (r["pose"][0], r["pose"][1], float(np.radians(r["pose"][2]))),
            tuple(tuple(p) for p in r["patrol"]),
            tuple(r["watch"]) if "watch" in r else None) for r in raw["robots"]),
        workflows=workflows, dwell_s=dwell)


def _row_normalised(m: list[list[float]]) -> np.ndarray:
    a = np.asarray(m, dtype=np.float64)
    if a.shape != (len(ACTIONS), len(ACTIONS)) or np.any(np.diag(a) != 0) or np.any(a < 0):
        raise ValueError("workflow transitions must be a 4x4 non-negative matrix, zero diagonal")
    return a / a.sum(axis=1, keepdims=True)
