"""Zenoh's usual command-line flags, shared by every ``swarm`` command that opens a session.

The flags are the ones of Zenoh's own example programs, so a user who knows ``z_sub`` knows
ours: ``--mode``, ``--connect``, ``--listen``, ``--config FILE``, ``--no-multicast-scouting``
and ``--cfg KEY:VALUE`` (VALUE is JSON5). On top of those we shorten the transport lease so
that a robot that vanishes without undeclaring its liveliness token (power cut, radio gone)
leaves the others' membership within a couple of seconds instead of Zenoh's default 10 s.

And a link's send queue holds 16 batches of data, not Zenoh's 2 (``DEFAULT_DATA_QUEUE``):
with 2, a burst of puts on a busy host found them busy and Zenoh dropped the rest, silently,
which the robots would read as packet loss nobody injected.

Precedence, lowest first: Zenoh's defaults, our short lease and send queue (each only where
the config file left Zenoh's default), the config file, the explicit flags, then ``--cfg``
pairs.
"""

from __future__ import annotations

import argparse
import json
import os
import re
from typing import Any

# Zenoh's own default link lease (ms); ours is applied only when the lease is still this.
ZENOH_DEFAULT_LEASE_MS = 10_000
# Our default: keep-alives every lease/4 = 250 ms, a silent peer is declared gone after 1 s.
DEFAULT_LEASE_MS = 1_000
DEFAULT_KEEP_ALIVE = 4

# Below this the keep-alives (lease / 4) would flood the links and a busy host would lose
# its peers: a lease is at least MIN_LEASE_MS.
MIN_LEASE_MS = 100

LEASE_KEY = "transport/link/tx/lease"
# The flag that set a config key, for error messages.
_FLAG_OF = {"mode": "--mode", "connect/endpoints": "--connect", "listen/endpoints": "--listen",
            "scouting/multicast/enabled": "--no-multicast-scouting"}
KEEP_ALIVE_KEY = "transport/link/tx/keep_alive"

# A put (CongestionControl.DROP, Zenoh's default for data) that finds every batch of a link's
# send queue in use waits 1 ms for one and is then dropped, silently, reliable link or not.
# Zenoh gives the data priority 2 batches; with express puts a robot's burst (its seen, then
# its embeddings and votes for every worker) takes one batch each, and on a busy host Zenoh's
# send task is often not scheduled within 1 ms: the burst loses its tail. Measured on this
# 2-core machine with two busy processes beside them: one publisher's bursts of 3 to 15 peers
# lost 0.5-5 % (up to 9 % with four) with 2 batches, none with 16 (nor with a 20 ms wait,
# which instead blocks the robot's loop: `late` rose in the 16-robot fleet). Applied where
# the config file leaves Zenoh's default.
DATA_QUEUE_KEY = "transport/link/tx/queue/size/data"
ZENOH_DEFAULT_DATA_QUEUE = 2
DEFAULT_DATA_QUEUE = 16


def add_zenoh_args(parser: argparse.ArgumentParser) -> None:
    """Add Zenoh's standard session flags to ``parser`` (in their own argument group)."""
    g = parser.add_argument_group("zenoh session")
    g.add_argument("--mode", "-m", choices=["peer", "client", "router"], default=None,
                   help="Zenoh session mode (default: the config file's, else peer)")
    g.add_argument("--connect", "-e", metavar="ENDPOINT", action="append", default=None,
                   help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    g.add_argument("--listen", "-l", metavar="ENDPOINT", action="append", default=None,
                   help="endpoint to listen on, e.g. tcp/127.0.0.1:0 (repeatable)")
    g.add_argument("--config", "-c", metavar="FILE", default=None,
                   help="Zenoh JSON5 configuration file (see deploy/)")
    g.add_argument("--no-multicast-scouting", action="store_true", default=False,
                   help="disable UDP multicast scouting (use explicit --connect endpoints)")
    g.add_argument("--cfg", metavar="KEY:VALUE", action="append", default=[],
                   help="any Zenoh config change as KEY:VALUE, VALUE in JSON5, e.g. "
                        "--cfg 'transport/link/tx/lease:2000' (repeatable)")
    g.add_argument("--lease-ms", type=int, default=DEFAULT_LEASE_MS,
                   help="transport lease in ms when the config does not set one, at least "
                        f"{MIN_LEASE_MS} (default: %(default)s; Zenoh's own default is 10000)")


def parse_cfg_pair(text: str) -> tuple[str, str]:
    """Split one ``--cfg`` argument at its first colon; the value stays JSON5 text."""
    key, sep, value = text.partition(":")
    if not sep or not key.strip() or not value.strip():
        raise ValueError(f"--cfg expects KEY:VALUE (VALUE in JSON5), got {text!r}")
    return key.strip(), value


def config_overrides(args: argparse.Namespace) -> list[tuple[str, str]]:
    """The (key, JSON5 value) insertions the flags ask for, in the order they apply.

    Kept apart from :func:`zenoh_config` so that it can be tested without Zenoh and so that
    the demo can forward the same settings to its child processes.
    """
    out: list[tuple[str, str]] = []
    if getattr(args, "mode", None):
        out.append(("mode", json.dumps(args.mode)))
    if getattr(args, "connect", None):
        out.append(("connect/endpoints", json.dumps(list(args.connect))))
    if getattr(args, "listen", None):
        out.append(("listen/endpoints", json.dumps(list(args.listen))))
    if getattr(args, "no_multicast_scouting", False):
        out.append(("scouting/multicast/enabled", json.dumps(False)))
    for pair in getattr(args, "cfg", None) or []:
        out.append(parse_cfg_pair(pair))
    return out


def zenoh_error_text(exc: BaseException) -> str:
    """Zenoh's error message without its Rust source locations and wrappers, on one line."""
    text = str(exc)
    m = re.search(r'msg: "((?:[^"\\]|\\.)*)"', text)
    if m:
        text = m.group(1)
    text = re.sub(r"\s+at /\S+\.rs:\d+\.?", "", text)
    return " ".join(text.split()).strip(" .[]") or type(exc).__name__


def check_lease(args: argparse.Namespace) -> int:
    lease = getattr(args, "lease_ms", DEFAULT_LEASE_MS)
    lease = DEFAULT_LEASE_MS if lease is None else int(lease)
    if lease < MIN_LEASE_MS:
        raise ValueError(f"--lease-ms must be at least {MIN_LEASE_MS} ms, got {lease}")
    return lease


def load_config_file(path: str) -> Any:
    """``zenoh.Config.from_file`` with errors that name the file and what is wrong."""
    import zenoh

    if not os.path.exists(path):
        raise ValueError(f"--config {path}: no such file")
    if os.path.isdir(path):
        raise ValueError(f"--config {path}: is a directory, not a JSON5 file")
    if not os.access(path, os.R_OK):
        raise ValueError(f"--config {path}: not readable")
    try:
        return zenoh.Config.from_file(path)
    except Exception as exc:  # zenoh.ZError: malformed JSON5, unknown key, bad value
        raise ValueError(f"--config {path}: not a valid Zenoh configuration: "
                         f"{zenoh_error_text(exc)}") from exc


def zenoh_config(args: argparse.Namespace) -> Any:
    """Build a ``zenoh.Config`` from the parsed flags (see the module doc for precedence).
    Raises ValueError naming the flag or file on anything wrong."""
    import zenoh

    lease = check_lease(args)
    path = getattr(args, "config", None)
    conf = load_config_file(path) if path else zenoh.Config()
    if get_json(conf, LEASE_KEY) == ZENOH_DEFAULT_LEASE_MS:
        conf.insert_json5(LEASE_KEY, json.dumps(lease))
        conf.insert_json5(KEEP_ALIVE_KEY, json.dumps(DEFAULT_KEEP_ALIVE))
    if get_json(conf, DATA_QUEUE_KEY) == ZENOH_DEFAULT_DATA_QUEUE:
        conf.insert_json5(DATA_QUEUE_KEY, json.dumps(DEFAULT_DATA_QUEUE))
    for key, value in config_overrides(args):
        try:
            conf.insert_json5(key, value)
        except Exception as exc:  # zenoh.ZError: unknown key or bad JSON5
            flag = _FLAG_OF.get(key)
            shown = value
            if flag in ("--listen", "--connect"):
                shown = " ".join(json.loads(value))
            what = f"{flag} {shown}" if flag else f"--cfg {key}:{value}"
            raise ValueError(f"{what}: {zenoh_error_text(exc)}") from exc
    return conf


def open_session(conf: Any) -> Any:
    """``zenoh.open`` with errors that name the flag (a busy or bad --listen endpoint, ...)."""
    import zenoh

    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh.ZError
        text = zenoh_error_text(exc)
        low = text.lower()
        listen, connect = _endpoints(conf, "listen"), _endpoints(conf, "connect")
        if "listener" in low or "bind" in low or "address already in use" in low:
            raise ValueError(f"--listen {listen}: {text}".replace("  ", " ")) from exc
        given = ", ".join(x for x in (listen and f"--listen {listen}",
                                      connect and f"--connect {connect}") if x)
        raise ValueError(f"cannot open the Zenoh session: {text}"
                         f"{f' (check {given})' if given else ''}") from exc


def _endpoints(conf: Any, what: str) -> str:
    """The endpoints the flags gave (a list), "" for Zenoh's per-mode defaults (a map)."""
    try:
        got = get_json(conf, f"{what}/endpoints")
    except Exception:
        return ""
    return " ".join(got) if isinstance(got, list) and all(isinstance(x, str) for x in got) else ""


def get_json(conf: Any, key: str) -> Any:
    """A config value as a Python object (``Config.get_json`` answers JSON text)."""
    raw = conf.get_json(key)
    return json.loads(raw) if isinstance(raw, str) else raw


def forward_args(args: argparse.Namespace) -> list[str]:
    """Command-line flags that reproduce the Zenoh settings of ``args`` (for child processes),
    except ``--connect``/``--listen`` which the caller chooses per child."""
    out: list[str] = []
    if getattr(args, "config", None):
        out += ["--config", args.config]
    if getattr(args, "no_multicast_scouting", False):
        out.append("--no-multicast-scouting")
    for pair in getattr(args, "cfg", None) or []:
        out += ["--cfg", pair]
    if getattr(args, "lease_ms", None) is not None:
        out += ["--lease-ms", str(args.lease_ms)]
    return out
