"""Bad local input: one line on stderr naming the flag or file, exit status 2, no traceback."""

from __future__ import annotations

import os
import pickle
import socket
import subprocess
from pathlib import Path

import pytest
import torch

from .procs import PY, ROOT, child_env, endpoint, free_port

pytestmark = pytest.mark.timeout(120)

LOOP = ["--no-multicast-scouting", "--listen", endpoint(0)]


def swarm(*argv: str, stdout=subprocess.PIPE, timeout: float = 90) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "swarm_cli.main", *argv], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, timeout=timeout, env=child_env(),
                          cwd=str(ROOT))


def assert_usage_error(res: subprocess.CompletedProcess, *needles: str) -> None:
    err = res.stderr
    assert res.returncode == 2, (res.returncode, err)
    assert "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)
    lines = [ln for ln in err.splitlines() if ln.strip() and "INFO" not in ln]
    assert len(lines) == 1, err


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad")
    out = {"unknown_key": d / "unknown.json5", "bad_mode": d / "mode.json5",
           "malformed": d / "broken.json5", "random": d / "random.pt", "pickle": d / "x.pkl",
           "no_keys": d / "nokeys.pt", "a_file": d / "a_file"}
    out["unknown_key"].write_text('{ mode: "peer", colour: "blue" }')
    out["bad_mode"].write_text('{ mode: "satellite" }')
    out["malformed"].write_text("{ mode: ")
    out["random"].write_bytes(os.urandom(4096))
    out["pickle"].write_bytes(pickle.dumps({"state": object.__name__}, protocol=4))
    torch.save({"format": 1, "meta": {}}, out["no_keys"])
    out["a_file"].write_text("not a directory")
    return out


@pytest.mark.parametrize(("args", "needles"), [
    (["--config", "/nonexistent/zenoh.json5"], ["--config /nonexistent/zenoh.json5",
                                                "no such file"]),
    (["--config", "{unknown_key}"], ["--config", "unknown field `colour`"]),
    (["--config", "{bad_mode}"], ["--config", "unknown variant `satellite`"]),
    (["--config", "{malformed}"], ["--config", "not a valid Zenoh configuration"]),
    (["--weights", "{random}"], ["--weights", "random.pt", "not a model bank file"]),
    (["--weights", "{pickle}"], ["--weights", "x.pkl", "not a model bank file"]),
    (["--weights", "{no_keys}"], ["--weights", "nokeys.pt", "not a usable model bank"]),
    (["--weights", "/nonexistent/bank.pt"], ["--weights /nonexistent/bank.pt", "no such file"]),
    (["--listen", "tcp/127.0.0.1:99999"], ["tcp/127.0.0.1:99999", "invalid port"]),
    (["--listen", "nonsense"], ["--listen nonsense", "Endpoints must be of the form"]),
    (["--connect", "tcp/"], ["--connect tcp/"]),
    (["--lease-ms", "-5"], ["--lease-ms must be at least 100 ms, got -5"]),
    (["--lease-ms", "99"], ["--lease-ms must be at least 100 ms, got 99"]),
    (["--late-frames", "0"], ["--late-frames must be within"]),
    (["--drop", "nan"], ["--drop must be within [0, 1]"]),
    (["--deadline-ms", "-1"], ["--deadline-ms must be within"]),
])
def test_peer_rejects_bad_local_input(files, args, needles):
    args = [a.format(**files) for a in args]
    argv = ["peer", "--robot", "r1", "--no-multicast-scouting"]
    if "--listen" not in args:
        argv += ["--listen", endpoint(0)]
    assert_usage_error(swarm(*argv, *args), *needles)


def test_peer_and_sim_reject_a_busy_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = endpoint(s.getsockname()[1])
        for cmd in (["peer", "--robot", "r1"], ["sim", "--seconds", "1"]):
            res = swarm(*cmd, "--no-multicast-scouting", "--listen", busy)
            assert_usage_error(res, f"--listen {busy}", "Address already in use")


@pytest.mark.parametrize(("args", "needles"), [
    (["--config", "{malformed}"], ["--config", "not a valid Zenoh configuration"]),
    (["--lease-ms", "-5"], ["--lease-ms must be at least 100 ms"]),
    (["--rate", "0"], ["--rate must be > 0"]),
    (["--listen", "nonsense"], ["--listen nonsense"]),
])
def test_sim_rejects_bad_local_input(files, args, needles):
    args = [a.format(**files) for a in args]
    argv = ["sim", "--seconds", "1", "--no-multicast-scouting"]
    if "--listen" not in args:
        argv += ["--listen", endpoint(0)]
    assert_usage_error(swarm(*argv, *args), *needles)


@pytest.mark.parametrize(("args", "needles"), [
    (["--log-dir", "{a_file}/logs"], ["--log-dir", "cannot create it"]),
    (["--log-dir", "{a_file}"], ["--log-dir", "exists and is not a directory"]),
    (["--json", "{a_file}/demo.json"], ["--json", "not a directory"]),
    (["--json", "/"], ["--json /: is a directory"]),
    (["--weights", "/nonexistent/bank.pt"], ["--weights /nonexistent/bank.pt: no such file"]),
    (["--seconds", "-3"], ["--seconds must be > 0"]),
    (["--rate", "0"], ["--rate must be within (0, 10] Hz"]),
    (["--rate", "25"], ["--rate must be within (0, 10] Hz"]),
])
def test_demo_checks_its_outputs_and_flags_before_it_starts(files, args, needles):
    args = [a.format(**files) for a in args]
    res = swarm("demo", "--port", str(free_port()), *args, timeout=60)
    assert_usage_error(res, *needles)
    assert "starting" not in res.stdout  # nothing was started


def test_peer_with_stdout_on_a_full_disk_exits_2(bank_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    with open("/dev/full", "w") as full:
        res = swarm("peer", "--robot", "r1", "--weights", bank_path, "--log-json", *LOOP,
                    stdout=full)
    assert res.returncode == 2, res.stderr
    assert "stdout: cannot write the event stream" in res.stderr
    assert "No space left on device" in res.stderr and "Traceback" not in res.stderr
    assert "Exception ignored" not in res.stderr


def test_demo_with_stdout_on_a_full_disk_exits_2():
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    with open("/dev/full", "w") as full:
        res = swarm("demo", "--port", str(free_port()), "--seconds", "1", stdout=full)
    assert_usage_error(res, "stdout: cannot write: No space left on device")


@pytest.mark.parametrize(("args", "needles"), [
    (["--listen", "tcp/127.0.0.1:99999"], ["tcp/127.0.0.1:99999", "invalid port"]),
    (["--lease-ms", "5"], ["--lease-ms must be at least 100 ms"]),
    (["--config", "/nonexistent/zenoh.json5"], ["--config /nonexistent/zenoh.json5"]),
])
def test_watch_rejects_bad_local_input(args, needles):
    argv = ["watch", "--once", "--no-multicast-scouting"]
    if "--listen" not in args:
        argv += ["--listen", endpoint(0)]
    assert_usage_error(swarm(*argv, *args), *needles)
