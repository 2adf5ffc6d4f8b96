"""Which of the model's classes are which of the swarm's (swarm/classes.py).

A CLASSES.json is one JSON object: keys are the model's class names (as the export's metadata
names them) or indices (``"0"``), values are swarm class names (``human``, ``chair``, ...,
case-insensitive). Model classes it does not name are dropped (counted by the detector). Without
a CLASSES.json a model whose classes are COCO's 80 gets :data:`COCO_DEFAULT_MAP`.

Every map must give ``human``: the swarm predicts what workers do, a detector that finds no
person gives it nothing to predict. Object classes may be missing (the graph then has fewer
context nodes; a warning names them).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from swarm.classes import ObjectClass
from swarm.errors import InputError

log = logging.getLogger(__name__)

# COCO-80 in the order YOLOv8 / YOLO11 detection exports emit them.
COCO80: tuple[str, ...] = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat",
    "traffic light", "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog",
    "horse", "sheep", "cow", "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella",
    "handbag", "tie", "suitcase", "frisbee", "skis", "snowboard", "sports ball", "kite",
    "baseball bat", "baseball glove", "skateboard", "surfboard", "tennis racket", "bottle",
    "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple", "sandwich",
    "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote",
    "keyboard", "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book",
    "clock", "vase", "scissors", "teddy bear", "hair drier", "toothbrush",
)

# The COCO classes with a counterpart on the factory floor. A workstation's computer is seen
# as its screen, laptop or keyboard; a table is COCO's dining table. Crates, boxes, pallets,
# desks, drawers, workbenches and CNC machines have no COCO class: a model fine-tuned on the
# factory (with its own CLASSES.json) finds those.
COCO_DEFAULT_MAP: dict[str, str] = {
    "person": "human",
    "chair": "chair",
    "dining table": "table",
    "tv": "computer",
    "laptop": "computer",
    "keyboard": "computer",
}

REQUIRED = (ObjectClass.HUMAN,)


def load_class_map(path: Path) -> dict[str, str]:
    """The raw map of a CLASSES.json (InputError when it is not a JSON object of strings)."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as exc:
        raise InputError(f"class map {path}: cannot read it: {exc.strerror or exc}") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"class map {path}: not JSON: {exc}") from exc
    if not isinstance(data, dict) or not data:
        raise InputError(f"class map {path}: expected a non-empty JSON object "
                         '{"model class name or index": "swarm class"}')
    for k, v in data.items():
        if not isinstance(v, str):
            raise InputError(f"class map {path}: {k!r} maps to {v!r}, expected a swarm class "
                             "name (a string)")
    return {str(k): v for k, v in data.items()}


def resolve_class_map(raw: dict[str, str], names: tuple[str, ...], source: str) -> np.ndarray:
    """(C,) int64: the swarm class of each model class, -1 where it is dropped.

    ``names`` are the model's C class names (indices as strings when the export has none);
    ``source`` names the map in errors (a path, or "the default COCO map").
    """
    index = {n: i for i, n in enumerate(names)}
    out = np.full(len(names), -1, dtype=np.int64)
    for key, value in raw.items():
        try:
            swarm_cls = ObjectClass[value.strip().upper().replace(" ", "_")]
        except KeyError:
            raise InputError(f"class map {source}: {value!r} is no swarm class (one of "
                             f"{', '.join(c.name.lower() for c in ObjectClass)})") from None
        if key in index:
            i = index[key]
        elif key.isdigit() and int(key) < len(names):
            i = int(key)
        else:
            raise InputError(f"class map {source}: the model has no class {key!r} (it has "
                             f"{len(names)}: {_preview(names)})")
        out[i] = int(swarm_cls)
    missing = [c.name.lower() for c in REQUIRED if int(c) not in out]
    if missing:
        raise InputError(f"class map {source}: no model class gives {', '.join(missing)}; the "
                         "swarm needs it (map the model's person class to it)")
    absent = [c.name.lower() for c in ObjectClass if int(c) not in out]
    if absent:
        log.warning("class map %s: the model gives no %s", source, ", ".join(absent))
    return out


def default_class_map(names: tuple[str, ...]) -> np.ndarray:
    """The map of a model without CLASSES.json: those of :data:`COCO_DEFAULT_MAP`'s names that
    the model has (a COCO-80 detector: all of them; a pose model: its person)."""
    if "person" not in names:
        raise InputError(f"the model's {len(names)} classes ({_preview(names)}) have no "
                         "'person': give a CLASSES.json (--detector onnx:MODEL.onnx,CLASSES.json)")
    raw = {k: v for k, v in COCO_DEFAULT_MAP.items() if k in names}
    return resolve_class_map(raw, names, "the default COCO map")


def _preview(names: tuple[str, ...], n: int = 6) -> str:
    shown = ", ".join(repr(s) for s in names[:n])
    return shown + (", ..." if len(names) > n else "")
