"""What ``--detector`` names: ``geometric``, ``pixels`` or ``onnx:MODEL.onnx[,CLASSES.json]``.

Light on purpose (no numpy, no onnxruntime): the command line, the peer's config and the
simulator's specs all check the flag with it before anything heavy starts. The kind
(``geometric``, ``pixels``, ``onnx``) picks the model bank trained for that detector's output
(swarm.bundle.detector_weights_path); the files are checked for existence here, their contents
when the detector is built (sim_bridge/yolo/model.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from swarm.errors import InputError

DETECTOR_KINDS = ("geometric", "pixels", "onnx")
ONNX_PREFIX = "onnx:"
SPEC_HELP = ("geometric | pixels | onnx:MODEL.onnx[,CLASSES.json] (a YOLOv8 / YOLO11 detection "
             "or pose export; docs/detectors.md)")


@dataclass(frozen=True)
class DetectorSpec:
    kind: str
    model_path: Path | None = None
    classes_path: Path | None = None

    @property
    def needs_images(self) -> bool:
        """Whether this detector reads camera images (the world must render them)."""
        return self.kind != "geometric"

    def __str__(self) -> str:
        if self.kind != "onnx":
            return self.kind
        tail = f",{self.classes_path}" if self.classes_path is not None else ""
        return f"{ONNX_PREFIX}{self.model_path}{tail}"


def parse_detector(text: str) -> DetectorSpec:
    """The spec of a ``--detector`` value; InputError naming what is wrong."""
    if not isinstance(text, str):
        raise InputError(f"--detector must be a string, got {type(text).__name__}")
    if text in ("geometric", "pixels"):
        return DetectorSpec(text)
    if not text.startswith(ONNX_PREFIX):
        raise InputError(f"--detector {text!r}: expected {SPEC_HELP}")
    body = text[len(ONNX_PREFIX):]
    model, classes = body, None
    # The class map is the part after the last comma when it names a .json file, so that a
    # model path with a comma in it still works.
    if "," in body:
        head, tail = body.rsplit(",", 1)
        if tail.lower().endswith(".json"):
            model, classes = head, tail
    if not model:
        raise InputError(f"--detector {text!r}: no model file after 'onnx:'")
    paths = [Path(model)] + ([Path(classes)] if classes else [])
    for p in paths:
        if not p.is_file():
            raise InputError(f"--detector {text!r}: {p}: no such file")
    return DetectorSpec("onnx", paths[0], paths[1] if classes else None)


def detector_kind(text: str) -> str:
    """``geometric``, ``pixels`` or ``onnx`` of a ``--detector`` value (InputError if bad)."""
    return parse_detector(text).kind
