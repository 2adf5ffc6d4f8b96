"""The flood of #21 against a real demo: 2000 well-formed embeddings a second under r2's and
r3's keys. The full run (``swarm demo --drop 0 --seconds 30``, 8 s of flood) is opt-in:

    SWARM_FLOOD_DEMO=1 .venv/bin/python -m pytest tests/peer/test_flood_demo.py -s

and asserts that every robot decides at least 90 % of the frames. The default run is shorter
(12 s, 4 s of flood) and asserts only what does not depend on the machine's speed: the flood
is counted where it should be, nothing crashes, every robot keeps deciding.
"""

from __future__ import annotations

import json
import os
import subprocess

import pytest

from .procs import PY, ROOT, child_env, endpoint, free_port

FULL = os.environ.get("SWARM_FLOOD_DEMO") == "1"
SECONDS, FLOOD_S, START_FRAME = (30, 8, 80) if FULL else (12, 4, 30)

pytestmark = pytest.mark.timeout(300)


def test_flood_under_two_robots_keys_is_shed_and_the_swarm_keeps_deciding(tmp_path, bank_path):
    port = free_port()
    out = tmp_path / "demo.json"
    weights = [] if FULL else ["--weights", bank_path]
    demo = subprocess.Popen([PY, "-m", "swarm_cli.main", "demo", "--drop", "0", "--seconds",
                             str(SECONDS), "--port", str(port), "--quiet", "--json", str(out),
                             *weights],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=child_env(), cwd=str(ROOT))
    flood = subprocess.Popen([PY, "-m", "peer.flood", "--connect", endpoint(port),
                              "--listen", endpoint(0), "--no-multicast-scouting", "--rate",
                              "2000", "--seconds", str(FLOOD_S), "--start-frame",
                              str(START_FRAME), "--wait-s", "200"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=child_env(), cwd=str(ROOT))
    try:
        f_out, f_err = flood.communicate(timeout=280)
        _, d_err = demo.communicate(timeout=280)
    finally:
        for p in (flood, demo):
            if p.poll() is None:
                p.kill()
                p.wait(10)
    assert flood.returncode == 0, f_err
    assert demo.returncode == 0, d_err[-3000:]
    sent = json.loads(f_out.strip().splitlines()[-1])
    summary = json.loads(out.read_text())
    rows = {r["robot"]: r for r in summary["robots"]}
    print(f"\nflood: {sent}")
    for r, row in rows.items():
        print(r, "decided_share", row["decided_share"], "rejected", row["rejected_by_reason"],
              "late", row["late"], "latency_ms", row["latency_ms"])
    assert sent["sent"] >= 0.5 * 2000 * FLOOD_S
    for r in ("r1", "r4"):
        by = rows[r]["rejected_by_reason"]
        assert by.get("flood", 0) + by.get("unannounced", 0) + by.get("overload", 0) \
            >= 0.5 * sent["sent"], (r, by)
    for r in ("r2", "r3"):  # their own keys: someone else publishing there
        assert rows[r]["rejected_by_reason"].get("spoof", 0) >= 0.25 * sent["sent"], rows[r]
    for r, row in rows.items():
        assert row["frames"] > 0, (r, row)
        if FULL:
            assert row["decided_share"] >= 0.9, (r, row)
    assert sent["info"]["polls"] >= 1
    if FULL:  # every robot's info answered every poll during the flood
        assert sent["info"]["min_robots"] == 4, sent
