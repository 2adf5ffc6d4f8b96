"""rmw_zenoh's topic keys: ``<domain_id>/<topic without leading slash>/<dds_ type>/<RIHS01>``.

(rmw_zenoh_cpp ``TopicInfo``: the fully qualified topic name stripped of its outer slashes.)
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ros2link.types import dds_type_name, ros_type_name, type_hash

_NAME = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")
_HASH = re.compile(r"^RIHS01_[0-9a-f]{64}$")


def check_namespace(ns: str) -> str:
    """A ROS namespace: absolute, no trailing slash (``/r1``, ``/site/r1``)."""
    if not _NAME.fullmatch(ns):
        raise ValueError(f"ROS namespace {ns!r}: expected /name[/name...] (letters, digits, _)")
    return ns


def topic_name(ns: str, relative: str) -> str:
    """The fully qualified name of ``relative`` (e.g. ``camera/image_raw``) under ``ns``."""
    fqn = f"{check_namespace(ns)}/{relative.strip('/')}"
    if not _NAME.fullmatch(fqn):
        raise ValueError(f"ROS topic {fqn!r} is not a valid name")
    return fqn


def topic_key(domain: int, fqn: str, typename: str) -> str:
    if not 0 <= int(domain) <= 232:
        raise ValueError(f"ROS domain id must be within 0..232, got {domain}")
    return f"{int(domain)}/{fqn.strip('/')}/{dds_type_name(typename)}/{type_hash(typename)}"


@dataclass(frozen=True)
class TopicKey:
    domain: int
    topic: str  # fully qualified, with its leading slash
    typename: str  # pkg/msg/Name
    type_hash: str


def parse_topic_key(key: str) -> TopicKey:
    """The parts of an rmw_zenoh topic key; ValueError when it does not have that layout."""
    parts = key.split("/")
    if len(parts) < 4 or not parts[0].isdigit():
        raise ValueError(f"not an rmw_zenoh topic key: {key!r}")
    if not _HASH.fullmatch(parts[-1]):
        raise ValueError(f"{key!r}: last chunk is not a RIHS01 hash")
    typename = ros_type_name(parts[-2])
    return TopicKey(int(parts[0]), "/" + "/".join(parts[1:-2]), typename, parts[-1])
