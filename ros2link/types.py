"""The ROS 2 message types: rosbags' typestore of the standard ones, plus the definitions
shipped in ``ros2link/msg`` (vision_msgs, which no rosbags store carries, and our swarm_msgs).

CDR (de)serialisation and the RIHS01 type hashes are rosbags' own; we write no CDR.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

MSG_DIR = Path(__file__).resolve().parent / "msg"
# The ROS 2 distribution whose standard definitions (and so type hashes) we speak.
DISTRO = "ROS2_JAZZY"

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
DETECTION2D_ARRAY = "vision_msgs/msg/Detection2DArray"
WORKER_INTENT = "swarm_msgs/msg/WorkerIntent"
MODE_CHANGE = "swarm_msgs/msg/ModeChange"


class Ros2TypeError(ValueError):
    """A payload that is not a valid CDR message of the type it was taken for."""


def shipped_definitions() -> dict[str, str]:
    """{type name: .msg text} of the definitions in ros2link/msg (pkg/msg/Name.msg)."""
    return {f"{p.parent.parent.name}/msg/{p.stem}": p.read_text()
            for p in sorted(MSG_DIR.glob("*/msg/*.msg"))}


@lru_cache(maxsize=1)
def typestore() -> Any:
    """rosbags' Jazzy typestore with vision_msgs and swarm_msgs registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(getattr(Stores, DISTRO))
    types: dict[str, Any] = {}
    for name, text in shipped_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def msg_class(typename: str) -> Any:
    return typestore().types[typename]


def serialize(msg: Any, typename: str) -> bytes:
    """CDR (little endian, with its 4-byte encapsulation header) of ``msg``."""
    return bytes(typestore().serialize_cdr(msg, typename))


def deserialize(payload: bytes, typename: str) -> Any:
    """The message in ``payload``; Ros2TypeError when it is not a whole ``typename``."""
    if len(payload) < 4 or payload[0] != 0 or payload[1] not in (0, 1):
        raise Ros2TypeError(f"{typename}: no CDR encapsulation header")
    try:
        return typestore().deserialize_cdr(payload, typename)
    except Exception as exc:  # rosbags raises struct / index / its own errors
        raise Ros2TypeError(f"{typename}: {type(exc).__name__}: {exc}") from exc


@lru_cache(maxsize=64)
def type_hash(typename: str) -> str:
    """The RIHS01 type hash (``RIHS01_<64 hex>``), as rosidl computes it."""
    return typestore().hash_rihs01(typename)


def dds_type_name(typename: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_``, the type name in rmw_zenoh's keys."""
    pkg, kind, name = typename.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def ros_type_name(dds_name: str) -> str:
    """The inverse of dds_type_name."""
    parts = dds_name.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_"):
        raise ValueError(f"not a dds_ type name: {dds_name!r}")
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"
