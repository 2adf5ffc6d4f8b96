"""The certificate tool: CA, member certificates, key files, add / remove / show."""

from __future__ import annotations

import datetime as dt
import ipaddress
import json
import stat
from pathlib import Path

import pytest
from cryptography import x509
from cryptography.x509.oid import ExtendedKeyUsageOID

from peer.fleet import certs
from peer.fleet.store import FleetError, FleetSpec, add_robot, init_fleet, remove_robot, show_fleet
from peer.fleet.zconfig import read_config

MEMBERS = ["r1", "r2", "r3", "r4", "sim", "watch"]


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def _sans(cert: x509.Certificate) -> tuple[set[str], set[str]]:
    ext = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    return ({str(i) for i in ext.get_values_for_type(x509.IPAddress)},
            set(ext.get_values_for_type(x509.DNSName)))


def test_every_member_gets_a_certificate_named_after_it_signed_by_the_ca(fleet_dir: Path):
    ca = certs.load_cert(fleet_dir / "ca.pem")
    bc = ca.extensions.get_extension_for_class(x509.BasicConstraints).value
    assert bc.ca and bc.path_length == 0
    assert sorted(p.name for p in fleet_dir.iterdir() if p.is_dir()) == sorted(MEMBERS)
    for m in MEMBERS:
        cert = certs.load_cert(fleet_dir / m / "cert.pem")
        assert certs.common_name(cert) == m
        assert certs.issued_by(cert, ca)
        assert certs.key_matches(cert, certs.load_key(fleet_dir / m / "key.pem"))
        assert not cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
        eku = cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
        assert set(eku) == {ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH}
        assert _sans(cert) == ({"127.0.0.1"}, {"localhost"})
    # Another member's key does not fit.
    r1 = certs.load_cert(fleet_dir / "r1" / "cert.pem")
    assert not certs.key_matches(r1, certs.load_key(fleet_dir / "r2" / "key.pem"))


def test_validity_dates_follow_days_and_the_ca_outlives_members(tmp_path: Path):
    before = dt.datetime.now(dt.UTC)
    init_fleet(tmp_path / "f", ["a"], FleetSpec(days=30, ca_days=400))
    after = dt.datetime.now(dt.UTC)
    cert = certs.load_cert(tmp_path / "f" / "a" / "cert.pem")
    ca = certs.load_cert(tmp_path / "f" / "ca.pem")
    skew = certs.CLOCK_SKEW + dt.timedelta(seconds=1)
    assert before - skew <= cert.not_valid_before_utc <= after - certs.CLOCK_SKEW
    assert before + dt.timedelta(days=30) - dt.timedelta(seconds=1) <= cert.not_valid_after_utc
    assert cert.not_valid_after_utc <= after + dt.timedelta(days=30)
    assert ca.not_valid_after_utc >= before + dt.timedelta(days=400) - dt.timedelta(seconds=1)
    # A member never outlives its CA.
    ca_i = certs.make_ca("x", days=10)
    m = certs.issue_member(ca_i, "m", certs.Sans(), days=100)
    assert m.cert.not_valid_after_utc == ca_i.cert.not_valid_after_utc


def test_sans_come_from_ip_and_dns(tmp_path: Path):
    init_fleet(tmp_path / "f", ["r1"], FleetSpec(ips=("10.77.0.1", "::1"), dns=("r1.lan",)))
    ips, dns = _sans(certs.load_cert(tmp_path / "f" / "r1" / "cert.pem"))
    assert ips == {"10.77.0.1", str(ipaddress.ip_address("::1"))} and dns == {"r1.lan"}
    with pytest.raises(FleetError, match="not an IP address"):
        FleetSpec(ips=("10.77.0.300",))


def test_keys_are_0600_certificates_0644(fleet_dir: Path):
    assert _mode(fleet_dir / "ca-key.pem") == 0o600
    assert _mode(fleet_dir / "ca.pem") == 0o644
    for m in MEMBERS:
        assert _mode(fleet_dir / m / "key.pem") == 0o600
        assert _mode(fleet_dir / m / "cert.pem") == 0o644
    # Rewriting a key over a looser file tightens it.
    p = fleet_dir / "loose.pem"
    p.write_bytes(b"x")
    p.chmod(0o666)
    certs.write_private(p, b"secret")
    assert _mode(p) == 0o600 and p.read_bytes() == b"secret"


def test_configs_are_tls_only_with_absolute_paths(fleet_dir: Path):
    for m in MEMBERS:
        conf = read_config(fleet_dir / m / "zenoh.json5")
        link = conf["transport"]["link"]
        assert link["protocols"] == ["tls"]
        assert all(e.startswith("tls/") for e in conf["listen"]["endpoints"])
        assert conf["connect"]["endpoints"] == []
        tls = link["tls"]
        assert tls["enable_mtls"] is True
        for k in ("root_ca_certificate", "listen_certificate", "listen_private_key",
                  "connect_certificate", "connect_private_key"):
            assert Path(tls[k]).is_absolute() and Path(tls[k]).is_file()
        assert tls["listen_certificate"] == str((fleet_dir / m / "cert.pem").resolve())
        assert conf["access_control"]["default_permission"] == "deny"


def test_add_and_remove_rewrite_every_members_config(fleet_dir: Path):
    add_robot(fleet_dir, "r5", ips=("10.0.0.5",))
    cert = certs.load_cert(fleet_dir / "r5" / "cert.pem")
    assert certs.common_name(cert) == "r5" and _sans(cert)[0] == {"10.0.0.5"}
    assert certs.issued_by(cert, certs.load_cert(fleet_dir / "ca.pem"))
    for m in [*MEMBERS, "r5"]:
        acl = read_config(fleet_dir / m / "zenoh.json5")["access_control"]
        assert ["r5"] in [s["cert_common_names"] for s in acl["subjects"]]
    with pytest.raises(FleetError, match="already a member"):
        add_robot(fleet_dir, "r5")
    remove_robot(fleet_dir, "r5")
    assert not (fleet_dir / "r5").exists()
    for m in MEMBERS:
        acl = read_config(fleet_dir / m / "zenoh.json5")["access_control"]
        assert ["r5"] not in [s["cert_common_names"] for s in acl["subjects"]]
    assert [m["id"] for m in json.loads((fleet_dir / "fleet.json").read_text())["members"]] \
        == MEMBERS


def test_init_refuses_bad_ids_and_an_existing_fleet(tmp_path: Path, fleet_dir: Path):
    with pytest.raises(FleetError, match="already holds a fleet"):
        init_fleet(fleet_dir, ["r1"], FleetSpec())
    with pytest.raises(FleetError, match="reserved"):
        init_fleet(tmp_path / "a", ["sim"], FleetSpec())
    with pytest.raises(FleetError, match="given twice"):
        init_fleet(tmp_path / "b", ["r1", "r1"], FleetSpec())
    with pytest.raises(FleetError, match="expected"):
        init_fleet(tmp_path / "c", ["r/1"], FleetSpec())


def test_show_lists_members_fingerprints_and_expiry(fleet_dir: Path, capsys):
    from swarm_cli.main import main

    spec, rows = show_fleet(fleet_dir)
    assert spec.fleet == "default"
    assert [r.member for r in rows] == ["ca", *MEMBERS]
    r3 = next(r for r in rows if r.member == "r3")
    cert = certs.load_cert(fleet_dir / "r3" / "cert.pem")
    assert r3.fingerprint == certs.fingerprint(cert) and len(r3.fingerprint) == 95
    assert r3.not_after == cert.not_valid_after_utc.isoformat()
    assert 364 < r3.days_left <= 365
    assert main(["fleet", "show", str(fleet_dir), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert [m["member"] for m in shown["members"]] == ["ca", *MEMBERS]


def test_cli_init_and_add(tmp_path: Path, capsys):
    from swarm_cli.main import main

    d = tmp_path / "cli"
    assert main(["fleet", "init", str(d), "--robots", "a1", "a2", "--ip", "127.0.0.1",
                 "10.1.1.1", "--dns", "localhost", "--days", "7"]) == 0
    assert main(["fleet", "add", str(d), "a3"]) == 0
    assert main(["fleet", "init", str(d), "--robots", "a1"]) == 2
    assert "already holds a fleet" in capsys.readouterr().err
    cert = certs.load_cert(d / "a3" / "cert.pem")
    assert _sans(cert)[0] == {"127.0.0.1", "10.1.1.1"}  # the fleet's SANs by default
    left = cert.not_valid_after_utc - dt.datetime.now(dt.UTC)
    assert dt.timedelta(days=6.99) < left <= dt.timedelta(days=7)
