"""One robot id, one process: find another live holder of our id, at start and later.

Two processes with one robot id would each count the other's messages as spoofs, the other
robots would take whichever copy came first, and ``robot/<id>/info`` would answer from both.

* **At start**, before our liveliness token is declared: a liveliness token
  ``swarm/<fleet>/alive/<robot>`` already held, or an ``info`` reply from another Zenoh id,
  means the id is taken: the peer refuses to start (exit 2). The probe runs while the model
  bank loads, so it costs little start-up time.
* **Later** (two partitions heal, each with its own copy): every CHECK_S, and when a sample
  arrives on our own keys from elsewhere, the node asks ``robot/<robot>/info``; a reply from
  another Zenoh id is a clash. Both copies log it; the younger one (later start, ties by the
  larger Zenoh id) stops publishing; both show it in ``info`` (``conflict``). When the other
  has not answered for EXPIRE_CHECKS checks the clash is over.
"""

from __future__ import annotations

import contextlib
import json
import logging
import threading
import time
from dataclasses import dataclass
from typing import Any

from codec import alive_key, info_key

log = logging.getLogger(__name__)

CHECK_S = 2.0
EXPIRE_CHECKS = 3
QUERY_TIMEOUT_S = 1.0


def ask_info(session: Any, fleet: str, robot: str, on_reply: Any) -> None:
    """Query ``robot``'s info, every reply to ``on_reply``: no consolidation, or Zenoh would
    keep one reply of the two holders of one key."""
    import zenoh

    session.get(info_key(fleet, robot), on_reply, timeout=QUERY_TIMEOUT_S,
                consolidation=zenoh.ConsolidationMode.NONE)


def parse_info_reply(reply: Any) -> dict[str, Any] | None:
    """The JSON of an ``info`` reply, or None when it is not one."""
    ok = getattr(reply, "ok", None)
    if ok is None:
        return None
    try:
        data = json.loads(ok.payload.to_string())
    except (ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("zid"), str) else None


class StartProbe:
    """Looks for another holder of ``robot`` from the moment it is made until :meth:`wait`."""

    def __init__(self, session: Any, fleet: str, robot: str) -> None:
        self.session = session
        self.fleet = fleet
        self.robot = robot
        self.zid = str(session.info.zid())
        self.found = threading.Event()
        self.evidence: str | None = None
        self._sub = session.liveliness().declare_subscriber(alive_key(fleet, robot),
                                                            self._on_token, history=True)
        self._ask()

    def _ask(self) -> None:
        with contextlib.suppress(Exception):
            ask_info(self.session, self.fleet, self.robot, self._on_reply)

    def _on_token(self, sample: Any) -> None:
        import zenoh

        if sample.kind == zenoh.SampleKind.PUT:
            self._found(f"its liveliness token {sample.key_expr} is held by a live peer")

    def _on_reply(self, reply: Any) -> None:
        data = parse_info_reply(reply)
        if data is not None and data["zid"] != self.zid:
            self._found(f"robot/{self.robot}/info answers from Zenoh id {data['zid']}")

    def _found(self, text: str) -> None:
        if self.evidence is None:
            self.evidence = text
        self.found.set()

    def wait(self, until: float) -> str | None:
        """Wait until monotonic ``until`` (asking once more half-way); the evidence or None."""
        half = (time.monotonic() + until) / 2
        if not self.found.wait(max(0.0, half - time.monotonic())):
            self._ask()
            self.found.wait(max(0.0, until - time.monotonic()))
        with contextlib.suppress(Exception):
            self._sub.undeclare()
        return self.evidence


@dataclass
class Conflict:
    other_zid: str
    other_started: float | None
    yielding: bool  # we are the younger one: not publishing
    since: float  # unix time it was found
    last_reply: float  # monotonic time of the other's last info reply


class ClashWatch:
    """The running peer's view of other holders of its id (fed by the node's loop)."""

    def __init__(self, robot: str, zid: str, started: float) -> None:
        self.robot = robot
        self.zid = zid
        self.started = started  # unix time this process started
        self.conflict: Conflict | None = None
        self.next_check = time.monotonic() + CHECK_S
        self.clashes = 0

    @property
    def muted(self) -> bool:
        return self.conflict is not None and self.conflict.yielding

    def on_info(self, data: dict[str, Any]) -> None:
        """An info reply for our id (any zid)."""
        other = data.get("zid")
        if not isinstance(other, str) or other == self.zid:
            return
        now = time.monotonic()
        if self.conflict is not None and self.conflict.other_zid == other:
            self.conflict.last_reply = now
            return
        theirs = data.get("started_unix")
        theirs = float(theirs) if isinstance(theirs, int | float) else None
        # The younger yields; without their start time (an older build), we do.
        yielding = theirs is None or (self.started, self.zid) > (theirs, other)
        self.conflict = Conflict(other, theirs, yielding, time.time(), now)
        self.clashes += 1
        log.error("%s: another live peer holds robot id %s (Zenoh id %s, started %s); %s",
                  self.robot, self.robot, other,
                  "?" if theirs is None else time.strftime("%H:%M:%S", time.localtime(theirs)),
                  "this one is younger and stops publishing" if yielding
                  else "the other one is younger and should stop publishing")

    def tick(self) -> bool:
        """True when a check is due (the node then asks ``info``); expires an old clash."""
        now = time.monotonic()
        c = self.conflict
        if c is not None and now - c.last_reply > EXPIRE_CHECKS * CHECK_S:
            log.warning("%s: the other holder of robot id %s (Zenoh id %s) is gone%s",
                        self.robot, self.robot, c.other_zid,
                        "; publishing again" if c.yielding else "")
            self.conflict = None
        if now < self.next_check:
            return False
        self.next_check = now + CHECK_S
        return True

    def soon(self) -> None:
        """Something arrived on our own keys from elsewhere: check within a fraction of a
        second (not at once on every such sample: a flood of them must stay cheap)."""
        self.next_check = min(self.next_check, time.monotonic() + 0.2)

    def as_dict(self) -> dict[str, Any] | None:
        c = self.conflict
        if c is None:
            return None
        return {"other_zid": c.other_zid, "other_started_unix": c.other_started,
                "publishing": not c.yielding, "since_unix": round(c.since, 3)}
