"""``swarm demo --ros2 --ros2-input images``: every sim-to-peer message is a ROS 2 message in
rmw_zenoh's layout, which an independent reader (plain zenoh, rosbags' own typestore and the
repo's .msg files, none of ros2link) decodes; every decision also comes out as WorkerIntent;
and at 0 % loss the decisions are those of the native pixel path (``--detector pixels``)."""

from __future__ import annotations

import json
import re
import subprocess
import threading
from pathlib import Path

import pytest

from tests.peer.procs import PY, ROOT, child_env, free_port

pytestmark = pytest.mark.timeout(240)

MSG_DIR = ROOT / "ros2link" / "msg" / "swarm_msgs" / "msg"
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
    for name in ("WorkerIntent", "ModeChange"):
        types.update(get_types_from_msg((MSG_DIR / f"{name}.msg").read_text(),
                                        f"swarm_msgs/msg/{name}"))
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
        self.sub = self.session.declare_subscriber("**", self._on)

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
        self.sub.undeclare()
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
    seen: dict[str, int] = {}
    for key, payload, att in samples:
        assert not re.fullmatch(r"swarm/[^/]+/sim/[^/]+/frame", key), key  # no native frame
        if not key[0].isdigit():
            continue
        m = KEY.fullmatch(key)
        assert m, f"not rmw_zenoh's layout: {key}"
        typename = f"{m.group(3)}/msg/{m.group(4)}"
        if typename in store.fielddefs:
            assert m.group(5) == store.hash_rihs01(typename), key
        assert att is not None and len(att) == 32, key  # seq, timestamp, gid
        if typename in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
                        "geometry_msgs/msg/PoseStamped", "swarm_msgs/msg/WorkerIntent",
                        "swarm_msgs/msg/ModeChange"):
            msg = store.deserialize_cdr(payload, typename)  # raises on anything malformed
            if typename == "sensor_msgs/msg/Image":
                assert msg.encoding == "bgr8" and len(msg.data) == msg.height * msg.step
            if typename == "swarm_msgs/msg/WorkerIntent":
                assert msg.mode == "ego" or msg.mode.startswith("collective-")
                assert len(msg.station_probabilities) == 4
        seen[typename] = seen.get(typename, 0) + 1
    for t in ("sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo",
              "geometry_msgs/msg/PoseStamped", "swarm_msgs/msg/WorkerIntent",
              "swarm_msgs/msg/ModeChange"):
        assert seen.get(t, 0) > 0, (t, seen)
    intents = seen["swarm_msgs/msg/WorkerIntent"]
    assert intents >= len(ros) - 2, (intents, len(ros))  # every decision (bar the last ones
    # published after the reader left), as WorkerIntent

    (tmp_path / "native").mkdir()
    native = _demo(tmp_path / "native", bank_path, ["--detector", "pixels"])
    assert len(native) >= 50
    # Whether a robot that does not see a worker decides on it in a frame depends on when the
    # other's vote lands (timing, in both paths); every decision both made must be the same.
    common = set(ros) & set(native)
    assert len(common) >= 0.9 * len(set(ros) | set(native)), (set(ros) ^ set(native))
    diff = {k: (ros[k], native[k]) for k in common if ros[k] != native[k]}
    assert not diff
