"""The two hub protocols, JSON and MessagePack, as pysignalr protocol objects."""

from typing import Any, Literal

import orjson
from pysignalr.messages import Message
from pysignalr.protocol.abstract import Protocol
from pysignalr.protocol.json import JSONProtocol
from pysignalr.protocol.messagepack import MessagepackProtocol

HubProtocol = Literal["json", "messagepack"]


class FastJsonProtocol(JSONProtocol):
    """pysignalr's JSON hub protocol, encoding with orjson: several times faster, and a NaN or infinity becomes
    null (which the hub refuses, naming the field) instead of invalid JSON."""

    def encode(self, message: Message | Any) -> str:
        return orjson.dumps(message.dump()).decode() + self.record_separator


def make_protocol(name: HubProtocol) -> Protocol:
    if name == "json":
        return FastJsonProtocol()
    if name == "messagepack":
        return MessagepackProtocol()
    raise ValueError(f"protocol: {name!r} is not a hub protocol; use 'json' or 'messagepack'")


def encoded_size(message: Any, name: HubProtocol) -> int:
    """Bytes a payload takes on the wire (close enough to keep batches under the hub's message limit)."""
    if name == "messagepack":
        import msgpack  # type: ignore[import-untyped]

        return len(msgpack.packb(message)) + 1
    return len(orjson.dumps(message)) + 1
