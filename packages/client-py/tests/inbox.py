"""Collects what a client receives, so a test awaits a matching message with a bound."""

import asyncio
import math
from typing import Any

from cam_sim import CamClient


def contains(got: Any, want: Any) -> bool:
    """True when every field of `want` is in `got` with the same value (numbers to 1e-9; the hub may add defaults)."""
    if want is None:
        return got is None
    if isinstance(want, dict):
        # null and absent are the same to the protocol (the hub drops nulls it does not need)
        return isinstance(got, dict) and all(contains(got.get(k), v) if v is None else k in got and contains(got[k], v)
                                             for k, v in want.items())
    if isinstance(want, list):
        return isinstance(got, list) and len(got) == len(want) and all(contains(g, w) for g, w in zip(got, want))
    if isinstance(want, (int, float)) and not isinstance(want, bool):
        return isinstance(got, (int, float)) and not isinstance(got, bool) and math.isclose(got, want, abs_tol=1e-9)
    return bool(got == want)


class Inbox:
    def __init__(self, client: CamClient, topics: list[str]) -> None:
        self.messages: dict[str, list[Any]] = {t: [] for t in topics}
        self._changed = asyncio.Event()
        for topic in topics:
            client.on(topic, lambda message, topic=topic: self._put(topic, message))

    def _put(self, topic: str, message: Any) -> None:
        self.messages[topic].append(message)
        self._changed.set()

    async def wait(self, topic: str, want: dict[str, Any], timeout: float = 10.0) -> Any:
        async def find() -> Any:
            while True:
                for message in self.messages[topic]:
                    if contains(message, want):
                        return message
                self._changed.clear()
                await self._changed.wait()

        try:
            return await asyncio.wait_for(find(), timeout)
        except (asyncio.TimeoutError, TimeoutError):
            raise AssertionError(f"no {topic} matching {want} within {timeout} s; got {self.messages[topic][-3:]}") from None
