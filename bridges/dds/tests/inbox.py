"""Collects what a CamClient receives, so tests can await a message with a bound."""

import asyncio
from typing import Any

from cam_sim import CamClient


class Inbox:
    def __init__(self, client: CamClient, topics: list[str]) -> None:
        self.messages: dict[str, list[Any]] = {topic: [] for topic in topics}
        self._changed = asyncio.Event()
        for topic in topics:
            client.on(topic, lambda message, topic=topic: self._put(topic, message))  # type: ignore[arg-type, misc]
        if "AgentState" in topics:
            client.on("AgentStateBatch", lambda batch: [self._put("AgentState", s) for s in batch["states"]])

    def _put(self, topic: str, message: Any) -> None:
        self.messages[topic].append(message)
        self._changed.set()

    async def wait(self, topic: str, match: dict[str, Any], timeout: float = 15.0) -> Any:
        async def find() -> Any:
            while True:
                for message in self.messages[topic]:
                    if all(message.get(k) == v for k, v in match.items()):
                        return message
                self._changed.clear()
                await self._changed.wait()

        try:
            return await asyncio.wait_for(find(), timeout)
        except (asyncio.TimeoutError, TimeoutError):
            raise AssertionError(f"no {topic} matching {match} within {timeout} s; got {self.messages[topic][-5:]}") from None


def same(dds_sample: Any, message: Any, path: str = "(message)") -> None:
    """Field by field: every member of the DDS sample equals the message's (None = absent) and back."""
    if isinstance(dds_sample, dict):
        assert isinstance(message, dict), f"{path}: message has {message!r}"
        for name, value in dds_sample.items():
            if value is None:
                assert message.get(name) is None, f"{path}.{name}: DDS has none, message has {message.get(name)!r}"
            else:
                assert name in message, f"{path}.{name}: DDS has {value!r}, message has none"
                same(value, message[name], f"{path}.{name}")
        extra = set(message) - set(dds_sample)
        assert not extra, f"{path}: members missing on DDS: {sorted(extra)}"
    elif isinstance(dds_sample, list):
        assert isinstance(message, list) and len(message) == len(dds_sample), f"{path}: {dds_sample!r} != {message!r}"
        for index, (a, b) in enumerate(zip(dds_sample, message)):
            same(a, b, f"{path}.{index}")
    else:
        assert type(dds_sample) is type(message) or {type(dds_sample), type(message)} <= {int, float}, \
            f"{path}: DDS {dds_sample!r} and message {message!r} differ in type"
        assert dds_sample == message, f"{path}: DDS {dds_sample!r} != message {message!r}"
