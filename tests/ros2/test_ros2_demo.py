"""``swarm demo --ros2 --ros2-input images``: every sim-to-peer message is a ROS 2 message in
rmw_zenoh's layout, which an independent reader (plain zenoh, rosbags' own typestore and the
repo's .msg files, none of ros2link) decodes; every decision also comes out as WorkerIntent;
and at 0 % loss the decisions are those of the native pixel path (``--detector pixels``)."""

from __future__ import annotations

import json
import re
import subprocess
import threading
import time
from pathlib import Path

import pytest

from tests.peer.procs import PY, ROOT, child_env, free_port

pytestmark = pytest.mark.timeout(240)

MSG_DIR = ROOT / "ros2link" / "msg"
KEY = re.compile(r"^(\d+)/((?:[A-Za-z0-9_]+/)*[A-Za-z0-9_]+)/([A-Za-z0-9_]+)::msg::dds_::"
                 r"([A-Za-z0-9_]+)_/(RIHS01_[0-9a-f]{64})$")
# Both runs: every message waited for (0 % loss, generous deadlines), no frame dropped late on
# a loaded machine, so that both decide every frame from the same inputs.
PEER_ARGS = ["--peer-arg=--deadline-ms=300", "--peer-arg=--vote-deadline-ms=300",
             "--peer-arg=--grace-ms=300", "--peer-arg=--late-frames=15"]


def _reader_store():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    # Ours, and vision_msgs (no rosbags store has it): the repo's .msg files, read as text.
    for path in sorted(MSG_DIR.glob("*/msg/*.msg")):
        types.update(get_types_from_msg(path.read_text(),
                                        f"{path.parent.parent.name}/msg/{path.stem}"))
    store.register(types)
    return store


class Reader:
    """Plain zenoh: every sample on every key, kept raw, decoded afterwards."""

    def __init__(self, port: int) -> None:
        import zenoh

        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps("peer"))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(False))
        conf.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
        conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
        self.session = zenoh.open(conf)
        self.samples: list[tuple[str, bytes, bytes | None]] = []
        self.tokens: set[str] = set()
        self._graph_read = False
        # ROS 2 keys of domain 0, and the native frame key (which must stay silent).
        self.subs = [self.session.declare_subscriber(k, self._on)
                     for k in ("0/**", "swarm/*/sim/*/frame")]

    def _on(self, s) -> None:
        att = s.attachment
        if not self._graph_read and "::Image_/" in str(s.key_expr):
            # The sim is publishing: read the graph (peers and sim) off Zenoh's thread.
            self._graph_read = True
            threading.Timer(0.3, self.graph).start()
        self.samples.append((str(s.key_expr), s.payload.to_bytes(),
                             None if att is None else att.to_bytes()))

    def graph(self) -> None:
        for r in self.session.liveliness().get("@ros2_lv/**", timeout=2.0):
            if r.ok is not None:
                self.tokens.add(str(r.ok.key_expr))

    def close(self) -> None:
        for sub in self.subs:
            sub.undeclare()
        self.session.close()


def _demo(tmp: Path, bank: str, extra: list[str], on_peers_up=None) -> dict:
    port = free_port()
    logs = tmp / "logs"
    argv = [PY, "-m", "swarm_cli.main", "demo", "--robots", "2", "--seconds", "3", "--drop",
            "0", "--seed", "0", "--port", str(port), "--quiet", "--weights", bank,
            "--log-dir", str(logs), "--json", str(tmp / "out.json"), *PEER_ARGS, *extra]
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         env=child_env(), cwd=str(ROOT))
    out: list[str] = []
    try:
        assert p.stdout is not None
        for line in p.stdout:
            out.append(line)
            if line.startswith("peers up") and on_peers_up is not None:
                on_peers_up(port)
        assert p.wait(200) == 0, "".join(out)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(5)
    dec = {}
    for r in ("r1", "r2"):
        for line in (logs / f"{r}.jsonl").read_text().splitlines():
            e = json.loads(line)
            if e.get("event") == "decision":
                dec[r, e["frame"], e["human"]] = (e["pred"], e["mode"], e["n"], e.get("vote"))
    return dec


def test_ros2_demo_is_ros2_on_the_wire_and_decides_as_the_native_path(bank_path, tmp_path):
    reader: list[Reader] = []

    def start_reader(port: int) -> None:
        reader.append(Reader(port))

    (tmp_path / "ros2").mkdir()
    ros = _demo(tmp_path / "ros2", bank_path, ["--ros2", "--ros2-input", "images"],
                start_reader)
    assert reader, "the demo never said its peers were up"
    rd = reader[0]
    samples = list(rd.samples)
    rd.close()
    from ros2link.graph import parse_entity_key

    graph = [parse_entity_key(k) for k in rd.tokens]
    for ns in ("%r1", "%r2"):
        assert any(g["kind"] == "NN" and g["namespace"] == ns and g["node"] == "swarm_peer"
                   for g in graph), rd.tokens
        assert any(g["kind"] == "MP" and g["topic"] == f"{ns}%swarm%intent" for g in graph)
        assert any(g["kind"] == "MP" and g["topic"] == f"{ns}%camera%image_raw"
                   for g in graph), rd.tokens
    store = _reader_store()
    from zenoh import ZBytes
    from zenoh.ext import Int64, UInt8, z_deserialize

    seen: dict[str, int] = {}
    last_seq: dict[str, int] = {}
    intents: dict[tuple, tuple] = {}
    for key, payload, att in samples:
        assert not re.fullmatch(r"swarm/[^/]+/sim/[^/]+/frame", key), key  # no native frame
        if not key[0].isdigit():
            continue
        m = KEY.fullmatch(key)
        assert m, f"not rmw_zenoh's layout: {key}"
        typename = f"{m.group(3)}/msg/{m.group(4)}"
        assert typename in store.fielddefs, key
        assert m.group(5) == store.hash_rihs01(typename), key
        # seq, timestamp, gid: read with zenoh-ext's own deserializer
        seq, ts_ns, gid = z_deserialize(tuple[Int64, Int64, list[UInt8]], ZBytes(att))
        assert len(gid) == 16 and abs(ts_ns / 1e9 - time.time()) < 600, key
        assert seq > last_seq.get(key, 0), key  # increasing, per publisher
        last_seq[key] = seq
        if typename in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
                        "geometry_msgs/msg/PoseStamped", "swarm_msgs/msg/WorkerIntent",
                        "swarm_msgs/msg/ModeChange", "vision_msgs/msg/Detection2DArray"):
            msg = store.deserialize_cdr(payload, typename)  # raises on anything malformed
            if typename == "sensor_msgs/msg/Image":
                assert msg.encoding == "bgr8" and len(msg.data) == msg.height * msg.step
            if typename == "swarm_msgs/msg/WorkerIntent":
                assert msg.mode == "ego" or msg.mode.startswith("collective-")
                assert len(msg.station_probabilities) == 4
                intents[msg.header.frame_id, msg.frame, msg.worker_id] = (
                    msg.predicted_station, msg.mode)
        seen[typename] = seen.get(typename, 0) + 1
    for t in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
              "geometry_msgs/msg/PoseStamped", "swarm_msgs/msg/WorkerIntent",
              "swarm_msgs/msg/ModeChange", "vision_msgs/msg/Detection2DArray"):
        assert seen.get(t, 0) > 0, (t, seen)
    # Every decision went out as a WorkerIntent (the peers count what they publish); what
    # the reader received of them carries the decision's prediction and mode. A loaded
    # machine may drop a few on the way to the reader (a Zenoh put is dropped under
    # congestion by default; the peer does not block its loop on a slow reader).
    for r in ("r1", "r2"):
        summary = _summary(tmp_path / "ros2" / "logs" / f"{r}.jsonl")
        assert summary["ros2"]["sent"]["intent"] == summary["tx"]["decision"], summary
    assert set(intents) <= set(ros) and len(intents) >= 0.8 * len(ros), (len(intents), len(ros))
    # (a robot deciding on a worker it does not see logs no mode of its own for it)
    bad = {k: (v, ros[k]) for k, v in intents.items()
           if v[0] != ros[k][0] or ros[k][1] not in (None, v[1])}
    assert not bad, bad

    (tmp_path / "native").mkdir()
    native = _demo(tmp_path / "native", bank_path, ["--detector", "pixels"])
    assert len(native) >= 40  # of 2 robots x 30 frames
    # A frame one run skipped (late on a loaded machine, or a vote that missed its round)
    # changes every later window of that robot's GRU: compare each robot's decisions up to
    # the first frame that is not decided in both runs. Every decision compared must agree.
    prefix = {r: _complete_prefix(ros, native, r) for r in ("r1", "r2")}
    compared = {k for k in set(ros) & set(native) if k[1] < prefix[k[0]]}
    assert prefix["r1"] >= 10, prefix  # r1 sees the worker: a real stretch of frames
    diff = {k: (ros[k], native[k]) for k in compared if ros[k] != native[k]}
    assert not diff, diff


def _summary(path: Path) -> dict:
    return [e for e in map(json.loads, path.read_text().splitlines())
            if e.get("event") == "summary"][-1]


def _complete_prefix(a: dict, b: dict, robot: str) -> int:
    fa = {f for (r, f, _) in a if r == robot}
    fb = {f for (r, f, _) in b if r == robot}
    k = 0
    while k in fa and k in fb:
        k += 1
    return k
