"""The attachment rmw_zenoh puts on every message: sequence number, source timestamp, gid.

rmw_zenoh_cpp ``AttachmentData::serialize_to_zbytes`` writes, with zenoh-ext's serializer:
int64 sequence_number, int64 source_timestamp (ns since the epoch), then the 16-byte gid as a
fixed-size array (no length prefix): 32 bytes, little endian.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

GID_SIZE = 16
_HEAD = struct.Struct("<qq")
SIZE = _HEAD.size + GID_SIZE


@dataclass(frozen=True)
class Attachment:
    sequence_number: int
    source_timestamp_ns: int
    gid: bytes

    def __post_init__(self) -> None:
        if len(self.gid) != GID_SIZE:
            raise ValueError(f"gid must be {GID_SIZE} bytes, got {len(self.gid)}")

    def encode(self) -> bytes:
        return _HEAD.pack(self.sequence_number, self.source_timestamp_ns) + bytes(self.gid)


def decode_attachment(raw: bytes | None) -> Attachment:
    """ValueError when ``raw`` is not rmw_zenoh's 32-byte attachment."""
    if raw is None or len(raw) != SIZE:
        raise ValueError(f"attachment: expected {SIZE} bytes, got "
                         f"{'none' if raw is None else len(raw)}")
    seq, ts = _HEAD.unpack_from(raw)
    return Attachment(seq, ts, bytes(raw[_HEAD.size:]))
