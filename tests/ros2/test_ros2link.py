"""rmw_zenoh's layout as ros2link writes it: topic keys, attachment, graph tokens, types."""

from __future__ import annotations

import numpy as np
import pytest

from ros2link import messages as M
from ros2link import types as T
from ros2link.attachment import SIZE, Attachment, decode_attachment
from ros2link.graph import PUBLISHER, NodeIdentity, gid_of, parse_entity_key
from ros2link.keys import parse_topic_key, topic_key


def test_topic_key_is_domain_name_dds_type_and_rihs01_hash():
    key = topic_key(0, "/r1/camera/image_raw", T.IMAGE)
    # The Jazzy hash of sensor_msgs/msg/Image, as rosidl publishes it.
    assert key == ("0/r1/camera/image_raw/sensor_msgs::msg::dds_::Image_/RIHS01_"
                   "d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47")
    parsed = parse_topic_key(key)
    assert (parsed.domain, parsed.topic, parsed.typename) == (0, "/r1/camera/image_raw",
                                                               T.IMAGE)
    with pytest.raises(ValueError):
        parse_topic_key("0/r1/camera/image_raw/sensor_msgs::msg::dds_::Image_/nohash")
    with pytest.raises(ValueError):
        topic_key(300, "/r1/x", T.IMAGE)


def test_attachment_is_two_int64_and_a_16_byte_gid_sequence():
    a = Attachment(7, 1_700_000_000_123_456_789, bytes(range(16)))
    raw = a.encode()
    assert len(raw) == SIZE == 33
    assert raw == ((7).to_bytes(8, "little") + (1_700_000_000_123_456_789).to_bytes(8, "little")
                   + b"\x10" + bytes(range(16)))
    assert decode_attachment(raw) == a
    for bad in (None, raw[:-1], raw + b"x", raw[:16] + b"\x11" + raw[17:]):
        with pytest.raises(ValueError):
            decode_attachment(bad)


def test_graph_tokens_have_rmw_zenohs_chunks():
    ident = NodeIdentity(0, "abc123", "/r1", "swarm_peer")
    assert ident.node_key() == "@ros2_lv/0/abc123/0/0/NN/%/%r1/swarm_peer"
    key = ident.entity_key(3, PUBLISHER, "/r1/swarm/intent", T.WORKER_INTENT)
    parts = parse_entity_key(key)
    assert parts["kind"] == "MP" and parts["topic"] == "%r1%swarm%intent"
    assert parts["type"] == "swarm_msgs::msg::dds_::WorkerIntent_"
    assert parts["hash"] == T.type_hash(T.WORKER_INTENT) and parts["qos"] == "::,10:,:,:,,"
    assert len(gid_of(key)) == 16 and gid_of(key) != gid_of(ident.node_key())


def test_messages_round_trip_and_truncation_is_refused():
    det = M.detections_msg(1.5, "r1/camera", np.array([0, 5]),
                           np.array([[10, 20, 30, 60], [1, 2, 3, 4]]), np.array([0.9, 0.4]),
                           np.array([0, -1]))
    raw = T.serialize(det, T.DETECTION2D_ARRAY)
    back = T.deserialize(raw, T.DETECTION2D_ARRAY)
    d0 = back.detections[0]
    assert (d0.bbox.center.position.x, d0.bbox.size_y, d0.id) == (20.0, 40.0, "0")
    assert back.detections[1].id == "" and M.seconds(back.header.stamp) == 1.5
    with pytest.raises(T.Ros2TypeError):
        T.deserialize(raw[: len(raw) // 2], T.DETECTION2D_ARRAY)
    x, y, yaw = M.planar(T.deserialize(T.serialize(M.pose_msg(0.1, 1.0, -2.0, 3.0),
                                                   T.POSE_STAMPED), T.POSE_STAMPED).pose)
    assert (x, y) == (1.0, -2.0) and yaw == pytest.approx(3.0)
