"""The ROS graph as rmw_zenoh keeps it: one liveliness token per node, publisher, subscriber.

Layout (rmw_zenoh_cpp liveliness_utils.cpp, ``Entity``)::

    @ros2_lv/<domain>/<zid>/<nid>/<id>/<NN|MP|MS>/<enclave>/<namespace>/<node>
        [/<topic>/<dds_ type>/<RIHS01 hash>/<qos>]

with every '/' inside a chunk replaced by '%' (so the root enclave and namespace are '%').
QoS is ``<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:
<liveliness>,<lease s>,<ns>`` with a field left empty when it is rmw_zenoh's default
(reliable, volatile, keep last 42, infinite durations, automatic liveliness).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from ros2link.types import dds_type_name, type_hash

ADMIN_SPACE = "@ros2_lv"
NODE, PUBLISHER, SUBSCRIPTION = "NN", "MP", "MS"
# Keep last 10 (rclcpp's default depth), every other field rmw_zenoh's default.
QOS_DEPTH_10 = "::,10:,:,:,,"


def mangle(name: str) -> str:
    return name.replace("/", "%")


@dataclass(frozen=True)
class NodeIdentity:
    domain: int
    zid: str  # the Zenoh session id, as Zenoh prints it
    namespace: str  # /r1
    name: str  # swarm_peer
    nid: int = 0
    enclave: str = "/"

    def entity_key(self, eid: int, kind: str, topic: str | None = None,
                   typename: str | None = None, qos: str = QOS_DEPTH_10) -> str:
        parts = [ADMIN_SPACE, str(self.domain), self.zid, str(self.nid), str(eid), kind,
                 mangle(self.enclave), mangle(self.namespace), mangle(self.name)]
        if kind != NODE:
            if topic is None or typename is None:
                raise ValueError("a publisher or subscription token needs its topic and type")
            parts += [mangle(topic), dds_type_name(typename), type_hash(typename), qos]
        return "/".join(parts)

    def node_key(self) -> str:
        return self.entity_key(self.nid, NODE)


def gid_of(token_key: str) -> bytes:
    """A 16-byte gid that names the entity: a hash of its liveliness key (rmw_zenoh hashes
    the same key with XXH3-128; subscribers treat the gid as opaque)."""
    return hashlib.blake2b(token_key.encode(), digest_size=16).digest()


def parse_entity_key(key: str) -> dict[str, str]:
    """The named chunks of a graph token; ValueError when it is not one."""
    parts = key.split("/")
    names = ("admin", "domain", "zid", "nid", "id", "kind", "enclave", "namespace", "node",
             "topic", "type", "hash", "qos")
    if parts[0] != ADMIN_SPACE or len(parts) not in (9, 13) or "" in parts:
        raise ValueError(f"not an rmw_zenoh graph token: {key!r}")
    out = dict(zip(names, parts, strict=False))
    if (out["kind"] == NODE) != (len(parts) == 9):
        raise ValueError(f"graph token {key!r}: kind {out['kind']} with {len(parts)} chunks")
    return out
