"""deploy/zenoh/secure-*.json5 are what ``swarm fleet init`` writes (they do not drift)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from peer.fleet.store import FleetSpec, init_fleet
from peer.fleet.zconfig import read_config
from tests.peer.procs import ROOT

ROBOTS = ["r1", "r2", "r3", "r4"]
LAN = FleetSpec(ips=("10.77.0.1", "10.77.0.2", "10.77.0.3", "10.77.0.4"),
                install_dir="/etc/swarm/fleet")
ROUTED = FleetSpec(dns=("router.site-a.example", "localhost"),
                   connect=("tls/router.site-a.example:7447",), install_dir="/etc/swarm/fleet")


@pytest.mark.parametrize(("example", "spec", "routers", "member"), [
    ("secure-lan.json5", LAN, [], "r1"),
    ("secure-router-peer.json5", ROUTED, ["site-a"], "r1"),
    ("secure-router.json5", ROUTED, ["site-a"], "site-a"),
])
def test_example_is_what_the_tool_writes(tmp_path: Path, example, spec, routers, member):
    init_fleet(tmp_path / "f", ROBOTS, spec, routers=routers)
    made = read_config(tmp_path / "f" / member / "zenoh.json5")
    shipped = read_config(ROOT / "deploy" / "zenoh" / example)
    assert json.dumps(shipped, sort_keys=True) == json.dumps(made, sort_keys=True)
    tls = shipped["transport"]["link"]["tls"]
    assert tls["listen_certificate"] == f"/etc/swarm/fleet/{member}/cert.pem"
