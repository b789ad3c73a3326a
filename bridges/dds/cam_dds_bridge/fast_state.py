"""Hand-written XCDR2 codec for cam::AgentState, the bulk of the traffic.

cyclonedds' Python serializer walks each member through an interpreter of ops (about 0.2 ms per
state here), too slow for 10,000 states per second. This codec packs the same bytes with two
struct calls: encapsulation D_CDR2_LE, the appendable DHEADER, then the members with XCDR2's
4-byte maximum alignment, and the @optional epoch as a presence byte. tests/test_fast_state.py
checks it byte for byte against cyclonedds' own serializer on seeded random states.
"""

import struct
from typing import Any

HEADER = b"\x00\x09\x00\x00"  # D_CDR2_LE, no options
_U32 = struct.Struct("<I")
_NUMBERS = struct.Struct("<I10d")  # seq, t, position[3], velocity[3], attitude[3]
_PAD = (b"", b"\x00\x00\x00", b"\x00\x00", b"\x00")  # indexed by length % 4


def encode(state: Any) -> bytes:
    return pack(state.id, state.seq, state.t, state.position, state.velocity, state.attitude, state.mode, state.epoch)


def pack(ident_text: str, seq: int, t: float, p: Any, v: Any, a: Any, mode_text: str, epoch: int | None) -> bytes:
    """The CDR bytes of one AgentState from its members (already checked by the caller)."""
    ident = ident_text.encode() + b"\x00"
    mode = mode_text.encode() + b"\x00"
    parts = [_U32.pack(len(ident)), ident, _PAD[len(ident) % 4],
             _NUMBERS.pack(seq, t, p[0], p[1], p[2], v[0], v[1], v[2], a[0], a[1], a[2]),
             _U32.pack(len(mode)), mode]
    size = 4 + len(ident) + len(_PAD[len(ident) % 4]) + _NUMBERS.size + 4 + len(mode)
    if epoch is None:
        parts.append(b"\x00")
        size += 1
    else:
        pad = _PAD[(size + 1) % 4]
        parts += [b"\x01", pad, _U32.pack(epoch)]
        size += 1 + len(pad) + 4
    return HEADER + _U32.pack(size) + b"".join(parts)


def decode(cls: Any, data: bytes) -> Any:
    """Decodes D_CDR2_LE bytes; members after epoch (a newer appendable writer) are skipped."""
    (size,) = _U32.unpack_from(data, 4)
    end = 8 + size
    offset = 8
    (length,) = _U32.unpack_from(data, offset)
    offset += 4
    ident = data[offset:offset + length - 1].decode()
    offset += length
    offset += -(offset - 4) % 4
    numbers = _NUMBERS.unpack_from(data, offset)
    offset += _NUMBERS.size
    (length,) = _U32.unpack_from(data, offset)
    offset += 4
    mode = data[offset:offset + length - 1].decode()
    offset += length
    epoch = None
    if offset < end and data[offset] == 1:
        offset += 1
        offset += -(offset - 4) % 4
        (epoch,) = _U32.unpack_from(data, offset)
    return cls(id=ident, seq=numbers[0], t=numbers[1], position=list(numbers[2:5]), velocity=list(numbers[5:8]),
               attitude=list(numbers[8:11]), mode=mode, epoch=epoch)
