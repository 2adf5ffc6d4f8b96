"""The action library and the detector's class catalogue.

Shared by the world, the graphs and the models.

Class ids are those a YOLOv8-class detector fine-tuned on this factory would emit: 0 is a
person, 1..10 the objects of interest of the four stations (MISSION.md). The chair is one
class although it stands at two stations: a detector cannot tell which desk a chair belongs to.
"""

from __future__ import annotations

from enum import IntEnum

ACTIONS: tuple[str, ...] = ("storage", "workstation", "assembly", "manufacturing")
NUM_ACTIONS = len(ACTIONS)


class ObjectClass(IntEnum):
    HUMAN = 0
    CRATE = 1
    BOX = 2
    PALLET = 3
    DESK = 4
    CHAIR = 5
    DRAWER = 6
    COMPUTER = 7
    WORKBENCH = 8
    CNC_MACHINE = 9
    TABLE = 10


NUM_CLASSES = len(ObjectClass)

# Which station's objects each class belongs to (chairs belong to two).
STATION_CLASSES: dict[int, tuple[ObjectClass, ...]] = {
    0: (ObjectClass.CRATE, ObjectClass.BOX, ObjectClass.PALLET),
    1: (ObjectClass.DESK, ObjectClass.CHAIR, ObjectClass.DRAWER, ObjectClass.COMPUTER),
    2: (ObjectClass.WORKBENCH, ObjectClass.CHAIR),
    3: (ObjectClass.CNC_MACHINE, ObjectClass.TABLE),
}

# COCO-17 keypoint order, as YOLOv8-pose emits them.
KEYPOINTS: tuple[str, ...] = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hip", "right_hip",
    "left_knee", "right_knee", "left_ankle", "right_ankle",
)
NUM_KEYPOINTS = len(KEYPOINTS)
