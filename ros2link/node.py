"""A ROS 2 node on a Zenoh session, as rmw_zenoh makes one: a graph token for the node, one
per publisher and subscription, and publishers that put CDR with rmw_zenoh's attachment."""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from ros2link.attachment import Attachment
from ros2link.graph import PUBLISHER, SUBSCRIPTION, NodeIdentity, gid_of
from ros2link.keys import check_namespace, topic_key, topic_name
from ros2link.types import serialize

log = logging.getLogger(__name__)

# rmw_zenoh numbers nodes and entities with one counter per context (Zenoh session): the graph
# tells nodes apart by (zid, nid), so several nodes on one session need distinct ids.
_IDS: dict[int, Iterator[int]] = {}
_IDS_LOCK = threading.Lock()


def _next_id(session: Any) -> int:
    with _IDS_LOCK:
        return next(_IDS.setdefault(id(session), itertools.count()))


class Ros2Publisher:
    def __init__(self, node: Ros2Node, eid: int, fqn: str, typename: str,
                 block: bool = False) -> None:
        self.topic, self.typename = fqn, typename
        self.key = topic_key(node.ident.domain, fqn, typename)
        self.token_key = node.ident.entity_key(eid, PUBLISHER, fqn, typename)
        self.gid = gid_of(self.token_key)
        self.seq = 0
        self._lock = threading.Lock()  # the sequence number and the put go together
        opts: dict[str, Any] = {}
        if block:
            import zenoh

            opts["congestion_control"] = zenoh.CongestionControl.BLOCK
        self._pub = node.session.declare_publisher(self.key, express=True, **opts)
        self._token = node.session.liveliness().declare_token(self.token_key)

    def put_cdr(self, payload: bytes, seq: int | None = None) -> int:
        """Publish CDR bytes as they are; ``seq``: a sequence number of the caller's (the sim
        numbers a robot's frames by index), else the next one. Returns the number used."""
        with self._lock:
            self.seq = self.seq + 1 if seq is None else int(seq)
            att = Attachment(self.seq, time.time_ns(), self.gid).encode()
            self._pub.put(payload, attachment=att)
            return self.seq

    def put(self, msg: Any, seq: int | None = None) -> int:
        return self.put_cdr(serialize(msg, self.typename), seq)

    def close(self) -> None:
        for ent in (self._token, self._pub):
            try:
                ent.undeclare()
            except Exception:  # already closed with the session
                log.debug("undeclare failed", exc_info=True)


class Ros2Node:
    """``session``: an open Zenoh session; the node's graph token is declared at once."""

    def __init__(self, session: Any, domain: int, namespace: str, name: str) -> None:
        self.session = session
        self.ident = NodeIdentity(int(domain), str(session.info.zid()),
                                  check_namespace(namespace), name, nid=_next_id(session))
        self._entities: list[Any] = []
        self._token = session.liveliness().declare_token(self.ident.node_key())

    def _eid(self) -> int:
        return _next_id(self.session)

    def fqn(self, relative: str) -> str:
        return topic_name(self.ident.namespace, relative)

    def publisher(self, relative: str, typename: str, block: bool = False) -> Ros2Publisher:
        """``block``: wait for room in the transmission queue rather than drop (Zenoh's
        default for puts is to drop under congestion)."""
        pub = Ros2Publisher(self, self._eid(), self.fqn(relative), typename, block)
        self._entities.append(pub)
        return pub

    def subscribe_raw(self, relative: str, typename: str, callback: Callable[[Any], None],
                      any_type: bool = False) -> str:
        """Subscribe to ``relative``'s key of ``typename`` (and say so in the graph); the
        callback gets the Zenoh sample. ``any_type``: every type published on that topic
        (the callback then sees, and can refuse, the wrong ones). Returns the key."""
        fqn = self.fqn(relative)
        key = f"{self.ident.domain}/{fqn.strip('/')}/*/*" if any_type else \
            topic_key(self.ident.domain, fqn, typename)
        self._entities.append(self.session.declare_subscriber(key, callback))
        self._entities.append(self.session.liveliness().declare_token(
            self.ident.entity_key(self._eid(), SUBSCRIPTION, fqn, typename)))
        return key

    def close(self) -> None:
        for ent in reversed(self._entities):
            try:
                ent.close() if isinstance(ent, Ros2Publisher) else ent.undeclare()
            except Exception:
                log.debug("undeclare failed", exc_info=True)
        self._entities.clear()
        try:
            self._token.undeclare()
        except Exception:
            log.debug("undeclare failed", exc_info=True)
