"""An ONNX export of YOLOv8 / YOLO11, opened with onnxruntime and checked before the first frame.

Layouts read (what ``yolo export format=onnx`` writes without ``nms=True``):

- detection: one input ``[1, 3, H, W]`` float (RGB in [0, 1]), one output ``[1, 4 + C, N]``
  float: per anchor ``cx, cy, w, h`` in input pixels, then the C class scores;
- pose: the same input, output ``[1, 4 + C + 51, N]`` with C = 1 (person): box, person score,
  17 keypoints as ``x, y, conf`` in input pixels (COCO-17 order, the swarm's own).

The export's metadata (Ultralytics writes ``names``, ``task``, ``kpt_shape``, ``imgsz``) gives
the class names and whether it is a pose model; without it a model with 56 channels is taken as
a pose model and one with 84 as COCO-80. Anything else is an :class:`InputError` naming the
file and what differs, raised once at start; one dry run on a blank image checks the shapes
the model really produces, since exports often leave them symbolic.
"""

from __future__ import annotations

import ast
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim_bridge.yolo.class_map import COCO80
from swarm.classes import NUM_KEYPOINTS
from swarm.errors import InputError

log = logging.getLogger(__name__)

BOX_CHANNELS = 4
KPT_CHANNELS = 3 * NUM_KEYPOINTS
# The input side of a model that leaves H and W dynamic (Ultralytics' default imgsz).
DEFAULT_INPUT_PX = 640


@dataclass(frozen=True)
class YoloModel:
    """An opened, checked export: the session and what its output means."""

    path: Path
    session: object  # onnxruntime.InferenceSession
    input_name: str
    input_hw: tuple[int, int]
    task: str  # "detect" | "pose"
    names: tuple[str, ...]

    @property
    def num_classes(self) -> int:
        return len(self.names)

    @property
    def channels(self) -> int:
        return BOX_CHANNELS + self.num_classes + (KPT_CHANNELS if self.task == "pose" else 0)

    def run(self, x: np.ndarray) -> np.ndarray:
        """(channels, N) float32 of one (1, 3, H, W) input."""
        out = self.session.run(None, {self.input_name: x})[0]
        return np.asarray(out)[0]


def open_model(path: Path, threads: int = 1) -> YoloModel:
    """Open and check ``path`` (InputError if it is no YOLO detection or pose export)."""
    import onnxruntime as ort

    path = Path(path)
    if not path.is_file():
        raise InputError(f"onnx model {path}: no such file")
    opts = ort.SessionOptions()
    # Several peers share a small machine: one thread each unless asked otherwise.
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    try:
        sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own (Fail, InvalidGraph, ...) types
        raise InputError(f"onnx model {path}: onnxruntime cannot load it: "
                         f"{_first_line(exc)}") from exc
    inputs, outputs = sess.get_inputs(), sess.get_outputs()
    if len(inputs) != 1:
        raise InputError(f"onnx model {path}: {len(inputs)} inputs, expected one image "
                         "input [1, 3, H, W]")
    inp = inputs[0]
    hw = _check_input(path, inp.type, inp.shape)
    if len(outputs) != 1:
        raise InputError(f"onnx model {path}: {len(outputs)} outputs, expected one "
                         "[1, 4 + C, N] (a segmentation export, or one with NMS built in, is "
                         "not a detection export)")
    meta = sess.get_modelmeta().custom_metadata_map
    out = outputs[0]
    if out.type != "tensor(float)":
        raise InputError(f"onnx model {path}: output {out.name!r} is {out.type}, expected "
                         "tensor(float)")
    if len(out.shape) != 3:
        raise InputError(f"onnx model {path}: output {out.name!r} has shape {out.shape}, "
                         "expected [1, 4 + C, N]")
    dry = sess.run(None, {inp.name: np.zeros((1, 3, *hw), np.float32)})[0]
    if dry.ndim != 3 or dry.shape[0] != 1:
        raise InputError(f"onnx model {path}: output has shape {list(dry.shape)}, expected "
                         "[1, 4 + C, N]")
    task, names = _task_and_names(path, meta, int(dry.shape[1]))
    model = YoloModel(path, sess, inp.name, hw, task, names)
    if dry.shape[1] != model.channels:
        raise InputError(f"onnx model {path}: output has {dry.shape[1]} channels; its "
                         f"{model.num_classes} classes{' and 17 keypoints' * (task == 'pose')} "
                         f"need 4 + {model.num_classes}"
                         f"{' + 51' * (task == 'pose')} = {model.channels}")
    log.info("onnx model %s: %s, input %dx%d, %d classes, %d anchors", path, task, hw[1], hw[0],
             model.num_classes, dry.shape[2])
    return model


def _check_input(path: Path, dtype: str, shape: list) -> tuple[int, int]:
    if dtype != "tensor(float)":
        raise InputError(f"onnx model {path}: input is {dtype}, expected tensor(float) "
                         "(an fp32 export; half=True exports are not read)")
    if len(shape) != 4:
        raise InputError(f"onnx model {path}: input has shape {shape}, expected [1, 3, H, W]")
    b, c, h, w = shape
    if (isinstance(b, int) and b != 1) or c != 3:
        raise InputError(f"onnx model {path}: input has shape {shape}, expected [1, 3, H, W]")
    dims = [d if isinstance(d, int) and d > 0 else DEFAULT_INPUT_PX for d in (h, w)]
    return dims[0], dims[1]


def _task_and_names(path: Path, meta: dict[str, str], channels: int
                    ) -> tuple[str, tuple[str, ...]]:
    """The task and class names from the export's metadata, else from the channel count."""
    names = _meta_names(path, meta.get("names"))
    pose = meta.get("task") == "pose" or "kpt_shape" in meta
    if "kpt_shape" in meta and _literal(path, "kpt_shape", meta["kpt_shape"]) != [17, 3]:
        raise InputError(f"onnx model {path}: keypoints {meta['kpt_shape']}, expected "
                         "[17, 3] (COCO-17 with a confidence each)")
    if not meta.get("task") and "kpt_shape" not in meta and names is None:
        pose = channels == BOX_CHANNELS + 1 + KPT_CHANNELS
    if names is None:
        c = channels - BOX_CHANNELS - (KPT_CHANNELS if pose else 0)
        if c < 1:
            raise InputError(f"onnx model {path}: output has {channels} channels, too few for "
                             f"4 box values{' and 51 keypoint values' * pose} and a class")
        names = ("person",) if pose and c == 1 else COCO80 if c == len(COCO80) else \
            tuple(str(i) for i in range(c))
    return ("pose" if pose else "detect"), names


def _meta_names(path: Path, text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    d = _literal(path, "names", text)
    if not isinstance(d, dict) or sorted(d) != list(range(len(d))) or not d:
        raise InputError(f"onnx model {path}: metadata 'names' is {text[:60]!r}, expected "
                         "{0: 'name', 1: ...}")
    return tuple(str(d[i]) for i in range(len(d)))


def _literal(path: Path, key: str, text: str) -> object:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError) as exc:
        raise InputError(f"onnx model {path}: metadata {key!r} is not readable: "
                         f"{text[:60]!r}") from exc


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else type(exc).__name__
