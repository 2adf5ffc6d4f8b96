"""The torch-free bank (.npz): same weights, same decisions, and nothing in it can run code."""

import json

import numpy as np
import pytest

from swarm.bank_arrays import META_KEY, ArrayBank, BankError
from swarm.runtime import RobotPerception


def test_arrays_roundtrip_and_decide_as_the_torch_bank(tmp_path, tiny_bank, episodes):
    path = tmp_path / "bank.npz"
    tiny_bank.to_arrays().save(path)
    arrays = ArrayBank.load(path)
    assert arrays.config == tiny_bank.config
    assert arrays.meta["data"] == "synthetic"
    for k, v in tiny_bank.state_dict().items():
        np.testing.assert_array_equal(arrays.state[k], v.numpy(), err_msg=k)
    ep = episodes["test"][0]
    torch_side = {r: RobotPerception(tiny_bank, r) for r in ep.robots}
    numpy_side = {r: RobotPerception(arrays, r) for r in ep.robots}
    votes = 0
    for f, frame_obs in enumerate(ep.observations()):
        a = {o.robot: torch_side[o.robot].embed(o) for o in frame_obs}
        b = {o.robot: numpy_side[o.robot].embed(o) for o in frame_obs}
        for h in ep.humans:
            for r in ep.robots:
                peers = {q: a[q][h].embedding for q in ep.robots if q != r and h in a[q]}
                va, vb = torch_side[r].decide(h, f, peers), numpy_side[r].decide(h, f, peers)
                assert (va is None) == (vb is None)
                if va is None:
                    continue
                np.testing.assert_array_equal(a[r][h].embedding, b[r][h].embedding)
                assert (va.pred, va.mode, va.conf) == (vb.pred, vb.mode, vb.conf)
                np.testing.assert_array_equal(va.forecast, vb.forecast)
                votes += 1
    assert votes > 50


def _write(path, entries):
    with path.open("wb") as f:
        np.savez(f, **entries)


def test_object_arrays_are_refused_never_unpickled(tmp_path):
    path = tmp_path / "evil.npz"
    head = json.dumps({"format": 1}).encode()
    _write(path, {META_KEY: np.frombuffer(head, np.uint8),
                  "gcn.conv1.weight": np.array([object()], dtype=object)})
    with pytest.raises(BankError, match=r"evil\.npz: not a model bank file"):
        ArrayBank.load(path)


@pytest.mark.parametrize("what", ["no_meta", "bad_json", "missing", "shape", "nan", "bytes"])
def test_files_that_are_no_bank_raise_a_bank_error_naming_them(tmp_path, tiny_bank, what):
    path = tmp_path / "x.npz"
    good = tiny_bank.to_arrays()
    head = {"format": 1, "version": "swarm-bank/1", "config": good.config.to_dict(),
            "cvm": good.cvm, "meta": {}}
    state = dict(good.state)
    meta = np.frombuffer(json.dumps(head).encode(), np.uint8)
    if what == "bytes":
        path.write_bytes(b"not a zip archive")
    else:
        if what == "no_meta":
            meta = None
        elif what == "bad_json":
            meta = np.frombuffer(b"{nope", np.uint8)
        elif what == "missing":
            del state["ego.head.weight"]
        elif what == "shape":
            state["gcn.conv1.weight"] = np.zeros((3, 3), np.float32)
        elif what == "nan":
            state["ego.head.bias"] = state["ego.head.bias"].copy()
            state["ego.head.bias"][0] = np.nan
        _write(path, {**({META_KEY: meta} if meta is not None else {}), **state})
    with pytest.raises(BankError, match=r"x\.npz"):
        ArrayBank.load(path)
