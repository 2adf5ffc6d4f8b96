"""The identity and localisation options of swarm sim / demo / dataset."""

from __future__ import annotations

import argparse
import json

import pytest

from swarm_cli.main import build_parser, main
from swarm_cli.world_args import WorldOptions, parse_pose_noise, world_options


def _parse(argv: list[str]) -> argparse.Namespace:
    return build_parser(argv).parse_args(argv)


def test_pose_noise_text():
    assert parse_pose_noise("0.10,2") == (0.1, 2.0)
    assert parse_pose_noise(" 0.3 , 0 ") == (0.3, 0.0)
    assert parse_pose_noise("0") == (0.0, 0.0)
    for bad in ("", "0.1", "a,b", "0.1,2,3", "-0.1,2", "0.1,nan", "inf,1"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_pose_noise(bad)


def test_bad_pose_noise_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as info:
        _parse(["sim", "--pose-noise", "0.1"])
    assert info.value.code == 2
    assert "expected M,DEG" in capsys.readouterr().err


def test_defaults_and_flags():
    sim = world_options(_parse(["sim"]))
    assert sim == WorldOptions("anonymous", 0.10, 2.0, False)
    demo = world_options(_parse(["demo"]))
    assert demo == sim  # the peers track and name the workers themselves
    ds = world_options(_parse(["dataset", "--ids", "oracle", "--pose-noise", "0,0",
                               "--same-clothes"]))
    assert ds == WorldOptions("oracle", 0.0, 0.0, True)


def test_demo_passes_the_world_options_to_the_sim():
    from peer.launch import LocalSwarm
    from swarm_cli.camera_args import camera_options
    from swarm_cli.cmd_demo import swarm_spec

    args = _parse(["demo", "--robots", "2", "--ids", "anonymous", "--pose-noise", "0.25,1.5",
                   "--same-clothes"])
    spec = swarm_spec(args, camera_options(args), None)
    assert spec.peer_args[spec.peer_args.index("--identity") + 1] == "track"
    oracle = _parse(["demo", "--ids", "oracle"])
    o_spec = swarm_spec(oracle, camera_options(oracle), None)
    assert o_spec.peer_args[o_spec.peer_args.index("--identity") + 1] == "frame"
    sim = LocalSwarm(spec).sim_argv()
    again = _parse(sim[sim.index("sim"):])
    assert world_options(again) == WorldOptions("anonymous", 0.25, 1.5, True)


def test_sim_builds_the_bridge_config_from_the_flags():
    from sim_bridge.bridge import BridgeConfig

    opts = world_options(_parse(["sim", "--ids", "oracle", "--pose-noise", "0"]))
    cfg = BridgeConfig(**opts.kwargs())
    spec = cfg.episode_spec()
    assert (spec.ids, spec.pose_noise_m, spec.pose_noise_deg) == ("oracle", 0.0, 0.0)
    world = cfg.world()
    assert world.ids == "oracle" and world.pose_noise == (0.0, 0.0)


def test_dataset_records_the_options(tmp_path):
    out = tmp_path / "ds"
    assert main(["dataset", "--scenario", "1", "--episodes", "1", "--seconds", "0.5",
                 "--robots", "2", "--pose-noise", "0.2,1", "--same-clothes", "--workers", "1",
                 "--out", str(out)]) == 0
    spec = json.loads((out / "dataset.json").read_text())["spec"]
    assert spec["pose_noise_m"] == 0.2 and spec["pose_noise_deg"] == 1.0
    assert spec["same_clothes"] is True and spec["ids"] == "anonymous"
