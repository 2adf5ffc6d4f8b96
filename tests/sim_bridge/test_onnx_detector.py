"""The ONNX detector on small graphs in YOLO's exact output layouts: what comes out of a
detection and a pose export (boxes back in the camera image, classes in the swarm's, scores,
NMS, threshold, keypoints), and every start-up error."""

from __future__ import annotations

import json

import numpy as np
import pytest
from onnx import TensorProto

from sim_bridge.yolo.detector import OnnxDetector, OnnxDetectorConfig
from swarm.classes import ObjectClass
from swarm.detector_spec import parse_detector
from swarm.errors import InputError
from swarm.observation import CameraModel
from tests.sim_bridge.yolo_graphs import (
    BICYCLE,
    CHAIR,
    PERSON,
    TABLE,
    detect_output,
    pose_output,
    write,
)

CAM = CameraModel(268.5, 268.5, 320.0, 240.0, 640, 480, 1.1, 16.0)
POSE = np.array([1.0, 2.0, 0.3])


def _image(w: int = 640, h: int = 480) -> np.ndarray:
    img = np.zeros((h, w, 3), np.uint8)
    img[:, :, 2] = 200  # red in BGR
    return img


def _cam(w: int, h: int) -> CameraModel:
    return CameraModel(268.5, 268.5, w / 2, h / 2, w, h, 1.1, 16.0)


def _detect(det: OnnxDetector, w: int = 640, h: int = 480):
    return det.detect("r1", 7, 0.7, POSE, _cam(w, h), _image(w, h))


def test_detection_export_boxes_classes_scores_nms_and_threshold(tmp_path):
    out = detect_output([
        ((320, 320, 100, 200), PERSON, 0.90),
        ((326, 322, 100, 200), PERSON, 0.80),   # IoU ~0.9 with the first: suppressed
        ((330, 330, 100, 200), CHAIR, 0.70),    # overlaps it too, other class: kept
        ((100, 400, 60, 40), TABLE, 0.26),      # just above the 0.25 threshold
        ((500, 300, 50, 50), PERSON, 0.24),     # just below: dropped
        ((560, 200, 40, 40), BICYCLE, 0.95),    # no swarm class: dropped and counted
    ])
    det = OnnxDetector(write(tmp_path, "det.onnx", out))
    assert (det.model.task, det.model.num_classes, det.model.input_hw) == ("detect", 80,
                                                                           (640, 640))
    obs = _detect(det)
    # A 640x480 image in a 640x640 input: scale 1, 80 px of grey above and below.
    assert obs.classes.tolist() == [int(ObjectClass.HUMAN), int(ObjectClass.CHAIR),
                                    int(ObjectClass.TABLE)]
    np.testing.assert_allclose(obs.boxes_px, [[270, 140, 370, 340], [280, 150, 380, 350],
                                              [70, 300, 130, 340]], atol=1e-3)
    np.testing.assert_allclose(obs.confs, [0.90, 0.70, 0.26], atol=1e-6)
    assert obs.tracks.tolist() == [0, -1, -1]
    assert obs.keypoints == {}
    assert det.dropped == {"bicycle": 1}
    np.testing.assert_allclose(obs.colors, [[200 / 255, 0, 0]] * 3, atol=1e-6)
    # Seen: the person and stations 1, 2 (chair) and 3 (table) of 4 stations + 1 worker.
    assert obs.visibility == pytest.approx(4 / 5)
    assert (obs.robot, obs.frame, obs.t_s) == ("r1", 7, 0.7)
    # A stricter NMS keeps both persons; a higher threshold drops the table.
    loose = OnnxDetector(det.model.path, config=OnnxDetectorConfig(iou_threshold=0.95))
    assert (_detect(loose).classes == int(ObjectClass.HUMAN)).sum() == 2
    strict = OnnxDetector(det.model.path, config=OnnxDetectorConfig(conf_threshold=0.3))
    assert int(ObjectClass.TABLE) not in _detect(strict).classes


def test_boxes_are_unletterboxed_at_another_scale_and_clipped(tmp_path):
    out = detect_output([((320, 320, 200, 100), PERSON, 0.9),
                         ((630, 320, 40, 40), CHAIR, 0.8)])  # reaches past the right edge
    det = OnnxDetector(write(tmp_path, "det.onnx", out))
    # 320x160 image: scale 2 into 640x320, 160 px padding above and below.
    obs = _detect(det, 320, 160)
    np.testing.assert_allclose(obs.boxes_px[0], [110, 55, 210, 105], atol=1e-3)
    np.testing.assert_allclose(obs.boxes_px[1], [305, 70, 319, 90], atol=1e-3)


def test_letterbox_pads_with_grey_and_keeps_the_aspect():
    from sim_bridge.yolo.decode import letterbox

    x, lb = letterbox(_image(320, 160), (640, 640))
    assert x.shape == (1, 3, 640, 640) and x.dtype == np.float32
    assert (lb.scale, lb.pad_x_px, lb.pad_y_px) == (2.0, 0, 160)
    assert np.allclose(x[0, :, :160], 114 / 255) and np.allclose(x[0, :, 480:], 114 / 255)
    # RGB order: the image's red is channel 0.
    assert np.allclose(x[0, 0, 160:480], 200 / 255) and np.allclose(x[0, 2, 160:480], 0)


def test_pose_export_keypoints_come_back_in_image_pixels(tmp_path):
    kp_a = np.stack([np.linspace(280, 360, 17), np.linspace(230, 410, 17),
                     np.linspace(0.1, 0.9, 17)], axis=1)
    kp_b = kp_a + np.array([200, 0, 0])
    out = pose_output([((320, 320, 100, 200), 0.9, kp_a), ((520, 320, 100, 200), 0.6, kp_b),
                       ((322, 321, 100, 200), 0.5, kp_a)])  # duplicate of the first
    det = OnnxDetector(write(tmp_path, "pose.onnx", out,
                             metadata={"task": "pose", "names": "{0: 'person'}",
                                       "kpt_shape": "[17, 3]"}))
    assert det.model.task == "pose"
    obs = _detect(det)
    assert obs.classes.tolist() == [0, 0] and obs.tracks.tolist() == [0, 1]
    np.testing.assert_allclose(obs.confs, [0.9, 0.6], atol=1e-6)
    want_a = kp_a - np.array([0, 80, 0])
    np.testing.assert_allclose(obs.keypoints[0], want_a, atol=1e-3)
    np.testing.assert_allclose(obs.keypoints[1], kp_b - np.array([0, 80, 0]), atol=1e-3)
    # Without metadata the 56 channels alone say it is a pose model.
    bare = OnnxDetector(write(tmp_path, "bare.onnx", out))
    assert bare.model.task == "pose" and bare.model.names == ("person",)
    np.testing.assert_allclose(_detect(bare).keypoints[0], want_a, atol=1e-3)


def test_class_map_by_name_and_by_index(tmp_path):
    out = detect_output([((100, 320, 50, 100), 0, 0.9), ((300, 320, 50, 50), 1, 0.8),
                         ((500, 320, 50, 50), 2, 0.7)], num_classes=3)
    model = write(tmp_path, "f.onnx", out,
                  metadata={"names": "{0: 'worker', 1: 'pallet', 2: 'forklift'}"})
    by_name = tmp_path / "names.json"
    by_name.write_text(json.dumps({"worker": "human", "pallet": "Pallet"}))
    obs = _detect(OnnxDetector.from_spec(f"onnx:{model},{by_name}"))
    assert obs.classes.tolist() == [int(ObjectClass.HUMAN), int(ObjectClass.PALLET)]
    by_index = tmp_path / "index.json"
    by_index.write_text(json.dumps({"0": "human", "2": "cnc_machine"}))
    det = OnnxDetector(model, by_index)
    assert _detect(det).classes.tolist() == [int(ObjectClass.HUMAN),
                                             int(ObjectClass.CNC_MACHINE)]
    assert det.dropped == {"pallet": 1}


def _err(tmp_path, output=None, classes=None, **kw) -> str:
    path = write(tmp_path, "m.onnx", detect_output([((1, 1, 1, 1), 0, 0.5)])
                 if output is None else output, **kw)
    cls = None
    if classes is not None:
        cls = tmp_path / "c.json"
        cls.write_text(classes)
    with pytest.raises(InputError) as e:
        OnnxDetector(path, cls)
    assert "\n" not in str(e.value)
    return str(e.value)


def test_models_of_another_layout_are_refused_at_start(tmp_path):
    one = detect_output([((1, 1, 1, 1), 0, 0.5)])
    assert "expected [1, 4 + C, N]" in _err(tmp_path, one[0])          # rank 2
    assert "expected [1, 4 + C, N]" in _err(tmp_path, one[:, :, :, None])  # rank 4
    assert "84 channels; its 3 classes need 4 + 3 = 7" in _err(
        tmp_path, one, metadata={"names": "{0: 'a', 1: 'b', 2: 'person'}"})
    assert "57 channels; its 1 classes and 17 keypoints need 4 + 1 + 51 = 56" in _err(
        tmp_path, np.zeros((1, 57, 3), np.float32),
        metadata={"kpt_shape": "[17, 3]", "names": "{0: 'person'}"})
    assert "keypoints [5, 2]" in _err(tmp_path, np.zeros((1, 15, 3), np.float32),
                                      metadata={"kpt_shape": "[5, 2]"})
    assert "too few" in _err(tmp_path, np.zeros((1, 4, 3), np.float32))
    assert "expected tensor(float)" in _err(tmp_path, input_type=TensorProto.UINT8)
    assert "expected [1, 3, H, W]" in _err(tmp_path, input_hw=(640,))
    assert "2 inputs" in _err(tmp_path, inputs=2)
    assert "have no 'person'" in _err(tmp_path, np.zeros((1, 9, 3), np.float32))


def test_unreadable_files_are_refused_at_start(tmp_path):
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a model")
    with pytest.raises(InputError, match="onnxruntime cannot load it"):
        OnnxDetector(junk)
    with pytest.raises(InputError, match="no such file"):
        parse_detector(f"onnx:{tmp_path / 'absent.onnx'}")
    with pytest.raises(InputError, match="no such file"):
        parse_detector(f"onnx:{junk},{tmp_path / 'absent.json'}")
    with pytest.raises(InputError, match="no model file"):
        parse_detector("onnx:")
    with pytest.raises(InputError, match="expected geometric"):
        parse_detector("yolo")


def test_bad_class_maps_are_refused_at_start(tmp_path):
    assert "no model class gives human" in _err(tmp_path, classes='{"chair": "chair"}')
    assert "the model has no class 'forklift'" in _err(tmp_path,
                                                       classes='{"forklift": "human"}')
    assert "the model has no class '80'" in _err(tmp_path, classes='{"80": "human"}')
    assert "'robot' is no swarm class" in _err(tmp_path,
                                               classes='{"person": "human", "car": "robot"}')
    assert "not JSON" in _err(tmp_path, classes='{"person": ')
    assert "expected a non-empty JSON object" in _err(tmp_path, classes='["person"]')
    assert "expected a swarm class name" in _err(tmp_path, classes='{"person": 0}')


def test_images_that_disagree_with_the_camera_are_refused(tmp_path):
    det = OnnxDetector(write(tmp_path, "d.onnx", detect_output([((1, 1, 1, 1), 0, 0.5)])))
    with pytest.raises(ValueError, match="camera model says 640x480"):
        det.detect("r1", 0, 0.0, POSE, CAM, _image(320, 240))
    with pytest.raises(ValueError, match="uint8"):
        det.detect("r1", 0, 0.0, POSE, CAM, _image().astype(np.float32))


def test_a_real_sized_conv_export_runs_with_8400_anchors(tmp_path):
    from sim_bridge.yolo.graphs import conv_model, save

    det = OnnxDetector(save(conv_model(), tmp_path / "conv.onnx"))
    raw = det.model.run(np.zeros((1, 3, 640, 640), np.float32))
    assert raw.shape == (84, 8400)
    obs = _detect(det)
    assert len(obs.classes) == len(obs.confs) and (obs.confs >= 0.25).all()


def test_bench_times_every_stage_at_the_default_input(tmp_path):
    from sim_bridge.yolo.bench import bench_onnx

    r = bench_onnx(frames=1, warmup=0)
    assert r["input_px"] == [640, 640] and r["images"] == 2 and r["classes"] == 80
    assert set(r["stages"]) == {"letterbox", "model", "decode_nms"}
    assert all(s["n"] == 2 and s["p50"] > 0 for s in r["stages"].values())
    # The generated model's bias leaves a trained model's handful of candidates, not 8400.
    assert 0 < r["kept_per_image"] < 100


def test_non_finite_outputs_are_dropped_and_counted(tmp_path):
    out = detect_output([((320, 320, 100, 200), PERSON, 0.9), ((100, 320, 50, 50), CHAIR, 0.8),
                         ((500, 320, 50, 50), CHAIR, 0.7)])
    out[0, 0, 1] = np.nan
    out[0, 3, 2] = np.inf
    det = OnnxDetector(write(tmp_path, "nan.onnx", out))
    obs = _detect(det)
    assert obs.classes.tolist() == [int(ObjectClass.HUMAN)] and np.isfinite(obs.boxes_px).all()
    assert det.dropped == {"(non-finite)": 2}


def test_the_peers_image_detector_registry_builds_the_onnx_detector_from_the_flag(tmp_path):
    # swarm peer --ros2-input images --detector onnx:MODEL.onnx runs the same code path.
    from peer.image_detectors import make_image_detector

    path = write(tmp_path, "det.onnx", detect_output([((320, 320, 100, 200), PERSON, 0.9)]))
    detect = make_image_detector(f"onnx:{path}")
    obs = detect("r1", 7, 0.7, POSE, _cam(640, 480), _image())
    assert obs.classes.tolist() == [int(ObjectClass.HUMAN)]
    assert obs.tracks.tolist() == [0]
    with pytest.raises(InputError):
        make_image_detector(f"onnx:{tmp_path / 'missing.onnx'}")
