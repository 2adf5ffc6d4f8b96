"""The attachment rmw_zenoh puts on every message: sequence number, source timestamp, gid.

rmw_zenoh_cpp ``AttachmentData::serialize_to_zbytes`` writes, with zenoh-ext's serializer:
int64 sequence_number, int64 source_timestamp (ns since the epoch), then the 16-byte gid
(``std::array<uint8_t, 16>``, which the Zenoh serialization format writes as a sequence: a
LEB128 length, 0x10, then the bytes): 33 bytes. We use zenoh-ext's own serializer for it.
"""

from __future__ import annotations

from dataclasses import dataclass

from zenoh import ZBytes
from zenoh.ext import Int64, z_deserialize, z_serialize

GID_SIZE = 16
SIZE = 8 + 8 + 1 + GID_SIZE


@dataclass(frozen=True)
class Attachment:
    sequence_number: int
    source_timestamp_ns: int
    gid: bytes

    def __post_init__(self) -> None:
        if len(self.gid) != GID_SIZE:
            raise ValueError(f"gid must be {GID_SIZE} bytes, got {len(self.gid)}")

    def encode(self) -> bytes:
        return z_serialize((Int64(self.sequence_number), Int64(self.source_timestamp_ns),
                            bytes(self.gid))).to_bytes()


def decode_attachment(raw: bytes | None) -> Attachment:
    """ValueError when ``raw`` is not rmw_zenoh's attachment."""
    if raw is None or len(raw) != SIZE:
        raise ValueError(f"attachment: expected {SIZE} bytes, got "
                         f"{'none' if raw is None else len(raw)}")
    try:
        seq, ts, gid = z_deserialize(tuple[Int64, Int64, bytes], ZBytes(raw))
    except Exception as exc:  # zenoh raises its own ZError
        raise ValueError(f"attachment: {exc}") from exc
    if len(gid) != GID_SIZE:
        raise ValueError(f"attachment: gid of {len(gid)} bytes")
    return Attachment(int(seq), int(ts), bytes(gid))
