import asyncio
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from hubproc import Proc, start_hub  # noqa: E402


@pytest.fixture(scope="module")
def hub_proc() -> Iterator[tuple[Proc, str]]:
    proc, base = start_hub()
    try:
        yield proc, base
    finally:
        proc.stop()


@pytest.fixture(scope="module")
def hub(hub_proc: tuple[Proc, str]) -> str:
    return hub_proc[1] + "/hub"


def run(coro: Any, timeout: float = 60.0) -> Any:
    """Runs one async test body with a bound."""
    return asyncio.run(asyncio.wait_for(coro, timeout))
