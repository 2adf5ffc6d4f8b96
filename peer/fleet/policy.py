"""Zenoh's ``access_control`` block, generated as data from the fleet's member list.

The specification (issue #15, docs/security.md):

* a robot may put only under its own keys ``swarm/<fleet>/robot/<id>/**`` and hold only its
  own liveliness token ``swarm/<fleet>/alive/<id>``;
* ``sim`` may put only under ``swarm/<fleet>/sim/**``;
* ``watch`` may put nothing;
* every member may subscribe (data and liveliness), query ``info``, and a robot may declare
  and reply on its own ``info`` queryable only;
* a site router (the router variant, ``--router``) relays for everyone: it is trusted with the
  whole fleet's traffic on its links, because it judged each sender on the sender's own link
  with this same block before forwarding.

Every rule is an *ingress* rule: in a peer mesh each member is its own gate and judges what
arrives on a link by the certificate common name of that link. One egress rule lets members
send fleet traffic to enrolled members only. Anything not allowed is denied
(``default_permission: "deny"``): a link whose certificate names no member matches no subject.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

ROLES = ("robot", "sim", "watch", "router")
# The fixed members besides the robots: the frame source and the read-only observer.
SIM = "sim"
WATCH = "watch"

ALL_MESSAGES = ("put", "delete", "declare_subscriber", "query", "declare_queryable", "reply",
                "liveliness_token", "declare_liveliness_subscriber", "liveliness_query")
# What a router forwards: everything but deletes (no member deletes).
RELAYED = tuple(m for m in ALL_MESSAGES if m != "delete")


@dataclass(frozen=True)
class Member:
    id: str
    role: str

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ValueError(f"member {self.id}: role must be one of {ROLES}, got {self.role!r}")


def role_of(member_id: str) -> str:
    return member_id if member_id in (SIM, WATCH) else "robot"


def members_of(robots: Iterable[str], routers: Iterable[str] = ()) -> list[Member]:
    """Every robot, then ``sim`` and ``watch``, then the site routers if any."""
    return ([Member(r, "robot") for r in robots] + [Member(SIM, "sim"), Member(WATCH, "watch")]
            + [Member(r, "router") for r in routers])


def _rule(rid: str, messages: Iterable[str], keys: Iterable[str],
          flow: str = "ingress") -> dict[str, Any]:
    return {"id": rid, "messages": list(messages), "flows": [flow], "permission": "allow",
            "key_exprs": list(keys)}


def access_control(fleet: str, members: Iterable[Member]) -> dict[str, Any]:
    """The ``access_control`` block that every member of the fleet runs with."""
    members = list(members)
    root = f"swarm/{fleet}"
    shared = [
        _rule("subscribe", ["declare_subscriber", "declare_liveliness_subscriber",
                            "liveliness_query"], [f"{root}/**"]),
        _rule("query-info", ["query"], [f"{root}/robot/*/info"]),
        # What this member sends, it sends to enrolled members only.
        _rule("send-to-members", ALL_MESSAGES, [f"{root}/**"], flow="egress"),
    ]
    rules = list(shared)
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for m in members:
        own: list[dict[str, Any]] = []
        if m.role == "robot":
            own = [_rule(f"put-{m.id}", ["put"], [f"{root}/robot/{m.id}/**"]),
                   _rule(f"alive-{m.id}", ["liveliness_token"], [f"{root}/alive/{m.id}"]),
                   _rule(f"info-{m.id}", ["declare_queryable", "reply"],
                         [f"{root}/robot/{m.id}/info"])]
        elif m.role == "sim":
            own = [_rule(f"put-{m.id}", ["put"], [f"{root}/sim/**"])]
        elif m.role == "router":
            own = [_rule(f"relay-{m.id}", RELAYED, [f"{root}/**"])]
        rules += own
        subjects.append({"id": f"cn-{m.id}", "cert_common_names": [m.id]})
        policies.append({"id": f"policy-{m.id}",
                         "rules": [r["id"] for r in shared + own],
                         "subjects": [f"cn-{m.id}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules,
            "subjects": subjects, "policies": policies}


def members_in_policy(acl: dict[str, Any]) -> list[str]:
    """The common names the block admits (what a running member will talk to)."""
    out: list[str] = []
    for s in acl.get("subjects", []) or []:
        out += [str(n) for n in s.get("cert_common_names", []) or []]
    return out
