import asyncio
import zlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from procs import CYCLONEDDS_URI, Peer, Proc, domain_for, start_bridge, start_hub  # noqa: E402

# In-process participants (unit tests) use the same loopback-only configuration.
os.environ["CYCLONEDDS_URI"] = CYCLONEDDS_URI


@pytest.fixture(scope="module")
def hub() -> Iterator[str]:
    proc, base = start_hub()
    try:
        yield base + "/hub"
    finally:
        proc.stop()


@pytest.fixture(scope="module")
def domain(request: pytest.FixtureRequest) -> int:
    # One domain per test module, so modules never see each other's samples.
    return domain_for(zlib.crc32(request.module.__name__.encode()) % 97)


@pytest.fixture(scope="module")
def bridge(hub: str, domain: int) -> Iterator[Proc]:
    proc = start_bridge(hub, domain, "--log-level", "INFO")
    try:
        proc.wait_line(r"connected to \S+ as dds-bridge", 60)
        yield proc
    finally:
        proc.stop()


@pytest.fixture(scope="module")
def peer(domain: int, bridge: Proc) -> Iterator[Peer]:
    p = Peer(domain)
    try:
        yield p
    finally:
        p.stop()


def run(coro: Any, timeout: float = 60.0) -> Any:
    """Runs one async test body with a bound."""
    return asyncio.run(asyncio.wait_for(coro, timeout))


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: Any) -> Any:
    outcome = yield
    report = outcome.get_result()
    if report.when == "call" and report.failed:
        bridge_proc = item.funcargs.get("bridge") if hasattr(item, "funcargs") else None
        if bridge_proc is None and hasattr(item, "funcargs") and "peer" in item.funcargs:
            bridge_proc = item._request.getfixturevalue("bridge")  # type: ignore[attr-defined]
        if isinstance(bridge_proc, Proc):
            report.sections.append(("bridge output", "\n".join(bridge_proc.lines[-60:])))
