"""Small ONNX graphs in YOLO's exact input and output layouts, made with ``onnx.helper``.

No real YOLO model ships with the repo and none is downloaded: the tests feed the detector
graphs whose output is a tensor they choose (``constant_model``), and ``swarm bench`` times it
on a small strided-conv network with YOLO's 640-input anchor grid (``conv_model``: 80x80 +
40x40 + 20x20 = 8400 anchors), so that pre- and post-processing run at their real size.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 17


def constant_model(output: np.ndarray, input_hw: tuple[int, int] = (640, 640),
                   metadata: dict[str, str] | None = None,
                   input_type: int = TensorProto.FLOAT, inputs: int = 1) -> onnx.ModelProto:
    """A model whose output is ``output`` whatever the image (plus 0 x the image's mean, so that
    the image is an input it really reads)."""
    out = np.asarray(output, dtype=np.float32)
    names = [f"images{i or ''}" for i in range(inputs)]
    ins = [helper.make_tensor_value_info(n, input_type, [1, 3, *input_hw]) for n in names]
    nodes = [helper.make_node("Cast", [names[0]], ["x"], to=TensorProto.FLOAT),
             helper.make_node("ReduceMean", ["x"], ["m"], keepdims=0),
             helper.make_node("Mul", ["m", "zero"], ["z"]),
             helper.make_node("Add", ["const", "z"], ["output0"])]
    inits = [numpy_helper.from_array(out, "const"),
             numpy_helper.from_array(np.zeros((), np.float32), "zero")]
    graph = helper.make_graph(nodes, "constant_yolo", ins,
                              [helper.make_tensor_value_info("output0", TensorProto.FLOAT,
                                                             list(out.shape))], inits)
    return _model(graph, metadata)


def conv_model(num_classes: int = 80, input_px: int = 640, seed: int = 0,
               pose: bool = False, class_bias: float = 0.0) -> onnx.ModelProto:
    """A small random conv net with YOLO's strides 8 / 16 / 32 and output [1, 4 + C, N]:
    sigmoid outputs, box channels scaled to input pixels, class logits shifted by
    ``class_bias`` (a negative one makes most anchors score near 0, as a trained model's do)."""
    rng = np.random.default_rng(seed)
    channels = 4 + num_classes + (51 if pose else 0)
    nodes, inits = [], []

    def conv(x: str, cin: int, cout: int, k: int, stride: int, name: str) -> str:
        w = rng.normal(0, (2.0 / (cin * k * k)) ** 0.5, (cout, cin, k, k)).astype(np.float32)
        inits.append(numpy_helper.from_array(w, f"{name}_w"))
        inits.append(numpy_helper.from_array(np.zeros(cout, np.float32), f"{name}_b"))
        nodes.append(helper.make_node("Conv", [x, f"{name}_w", f"{name}_b"], [f"{name}_c"],
                                      kernel_shape=[k, k], strides=[stride, stride],
                                      pads=[k // 2] * 4))
        nodes.append(helper.make_node("Relu", [f"{name}_c"], [name]))
        return name

    x = conv("images", 3, 16, 3, 2, "s2")
    x = conv(x, 16, 32, 3, 2, "s4")
    p3 = conv(x, 32, 64, 3, 2, "p3")
    p4 = conv(p3, 64, 64, 3, 2, "p4")
    p5 = conv(p4, 64, 64, 3, 2, "p5")
    scale = np.r_[np.full(4, float(input_px)), np.ones(num_classes),
                  np.tile([float(input_px), float(input_px), 1.0], 17 if pose else 0)]
    bias = np.r_[np.zeros(4), np.full(num_classes, class_bias), np.zeros(51 if pose else 0)]
    inits.append(numpy_helper.from_array(scale.astype(np.float32).reshape(1, -1, 1), "scale"))
    inits.append(numpy_helper.from_array(bias.astype(np.float32).reshape(1, -1, 1), "bias"))
    inits.append(numpy_helper.from_array(np.array([1, channels, -1], np.int64), "shape"))
    flat = []
    for p in (p3, p4, p5):
        w = rng.normal(0, 0.5, (channels, 64, 1, 1)).astype(np.float32)
        inits.append(numpy_helper.from_array(w, f"{p}_hw"))
        nodes.append(helper.make_node("Conv", [p, f"{p}_hw"], [f"{p}_h"], kernel_shape=[1, 1]))
        nodes.append(helper.make_node("Reshape", [f"{p}_h", "shape"], [f"{p}_f"]))
        flat.append(f"{p}_f")
    nodes.append(helper.make_node("Concat", flat, ["cat"], axis=2))
    nodes.append(helper.make_node("Add", ["cat", "bias"], ["shifted"]))
    nodes.append(helper.make_node("Sigmoid", ["shifted"], ["sig"]))
    nodes.append(helper.make_node("Mul", ["sig", "scale"], ["output0"]))
    n = sum((input_px // s) ** 2 for s in (8, 16, 32))
    graph = helper.make_graph(
        nodes, "conv_yolo",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, input_px, input_px])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, channels, n])], inits)
    meta = {"task": "pose" if pose else "detect", "imgsz": f"[{input_px}, {input_px}]"}
    if pose:
        meta.update(names="{0: 'person'}", kpt_shape="[17, 3]")
    return _model(graph, meta)


def save(model: onnx.ModelProto, path: Path) -> Path:
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return Path(path)


def _model(graph: onnx.GraphProto, metadata: dict[str, str] | None) -> onnx.ModelProto:
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)])
    # An IR version every onnxruntime of the last years reads.
    m.ir_version = 8
    for k, v in (metadata or {}).items():
        m.metadata_props.append(onnx.StringStringEntryProto(key=k, value=v))
    return m
