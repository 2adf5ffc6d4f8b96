"""The ``swarm/<fleet>/robot/<robot>/info`` queryable: a robot's status as JSON.

Any Zenoh tool can read it (``z_get -s 'swarm/default/robot/*/info'``). Keys:

  robot, fleet, zid              who answers
  frames                         frames decided so far (at least one consensus published)
  frames_received, last_frame    own camera frames taken in, newest index
  alive_peers                    the other robots holding a liveliness token, sorted
  modes                          {human: active mode} ("ego" | "collective-<n>")
  votes, decisions               {human: last own vote / last consensus}
  rejected, rejected_by_reason   messages refused (total, per reason)
  dropped, dropped_by_kind       messages discarded by the injected loss (total, per kind)
  late                           admitted messages that came after their round ended
  models, model_versions         versions of the model bank in use (same dict)
  mode_frames, switches          frames decided per mode, mode changes
  rx, tx                         messages taken in / published, per kind
  latency_ms                     frame publication -> decision, {p50, p99, n}
  detector                       what produces this robot's frames (picks the bank)
  drop, delay_ms, deadline_ms, vote_deadline_ms, late_frames, uptime_s, queries
  started_unix                   when this process started (unix s; the younger of two
                                 holders of one robot id yields, peer/identity.py)
  conflict                       null, or {other_zid, other_started_unix, publishing,
                                 since_unix}: another live process holds this robot id
  muted                          (only when > 0) messages not published while yielding
  ros2                           (only with --ros2-input) {namespace, domain, taken: {topic:
                                 n}, sent: {intent, mode}, same_slot, backlog, lost: gaps in
                                 the publishers' sequence numbers} (docs/ros2.md)
"""

from __future__ import annotations

import json
from typing import Any

from codec import info_sub


def build_info(engine: Any, zid: str | None = None, queries: int = 0,
               counters: dict[str, Any] | None = None) -> dict[str, Any]:
    try:
        models = engine.perception.versions()
    except Exception:
        models = {}
    cfg = engine.cfg
    return {
        "robot": engine.me,
        "fleet": cfg.fleet,
        "zid": zid,
        "alive_peers": engine.membership.peers(),
        "modes": {str(h): m for h, m in sorted(engine.modes.items())},
        "models": models,
        "model_versions": models,
        **(engine.counters() if counters is None else counters),
        "votes": {str(h): v for h, v in sorted(engine.last_vote.items())},
        "decisions": {str(h): d for h, d in sorted(engine.last_decision.items())},
        "detector": cfg.detector,
        "drop": cfg.drop,
        "delay_ms": cfg.delay_ms,
        "deadline_ms": cfg.deadline_ms,
        "vote_deadline_ms": cfg.vote_deadline_ms,
        "late_frames": cfg.late_frames,
        # Who is who: this robot's tracks and what its fleet-id rules did (docs/association.md).
        "workers": engine.identity.stats(),
        "uptime_s": round(engine.clock() - engine.started, 3),
        "queries": queries,
    }


def fetch_infos(session: Any, fleet: str = "default", robot: str = "*",
                timeout: float = 2.0) -> dict[str, dict[str, Any]]:
    """Query every robot's info (or one robot's); {robot: info} of the replies that parsed."""
    out: dict[str, dict[str, Any]] = {}
    for reply in session.get(info_sub(fleet, robot), timeout=timeout):
        ok = reply.ok
        if ok is None:
            continue
        try:
            data = json.loads(ok.payload.to_string())
        except (ValueError, UnicodeDecodeError):
            continue
        if isinstance(data, dict) and isinstance(data.get("robot"), str):
            out[data["robot"]] = data
    return out
