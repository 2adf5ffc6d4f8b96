"""An adversary for testing: a flood of well-formed embeddings under other robots' keys.

    python -m peer.flood -e tcp/127.0.0.1:7447 --rate 2000 --seconds 8 --robots r2 r3

Follows the swarm's frame clock on ``sim/truth`` and publishes, at ``--rate`` a second, valid
embedding messages claiming the given robots, with random human ids and frames inside the
window the peers accept (``--behind`` 20 .. ``--ahead`` 50 of the current frame). What a robot does
with them shows in its ``info`` (``rejected_by_reason``: ``flood``, ``unannounced``; the
robots named see ``spoof``). Meanwhile it asks every robot's ``info`` twice a second, to
show whether the peers still answer. Prints one JSON line at the end: messages sent, seconds,
rate, and ``info``: polls, the fewest robots that answered one, the slowest reply (ms).
"""

from __future__ import annotations

import argparse
import json
import logging
import random
import sys
import threading
import time

import msgpack
import numpy as np

from codec import SCHEMA_VERSION, embedding_key, info_sub, truth_key

log = logging.getLogger(__name__)


def flood_payload(robot: str, human: int, frame: int, emb: bytes,
                  version: int = SCHEMA_VERSION) -> bytes:
    """One valid embedding message (built with msgpack directly: cheaper than the codec)."""
    return msgpack.packb({"v": version, "robot": robot, "frame": frame, "ts": time.time(),
                          "human": human, "emb": emb, "vis": 0.5}, use_bin_type=True)


def run_flood(session, robots: list[str], rate: float, seconds: float, fleet: str = "default",
              behind: int = 20, ahead: int = 50, wait_s: float = 30.0, seed: int = 0,
              start_frame: int = 0, version: int = SCHEMA_VERSION,
              stop: threading.Event | None = None) -> dict[str, float]:
    """Flood for ``seconds`` once the frame clock reaches ``start_frame`` (waits up to
    ``wait_s`` for it)."""
    stop = stop or threading.Event()
    current: list[int] = []
    have = threading.Event()

    def on_truth(sample) -> None:
        # Read the frame index only, whatever the schema version (to flood older builds too).
        try:
            frame = msgpack.unpackb(sample.payload.to_bytes(), raw=False).get("frame")
        except (ValueError, AttributeError, msgpack.ExtraData):
            return
        if type(frame) is not int:
            return
        current.append(frame)
        del current[:-1]
        if current[-1] >= start_frame:
            have.set()

    sub = session.declare_subscriber(truth_key(fleet), on_truth)
    rng = random.Random(seed)
    emb = np.random.default_rng(seed).standard_normal(128).astype("<f4").tobytes()
    sent = 0
    t0 = t_end = time.monotonic()
    polls: list[tuple[int, float]] = []  # (robots that answered, ms to the last reply)
    done = threading.Event()
    poller = threading.Thread(target=_poll_infos, args=(session, fleet, done, polls),
                              daemon=True)
    try:
        if not have.wait(wait_s):
            raise RuntimeError(f"no frame >= {start_frame} on {truth_key(fleet)} within "
                               f"{wait_s} s")
        t0 = time.monotonic()
        poller.start()
        while not stop.is_set():
            now = time.monotonic()
            if now - t0 >= seconds:
                break
            due = int((now - t0) * rate)
            while sent < due:
                robot = robots[sent % len(robots)]
                human = rng.randint(100, 2**31 - 1)
                frame = max(0, current[-1] + rng.randint(-behind, ahead))
                session.put(embedding_key(fleet, robot, human),
                            flood_payload(robot, human, frame, emb, version))
                sent += 1
            time.sleep(0.001)
        t_end = time.monotonic()
    finally:
        done.set()
        if poller.is_alive():
            poller.join(5)
        sub.undeclare()
    span = max(1e-9, t_end - t0)
    return {"sent": sent, "seconds": round(span, 3), "rate": round(sent / span, 1),
            "info": {"polls": len(polls),
                     "min_robots": min((n for n, _ in polls), default=0),
                     "max_ms": round(max((ms for _, ms in polls), default=0.0), 1)}}


def _poll_infos(session, fleet: str, done: threading.Event,
                out: list[tuple[int, float]]) -> None:
    """Every 0.5 s until ``done``: who answers ``info`` (2 s timeout), how fast."""
    while not done.wait(0.5):
        t = time.monotonic()
        robots, last = set(), t
        for reply in session.get(info_sub(fleet, "*"), timeout=2.0):
            if reply.ok is not None:
                robots.add(str(reply.ok.key_expr))
                last = time.monotonic()
        out.append((len(robots), (last - t) * 1000.0))


def main(argv: list[str] | None = None) -> int:
    from peer.zenoh_args import add_zenoh_args, open_session, zenoh_config

    p = argparse.ArgumentParser(prog="python -m peer.flood", description=__doc__.splitlines()[0])
    p.add_argument("--robots", nargs="+", default=["r2", "r3"])
    p.add_argument("--rate", type=float, default=2000.0, help="messages a second")
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--fleet", default="default")
    p.add_argument("--wait-s", type=float, default=60.0, help="wait this long for frames")
    p.add_argument("--start-frame", type=int, default=0, help="start at this frame index")
    p.add_argument("--behind", type=int, default=20,
                   help="frames up to this far behind the current one (the peers' stale bound)")
    p.add_argument("--ahead", type=int, default=50,
                   help="frames up to this far ahead (the peers' future bound)")
    p.add_argument("--schema-version", type=int, default=SCHEMA_VERSION,
                   help="the `v` to write (to flood a build of another schema version)")
    add_zenoh_args(p)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    try:
        session = open_session(zenoh_config(args))
    except ValueError as exc:
        print(f"flood: {exc}", file=sys.stderr)
        return 2
    try:
        out = run_flood(session, args.robots, args.rate, args.seconds, args.fleet,
                        behind=args.behind, ahead=args.ahead, wait_s=args.wait_s,
                        start_frame=args.start_frame,
                        version=args.schema_version)
    except RuntimeError as exc:
        print(f"flood: {exc}", file=sys.stderr)
        return 1
    finally:
        session.close()
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
