"""Plumbing of the camera options: ``--detector``, ``--blur``, ``--noise``, ``--degrade-robots``
through ``swarm sim`` / ``demo`` / ``eval`` / ``peer``, and ``swarm sim --save-images``."""

from __future__ import annotations

import threading

import pytest

from sim_bridge.bridge import BridgeConfig, run_bridge
from sim_bridge.degrade import DegradeConfig
from swarm_cli.camera_args import CameraOptions, camera_options
from swarm_cli.main import build_parser, main


def _parse(argv: list[str]):
    return build_parser(argv).parse_args(argv)


def test_camera_options_validate_and_round_trip_through_argv():
    with pytest.raises(ValueError, match="--detector pixels"):
        CameraOptions(detector="geometric", noise_std_8bit=5.0)
    with pytest.raises(ValueError, match="odd"):
        CameraOptions(detector="pixels", blur_kernel_px=4)
    cam = CameraOptions("pixels", 3, 70.0, ("r1",))
    # What the demo hands to the sim parses back into the same options.
    back = camera_options(_parse(["sim", *cam.argv()]))
    assert back == cam


def test_bad_camera_options_exit_2_before_any_network(capsys):
    assert main(["sim", "--detector", "geometric", "--blur", "3"]) == 2
    assert main(["eval", "scenarios", "--noise", "9"]) == 2
    assert main(["demo", "--blur", "2", "--detector", "pixels"]) == 2
    assert "odd" in capsys.readouterr().err


def test_demo_passes_the_camera_to_the_sim_and_the_detector_to_the_peers():
    from swarm_cli.cmd_demo import swarm_spec

    args = _parse(["demo", "--robots", "2", "--detector", "pixels", "--blur", "3", "--noise",
                   "70", "--degrade-robots", "r1"])
    from peer.launch import LocalSwarm

    swarm = LocalSwarm(swarm_spec(args, camera_options(args), None))
    sim = swarm.sim_argv()
    assert sim[sim.index("--detector") + 1] == "pixels"
    assert camera_options(_parse(sim[sim.index("sim"):])) == CameraOptions(
        "pixels", 3, 70.0, ("r1",))
    peer = swarm.peer_argv("r2")
    assert peer[peer.index("--detector") + 1] == "pixels"
    assert _parse(peer[peer.index("peer"):]).detector == "pixels"


def test_eval_episodes_use_the_chosen_detector_and_damage():
    from swarm_cli.cmd_eval import eval_spec

    args = _parse(["eval", "scenarios", "--robots", "3", "--detector", "pixels", "--noise", "90",
                   "--blur", "3", "--degrade-robots", "r2"])
    spec = eval_spec(args, 2, camera_options(args))
    assert (spec.scenario, spec.robots, spec.detector) == (2, 3, "pixels")
    world = spec.world()
    assert world.pixel_detector is not None
    assert world.rig.damage_of("r2") == DegradeConfig(3, 90.0)
    assert world.rig.damage_of("r1").clean and world.rig.damage_of("r3").clean
    geo = eval_spec(_parse(["eval", "scenarios"]), 1, CameraOptions())
    assert geo.detector == "geometric" and geo.world().rig is None


def test_degrading_a_robot_the_world_lacks_is_refused():
    with pytest.raises(ValueError, match="r5"):
        BridgeConfig(robots=2, detector="pixels", noise_std_8bit=5.0,
                     degrade_robots=("r5",)).world()


def test_peer_reports_its_detector_and_falls_back_to_the_default_bank(caplog):
    from peer.config import PeerConfig
    from peer.perception import RuntimePerception
    from swarm.bundle import default_weights_path, detector_weights_path

    with pytest.raises(ValueError, match="detector"):
        PeerConfig(robot="r1", detector="lidar")
    path, own = detector_weights_path("pixels")
    assert (path, own) == (default_weights_path(), False)  # no pixels.pt shipped
    with caplog.at_level("WARNING"):
        rp = RuntimePerception("r1", None, detector="pixels")
    assert "no bank trained for the pixels detector" in caplog.text
    v = rp.versions()
    assert v["detector"] == "pixels" and v["detector_bank"] is False
    assert v["weights"] == "default.npz"  # the torch-free arrays of default.pt


class _Pub:
    def __init__(self, sent: list) -> None:
        self.sent = sent

    def put(self, payload: bytes) -> None:
        self.sent.append(payload)

    def undeclare(self) -> None:
        pass


class _Session:
    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def declare_publisher(self, key: str, express: bool = False) -> _Pub:
        return _Pub(self.sent)


def test_sim_saves_every_nth_frame_of_every_robot_up_to_the_cap(tmp_path):
    cfg = BridgeConfig(scenario=1, robots=2, seconds=0.25, rate_hz=100.0, lookahead=0,
                       save_images_dir=str(tmp_path), save_every=10, save_max=4)
    session = _Session()
    n = run_bridge(session, cfg, threading.Event())
    assert n == 25 and len(session.sent) == 25 * 3  # 2 frames + truth per tick
    saved = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.png"))
    # Frames 0 and 10 of both robots; frame 20 would pass the cap of 4.
    assert saved == ["r1/frame_000000.png", "r1/frame_000010.png", "r2/frame_000000.png",
                     "r2/frame_000010.png"]


def test_eval_detection_reports_recall_and_failures_rise_with_damage(tmp_path, capsys):
    import json

    out = tmp_path / "det.json"
    assert main(["eval", "detection", "--episodes", "1", "--seconds", "3", "--robots", "2",
                 "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert len(rows) == 4 and "recall vs geometric" in capsys.readouterr().out
    fails = [r["failed_detections"] for r in rows]
    assert fails[-1] > fails[0]
    assert all(set(r) >= {"recall_vs_geometric", "human_detection_rate"} for r in rows)
