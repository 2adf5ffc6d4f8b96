"""Two sites of two robots in network namespaces, as a secure fleet: joined, partitioned,
healed (issue #19). Skipped where namespaces cannot be made (not root, no iproute2)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from peer.sites import netns
from peer.sites.run import Phases, site_test
from peer.sites.topology import Sites

ROOT = Path(__file__).resolve().parents[2]
PREFIX = "swsitet"  # apart from a manual deploy/sites-netns.sh run (swsite-*)


def _why_not() -> str | None:
    if os.geteuid() != 0:
        return "network namespaces need root"
    return netns.netns_permitted()


@pytest.fixture
def sites():
    why = _why_not()
    if why:
        pytest.skip(f"cannot make network namespaces here: {why}")
    t = Sites(2, 2, prefix=PREFIX)
    try:
        yield t
    finally:
        netns.down(PREFIX)
        assert netns.namespaces(PREFIX) == []


def _layout(tmp_path) -> str:
    """The shipped floor with the robots placed so that each site sees the worker most of the
    time (in 28 of the first 40 frames both do, seed 0), so that 3 s phases have collectives
    across the two sites to count: by default r3 and r4 see it a fifth of the time or less."""
    raw = json.loads((ROOT / "sim_bridge/layouts/default.json").read_text())
    by_id = {r["id"]: r for r in raw["robots"]}
    raw["robots"] = [dict(by_id[old], id=new)
                     for new, old in (("r1", "r2"), ("r2", "r5"), ("r3", "r1"), ("r4", "r6"))]
    path = tmp_path / "layout.json"
    path.write_text(json.dumps(raw))
    return str(path)


@pytest.mark.timeout(240)
def test_secure_sites_join_partition_heal_and_routers_gate_their_robots(sites, tmp_path):
    report = site_test(sites, tmp_path / "run", Phases(joined_s=3.0, partitioned_s=3.0,
                                                        healed_s=3.0), secure=True,
                       layout=_layout(tmp_path))
    assert report["multicast_isolated"] is True  # no robot saw the other site's without routers
    phases = {p["name"]: p for p in report["phases"]}
    assert list(phases) == ["joined", "partitioned", "healed"]
    assert phases["joined"]["cross_site_decisions"] > 0
    assert phases["partitioned"]["cross_site_decisions"] == 0
    assert phases["partitioned"]["decisions"] > 0  # the sites went on deciding alone
    assert phases["healed"]["cross_site_decisions"] > 0
    assert report["heal_s"] is not None
    spoof = report["spoof"]
    assert spoof["received_own"] > 0  # the path through both routers works for r1's own keys
    assert spoof["received_victim"] == 0  # ... but router 1 refused r1 putting as r3
    assert netns.namespaces(PREFIX) == []  # site_test tore everything down itself
