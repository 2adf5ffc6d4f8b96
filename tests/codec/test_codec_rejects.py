"""Mutated payloads and invalid messages raise CodecError with the right reason and message."""

from __future__ import annotations

import math
import struct
from typing import Any

import msgpack
import numpy as np
import pytest
from codec_strategies import FIELDS, MESSAGES, WRONG_TYPES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from codec import (
    EMBEDDING_DIM,
    MAX_PAYLOAD_BYTES,
    REASONS,
    SCHEMA_VERSION,
    CodecError,
    DecisionMsg,
    EmbeddingMsg,
    FrameMsg,
    SeenMsg,
    TruthHuman,
    TruthMsg,
    TruthView,
    VoteMsg,
    decode,
    decode_embedding,
    decode_frame,
    decode_sample,
    decode_truth,
    encode,
)

SETTINGS = settings(max_examples=300, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
CAM = [600.0, 600.0, 320.0, 240.0, 640.0, 480.0, 0.45, 12.0]


def wire(msg: Any) -> dict[str, Any]:
    return msgpack.unpackb(encode(msg), raw=False)


def reject(kind: str, m: object) -> CodecError:
    payload = msgpack.packb(m, use_bin_type=True)
    with pytest.raises(CodecError) as info:
        decode(kind, payload)
    assert info.value.reason in REASONS
    return info.value


def emb_map() -> dict[str, Any]:
    return wire(EmbeddingMsg(robot="r1", human=2, frame=3, ts=4.0,
                             emb=np.zeros(EMBEDDING_DIM), vis=0.5))


def frame_map() -> dict[str, Any]:
    return wire(FrameMsg(
        robot="r1", frame=0, ts=0.0, t=0.0, pose=[0, 0, 0], cam=CAM, cls=[0, 1],
        box=[[0, 0, 1, 1], [2, 2, 3, 3]], conf=[0.5, 0.5], track=[4, -1],
        color=np.zeros((2, 3)), kp={0: np.zeros((17, 3))}, vis=0.5,
    ))


def nan_bin(b: bytes) -> bytes:
    return struct.pack("<f", math.nan) + b[4:]


# --- property: one mutation of one field of a valid message --------------------------------


@st.composite
def mutations(draw: st.DrawFn) -> tuple[str, dict[str, Any], str]:
    """(kind, mutated wire map, expected reason)."""
    kind = draw(st.sampled_from(sorted(MESSAGES)))
    m = wire(draw(MESSAGES[kind]))
    name = draw(st.sampled_from(sorted(FIELDS[kind])))
    wtype = FIELDS[kind][name]
    ops = ["drop", "extra", "wrong_type"]
    if name == "v":
        ops.append("version")
    if wtype == "float":
        ops.append("nonfinite")
    if wtype == "bin":
        ops.append("bin_len")
        if len(m[name]) >= 4:
            ops.append("nan_bin")
    op = draw(st.sampled_from(ops))
    if op == "drop":
        del m[name]
        return kind, m, "schema"
    if op == "extra":
        m[draw(st.sampled_from(["zz", "V", "extra", name + "_"]))] = 0
        return kind, m, "schema"
    if op == "wrong_type":
        m[name] = draw(st.sampled_from(WRONG_TYPES[wtype]))
        return kind, m, "schema"
    if op == "version":
        m[name] = draw(st.sampled_from([0, SCHEMA_VERSION - 1, SCHEMA_VERSION + 1, 99, -1,
                                        2**40]))
        return kind, m, "version"
    if op == "nonfinite":
        m[name] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        return kind, m, "nonfinite"
    if op == "bin_len":
        b = m[name]
        m[name] = draw(st.sampled_from([b + b"\0\0\0\0", b + b"\0", b[:-1] if b else b"\0"]))
        return kind, m, "size"
    m[name] = nan_bin(m[name])
    return kind, m, "nonfinite"


@SETTINGS
@given(mutations())
def test_mutated_payload_rejected_with_reason(case: tuple[str, dict[str, Any], str]) -> None:
    kind, m, reason = case
    err = reject(kind, m)
    assert err.reason == reason, str(err)
    assert str(err).startswith(kind)
    assert "internal" not in str(err)


# --- specific cases and messages -------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "reason", "text"),
    [
        ("vis", 1.5, "range", "embedding.vis: expected float in [0.0, 1.0], got 1.5"),
        ("vis", -0.1, "range", "embedding.vis"),
        ("human", -1, "range", "embedding.human: expected int in [0, 2147483647], got -1"),
        ("human", 2**31, "range", "embedding.human"),
        ("frame", -1, "range", "embedding.frame"),
        ("frame", 2**64 - 1, "range", "embedding.frame"),
        ("ts", -1.0, "range", "embedding.ts"),
        ("robot", "r 1", "range", "embedding.robot: expected an id matching"),
        ("robot", "", "range", "embedding.robot"),
        ("robot", "r" * 33, "range", "embedding.robot"),
        ("robot", "r1\n", "range", "embedding.robot"),
        ("robot", "r/1", "range", "embedding.robot"),
        ("v", SCHEMA_VERSION + 1, "version", f"embedding.v: expected schema version "
         f"{SCHEMA_VERSION}, got {SCHEMA_VERSION + 1}"),
        ("v", 1, "version", f"embedding.v: expected schema version {SCHEMA_VERSION}, got 1"),
        ("v", True, "schema", "embedding.v: expected int, got bool"),
        ("v", 1.0, "schema", "embedding.v: expected int, got float"),
        ("human", True, "schema", "embedding.human: expected int, got bool"),
        ("vis", True, "schema", "embedding.vis: expected float, got bool"),
        ("emb", b"\0" * 508, "size", "embedding.emb: expected 512 bytes (128 float32"),
        ("emb", [0.0] * 128, "schema", "embedding.emb: expected bin, got array"),
        ("emb", nan_bin(b"\0" * 512), "nonfinite", "embedding.emb"),
        ("vis", math.nan, "nonfinite", "embedding.vis: expected a finite float, got nan"),
    ],
)
def test_embedding_field_errors(field: str, value: object, reason: str, text: str) -> None:
    m = emb_map()
    m[field] = value
    err = reject("embedding", m)
    assert err.reason == reason
    assert text in str(err)
    assert err.field is not None and err.field.startswith("embedding.")


def test_wrong_version_reported_before_other_problems() -> None:
    err = reject("embedding", {"v": SCHEMA_VERSION + 1, "something": "else"})
    assert err.reason == "version"


def test_missing_and_unknown_keys_named() -> None:
    m = emb_map()
    del m["emb"]
    assert "missing key(s) ['emb']" in str(reject("embedding", m))
    m = emb_map()
    m["extra"] = 1
    assert "unknown key(s) ['extra']" in str(reject("embedding", m))
    m = emb_map()
    del m["v"]
    err = reject("embedding", m)
    assert err.reason == "schema" and "embedding.v: missing key" in str(err)


def test_duplicate_key_rejected() -> None:
    m = emb_map()
    body = b"".join(msgpack.packb(k) + msgpack.packb(v, use_bin_type=True) for k, v in m.items())
    payload = bytes([0x80 | (len(m) + 1)]) + body + msgpack.packb("vis") + msgpack.packb(0.1)
    with pytest.raises(CodecError) as info:
        decode_embedding(payload)
    assert info.value.reason == "schema" and "duplicate map key 'vis'" in str(info.value)


@pytest.mark.parametrize(
    ("payload", "reason"),
    [
        (b"", "undecodable"),
        (b"\xc1", "undecodable"),
        (b"\x81", "undecodable"),
        (msgpack.packb({1: 2}), "undecodable"),  # non-string map key
        (msgpack.packb({"a": 1}) + b"\x00", "undecodable"),  # trailing bytes
        (msgpack.packb(msgpack.ExtType(5, b"abc")), "undecodable"),
        (b"\xa2\xff\xfe", "undecodable"),  # invalid UTF-8
        (msgpack.packb([1, 2, 3]), "schema"),
        (msgpack.packb(7), "schema"),
        (msgpack.packb(None), "schema"),
        (msgpack.packb({b"v": 1}, use_bin_type=True), "schema"),  # bin key: not a str key
        (msgpack.packb({"v": 1, "emb": b"\0" * (MAX_PAYLOAD_BYTES + 1)}), "size"),
    ],
)
def test_top_level_rejections(payload: bytes, reason: str) -> None:
    with pytest.raises(CodecError) as info:
        decode_embedding(payload)
    assert info.value.reason == reason, str(info.value)


@pytest.mark.parametrize("payload", ["text", None, 12, [b"x"]])
def test_non_bytes_input(payload: object) -> None:
    with pytest.raises(CodecError) as info:
        decode_embedding(payload)  # type: ignore[arg-type]
    assert info.value.reason == "undecodable"


def test_bytearray_and_memoryview_accepted() -> None:
    payload = msgpack.packb(emb_map())
    assert decode_embedding(bytearray(payload)) == decode_embedding(memoryview(payload))


def test_unknown_kind() -> None:
    with pytest.raises(CodecError) as info:
        decode("alive", b"")
    assert info.value.reason == "schema"


@pytest.mark.parametrize(
    ("field", "value", "reason", "text"),
    [
        ("cls", [0, 1, 2], "size", "frame.box: expected 48 bytes"),
        ("cls", [0, 256], "range", "frame.cls[1]: expected int in [0, 255], got 256"),
        ("cls", [0] * 257, "size", "frame.cls: expected at most 256 items"),
        ("track", [4], "size", "frame.track: expected 2 ints, got 1"),
        ("track", [4, -2], "range", "frame.track[1]"),
        ("conf", struct.pack("<2f", 0.5, 1.5), "range", "frame.conf: expected values in [0.0"),
        ("color", struct.pack("<6f", 0, 0, 0, 0, 0, -0.5), "range", "frame.color"),
        ("box", struct.pack("<8f", 5, 0, 1, 1, 2, 2, 3, 3), "range", "frame.box[0]: expected x1"),
        ("cam", struct.pack("<8f", 0, 600, 320, 240, 640, 480, 0.4, 12), "range", "frame.cam.fx"),
        ("cam", struct.pack("<8f", 1, 1, 1, 1, 640.5, 480, 0.4, 12), "range",
         "frame.cam.width_px: expected a whole number"),
        ("cam", struct.pack("<8f", 1, 1, 1, 1, 640, 480, -1, 12), "range",
         "frame.cam.mount_height_m"),
        ("pose", struct.pack("<3f", 0, math.inf, 0), "nonfinite", "frame.pose"),
        ("t", -1.0, "range", "frame.t"),
        ("kp", [{"det": 0, "kp": b"\0" * 200}], "size", "frame.kp[0].kp: expected 204 bytes"),
        ("kp", [{"det": 0}], "schema", "frame.kp[0]: missing key(s) ['kp']"),
        ("kp", [{"det": 0, "kp": b"\0" * 204, "x": 1}], "schema", "frame.kp[0]: unknown"),
        ("kp", [{"human": 0, "kp": b"\0" * 204}], "schema", "frame.kp[0]: missing key(s) ['det']"),
        ("kp", [{"det": -1, "kp": b"\0" * 204}], "range", "frame.kp.det"),
        ("kp", [{"det": 2, "kp": b"\0" * 204}], "range", "frame.kp.det: expected int in [0, 1]"),
        ("kp", [{"det": 1, "kp": b"\0" * 204}], "range",
         "frame.kp.det: expected the row of a person (class 0), got row 1 (class 1)"),
        ("kp", [{"det": True, "kp": b"\0" * 204}], "schema", "frame.kp[0].det: expected int"),
        ("kp", [{"det": 0, "kp": b"\0" * 204}, {"det": 0, "kp": b"\0" * 204}], "range",
         "frame.kp[1].det: expected distinct, increasing det rows, got 0 after 0"),
        ("kp", [{"det": h, "kp": b"\0" * 204} for h in range(17)], "size", "frame.kp"),
        ("kp", [{"det": 0, "kp": struct.pack("<51f", *([0.0] * 50 + [2.0]))}], "range",
         "frame.kp[0]: expected conf in [0, 1]"),
        ("kp", [{"det": 0, "kp": nan_bin(b"\0" * 204)}], "nonfinite", "frame.kp[0]"),
    ],
)
def test_frame_field_errors(field: str, value: object, reason: str, text: str) -> None:
    m = frame_map()
    m[field] = value
    err = reject("frame", m)
    assert err.reason == reason, str(err)
    assert text in str(err), str(err)


def truth_map() -> dict[str, Any]:
    return wire(TruthMsg(frame=1, ts=1.0, humans=(
        TruthHuman(human=1, pos=[0, 0], label=0, future=[1, 2]),
        TruthHuman(human=2, pos=[1, 1], label=3),
    ), views=(TruthView(robot="r1", det=[0, 3], human=[2, 1]), TruthView(robot="r2"))))


@pytest.mark.parametrize(
    ("mutate", "reason", "text"),
    [
        (lambda m: m.update(robot="r1"), "range", "truth.robot: expected 'sim'"),
        (lambda m: m["humans"][1].update(label=4), "range", "truth.humans[1].label"),
        (lambda m: m["humans"][0].update(future=[0] * 51), "size", "truth.humans[0].future"),
        (lambda m: m["humans"][0].update(future=[0, 7]), "range", "truth.humans[0].future[1]"),
        (lambda m: m["humans"][0].update(future=[0, True]), "schema", "future[1]: expected int"),
        (lambda m: m["humans"][1].update(human=1), "range", "expected distinct human ids"),
        (lambda m: m["humans"][0].update(pos=b"\0" * 12), "size", "truth.humans[0].pos"),
        (lambda m: m["humans"][0].update(pos=nan_bin(b"\0" * 8)), "nonfinite",
         "truth.humans[0].pos"),
        (lambda m: m["humans"][0].pop("label"), "schema", "truth.humans[0]: missing"),
        (lambda m: m["humans"].append(3), "schema", "truth.humans[2]: expected map"),
        (lambda m: m.update(humans=[m["humans"][0]] * 65), "size", "truth.humans"),
        (lambda m: m["views"][0].update(det=[2, 1]), "range",
         "truth.views[0].det: expected increasing, distinct rows"),
        (lambda m: m["views"][0].update(det=[1, 1]), "range", "truth.views[0].det"),
        (lambda m: m["views"][0].update(det=[256], human=[1]), "range",
         "truth.views[0].det[0]: expected int in [0, 255]"),
        (lambda m: m["views"][0].update(human=[1]), "size",
         "truth.views[0].human: expected 2 ints, got 1"),
        (lambda m: m["views"][0].update(human=[1, -1]), "range", "truth.views[0].human[1]"),
        (lambda m: m["views"][0].update(robot="bad id"), "range", "truth.views[0].robot"),
        (lambda m: m["views"][1].update(robot="r1"), "range", "expected distinct robots"),
        (lambda m: m["views"][0].pop("human"), "schema", "truth.views[0]: missing"),
        (lambda m: m["views"].append(3), "schema", "truth.views[2]: expected map"),
        (lambda m: m.update(views=[m["views"][0]] * 257), "size", "truth.views"),
        (lambda m: m.pop("views"), "schema", "truth: missing key(s) ['views']"),
    ],
)
def test_truth_errors(mutate: Any, reason: str, text: str) -> None:
    m = truth_map()
    mutate(m)
    err = reject("truth", m)
    assert err.reason == reason, str(err)
    assert text in str(err), str(err)


def vote_map() -> dict[str, Any]:
    return wire(VoteMsg(robot="r1", human=0, frame=0, ts=0.0, pred=0, conf=0.5, vis=0.5,
                        mode="ego", probs=[0.25] * 4))


def decision_map() -> dict[str, Any]:
    return wire(DecisionMsg(robot="r1", human=0, frame=0, ts=0.0, frame_ts=0.0, pred=0,
                            mode="collective-2", n=2, voters=("r1", "r2"), weights=[1, 0, 0, 0]))


@pytest.mark.parametrize(
    ("kind", "field", "value", "reason", "text"),
    [
        ("vote", "pred", 4, "range", "vote.pred"),
        ("vote", "pred", -1, "range", "vote.pred"),
        ("vote", "conf", 1.01, "range", "vote.conf"),
        ("vote", "mode", "collective-1", "range", "vote.mode"),
        ("vote", "mode", "collective-02", "range", "vote.mode"),
        ("vote", "mode", "collective-257", "range", "vote.mode"),
        ("vote", "mode", "Ego", "range", "vote.mode"),
        ("vote", "probs", struct.pack("<4f", 0.5, 0.5, 0.5, 0.0), "range", "summing to 1"),
        ("vote", "probs", struct.pack("<4f", 1.5, -0.5, 0.0, 0.0), "range", "vote.probs"),
        ("decision", "n", 3, "size", "decision.voters: expected n = 3 ids, got 2"),
        ("decision", "n", 0, "range", "decision.n"),
        ("decision", "voters", ["r1", "r1"], "range", "distinct"),
        ("decision", "voters", ["r1", "bad id"], "range", "decision.voters[1]"),
        ("decision", "voters", ["r1", 2], "schema", "decision.voters[1]: expected str, got int"),
        ("decision", "weights", struct.pack("<4f", 1, -1, 0, 0), "range", "decision.weights"),
        ("decision", "mode", "", "range", "decision.mode"),
    ],
)
def test_vote_decision_errors(kind: str, field: str, value: object, reason: str, text: str) -> None:
    m = vote_map() if kind == "vote" else decision_map()
    m[field] = value
    err = reject(kind, m)
    assert err.reason == reason, str(err)
    assert text in str(err), str(err)


def seen3(**kw: Any) -> SeenMsg:
    """A seen message of three humans; ``kw`` replaces fields."""
    fields: dict[str, Any] = {
        "robot": "r2", "frame": 9, "ts": 1.0, "humans": [1, 4, 7], "det": [0, 2, 5],
        "pos": [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]], "vel": np.zeros((3, 2)),
        "std": [0.2, 0.3, 0.4], "app": np.full((3, 3), 0.5), "born": [0, 3, 9], "since": [5, 3, 9]}
    return SeenMsg(**{**fields, **kw})


def seen_map() -> dict[str, Any]:
    return wire(seen3())


@pytest.mark.parametrize(
    ("value", "reason", "text"),
    [
        ([4, 1, 7], "range", "seen.humans: expected sorted, distinct human ids, got [4, 1, 7]"),
        ([1, 1, 7], "range", "sorted, distinct"),
        ([-1, 2, 7], "range", "seen.humans[0]: expected int in [0, 2147483647], got -1"),
        ([1, 2**31, 7], "range", "seen.humans[1]"),
        ([1, True, 7], "schema", "seen.humans[1]: expected int, got bool"),
        ([1, 2.0, 7], "schema", "seen.humans[1]: expected int, got float"),
        (list(range(257)), "size", "seen.humans: expected at most 256 items, got 257"),
        (b"\x01", "schema", "seen.humans: expected array, got bin"),
        (None, "schema", "seen.humans: expected array, got nil"),
    ],
)
def test_seen_errors(value: object, reason: str, text: str) -> None:
    m = seen_map()
    m["humans"] = value
    err = reject("seen", m)
    assert err.reason == reason, str(err)
    assert text in str(err), str(err)


@pytest.mark.parametrize(
    ("field", "value", "reason", "text"),
    [
        ("det", [0, 2], "size", "seen.det: expected 3 ints, got 2"),
        ("det", [0, 2, 2], "range", "seen.det: expected distinct detection rows"),
        ("det", [0, 2, 256], "range", "seen.det[2]: expected int in [0, 255]"),
        ("det", [0, 2, -1], "range", "seen.det[2]"),
        ("det", [0, 2, 1.0], "schema", "seen.det[2]: expected int, got float"),
        ("pos", struct.pack("<5f", *range(5)), "size", "seen.pos: expected 24 bytes"),
        ("pos", nan_bin(struct.pack("<6f", *range(6))), "nonfinite", "seen.pos"),
        ("vel", struct.pack("<6f", 0, 0, 0, math.inf, 0, 0), "nonfinite", "seen.vel"),
        ("vel", [0.0] * 6, "schema", "seen.vel: expected bin, got array"),
        ("std", struct.pack("<3f", 0.2, 0.0, 0.3), "range", "seen.std: expected values > 0"),
        ("std", struct.pack("<3f", 0.2, -1.0, 0.3), "range", "seen.std"),
        ("std", struct.pack("<2f", 0.2, 0.3), "size", "seen.std: expected 12 bytes"),
        ("app", struct.pack("<9f", *([0.5] * 8 + [1.5])), "range", "seen.app: expected values"),
        ("app", struct.pack("<6f", *([0.5] * 6)), "size", "seen.app: expected 36 bytes"),
        ("born", [0, 3], "size", "seen.born: expected 3 ints, got 2"),
        ("born", [0, 3, -1], "range", "seen.born[2]"),
        ("born", [0, 3, 2**64 - 1], "range", "seen.born[2]"),
        ("since", [0, 3], "size", "seen.since: expected 3 ints, got 2"),
        ("since", [0, -3, 1], "range", "seen.since[1]"),
    ],
)
def test_seen_association_field_errors(field: str, value: object, reason: str, text: str) -> None:
    m = seen_map()
    m[field] = value
    err = reject("seen", m)
    assert err.reason == reason, str(err)
    assert text in str(err), str(err)


def test_seen_fields_follow_humans() -> None:
    """Extra humans without their fields, or fields of nobody, are size errors."""
    m = seen_map()
    m["humans"] = [1, 4, 7, 9]
    assert reject("seen", m).reason == "size"
    with pytest.raises(CodecError) as info:
        SeenMsg(robot="r1", frame=0, ts=0.0, humans=[3])
    assert info.value.reason == "size" and "seen.det" in str(info.value)
    with pytest.raises(CodecError) as info:
        seen3(pos=np.zeros(6))
    assert info.value.reason == "size" and "seen.pos: expected shape (3, 2)" in str(info.value)


def test_seen_constructor_validates() -> None:
    with pytest.raises(CodecError) as info:
        seen3(humans=[3, 2, 1])
    assert info.value.reason == "range"
    with pytest.raises(CodecError) as info:
        SeenMsg(robot="r1", frame=0, ts=0.0, humans=np.zeros((2, 2), np.int64))
    assert info.value.reason == "size"
    ok = seen3(humans=np.array([2, 5, 6], np.int32), det=np.array([1, 0, 3], np.int16))
    assert ok.humans.dtype == np.int64 and ok.humans.tolist() == [2, 5, 6]
    assert ok.det.dtype == np.int64 and ok.pos.dtype == np.float32 and ok.pos.shape == (3, 2)
    empty = SeenMsg(robot="r1", frame=0, ts=0.0, humans=[])
    assert empty.pos.shape == (0, 2) and empty.app.shape == (0, 3) and empty.born.shape == (0,)


def test_constructors_validate() -> None:
    emb = np.zeros(EMBEDDING_DIM)
    with pytest.raises(CodecError, match=r"embedding\.emb: expected shape") as info:
        EmbeddingMsg(robot="r1", human=0, frame=0, ts=0.0, emb=np.zeros(127), vis=0)
    assert info.value.reason == "size"
    with pytest.raises(CodecError) as info:
        EmbeddingMsg(robot="r1", human=0, frame=0, ts=0.0, emb=np.full(128, 1e39), vis=0)
    assert info.value.reason == "nonfinite"  # overflows float32
    with pytest.raises(CodecError) as info:
        EmbeddingMsg(robot="r1", human=0, frame=0, ts=0.0, emb=emb.astype(bool), vis=0)
    assert info.value.reason == "schema"
    with pytest.raises(CodecError) as info:
        EmbeddingMsg(robot="r1", human=np.int64(3), frame=0, ts=0.0, emb=emb, vis=np.bool_(1))
    assert info.value.reason == "schema"
    with pytest.raises(CodecError) as info:
        EmbeddingMsg(robot="r1", human=0, frame=0, ts=0.0, emb=emb, vis=0, v=SCHEMA_VERSION + 1)
    assert info.value.reason == "version"
    with pytest.raises(CodecError) as info:
        TruthMsg(frame=0, ts=0.0, humans=({"human": 1},))  # type: ignore[arg-type]
    assert info.value.reason == "schema"
    with pytest.raises(CodecError) as info:
        FrameMsg(robot="r1", frame=0, ts=0.0, t=0.0, pose=[0, 0, 0], cam=CAM, cls=[1.0])
    assert info.value.reason == "schema"
    with pytest.raises(CodecError) as info:
        FrameMsg(robot="r1", frame=0, ts=0.0, t=0.0, pose=[0, 0, 0], cam=CAM, kp={"a": 1})
    assert info.value.reason == "schema"
    ok = EmbeddingMsg(robot="r1", human=np.int64(3), frame=np.uint8(1), ts=np.float32(2),
                      emb=emb, vis=np.float64(0.5))
    assert type(ok.human) is int and type(ok.frame) is int and type(ok.ts) is float


def test_decode_sample_checks_key() -> None:
    payload = msgpack.packb(emb_map())
    assert decode_sample("swarm/default/robot/r1/embedding/2", payload).human == 2
    for key, reason in [
        ("swarm/default/robot/r9/embedding/2", "mismatch"),
        ("swarm/default/robot/r1/embedding/3", "mismatch"),
        ("swarm/default/robot/r1/vote/2", "schema"),
        ("swarm/default/robot/r1/info", "key"),
        ("swarm/default/robot/r1/seen", "schema"),
        ("swarm/default/alive/r1", "key"),
        ("swarm/default/robot/r1/embedding/x", "key"),
    ]:
        with pytest.raises(CodecError) as info:
            decode_sample(key, payload)
        assert info.value.reason == reason, key
    truth = encode(TruthMsg(frame=0, ts=0.0))
    assert decode_truth(truth) == decode_sample("swarm/lab/sim/truth", truth)


def test_frame_with_nan_in_kp_never_reaches_caller() -> None:
    m = frame_map()
    m["kp"][0]["kp"] = nan_bin(m["kp"][0]["kp"])
    with pytest.raises(CodecError):
        decode_frame(msgpack.packb(m))
