"""``--secure DIR`` for the commands that open a session: pick the member, check its files.

The member's ``zenoh.json5`` is the truth at run time (its TLS paths and its access control),
so the checks read it, not the manifest. Everything here runs before any session opens;
problems raise :class:`FleetError` (one line: file and problem), which the CLI turns into
exit status 2.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from peer.fleet.check import check_member
from peer.fleet.policy import SIM, WATCH, members_in_policy
from peer.fleet.store import CERT, MANIFEST, ZCONF, FleetError

# The certificate and key pairs a member's TLS config names (both are the member's own).
TLS_PAIRS = (("listen_certificate", "listen_private_key"),
             ("connect_certificate", "connect_private_key"))


@dataclass(frozen=True)
class SecureMember:
    id: str
    dir: Path
    config: Path
    fleet: str | None  # from the fleet's manifest when it is there


def add_secure_arg(parser: argparse.ArgumentParser, who: str) -> None:
    parser.add_argument("--secure", metavar="DIR", default=None,
                        help=f"join a secure fleet made by `swarm fleet init` as {who}: mutual "
                             "TLS with DIR's certificates and its access control "
                             "(DIR: the fleet folder or the member's own folder)")


def _member_dirs(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir() if (p / ZCONF).is_file())


def _pick_dir(root: Path, wanted: str | None, role: str) -> Path:
    if not root.is_dir():
        raise FleetError(f"{root}: no such fleet directory")
    if (root / CERT).exists() or (root / ZCONF).exists():
        return root  # a member's own folder (what gets copied onto a robot)
    members = _member_dirs(root)
    if wanted is None and role == "robot":
        robots = [m for m in members if m not in (SIM, WATCH)]
        if len(robots) != 1:
            raise FleetError(f"{root}: holds robots {', '.join(robots) or 'none'}: name the "
                             "one to run with --robot")
        wanted = robots[0]
    wanted = wanted or role
    d = root / wanted
    if not (d / ZCONF).is_file():
        raise FleetError(f"{d}: member {wanted!r} is not in the fleet (members: "
                         f"{', '.join(members) or 'none'})")
    return d


def _tls_value(tls: dict[str, Any], key: str, config: Path) -> Path:
    v = tls.get(key)
    if not v:
        raise FleetError(f"{config}: transport.link.tls.{key} is not set")
    return Path(str(v))


def _endpoints(conf_part: Any) -> list[str]:
    """``listen``/``connect`` endpoints: a list, or Zenoh's per-mode map of lists."""
    if isinstance(conf_part, dict):
        return [str(e) for v in conf_part.values() for e in (v or [])]
    return [str(e) for e in (conf_part or [])]


def check_tls_endpoints(endpoints: list[str], where: str) -> None:
    for ep in endpoints:
        if not ep.startswith("tls/"):
            raise FleetError(f"{where}: endpoint {ep} is not TLS; a secure member listens and "
                             "connects on tls/ADDR:PORT only")


def resolve_member(secure: str | Path, wanted: str | None, role: str) -> SecureMember:
    """The member to run as, its files checked (issue #15 item 4)."""
    from peer.zenoh_args import get_json

    member_dir = _pick_dir(Path(secure).resolve(), wanted, role)
    config = member_dir / ZCONF
    conf = _load_config(config)
    tls = get_json(conf, "transport/link/tls") or {}
    acl = get_json(conf, "access_control") or {}
    if not acl.get("enabled") or acl.get("default_permission") != "deny":
        raise FleetError(f"{config}: access_control must be enabled with default_permission "
                         "\"deny\"")
    check_tls_endpoints(_endpoints(get_json(conf, "listen/endpoints")), str(config))
    check_tls_endpoints(_endpoints(get_json(conf, "connect/endpoints")), str(config))
    if not tls.get("enable_mtls"):
        raise FleetError(f"{config}: transport.link.tls.enable_mtls must be true")
    # Without --robot, a robot's certificate says who it is; sim and watch are fixed names.
    expected = wanted if wanted else (None if role == "robot" else role)
    ca = _tls_value(tls, "root_ca_certificate", config)
    ident = None
    for cert_key, key_key in TLS_PAIRS:
        checked = check_member(ca, _tls_value(tls, cert_key, config),
                               _tls_value(tls, key_key, config), members_in_policy(acl),
                               expected)
        if ident is not None and checked.id != ident:
            raise FleetError(f"{config}: listen and connect certificates name different "
                             f"members ({ident}, {checked.id})")
        ident = checked.id
    assert ident is not None
    if role == "robot" and ident in (SIM, WATCH):
        raise FleetError(f"{config}: member {ident!r} is not a robot")
    if role == "router" and not any(r.get("id") == f"relay-{ident}"
                                    for r in acl.get("rules", []) or []):
        raise FleetError(f"{config}: member {ident!r} is not a router of the fleet")
    if role not in ("robot", "router") and ident != role:
        raise FleetError(f"{config}: member {ident!r} cannot run as {role}")
    return SecureMember(ident, member_dir, config, _fleet_name(member_dir))


def _load_config(config: Path) -> Any:
    import zenoh

    if not config.is_file():
        raise FleetError(f"{config}: Zenoh config file is missing")
    try:
        return zenoh.Config.from_file(str(config))
    except Exception as exc:  # zenoh.ZError: unreadable or invalid JSON5
        raise FleetError(f"{config}: not a valid Zenoh config ({_one_line(exc)})") from exc


def _one_line(exc: Exception) -> str:
    """Zenoh's parse errors span lines and end in a Rust source path: keep what and where."""
    import re

    text = str(exc)
    where = re.search(r"-->\s*(\d+):(\d+)", text)
    what = re.search(r"=\s*(.+?)(?:\s+at\s+/\S+\.rs:\d+)?\.?\s*$", text, re.S)
    if what:
        msg = " ".join(what.group(1).split())
        return f"line {where.group(1)} column {where.group(2)}: {msg}" if where else msg
    return " ".join(re.sub(r"\s+at\s+/\S+\.rs:\d+\.?", "", text).split())


def _fleet_name(member_dir: Path) -> str | None:
    for path in (member_dir / MANIFEST, member_dir.parent / MANIFEST):
        try:
            return str(json.loads(path.read_text())["fleet"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return None


def apply_secure(args: argparse.Namespace, role: str,
                 wanted: str | None = None) -> SecureMember | None:
    """With ``--secure``: check the member and point ``args.config`` at its zenoh.json5, so
    that :func:`peer.zenoh_args.zenoh_config` builds the session as for any config file."""
    if not getattr(args, "secure", None):
        return None
    member = resolve_member(args.secure, wanted, role)
    check_tls_endpoints(list(getattr(args, "listen", None) or []), "--listen")
    check_tls_endpoints(list(getattr(args, "connect", None) or []), "--connect")
    if getattr(args, "config", None):
        raise FleetError(f"--config {args.config}: --secure brings its own config "
                         f"({member.config}); use --cfg for changes")
    fleet = getattr(args, "fleet", None)
    if member.fleet and fleet and fleet != member.fleet:
        raise FleetError(f"{member.dir.parent / MANIFEST}: the fleet is {member.fleet!r}; "
                         f"pass --fleet {member.fleet}")
    args.config = str(member.config)
    return member


def session_config(member_dir: Path, listen: list[str], connect: list[str],
                   multicast: bool = False) -> Any:
    """A Zenoh config of a member for a session on given endpoints (demo, bench, tests)."""
    conf = _load_config(Path(member_dir) / ZCONF)
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(multicast))
    return conf


def check_local_fleet(root: str | Path, robots: list[str]) -> None:
    """Before a local swarm starts (demo, bench): every process's member checks out."""
    for r in robots:
        resolve_member(root, r, "robot")
    resolve_member(root, None, SIM)
    resolve_member(root, None, WATCH)


def throwaway_fleet(robots: list[str], fleet: str = "default") -> Path:
    """A fleet in a new temporary folder (the caller deletes it): ``swarm demo --secure``."""
    import tempfile

    from peer.fleet.store import FleetSpec, init_fleet

    root = Path(tempfile.mkdtemp(prefix="swarm-fleet-"))
    init_fleet(root, robots, FleetSpec(fleet=fleet, days=1))
    return root
