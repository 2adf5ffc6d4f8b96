"""A fleet directory: the CA, one folder per member, and ``fleet.json`` (the member list).

Layout (issue #15)::

    DIR/fleet.json            fleet name, members and roles, SANs, validity (no secrets)
    DIR/ca.pem                the fleet CA certificate (every member needs it)
    DIR/ca-key.pem            the CA key, 0600: needed to enrol, never at run time
    DIR/<member>/cert.pem     CN = member id
    DIR/<member>/key.pem      0600
    DIR/<member>/zenoh.json5  the member's complete Zenoh config

Every change of the member list rewrites every member's config, since each one carries the
whole fleet's access control.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from peer.config import valid_id
from peer.fleet import certs
from peer.fleet.policy import SIM, WATCH, Member, access_control, members_of, role_of
from peer.fleet.zconfig import TlsFiles, member_config, write_config

log = logging.getLogger(__name__)

MANIFEST = "fleet.json"
ROUTER_LISTEN = "tls/0.0.0.0:7447"
CA_CERT = "ca.pem"
CA_KEY = "ca-key.pem"
CERT = "cert.pem"
KEY = "key.pem"
ZCONF = "zenoh.json5"


class FleetError(ValueError):
    """A problem with fleet files: the message names the file and the problem, on one line."""


@dataclass
class FleetSpec:
    fleet: str = "default"
    members: list[Member] = field(default_factory=list)
    ips: tuple[str, ...] = certs.DEFAULT_SANS_IP
    dns: tuple[str, ...] = certs.DEFAULT_SANS_DNS
    days: int = 365
    ca_days: int = 3650
    verify_name: bool = True
    # The router variant: members are clients of these site routers (tls/HOST:PORT).
    connect: tuple[str, ...] = ()
    # Where the folder will be on the members' machines, if not here: the configs name the
    # PEM files by absolute path there.
    install_dir: str | None = None

    def __post_init__(self) -> None:
        if not valid_id(self.fleet):
            raise FleetError(f"fleet name {self.fleet!r}: expected [A-Za-z0-9_-]{{1,32}}")
        if self.days < 1 or self.ca_days < 1:
            raise FleetError("--days and --ca-days must be >= 1")
        for ep in self.connect:
            if not ep.startswith("tls/"):
                raise FleetError(f"--connect {ep}: a secure fleet connects on tls/HOST:PORT")
        if self.install_dir is not None and not Path(self.install_dir).is_absolute():
            raise FleetError(f"--install-dir {self.install_dir}: must be an absolute path")
        try:
            certs.Sans(tuple(self.ips), tuple(self.dns))
        except ValueError as exc:
            raise FleetError(str(exc)) from exc

    @property
    def sans(self) -> certs.Sans:
        return certs.Sans(tuple(self.ips), tuple(self.dns))

    @property
    def robots(self) -> list[str]:
        return [m.id for m in self.members if m.role == "robot"]

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["members"] = [asdict(m) for m in self.members]
        d["ips"], d["dns"], d["connect"] = list(self.ips), list(self.dns), list(self.connect)
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> FleetSpec:
        return cls(fleet=d["fleet"], members=[Member(**m) for m in d["members"]],
                   ips=tuple(d["ips"]), dns=tuple(d["dns"]), days=int(d["days"]),
                   ca_days=int(d["ca_days"]), verify_name=bool(d.get("verify_name", True)),
                   connect=tuple(d.get("connect", ())), install_dir=d.get("install_dir"))

    @property
    def routers(self) -> list[str]:
        return [m.id for m in self.members if m.role == "router"]


def check_robot_ids(robots: list[str]) -> None:
    if not robots:
        raise FleetError("--robots: name at least one robot")
    seen: set[str] = set()
    for r in robots:
        if not valid_id(r):
            raise FleetError(f"robot id {r!r}: expected [A-Za-z0-9_-]{{1,32}}")
        if r in (SIM, WATCH):
            raise FleetError(f"robot id {r!r} is reserved for the {r} member")
        if r in seen:
            raise FleetError(f"robot id {r!r} given twice")
        seen.add(r)


def load_spec(root: Path) -> FleetSpec:
    path = root / MANIFEST
    try:
        return FleetSpec.from_json(json.loads(path.read_text()))
    except OSError as exc:
        raise FleetError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    except (ValueError, KeyError, TypeError) as exc:
        raise FleetError(f"{path}: not a fleet manifest ({exc})") from exc


def _save_spec(root: Path, spec: FleetSpec) -> None:
    (root / MANIFEST).write_text(json.dumps(spec.to_json(), indent=2) + "\n")


def _load_ca(root: Path) -> certs.Issued:
    try:
        return certs.load_issued(root / CA_CERT, root / CA_KEY)
    except OSError as exc:
        raise FleetError(f"{exc.filename}: cannot read ({exc.strerror}); enrolling needs the "
                         "CA key") from exc


def _enrol(root: Path, ca: certs.Issued, member: str, spec: FleetSpec) -> None:
    d = root / member
    d.mkdir(mode=0o700, exist_ok=True)
    issued = certs.issue_member(ca, member, spec.sans, spec.days)
    certs.write_public(d / CERT, certs.cert_pem(issued.cert))
    certs.write_private(d / KEY, certs.key_pem(issued.key))


def write_configs(root: Path, spec: FleetSpec) -> list[Path]:
    """Every member's zenoh.json5 from the member list (the access control is the same)."""
    acl = access_control(spec.fleet, spec.members)
    at = Path(spec.install_dir) if spec.install_dir else root
    out = []
    for m in spec.members:
        d = root / m.id
        files = TlsFiles(at / CA_CERT, at / m.id / CERT, at / m.id / KEY)
        if m.role == "router":
            # A site router: a fixed TLS port, no multicast (sites are joined by connect).
            conf = member_config(files, acl, listen=(ROUTER_LISTEN,), multicast=False,
                                 verify_name=spec.verify_name, mode="router")
        elif spec.connect:
            # Clients of the site routers: Zenoh 1.x routers broker clients, while peers south
            # of a router are taken to be meshed among themselves and are not forwarded for.
            conf = member_config(files, acl, listen=(), connect=spec.connect, multicast=False,
                                 verify_name=spec.verify_name, mode="client")
        else:
            conf = member_config(files, acl, verify_name=spec.verify_name)
        header = (f"Zenoh config of fleet member {m.id} ({m.role}) of fleet {spec.fleet}, "
                  "written by `swarm fleet`.\nTLS links only, mutual TLS, access control with "
                  "default deny (docs/security.md).\nRewritten whenever a member is added or "
                  "removed: edit the fleet, not this file.")
        write_config(d / ZCONF, conf, header)
        out.append(d / ZCONF)
    return out


def init_fleet(root: Path, robots: list[str], spec: FleetSpec,
               routers: list[str] | None = None) -> FleetSpec:
    root = root.resolve()
    check_robot_ids(robots)
    routers = list(routers or [])
    check_robot_ids(robots + routers)
    if (root / CA_CERT).exists() or (root / MANIFEST).exists():
        raise FleetError(f"{root}: already holds a fleet; enrol with `swarm fleet add`")
    root.mkdir(parents=True, exist_ok=True)
    spec.members = members_of(robots, routers)
    ca = certs.make_ca(spec.fleet, spec.ca_days)
    certs.write_public(root / CA_CERT, certs.cert_pem(ca.cert))
    certs.write_private(root / CA_KEY, certs.key_pem(ca.key))
    for m in spec.members:
        _enrol(root, ca, m.id, spec)
    _save_spec(root, spec)
    write_configs(root, spec)
    log.debug("fleet %s: CA and %d members in %s", spec.fleet, len(spec.members), root)
    return spec


def add_robot(root: Path, robot: str, ips: tuple[str, ...] | None = None,
              dns: tuple[str, ...] | None = None, days: int | None = None) -> FleetSpec:
    root = root.resolve()
    spec = load_spec(root)
    check_robot_ids([robot])
    if any(m.id == robot for m in spec.members):
        raise FleetError(f"{root}: {robot} is already a member")
    ca = _load_ca(root)
    one = FleetSpec(fleet=spec.fleet, ips=ips if ips is not None else spec.ips,
                    dns=dns if dns is not None else spec.dns, days=days or spec.days,
                    ca_days=spec.ca_days)
    _enrol(root, ca, robot, one)
    robots = [*spec.robots, robot]
    spec.members = members_of(robots, spec.routers)
    _save_spec(root, spec)
    write_configs(root, spec)
    return spec


def remove_robot(root: Path, robot: str) -> FleetSpec:
    """Retire a robot: off the member list and every config; its key and certificate deleted.
    Its certificate still chains to the CA, but no policy names it: every member denies it."""
    root = root.resolve()
    spec = load_spec(root)
    if role_of(robot) != "robot" or robot not in spec.robots:
        raise FleetError(f"{root}: {robot} is not a robot of the fleet "
                         f"(robots: {', '.join(spec.robots)})")
    spec.members = members_of([r for r in spec.robots if r != robot], spec.routers)
    _save_spec(root, spec)
    write_configs(root, spec)
    shutil.rmtree(root / robot, ignore_errors=True)
    return spec


@dataclass
class MemberRow:
    member: str
    role: str
    common_name: str | None
    fingerprint: str
    not_before: str
    not_after: str
    days_left: float
    sans: list[str]


def show_fleet(root: Path) -> tuple[FleetSpec, list[MemberRow]]:
    import datetime as dt

    root = root.resolve()
    spec = load_spec(root)
    now = dt.datetime.now(dt.UTC)
    rows: list[MemberRow] = []
    entries = [("ca", "ca", root / CA_CERT)] + [(m.id, m.role, root / m.id / CERT)
                                                for m in spec.members]
    for mid, role, path in entries:
        try:
            c = certs.load_cert(path)
        except (OSError, ValueError) as exc:
            raise FleetError(f"{path}: cannot read a certificate ({exc})") from exc
        s = certs.sans_of(c)
        rows.append(MemberRow(mid, role, certs.common_name(c), certs.fingerprint(c),
                              c.not_valid_before_utc.isoformat(), c.not_valid_after_utc.isoformat(),
                              round((c.not_valid_after_utc - now).total_seconds() / 86400, 1),
                              [*s.dns, *s.ips]))
    return spec, rows


def key_mode(path: Path) -> int:
    return os.stat(path).st_mode & 0o777
