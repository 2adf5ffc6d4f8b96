"""A member's complete Zenoh config: TLS links only, mutual TLS, the fleet's access control.

Written as JSON (valid JSON5) so that any tool reads it. Certificates are referred to by
absolute path to their PEM files: an operator rotates a certificate by replacing the file,
without rewriting the config.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

TLS_KEY = "transport/link/tls"
# The default listener: every interface, a port the OS picks; multicast scouting tells the
# others where. Every member listens so that links are direct (peers do not forward).
DEFAULT_LISTEN = ("tls/0.0.0.0:0",)


@dataclass(frozen=True)
class TlsFiles:
    ca: Path
    cert: Path
    key: Path


def member_config(files: TlsFiles, acl: dict[str, Any],
                  listen: tuple[str, ...] = DEFAULT_LISTEN,
                  connect: tuple[str, ...] = (), multicast: bool = True,
                  verify_name: bool = True, mode: str = "peer") -> dict[str, Any]:
    ca, cert, key = (str(Path(p).absolute()) for p in (files.ca, files.cert, files.key))
    return {
        "mode": mode,
        "listen": {"endpoints": list(listen)},
        "connect": {"endpoints": list(connect)},
        "scouting": {
            "multicast": {"enabled": multicast, "address": "224.0.0.224:7446",
                          "interface": "auto",
                          "autoconnect": {"peer": ["router", "peer"], "router": []},
                          "listen": True},
            "gossip": {"enabled": True},
        },
        "transport": {
            "link": {
                # Only TLS links are accepted or opened: no plain tcp/udp listener or connect.
                "protocols": ["tls"],
                # A robot that vanishes leaves the others' membership after about a second.
                "tx": {"lease": 1000, "keep_alive": 4},
                "tls": {
                    "root_ca_certificate": ca,
                    "listen_certificate": cert,
                    "listen_private_key": key,
                    "connect_certificate": cert,
                    "connect_private_key": key,
                    "enable_mtls": True,
                    "verify_name_on_connect": verify_name,
                    # A member whose certificate runs out is cut off, not kept until restart.
                    "close_link_on_expiration": True,
                },
            },
        },
        "access_control": acl,
    }


def write_config(path: Path, conf: dict[str, Any], header: str) -> None:
    text = "".join(f"// {line}\n" for line in header.splitlines()) + json.dumps(conf, indent=2)
    path.write_text(text + "\n")


def read_config(path: Path) -> dict[str, Any]:
    """Read a config that :func:`write_config` wrote (``//`` comment lines, then JSON)."""
    lines = [ln for ln in path.read_text().splitlines() if not ln.lstrip().startswith("//")]
    return json.loads("\n".join(lines))
