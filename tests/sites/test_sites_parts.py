"""The sites' pure parts: topology, configs, the phase metrics (no namespaces needed)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from peer.fleet.zconfig import read_config
from peer.sites import metrics, zconf
from peer.sites.run import make_fleet
from peer.sites.topology import Sites

ROOT = Path(__file__).resolve().parents[2]


def test_topology_blocks_and_addresses():
    t = Sites(3, 4)
    assert t.robots_of(2) == ["r5", "r6", "r7", "r8"]
    assert [t.site_of(r) for r in ("r1", "r4", "r5", "r12")] == [1, 1, 2, 3]
    assert t.robot_ip("r6") == "10.80.2.2" and t.router_bb_ip(3) == "10.78.0.3"
    assert len(set(t.all_ips)) == len(t.all_ips)
    with pytest.raises(KeyError):
        t.site_of("r13")
    with pytest.raises(ValueError):
        Sites(0, 4)


def test_plain_configs_load_and_keep_sites_apart(tmp_path):
    import zenoh

    t = Sites(2, 2)
    paths = zconf.plain_configs(t, tmp_path)
    for p in paths.values():
        zenoh.Config.from_file(str(p))
    robot = read_config(paths["r3"])
    assert robot["connect"]["endpoints"] == ["tcp/10.80.2.254:7447"]
    assert robot["scouting"]["multicast"]["interface"] == "lan0"
    assert robot["scouting"]["gossip"]["enabled"] is False
    router = read_config(paths["site1"])
    assert router["mode"] == "router" and router["connect"]["endpoints"] == ["tcp/10.78.0.2:7447"]
    assert router["scouting"]["gossip"]["enabled"] is False


def test_shipped_site_examples_are_the_generated_shapes(tmp_path):
    import zenoh

    made = zconf.plain_configs(Sites(3, 4), tmp_path)
    for name, member in (("site-router.json5", "site1"), ("site-robot.json5", "r1")):
        ours = read_config(made[member])
        shipped = zenoh.Config.from_file(str(ROOT / "deploy/zenoh" / name))
        for key in ("mode", "listen/endpoints", "connect/endpoints", "connect/retry",
                    "scouting/multicast/enabled", "scouting/gossip/enabled",
                    "transport/link/tx/lease",
                    "transport/link/tx/queue/congestion_control/block/wait_before_close"):
            want = ours
            for part in key.split("/"):
                want = want[part]
            got = json.loads(shipped.get_json(key))
            if isinstance(want, dict):
                got = {k: got[k] for k in want}
            assert got == want, (name, key)


def test_secure_router_is_the_gate_of_its_own_site_only(tmp_path):
    t = Sites(2, 2)
    fleet = make_fleet(t, tmp_path / "fleet")
    folders = zconf.secure_configs(t, fleet, tmp_path / "members")
    gate = read_config(folders["site1"] / "zenoh.json5")
    names = {n for s in gate["access_control"]["subjects"] for n in s["cert_common_names"]}
    assert names == {"r1", "r2", "sim", "watch", "site1", "site2"}  # no robot of site 2
    rules = {r["id"]: r for r in gate["access_control"]["rules"]}
    assert rules["put-r1"]["key_exprs"] == ["swarm/default/robot/r1/**"]
    assert gate["transport"]["link"]["protocols"] == ["tls"]
    assert gate["listen"]["endpoints"] == ["tls/0.0.0.0:7447"]
    robot = read_config(folders["r3"] / "zenoh.json5")
    assert robot["connect"]["endpoints"] == ["tls/10.80.2.254:7447"]
    robot_names = {n for s in robot["access_control"]["subjects"]
                   for n in s["cert_common_names"]}
    assert {"r1", "r4", "site1", "site2"} <= robot_names


def _dec(t, robot, frame, voters, mode="collective-2", seen=True):
    return {"t": t, "robot": robot, "frame": frame, "voters": voters, "mode": mode, "seen": seen}


def test_phase_report_counts_cross_site_and_stalls():
    t = Sites(2, 2)
    truth = [{"frame": f, "ts": 100 + f / 10, "seen": {"r1": [1], "r3": [1]}} for f in range(40)]
    decs = []
    for f in range(40):
        ts = 100 + f / 10 + 0.02
        decs.append(_dec(ts, "r1", f, ["r1", "r3"] if f < 20 else ["r1", "r2"]))
        if not 5 <= f < 20:  # r3 decides nothing for 15 frames it saw: a stall
            decs.append(_dec(ts, "r3", f, ["r3"], mode="ego"))
    w1 = metrics.Window("joined", 100.0, 102.0)
    w2 = metrics.Window("partitioned", 102.0, 104.0)
    rep1 = metrics.phase_report(w1, decs, truth, t.site_of, t.robots, 10.0)
    rep2 = metrics.phase_report(w2, decs, truth, t.site_of, t.robots, 10.0)
    assert rep1["cross_site_decisions"] == 20 and rep2["cross_site_decisions"] == 0
    assert rep1["stalled_robots"] == ["r3"] and rep2["stalled_robots"] == []
    assert rep1["modes"] == {"collective-2": 20, "ego": 5}
    assert rep1["seen_frames_undecided"]["r3"] == 15
    cut_s, heal_s = metrics.cut_and_heal(decs, t.site_of, 101.5, 103.0)
    assert cut_s == pytest.approx(0.42, abs=0.011) and heal_s is None


def test_a_gap_below_one_second_is_no_stall():
    assert not metrics.stalled("r1", list(range(30)), set(range(30)) - set(range(5, 15)), 10)
    assert metrics.stalled("r1", list(range(30)), set(range(30)) - set(range(5, 16)), 10)
    # frames not seen break the run: not deciding what one does not see is no stall
    assert not metrics.stalled("r1", [*range(0, 8), *range(9, 16)], set(), 10)


def test_cross_site_count_can_start_after_the_cut_is_noticed():
    t = Sites(2, 2)
    decs = [_dec(10.1, "r1", 1, ["r1", "r3"]), _dec(11.5, "r1", 15, ["r1", "r2"])]
    w = metrics.Window("partitioned", 10.0, 13.0)
    assert metrics.phase_report(w, decs, [], t.site_of, t.robots, 10.0)[
        "cross_site_decisions"] == 1
    rep = metrics.phase_report(w, decs, [], t.site_of, t.robots, 10.0, cross_from=11.0)
    assert rep["cross_site_decisions"] == 0 and rep["decisions"] == 2


def test_sim_behind_its_schedule():
    truth = [{"frame": f, "ts": 50.0 + f / 10 + (0.5 if f >= 5 else 0.0)} for f in range(10)]
    assert metrics.sim_behind(truth, 10.0) == {"p50": 0.5, "max": 0.5}
    assert metrics.sim_behind([], 10.0) == {"p50": 0.0, "max": 0.0}


def test_membership_settles_when_every_robot_has_its_set():
    ev = {"r1": [{"t": 10.4, "alive": ["r2"]}], "r2": [{"t": 10.2, "alive": ["r1", "r3"]},
                                                       {"t": 10.9, "alive": ["r1"]}]}
    want = {"r1": {"r2"}, "r2": {"r1"}}
    assert metrics.membership_settled(ev, want, 10.0) == 0.9
    assert metrics.membership_settled(ev, {"r1": {"r3"}}, 10.0) is None


def test_scripts_parse_and_the_router_unit_runs_swarm_router():
    import subprocess

    for script in ("sites-netns.sh", "sites-test.sh"):
        subprocess.run(["bash", "-n", str(ROOT / "deploy" / script)], check=True)
    unit = (ROOT / "deploy/systemd/swarm-router.service").read_text()
    assert "swarm router" in unit and "KillSignal=SIGINT" in unit
    sysctl = (ROOT / "deploy/sysctl/90-swarm-router.conf").read_text()
    from peer.sites.netns import ROUTER_TCP_RETRIES2

    assert f"net.ipv4.tcp_retries2 = {ROUTER_TCP_RETRIES2}" in sysctl
