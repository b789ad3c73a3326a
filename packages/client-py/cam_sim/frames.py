"""Compact state frames (AgentStateFrame): the hub's binary columns of states, decoded without a dict per state.

Layout (docs/protocol.md, "Compact state frames"), little-endian, offsets from the start of the frame:
  header, 24 bytes: u8 version (1) | u8 flags | u16 header bytes | u32 states | u32 handleSpace | u32 blocks
                    | f64 hubTime (ms)
  each block, starting at a multiple of 8: u32 n | u32 0 | f64 t[n] | f32 position[3n] | f32 velocity[3n]
                    | f32 attitude[3n] | u32 handle[n] | u32 seq[n] | u32 epoch[n] (0xFFFFFFFF: none) | u8 mode[n]
                    | zero padding to a multiple of 8
Agents are named by the numeric handle of their announcement and snapshot entry; `HandleTable` keeps the map (a
removal forgets its handle, which the hub may give another agent later, in its announcement) and
drops frames of another handleSpace (another hub process), as the protocol says.
"""

import base64
import binascii
import struct
import sys
from array import array
from collections.abc import Iterator
from typing import Any, get_args

from .models import AgentAnnouncement, AgentState, FlightMode, WorldSnapshot

FRAME_VERSION = 1
HEADER_BYTES = 24
BLOCK_HEADER_BYTES = 8
BYTES_PER_STATE = 8 + 3 * 12 + 3 * 4 + 1
NO_EPOCH = 0xFFFFFFFF
#: Flight modes in the order of their index in a frame's mode column (FlightMode's list in the protocol).
FLIGHT_MODES: tuple[FlightMode, ...] = get_args(FlightMode)

_HEADER = struct.Struct("<BBHIIId")
_BLOCK_HEADER = struct.Struct("<II")
_U32 = "I" if array("I").itemsize == 4 else "L"
_SWAP = sys.byteorder == "big"  # the frame is little-endian; array() reads native order


class FrameError(ValueError):
    """A frame that cannot be decoded; the message names what is wrong (`AgentStateFrame: frame: ...`)."""


def block_bytes(n: int) -> int:
    """Bytes of a block of n states, padding included."""
    return (BLOCK_HEADER_BYTES + BYTES_PER_STATE * n + 7) & ~7


class StateFrame:
    """One decoded frame: columns of `count` states. Vectors are interleaved (`position[3 * i + k]`); `ids[i]` is
    None for a handle this client was never told of. The columns are `array.array`s (float64 t, float32 vectors,
    uint32 handle/seq/epoch) and `mode` is bytes of FLIGHT_MODES indices: no object per state."""

    __slots__ = ("handle_space", "hub_time", "count", "handles", "ids", "t", "position", "velocity", "attitude",
                 "seq", "epoch", "mode")

    def __init__(self, handle_space: int, hub_time: float, count: int) -> None:
        self.handle_space = handle_space
        self.hub_time = hub_time  # ms, when the hub built the frame
        self.count = count
        self.handles = array(_U32)
        self.ids: list[str | None] = []
        self.t = array("d")
        self.position = array("f")
        self.velocity = array("f")
        self.attitude = array("f")
        self.seq = array(_U32)
        self.epoch = array(_U32)
        self.mode = b""

    def __len__(self) -> int:
        return self.count

    def mode_of(self, i: int) -> FlightMode:
        index = self.mode[i]
        return FLIGHT_MODES[index] if index < len(FLIGHT_MODES) else "hold"

    def state(self, i: int) -> AgentState:
        """State i as an AgentState dict (vectors as the float32 values the frame carries; id "" for an unknown
        handle)."""
        k = 3 * i
        p, v, a = self.position, self.velocity, self.attitude
        out: AgentState = {"id": self.ids[i] or "", "seq": self.seq[i], "t": self.t[i],
                           "position": [p[k], p[k + 1], p[k + 2]], "velocity": [v[k], v[k + 1], v[k + 2]],
                           "attitude": [a[k], a[k + 1], a[k + 2]], "mode": self.mode_of(i)}
        if self.epoch[i] != NO_EPOCH:
            out["epoch"] = self.epoch[i]
        return out

    def states(self) -> Iterator[AgentState]:
        """The states as AgentState dicts, for code that wants them; states of unknown handles are skipped."""
        for i in range(self.count):
            if self.ids[i] is not None:
                yield self.state(i)

    def numpy(self) -> dict[str, Any]:
        """The columns as numpy arrays (vectors shaped (count, 3)); needs numpy (the pandas extra brings it)."""
        import numpy as np

        return {"handle": np.frombuffer(self.handles, dtype=np.uint32), "t": np.frombuffer(self.t, dtype=np.float64),
                "position": np.frombuffer(self.position, dtype=np.float32).reshape(-1, 3),
                "velocity": np.frombuffer(self.velocity, dtype=np.float32).reshape(-1, 3),
                "attitude": np.frombuffer(self.attitude, dtype=np.float32).reshape(-1, 3),
                "seq": np.frombuffer(self.seq, dtype=np.uint32), "epoch": np.frombuffer(self.epoch, dtype=np.uint32),
                "mode": np.frombuffer(self.mode, dtype=np.uint8)}


def frame_bytes(frame: Any) -> bytes | memoryview:
    """The bytes of an AgentStateFrame's `frame`: MessagePack bin as is, JSON base64 text decoded."""
    if isinstance(frame, (bytes, bytearray, memoryview)):
        return frame
    if isinstance(frame, str):
        try:
            return base64.b64decode(frame, validate=True)
        except (binascii.Error, ValueError) as exc:
            raise FrameError(f"AgentStateFrame: frame: not base64 ({exc})") from None
    raise FrameError(f"AgentStateFrame: frame: expected bytes (MessagePack bin) or base64 text, got {type(frame).__name__}")


def _column(code: str, data: memoryview, start: int, count: int) -> "array[Any]":
    column = array(code)
    column.frombytes(data[start:start + count * column.itemsize])
    if _SWAP:
        column.byteswap()
    return column


def decode_frame(frame: Any, ids: "dict[int, str] | None" = None) -> StateFrame:
    """Decodes a frame (bytes, or base64 text from a JSON connection); `ids` maps handles to agent ids."""
    data = memoryview(frame_bytes(frame)).cast("B")
    size = len(data)
    if size < HEADER_BYTES:
        raise FrameError(f"AgentStateFrame: frame: {size} bytes, shorter than the {HEADER_BYTES}-byte header")
    version, _flags, header, count, space, blocks, hub_time = _HEADER.unpack_from(data, 0)
    if version != FRAME_VERSION:
        raise FrameError(f"AgentStateFrame: frame: layout version {version}, this decoder reads version {FRAME_VERSION}")
    if header < HEADER_BYTES or header > size:
        raise FrameError(f"AgentStateFrame: frame: header size {header} bytes, outside {HEADER_BYTES}..{size}")
    out = StateFrame(space, hub_time, count)
    at, held = header, 0
    for b in range(blocks):
        if at + BLOCK_HEADER_BYTES > size:
            raise FrameError(f"AgentStateFrame: frame: block {b} starts past the end ({size} bytes)")
        n, _zero = _BLOCK_HEADER.unpack_from(data, at)
        if at + block_bytes(n) > size or held + n > count:
            raise FrameError(f"AgentStateFrame: frame: block {b} of {n} states overruns the frame "
                             f"({size} bytes, {count} states)")
        c = at + BLOCK_HEADER_BYTES
        out.t.extend(_column("d", data, c, n))
        c += 8 * n
        out.position.extend(_column("f", data, c, 3 * n))
        c += 12 * n
        out.velocity.extend(_column("f", data, c, 3 * n))
        c += 12 * n
        out.attitude.extend(_column("f", data, c, 3 * n))
        c += 12 * n
        out.handles.extend(_column(_U32, data, c, n))
        c += 4 * n
        out.seq.extend(_column(_U32, data, c, n))
        c += 4 * n
        out.epoch.extend(_column(_U32, data, c, n))
        c += 4 * n
        out.mode += bytes(data[c:c + n])
        held += n
        at += block_bytes(n)
    if held != count:
        raise FrameError(f"AgentStateFrame: frame: header says {count} states, blocks hold {held}")
    if ids is not None:
        get = ids.get
        out.ids = [get(h) for h in out.handles]
    return out


class HandleTable:
    """handle -> agent id, from snapshots (each names its handleSpace) and announcements, forgotten on removals: a hub
    gives a removed agent's handle to another agent later, in that agent's announcement. A frame of another
    handleSpace than the last snapshot's is from another hub process: `decode` returns None and counts it."""

    def __init__(self) -> None:
        self.space: int | None = None
        self.ids: dict[int, str] = {}
        self.handles: dict[str, int] = {}  # id -> handle, so a removal forgets its handle
        self.foreign = 0  # frames ignored: another handleSpace
        self.unknown = 0  # states whose handle this table did not know

    def snapshot(self, snapshot: WorldSnapshot) -> None:
        space = snapshot.get("handleSpace")
        if space is not None and space != self.space:
            self.space, self.ids, self.handles = space, {}, {}
        for entry in snapshot.get("agents", []):
            announcement = entry.get("announcement", {})
            handle = entry.get("handle", announcement.get("handle"))
            if handle is not None and "id" in announcement:
                self._name(handle, announcement["id"])

    def announced(self, announcement: AgentAnnouncement) -> None:
        """An announcement names its agent's handle, which may have been another (removed) agent's."""
        handle = announcement.get("handle")
        if handle is not None:
            self._name(handle, announcement["id"])

    def removed(self, agent_id: str) -> None:
        """A removed agent's handle names nobody until an announcement gives it again."""
        handle = self.handles.pop(agent_id, None)
        if handle is not None and self.ids.get(handle) == agent_id:
            del self.ids[handle]

    def _name(self, handle: int, agent_id: str) -> None:
        was = self.ids.get(handle)
        if was is not None and was != agent_id and self.handles.get(was) == handle:
            del self.handles[was]
        old = self.handles.get(agent_id)
        if old is not None and old != handle and self.ids.get(old) == agent_id:
            del self.ids[old]
        self.ids[handle] = agent_id
        self.handles[agent_id] = handle

    def id_of(self, handle: int) -> str | None:
        return self.ids.get(handle)

    def decode(self, frame: Any) -> StateFrame | None:
        decoded = decode_frame(frame, self.ids)
        if self.space is not None and decoded.handle_space != self.space:
            self.foreign += 1
            return None
        self.unknown += decoded.ids.count(None)
        return decoded
