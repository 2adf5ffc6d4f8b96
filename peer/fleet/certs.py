"""The fleet CA and member certificates, with the ``cryptography`` library (no crypto of ours).

Keys are ECDSA P-256 (what rustls, under Zenoh's TLS, accepts and what is fast to handshake).
A member certificate's common name is the member id: Zenoh's access control matches subjects
by ``cert_common_names``. Every member both listens and connects, so each certificate is
valid for server and client authentication; its SANs are the addresses and names peers dial
(rustls checks the SAN, never the CN, when ``verify_name_on_connect`` is on).
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

# Certificates start this long before "now": robots whose clocks lag a little still accept them.
CLOCK_SKEW = dt.timedelta(minutes=5)
DEFAULT_SANS_IP = ("127.0.0.1",)
DEFAULT_SANS_DNS = ("localhost",)


@dataclass(frozen=True)
class Sans:
    """Subject alternative names put in every member certificate."""

    ips: tuple[str, ...] = DEFAULT_SANS_IP
    dns: tuple[str, ...] = DEFAULT_SANS_DNS

    def __post_init__(self) -> None:
        for ip in self.ips:
            try:
                ipaddress.ip_address(ip)
            except ValueError as exc:
                raise ValueError(f"--ip {ip!r}: not an IP address") from exc
        for name in self.dns:
            if not name or any(c.isspace() for c in name) or "/" in name:
                raise ValueError(f"--dns {name!r}: not a DNS name")

    def general_names(self) -> list[x509.GeneralName]:
        out: list[x509.GeneralName] = [x509.DNSName(n) for n in self.dns]
        out += [x509.IPAddress(ipaddress.ip_address(ip)) for ip in self.ips]
        return out


@dataclass
class Issued:
    cert: x509.Certificate
    key: ec.EllipticCurvePrivateKey


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


def new_key() -> ec.EllipticCurvePrivateKey:
    return ec.generate_private_key(ec.SECP256R1())


def make_ca(fleet: str, days: int, now: dt.datetime | None = None) -> Issued:
    """A self-signed fleet CA that may sign member certificates only (path length 0)."""
    now = now or _now()
    key = new_key()
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"swarm fleet {fleet} CA"),
                      x509.NameAttribute(NameOID.ORGANIZATION_NAME, "swarm")])
    ski = x509.SubjectKeyIdentifier.from_public_key(key.public_key())
    cert = (x509.CertificateBuilder()
            .subject_name(name).issuer_name(name)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - CLOCK_SKEW)
            .not_valid_after(now + dt.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False,
                                         key_encipherment=False, data_encipherment=False,
                                         key_agreement=False, key_cert_sign=True, crl_sign=True,
                                         encipher_only=False, decipher_only=False),
                           critical=True)
            .add_extension(ski, critical=False)
            .sign(key, hashes.SHA256()))
    return Issued(cert, key)


def issue_member(ca: Issued, member: str, sans: Sans, days: int,
                 now: dt.datetime | None = None) -> Issued:
    """A certificate for ``member`` (CN = member id), signed by the fleet CA."""
    now = now or _now()
    key = new_key()
    not_after = min(now + dt.timedelta(days=days), ca.cert.not_valid_after_utc)
    cert = (x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, member),
                                     x509.NameAttribute(NameOID.ORGANIZATION_NAME, "swarm")]))
            .issuer_name(ca.cert.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - CLOCK_SKEW)
            .not_valid_after(not_after)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, content_commitment=False,
                                         key_encipherment=False, data_encipherment=False,
                                         key_agreement=True, key_cert_sign=False, crl_sign=False,
                                         encipher_only=False, decipher_only=False),
                           critical=True)
            # Each member listens (server) and dials (client) in the mesh.
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                  ExtendedKeyUsageOID.CLIENT_AUTH]),
                           critical=False)
            .add_extension(x509.SubjectAlternativeName(sans.general_names()), critical=False)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()),
                           critical=False)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(
                ca.key.public_key()), critical=False)
            .sign(ca.key, hashes.SHA256()))
    return Issued(cert, key)


# -- files -------------------------------------------------------------------------------------

def cert_pem(cert: x509.Certificate) -> bytes:
    return cert.public_bytes(serialization.Encoding.PEM)


def key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def write_private(path: Path, data: bytes) -> None:
    """Write a secret: created 0600 (never briefly world-readable), 0600 also if it existed."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, data)
    finally:
        os.close(fd)


def write_public(path: Path, data: bytes) -> None:
    path.write_bytes(data)
    os.chmod(path, 0o644)


def load_cert(path: Path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def load_key(path: Path) -> ec.EllipticCurvePrivateKey:
    key = serialization.load_pem_private_key(path.read_bytes(), password=None)
    return key  # type: ignore[return-value]


def load_issued(cert_path: Path, key_path: Path) -> Issued:
    return Issued(load_cert(cert_path), load_key(key_path))


# -- facts ---------------------------------------------------------------------------------------

def common_name(cert: x509.Certificate) -> str | None:
    attrs = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return str(attrs[0].value) if attrs else None


def fingerprint(cert: x509.Certificate) -> str:
    """SHA-256 of the DER certificate, as colon-separated hex (what openssl x509 -fingerprint
    -sha256 prints)."""
    return ":".join(f"{b:02X}" for b in cert.fingerprint(hashes.SHA256()))


def sans_of(cert: x509.Certificate) -> Sans:
    try:
        ext = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return Sans((), ())
    return Sans(tuple(str(ip) for ip in ext.get_values_for_type(x509.IPAddress)),
                tuple(ext.get_values_for_type(x509.DNSName)))


def key_matches(cert: x509.Certificate, key: object) -> bool:
    pub = getattr(key, "public_key", None)
    if pub is None:
        return False
    fmt = (serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo)
    return pub().public_bytes(*fmt) == cert.public_key().public_bytes(*fmt)


def issued_by(cert: x509.Certificate, ca: x509.Certificate) -> bool:
    """True when ``ca`` signed ``cert`` (issuer name and signature both checked)."""
    try:
        cert.verify_directly_issued_by(ca)
    except (ValueError, TypeError, InvalidSignature):
        return False
    return True
