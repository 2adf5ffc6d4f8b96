"""Item 4 of issue #15: every bad fleet input stops the command before any session opens,
with one line that names the file and the problem, and exit status 2."""

from __future__ import annotations

import datetime as dt
import select
import shutil
import socket
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from peer.fleet import certs
from peer.fleet.runtime import resolve_member
from peer.fleet.store import FleetError
from tests.peer.procs import ROOT, child_env


def _reissue(fleet_dir: Path, member: str, cn: str | None = None, days: int = 10,
             now: dt.datetime | None = None, ca_dir: Path | None = None) -> None:
    """Replace a member's certificate and key (CN ``cn``, signed by ``ca_dir``'s CA)."""
    ca_dir = ca_dir or fleet_dir
    ca = certs.load_issued(ca_dir / "ca.pem", ca_dir / "ca-key.pem")
    issued = certs.issue_member(ca, cn or member, certs.Sans(), days, now=now)
    certs.write_public(fleet_dir / member / "cert.pem", certs.cert_pem(issued.cert))
    certs.write_private(fleet_dir / member / "key.pem", certs.key_pem(issued.key))


NOW = dt.datetime.now(dt.UTC)

# name -> (break the fleet, --robot, what the line must say, the file it must name)
Breaker = Callable[[Path, Path], None]
CASES: dict[str, tuple[Breaker, str | None, str, str]] = {
    "missing key": (lambda d, o: (d / "r3" / "key.pem").unlink(), "r3",
                    "private key file is missing", "r3/key.pem"),
    "missing CA": (lambda d, o: (d / "ca.pem").unlink(), "r3",
                   "CA certificate file is missing", "ca.pem"),
    "missing config": (lambda d, o: (d / "r3" / "zenoh.json5").unlink(), "r3",
                       "is not in the fleet", "r3"),
    "unreadable certificate": (lambda d, o: ((d / "r3" / "cert.pem").unlink(),
                                             (d / "r3" / "cert.pem").mkdir()), "r3",
                               "certificate file is a directory", "r3/cert.pem"),
    "garbage certificate": (lambda d, o: (d / "r3" / "cert.pem").write_text("hello"), "r3",
                            "not a PEM certificate", "r3/cert.pem"),
    "garbage config": (lambda d, o: (d / "r3" / "zenoh.json5").write_text("{ nope"), "r3",
                       "not a valid Zenoh config", "r3/zenoh.json5"),
    "key of another member": (lambda d, o: shutil.copy(d / "r2" / "key.pem",
                                                       d / "r3" / "key.pem"), "r3",
                              "private key does not match the certificate", "r3/key.pem"),
    "expired certificate": (lambda d, o: _reissue(d, "r3", days=10,
                                                  now=NOW - dt.timedelta(days=30)), "r3",
                            "certificate expired on", "r3/cert.pem"),
    "not yet valid": (lambda d, o: _reissue(d, "r3", now=NOW + dt.timedelta(days=3)), "r3",
                      "certificate not valid before", "r3/cert.pem"),
    "another CA": (lambda d, o: _reissue(d, "r3", ca_dir=o), "r3",
                   "not issued by the fleet CA", "r3/cert.pem"),
    "not in the fleet": (lambda d, o: None, "r9", "member 'r9' is not in the fleet", "r9"),
    "--robot disagrees": (lambda d, o: (shutil.copy(d / "r2" / "cert.pem", d / "r3"),
                                        shutil.copy(d / "r2" / "key.pem", d / "r3")), "r3",
                          "certificate is for member 'r2', not 'r3'", "r3/cert.pem"),
    "enrolled by the CA, not in the policy": (lambda d, o: _reissue(d, "r3", cn="r9"), None,
                                              "member 'r9' is not in the fleet",
                                              "r3/cert.pem"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_resolve_member_names_the_file_and_the_problem(case, fleet_dir, other_fleet_dir):
    breaker, robot, words, where = CASES[case]
    breaker(fleet_dir, other_fleet_dir)
    # The last case runs from the member's own folder: its certificate says who it is.
    target = fleet_dir / "r3" if robot is None else fleet_dir
    with pytest.raises(FleetError) as err:
        resolve_member(target, robot, "robot")
    msg = str(err.value)
    assert words in msg and str(fleet_dir / where) in msg and "\n" not in msg


def test_the_right_member_passes(fleet_dir):
    assert resolve_member(fleet_dir, "r3", "robot").id == "r3"
    assert resolve_member(fleet_dir / "r2", None, "robot").id == "r2"
    assert resolve_member(fleet_dir, None, "sim").id == "sim"
    with pytest.raises(FleetError, match="name the one to run with --robot"):
        resolve_member(fleet_dir, None, "robot")
    with pytest.raises(FleetError, match="certificate is for member 'watch', not 'sim'"):
        resolve_member(fleet_dir / "watch", None, "sim")
    with pytest.raises(FleetError, match="'sim' is not a robot"):
        resolve_member(fleet_dir / "sim", None, "robot")


# -- the commands: exit 2, one line, and no connection attempted -------------------------------


def _run(argv: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarm_cli.main", *argv], capture_output=True,
                          text=True, timeout=60, env=child_env(), cwd=str(ROOT))


@pytest.fixture
def listener():
    """A TCP socket where the command is told to connect: nothing may knock."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(4)
    yield f"tls/127.0.0.1:{s.getsockname()[1]}", s
    s.close()


def _no_knock(sock: socket.socket) -> bool:
    return not select.select([sock], [], [], 0)[0]


COMMANDS = {
    "peer": (["peer", "--robot", "r3"], "r3", "key.pem"),
    "sim": (["sim", "--seconds", "1"], "sim", "key.pem"),
    "watch": (["watch", "--once"], "watch", "key.pem"),
}


@pytest.mark.parametrize("cmd", list(COMMANDS))
def test_commands_stop_before_any_session(cmd, fleet_dir, listener):
    argv, member, victim = COMMANDS[cmd]
    shutil.copy(fleet_dir / "r1" / "key.pem", fleet_dir / member / victim)
    ep, sock = listener
    r = _run([*argv, "--secure", str(fleet_dir), "--no-multicast-scouting", "--connect", ep])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, r.stderr
    assert len(lines) == 1, r.stderr
    assert str(fleet_dir / member / victim) in lines[0]
    assert "does not match the certificate" in lines[0]
    assert _no_knock(sock)


def test_plain_endpoints_are_refused_with_secure(fleet_dir, listener):
    ep, sock = listener
    r = _run(["peer", "--secure", str(fleet_dir), "--robot", "r1",
              "--connect", ep.replace("tls/", "tcp/")])
    assert r.returncode == 2 and "is not TLS" in r.stderr and _no_knock(sock)


def test_demo_checks_every_member_before_starting(fleet_dir, tmp_path):
    (fleet_dir / "r4" / "cert.pem").unlink()
    r = _run(["demo", "--secure", str(fleet_dir), "--seconds", "1", "--port", "1"])
    assert r.returncode == 2
    assert f"{fleet_dir / 'r4' / 'cert.pem'}: certificate file is missing" in r.stderr
    assert "starting" not in r.stdout


def test_a_key_readable_by_others_is_warned_about(fleet_dir, caplog):
    key = fleet_dir / "r3" / "key.pem"
    key.chmod(0o644)
    with caplog.at_level("WARNING", logger="peer.fleet.check"):
        assert resolve_member(fleet_dir, "r3", "robot").id == "r3"
    assert any(str(key) in r.getMessage() and "chmod 600" in r.getMessage()
               for r in caplog.records)
