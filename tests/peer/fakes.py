"""Small test doubles for the peer: a fake perception, frame builders and a session that
records what is published (tests only)."""

from __future__ import annotations

import time

import numpy as np

from codec import EmbeddingMsg, FrameMsg, SeenMsg, VoteMsg
from peer.gather import EMB
from peer.perception import OwnEmbedding, OwnVote

CAM = np.array([600.0, 600.0, 320.0, 240.0, 640.0, 480.0, 1.0, 12.0], dtype=np.float32)


def frame_msg(robot: str, frame: int, humans: list[int], ts: float | None = None) -> FrameMsg:
    """A frame in which ``robot`` detects ``humans`` (persons) and one desk."""
    m = len(humans) + 1
    cls = np.array([0] * len(humans) + [4], dtype=np.int64)
    box = np.tile(np.array([100, 100, 160, 300], dtype=np.float32), (m, 1))
    track = np.array([*humans, -1], dtype=np.int64)
    # Keypoints by the row of their person detection (wire schema 2).
    kp = {row: np.full((17, 3), 0.5, dtype=np.float32) for row in range(len(humans))}
    return FrameMsg(robot=robot, frame=frame, ts=time.time() if ts is None else ts,
                    t=frame / 10.0, pose=np.zeros(3, np.float32), cam=CAM, cls=cls, box=box,
                    conf=np.full(m, 0.9, np.float32), track=track,
                    color=np.full((m, 3), 0.5, np.float32), kp=kp, vis=0.5)


def seen_msg(robot: str, frame: int, humans, ts: float = 1.0) -> SeenMsg:
    """A seen message listing ``humans`` (sorted), each on its own detection row and spot."""
    hs = sorted(int(h) for h in humans)
    k = len(hs)
    return SeenMsg(robot=robot, frame=frame, ts=ts, humans=hs, det=list(range(k)),
                   pos=[[float(h), 1.0] for h in hs], vel=np.zeros((k, 2)), std=np.full(k, 0.3),
                   app=np.full((k, 3), 0.5), born=[0] * k, since=[0] * k)


def emb_msg(robot: str, frame: int, human: int, value: float = 0.1, **kw) -> EmbeddingMsg:
    return EmbeddingMsg(robot=robot, human=human, frame=frame, ts=time.time(),
                        emb=np.full(128, value, np.float32), vis=kw.pop("vis", 0.5), **kw)


def vote_msg(robot: str, frame: int, human: int, pred: int = 1, conf: float = 0.8,
             mode: str = "ego") -> VoteMsg:
    probs = np.full(4, (1 - conf) / 3, np.float32)
    probs[pred] = conf
    probs /= probs.sum()
    return VoteMsg(robot=robot, human=human, frame=frame, ts=time.time(), pred=pred, conf=conf,
                   vis=0.5, mode=mode, probs=probs)


class FakePerception:
    """Predicts action (number of contributors) % 4, so tests can see who contributed."""

    def __init__(self, robot: str = "r1") -> None:
        self.robot = robot
        self.seen: dict[int, set[int]] = {}
        self.decided: list[tuple[int, int, tuple[str, ...]]] = []
        self.recorded: list[tuple[int, int, tuple[str, ...]]] = []
        self.renamed: list[tuple[int, int]] = []
        self.resets = 0

    def embed(self, obs):
        hs = obs.humans()
        self.seen[obs.frame] = set(hs)
        return {h: OwnEmbedding(h, np.full(128, 0.5, np.float32), 0.6) for h in hs}

    def decide(self, frame, human, others, scores=None):
        for e in others.values():
            assert e.shape == (128,) and np.all(np.isfinite(e))
        self.decided.append((frame, human, tuple(sorted(others))))
        if human not in self.seen.get(frame, set()):
            return None
        n = 1 + len(others)
        mode = "ego" if n == 1 else f"collective-{min(n, 4)}"
        probs = np.full(4, 0.1, np.float32)
        probs[n % 4] = 0.7
        return OwnVote(human, n % 4, 0.7, 0.6, mode, probs)

    def record(self, frame, human, others):
        self.recorded.append((frame, human, tuple(sorted(others))))

    def rename(self, renames) -> None:
        self.renamed.extend(renames.items())

    def reset(self):
        self.resets += 1
        self.seen.clear()

    def versions(self):
        return {"bank": "fake/1"}


def delivered_round(gather, frame: int = 0, peers: tuple[str, ...] = ("r2", "r3"),
                    human: int = 1, t0: float = 0.0) -> None:
    """A finished round of ``gather`` in which every peer delivered its embedding of ``human``
    1 ms after our frame and we voted at 2 ms: the history "likely to deliver" rests on."""
    rnd = gather.start(frame, {human}, set(peers), now=t0)
    for p in peers:
        gather.add(EMB, p, frame, human, "e", t0 + 0.001)
    rnd.start_votes(t0 + 0.002)
    gather.finish(rnd)


class RecordingPublisher:
    """A Zenoh publisher that appends (key, payload) to its session's ``sent``."""

    def __init__(self, key: str, sent: list) -> None:
        self.key, self.sent = key, sent

    def put(self, payload: bytes) -> None:
        self.sent.append((self.key, payload))

    def undeclare(self) -> None:
        pass


class RecordingSession:
    """Enough of a Zenoh session for the sim's bridge: every put lands in ``sent``."""

    def __init__(self) -> None:
        self.sent: list[tuple[str, bytes]] = []

    def declare_publisher(self, key: str, express: bool = False) -> RecordingPublisher:
        return RecordingPublisher(key, self.sent)
