"""Say so when a session that should have links has none: TLS handshakes that all fail.

Zenoh retries a failing connect in silence (the listener logs a warning, the dialler does
not), so a peer with a wrong certificate would run alone without a word. After ``after_s``
with no link while it has endpoints to dial (or scouts for peers), this logs one error that
says which endpoint accepts TCP but no Zenoh link came up (the TLS handshake fails), or that
nobody accepts there; and one info line when the first link comes up later.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import threading
from typing import Any

log = logging.getLogger(__name__)

CHECK_AFTER_S = 4.0  # the error is in the log within 5 s of the session opening


def _endpoints(value: Any) -> list[str]:
    if isinstance(value, dict):
        return [str(e) for v in value.values() for e in (v or [])]
    return [str(e) for e in (value or [])]


def host_port(endpoint: str) -> tuple[str, int] | None:
    """``tls/127.0.0.1:7447#iface=lo`` -> ("127.0.0.1", 7447); None if not host:port."""
    _, _, addr = endpoint.partition("/")
    addr = addr.split("#", 1)[0].split("?", 1)[0]
    host, sep, port = addr.rpartition(":")
    if not sep or not port.isdigit():
        return None
    return host.strip("[]"), int(port)


def tcp_answers(endpoint: str, timeout_s: float = 0.5) -> bool:
    hp = host_port(endpoint)
    if hp is None:
        return False
    try:
        with socket.create_connection(hp, timeout=timeout_s):
            return True
    except OSError:
        return False


def diagnose(name: str, connect: list[str], multicast: bool) -> str:
    if not connect:
        return (f"{name}: no link to any other Zenoh session {CHECK_AFTER_S:g} s after start "
                "(alone on the network, or every TLS handshake with the peers scouted "
                "failed: check that their certificates come from the same fleet CA)")
    answering = [ep for ep in connect if ep.startswith("tls/") and tcp_answers(ep)]
    if answering:
        return (f"{name}: no Zenoh link {CHECK_AFTER_S:g} s after start: "
                f"{', '.join(answering)} accepts TCP but every TLS handshake fails "
                "(a certificate of another fleet CA, expired, or SANs that do not cover the "
                "address dialled; see docs/security.md); running alone")
    return (f"{name}: no Zenoh link {CHECK_AFTER_S:g} s after start: nobody accepts on "
            f"{', '.join(connect)}; running alone until a peer comes")


class LinkWatch:
    def __init__(self, session: Any, connect: list[str], multicast: bool, name: str,
                 after_s: float = CHECK_AFTER_S) -> None:
        self.session = session
        self.connect = connect
        self.multicast = multicast
        self.name = name
        self.after_s = after_s
        self.stop_ev = threading.Event()
        self.warned: str | None = None
        self._t = threading.Thread(target=self._run, daemon=True, name="linkwatch")

    @classmethod
    def for_config(cls, session: Any, zconf: Any, name: str) -> LinkWatch:
        from peer.zenoh_args import get_json

        connect, multicast = [], False
        with contextlib.suppress(Exception):
            connect = _endpoints(get_json(zconf, "connect/endpoints"))
            multicast = bool(get_json(zconf, "scouting/multicast/enabled"))
        return cls(session, connect, multicast, name)

    def start(self) -> LinkWatch:
        if self.connect or self.multicast:
            self._t.start()
        return self

    def _links(self) -> int:
        try:
            return len(list(self.session.info.peers_zid())) + len(
                list(self.session.info.routers_zid()))
        except Exception:
            return -1  # session closing

    def _run(self) -> None:
        if self.stop_ev.wait(self.after_s) or self._links() != 0:
            return
        self.warned = diagnose(self.name, self.connect, self.multicast)
        # Endpoints that do not answer are an error; scouting alone may just be the first up.
        log.log(logging.ERROR if self.connect else logging.WARNING, "%s", self.warned)
        while not self.stop_ev.wait(1.0):
            n = self._links()
            if n > 0:
                log.info("%s: first Zenoh link up", self.name)
                return
            if n < 0:
                return

    def stop(self) -> None:
        self.stop_ev.set()
        if self._t.is_alive():
            self._t.join(2.0)
