"""Item 4 of issue #15: a member's TLS files checked before any Zenoh session opens.

Each problem raises :class:`FleetError` with one line that names the file and the problem:
a missing or unreadable file, a key that does not match its certificate, an expired or not
yet valid certificate, a certificate from another CA, a member that is not in the fleet.
Zenoh would otherwise open the session and fail every handshake in silence.
"""

from __future__ import annotations

import datetime as dt
import logging
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509

from peer.fleet import certs
from peer.fleet.store import FleetError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CheckedMember:
    id: str
    cert: x509.Certificate
    ca: x509.Certificate


def _read(path: Path, what: str) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError as exc:
        raise FleetError(f"{path}: {what} file is missing") from exc
    except IsADirectoryError as exc:
        raise FleetError(f"{path}: {what} file is a directory") from exc
    except OSError as exc:
        raise FleetError(f"{path}: cannot read the {what} file ({exc.strerror})") from exc


def _cert(path: Path, what: str) -> x509.Certificate:
    data = _read(path, what)
    try:
        return x509.load_pem_x509_certificate(data)
    except ValueError as exc:
        raise FleetError(f"{path}: not a PEM certificate") from exc


def _key(path: Path) -> object:
    from cryptography.hazmat.primitives import serialization

    data = _read(path, "private key")
    mode = os.stat(path).st_mode & 0o777
    if mode & 0o077:  # as ssh does: say so, the key may have been read by others already
        log.warning("%s: private key is readable by others (mode %04o); chmod 600 it", path,
                    mode)
    try:
        return serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError) as exc:
        raise FleetError(f"{path}: not an unencrypted PEM private key") from exc


def _dates(path: Path, cert: x509.Certificate, now: dt.datetime) -> None:
    if now < cert.not_valid_before_utc:
        raise FleetError(f"{path}: certificate not valid before "
                         f"{cert.not_valid_before_utc:%Y-%m-%d %H:%M:%S} UTC (now "
                         f"{now:%Y-%m-%d %H:%M:%S}; check this machine's clock)")
    if now > cert.not_valid_after_utc:
        raise FleetError(f"{path}: certificate expired on "
                         f"{cert.not_valid_after_utc:%Y-%m-%d %H:%M:%S} UTC")


def check_member(ca_path: Path, cert_path: Path, key_path: Path,
                 fleet_members: Iterable[str], expected: str | None = None,
                 now: dt.datetime | None = None) -> CheckedMember:
    """Check a member's CA, certificate and key; ``expected`` is the id the caller asked for
    (``--robot``), ``fleet_members`` the common names the fleet's access control admits."""
    now = now or dt.datetime.now(dt.UTC)
    ca = _cert(ca_path, "CA certificate")
    cert = _cert(cert_path, "certificate")
    key = _key(key_path)
    if not certs.key_matches(cert, key):
        raise FleetError(f"{key_path}: private key does not match the certificate {cert_path}")
    _dates(ca_path, ca, now)
    _dates(cert_path, cert, now)
    if not certs.issued_by(cert, ca):
        raise FleetError(f"{cert_path}: certificate not issued by the fleet CA {ca_path} "
                         f"(its issuer: {cert.issuer.rfc4514_string()})")
    cn = certs.common_name(cert)
    if not cn:
        raise FleetError(f"{cert_path}: certificate has no common name (the member id)")
    if expected is not None and cn != expected:
        raise FleetError(f"{cert_path}: certificate is for member {cn!r}, not {expected!r}")
    members = list(fleet_members)
    if cn not in members:
        raise FleetError(f"{cert_path}: member {cn!r} is not in the fleet (members: "
                         f"{', '.join(members) or 'none'})")
    return CheckedMember(cn, cert, ca)
