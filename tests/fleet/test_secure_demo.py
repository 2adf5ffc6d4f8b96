"""``swarm demo --secure`` without DIR: a throwaway fleet, every process a member over TLS."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from tests.peer.procs import PY, ROOT, child_env, free_port

pytestmark = pytest.mark.timeout(150)


def test_short_secure_demo_decides_over_tls(bank_path, tmp_path):
    out = tmp_path / "demo.json"
    port = free_port()
    p = subprocess.run(
        [PY, "-m", "swarm_cli.main", "demo", "--secure", "--robots", "2", "--seconds", "3",
         "--drop", "0.3", "--seed", "2", "--port", str(port), "--weights", bank_path,
         "--json", str(out), "--quiet"],
        capture_output=True, text=True, timeout=140, env=child_env(), cwd=str(ROOT))
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    assert f"r1 on tls/127.0.0.1:{port}" in p.stdout
    fleet = Path(re.search(r"throwaway fleet in (\S+)", p.stdout).group(1))
    assert not fleet.exists()  # deleted at the end
    s = json.loads(out.read_text())
    assert s["frames"] >= 25 and all(v == 0 for v in s["exit_codes"].values())
    for r in s["robots"]:
        assert r["frames"] > 0 and r["rejected"] == 0
    # Both robots heard each other: some frames ran the 2-robot collective model.
    assert any(r["mode_frames"].get("collective-2", 0) > 0 for r in s["robots"])
