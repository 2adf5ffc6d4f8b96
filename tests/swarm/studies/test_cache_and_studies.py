import json
import pickle

import pytest
import torch

from swarm.config import BankConfig
from swarm.studies import cache
from swarm.studies.cache import CacheError, Variant, get_bank
from swarm.studies.registry import STUDIES
from tests.swarm.conftest import TINY
from tests.swarm.synth import make_episode


class Evil:
    def __reduce__(self):
        return (print, ("unpickled!",))


def test_cache_round_trips_and_refuses_pickled_objects(ctx, tiny_bank):
    calls = []

    def trainer(train, val, config, tcfg, meta):
        calls.append((len(train), len(val), meta["variant"]))
        return tiny_bank

    ctx.train = type(ctx.train)(episodes=3, budget_s=5.0)
    v = Variant("tiny", TINY, robots=3)
    first = get_bank(ctx, v, trainer)
    again = get_bank(ctx, v, trainer)
    assert calls == [(2, 1, "tiny")]  # trained once, on 2 train + 1 val episodes
    for k, t in first.state_dict().items():
        assert torch.equal(t, again.state_dict()[k])
    assert v.path(ctx).exists()
    # Another config or budget is another key.
    assert Variant("tiny", BankConfig(n_max=3), robots=3).key(ctx) != v.key(ctx)
    v.path(ctx).write_bytes(pickle.dumps({"format": 1, "x": Evil()}))
    with pytest.raises(CacheError, match="delete it"):
        get_bank(ctx, v, trainer)
    torch.save({"x": Evil()}, v.path(ctx))
    with pytest.raises(CacheError):
        get_bank(ctx, v, trainer)


EXPECTED_KEYS = {
    "robots": {"robot", "gnn", "ego_t", "ego_h", "collective_t", "collective_h", "consensus"},
    "errors": {"since_s", "samples", "gnn", "ego_t", "collective_t", "cvm"},
    "loss": {"model", "drop", "samples", "acc"},
    "count": {"robots", "ego_t", "collective_t", "consensus", "consensus_r1", "coverage",
              "consensus_decided"},
    "window": {"seconds", "ego_t", "collective_t", "collective_h"},
    "frames": {"frames", "ego_t", "collective_t", "collective_h"},
    "humans": {"robot", "model", "human", "colour", "acc"},
    # The tiny bank's n_max is 3.
    "crowd": {"rule", "drop", "collective_3_samples", "collective_3", "consensus_samples",
              "consensus"},
    "noise": {"blur", "noise", "ego_robot", "frames", "failed_detections",
              "human_detection_rate", "detection_conf", "mean_nodes", "gnn", "ego", "ego_conf",
              "consensus", "gnn_seen", "ego_seen", "vote", "consensus_covered",
              "peers_human_detection_rate", "level"},
}


def synthetic_levels(cfg, seed: int) -> list:
    """The noise study's LevelSource on synthetic episodes: the same episode at every level."""
    return [make_episode(seed=seed % 1000, robots=cfg.robots) for _ in cfg.levels]


@pytest.mark.parametrize("name", list(STUDIES))
def test_every_study_writes_its_json_shape(name, ctx, fast_training):
    ctx.train = type(ctx.train)(episodes=2, budget_s=1.0)
    ctx.options = {"max_robots": 3, "window": (1.0, 2.0), "frames": (3, 10),
                   "drop": (0.0, 0.5), "scenarios": (1, 2, 3), "crowd_robots": 5,
                   "noise_episodes": 1, "workers": 1}
    ctx.sources = {"noise_levels": synthetic_levels}
    res = STUDIES[name](ctx)
    payload = json.loads(json.dumps(res.payload))  # JSON-serialisable
    assert res.markdown.count("|") > 8
    if name == "correlation":
        for k in ("visibility", "confidence"):
            assert set(payload[k]) == {"rho", "p"}
        return
    rows = payload["rows"]
    assert rows and all(set(r) == EXPECTED_KEYS[name] for r in rows)
    if name == "loss":
        assert {r["model"] for r in rows} == {"gnn", "ego", "collective-2", "collective-3",
                                              "consensus"}
        assert all((r["acc"] is None) == (r["samples"] == 0) for r in rows)
    if name == "crowd":  # 5 robots: 4 peers for a 3-robot model, where the rules differ
        assert [(r["rule"], r["drop"]) for r in rows] == [("all", 0.0), ("best", 0.0),
                                                         ("all", 0.3), ("best", 0.3)]
    if name == "errors":
        assert sum(r["samples"] for r in rows) == sum(v["samples"]
                                                      for v in payload["split"].values())
    if name == "robots":
        assert rows[-1]["robot"] == "overall"
        assert len(payload["confusion"]["ego"]) == 4
    if name == "count":
        assert [r["robots"] for r in rows] == [1, 2, 3] and rows[0]["collective_t"] is None
        cov = [r["coverage"] for r in rows]
        assert cov == sorted(cov)  # more robots never see less of the hall
        assert all(r["consensus"] <= r["coverage"] for r in rows)
        # With one robot, its own frames are exactly the covered ones.
        assert rows[0]["consensus_r1"] == pytest.approx(rows[0]["consensus_decided"])
        assert rows[0]["consensus"] == pytest.approx(rows[0]["consensus_decided"] * cov[0])
    for f in res.figures:
        assert f.stat().st_size > 1000
    if name in ("count", "window", "frames", "humans"):
        assert fast_training  # the banks came through on-demand training


def test_on_demand_banks_are_cached_between_studies(ctx, fast_training):
    ctx.train = type(ctx.train)(episodes=2, budget_s=1.0)
    ctx.options = {"window": (2.0,), "frames": (10,)}
    STUDIES["window"](ctx)
    STUDIES["frames"](ctx)  # (2 s, 10 frames) is one bank: trained once
    assert fast_training == ["w2s-f10"]
    STUDIES["humans"](ctx)  # its single-appearance bank is that same bank
    assert fast_training == ["w2s-f10", "humans-varied"]
    assert cache.Variant  # module still importable after monkeypatching


def test_episode_sets_are_generated_once_per_run(tmp_path):
    from swarm.studies.context import StudyContext
    from tests.swarm.studies.conftest import synthetic_source

    calls: list[dict] = []
    c = StudyContext(source=synthetic_source(calls), seed=1, episodes=2, progress=False)
    two = c.eval_episodes(3, robots=2)
    one = c.eval_episodes(3, robots=2, episodes=1)  # a prefix of the larger set
    c.eval_episodes(3, robots=2)
    assert len(calls) == 1 and one[0] is two[0]
    c.eval_episodes(3, robots=3)
    assert len(calls) == 2


def test_seconds_since_change_buckets():
    import numpy as np

    from swarm.studies.errors import MAX_BUCKET_S, seconds_since_change

    label = np.array([0] * 25 + [1] * 5 + [2] * 200)
    since = seconds_since_change(label, fps=10.0)
    assert list(since[:25]) == [0] * 10 + [1] * 10 + [2] * 5
    assert list(since[25:30]) == [0] * 5  # a new destination restarts the clock
    assert since[30 + 10] == 1 and since[-1] == MAX_BUCKET_S
