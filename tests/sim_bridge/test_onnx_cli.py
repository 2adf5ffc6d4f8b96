"""``--detector onnx:MODEL.onnx[,CLASSES.json]`` wherever ``--detector pixels`` goes: the flag
through ``swarm sim`` / ``demo`` / ``peer``, one-line start-up errors (exit 2, before any
network), the sim's frames made by the model, and who its person boxes are (scoring only)."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from codec import decode_frame, decode_truth
from sim_bridge.bridge import BridgeConfig, run_bridge
from sim_bridge.render.renderer import RenderedView
from sim_bridge.yolo.truth import FALSE_PERSON_ID, label_persons
from swarm.classes import ObjectClass
from swarm.observation import CameraModel, FrameObservation
from swarm_cli.camera_args import CameraOptions, camera_options
from swarm_cli.main import build_parser, main
from tests.peer.fakes import RecordingSession
from tests.sim_bridge.yolo_graphs import CHAIR, PERSON, detect_output, write


def _parse(argv: list[str]):
    return build_parser(argv).parse_args(argv)


@pytest.fixture
def model(tmp_path):
    # Input 640x640; the sim's 320x240 images come in at scale 2 with 80 px of padding.
    return write(tmp_path, "coco.onnx", detect_output([((320, 320, 200, 300), PERSON, 0.9),
                                                       ((100, 300, 60, 60), CHAIR, 0.8)]))


def test_the_flag_round_trips_through_the_demo_to_the_sim_and_the_peers(model):
    from peer.launch import LocalSwarm
    from swarm_cli.cmd_demo import swarm_spec

    flag = f"onnx:{model}"
    args = _parse(["demo", "--robots", "2", "--detector", flag, "--noise", "5"])
    cam = camera_options(args)
    assert cam == CameraOptions(flag, 0, 5.0)
    swarm = LocalSwarm(swarm_spec(args, cam, None))
    sim = swarm.sim_argv()
    assert camera_options(_parse(sim[sim.index("sim"):])) == cam
    peer = swarm.peer_argv("r2")
    assert _parse(peer[peer.index("peer"):]).detector == flag


def test_start_up_errors_are_one_line_and_exit_2_before_any_network(tmp_path, model, capsys):
    bad = write(tmp_path, "bad.onnx", np.zeros((1, 84), np.float32))
    assert main(["sim", "--detector", f"onnx:{bad}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("swarm sim: onnx model") and "expected [1, 4 + C, N]" in err
    assert "\n" not in err
    cls = tmp_path / "c.json"
    cls.write_text(json.dumps({"chair": "chair"}))
    assert main(["demo", "--detector", f"onnx:{model},{cls}", "--port", "21002"]) == 2
    err = capsys.readouterr().err.strip()
    assert "no model class gives human" in err and "\n" not in err
    assert main(["peer", "--robot", "r1", "--detector", f"onnx:{tmp_path}/none.onnx"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["sim", "--detector", "yolo"]) == 2
    assert "onnx:MODEL.onnx" in capsys.readouterr().err


def test_the_peer_picks_the_onnx_bank_by_kind(model, caplog):
    from peer.config import PeerConfig
    from peer.perception import RuntimePerception

    flag = f"onnx:{model}"
    assert PeerConfig(robot="r1", detector=flag).detector == flag
    with caplog.at_level("WARNING"):
        v = RuntimePerception("r1", None, detector=flag).versions()
    assert "no bank trained for the onnx detector" in caplog.text
    assert v["detector"] == flag and v["detector_bank"] is False


def test_the_sim_publishes_the_models_detections(model):
    cfg = BridgeConfig(scenario=1, robots=2, seconds=0.03, rate_hz=100.0, lookahead=0,
                       detector=f"onnx:{model}")
    session = RecordingSession()
    assert run_bridge(session, cfg, threading.Event()) == 3
    frames = [decode_frame(p) for k, p in session.sent if k.endswith("/frame")]
    assert len(frames) == 6
    for f in frames:
        assert f.cls.tolist() == [int(ObjectClass.HUMAN), int(ObjectClass.CHAIR)]
        # Back in the 320x240 image: (input - pad) / 2.
        np.testing.assert_allclose(f.box, [[110, 45, 210, 195], [35, 95, 65, 125]], atol=1e-3)
        np.testing.assert_allclose(f.conf, [0.9, 0.8], atol=1e-6)
    truth = [decode_truth(p) for k, p in session.sent if k.endswith("/truth")]
    assert len(truth) == 3 and all(len(t.views) == 2 for t in truth)


def _view(instances: np.ndarray, keys: list[tuple[str, int]]) -> RenderedView:
    cam = CameraModel(100, 100, 10, 10, 20, 20, 1.0, 10.0)
    return RenderedView(np.zeros((20, 20, 3), np.uint8), cam, np.zeros((20, 20), np.uint8),
                        instances, keys)


def test_person_boxes_get_the_worker_whose_pixels_fill_them():
    inst = np.zeros((20, 20), np.uint8)
    inst[2:10, 2:6] = 2    # worker 3
    inst[2:10, 12:16] = 3  # worker 5
    view = _view(inst, [("object", 0), ("human", 3), ("human", 5)])
    kp = np.zeros((17, 3), np.float32)
    obs = FrameObservation(
        robot="r1", frame=0, t_s=0.0, pose=np.zeros(3), camera=view.camera,
        classes=np.array([0, 0, 5, 0]), boxes_px=np.array(
            [[11, 1, 17, 11], [1, 1, 7, 11], [0, 0, 19, 19], [1, 14, 8, 19]], np.float32),
        confs=np.array([0.9, 0.8, 0.7, 0.6], np.float32), tracks=np.array([0, 1, -1, 2]),
        colors=np.zeros((4, 3), np.float32), keypoints={0: kp, 1: kp + 1})
    out = label_persons(obs, view)
    # The last box lies on no worker: a false positive, an id no worker has.
    assert out.tracks.tolist() == [5, 3, -1, FALSE_PERSON_ID + 2]
    assert sorted(out.keypoints) == [3, 5]
    assert (out.keypoints[3] == 1).all() and (out.keypoints[5] == 0).all()
