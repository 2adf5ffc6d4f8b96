"""``swarm sim`` for sites: each site's robots' frames on that site's own session, and the
truth log a sites run scores stalls with."""

from __future__ import annotations

import io
import json
import threading

import pytest

from codec import decode
from sim_bridge.bridge import BridgeConfig, run_bridge
from swarm_cli.cmd_sim import site_connect, truth_writer
from tests.peer.fakes import RecordingSession


def test_frames_go_on_their_sites_session_and_truth_is_logged():
    main, site2 = RecordingSession(), RecordingSession()
    out = io.StringIO()
    cfg = BridgeConfig(scenario=1, robots=4, seconds=0.1, rate_hz=100.0, lookahead=0)
    n = run_bridge(main, cfg, threading.Event(), robot_sessions={"r3": site2, "r4": site2},
                   on_truth=truth_writer(out))
    assert n == 10
    assert {k for k, _ in site2.sent} == {"swarm/default/sim/r3/frame",
                                          "swarm/default/sim/r4/frame"}
    assert {k for k, _ in main.sent} == {"swarm/default/sim/r1/frame",
                                         "swarm/default/sim/r2/frame", "swarm/default/sim/truth"}
    lines = [json.loads(x) for x in out.getvalue().splitlines()]
    assert [x["frame"] for x in lines] == list(range(10))
    truths = [decode("truth", p) for k, p in main.sent if k.endswith("/truth")]
    for line, tm in zip(lines, truths, strict=True):
        assert line["seen"] == {v.robot: sorted({int(h) for h in v.human}) for v in tm.views}


def test_site_connect_parses_and_names_what_is_wrong():
    assert site_connect("r1,r2=tcp/10.79.1.1:7447") == (["r1", "r2"], "tcp/10.79.1.1:7447")
    for bad in ("r1,r2", "=tcp/1.2.3.4:7447", "r1=nowhere"):
        with pytest.raises(ValueError, match="--site-connect"):
            site_connect(bad)
