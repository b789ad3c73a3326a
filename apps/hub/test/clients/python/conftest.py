"""Shared fixtures: the hub's base URL comes from CAM_HUB_URL (scripts/test-python-clients.sh sets it)."""
import os

import pytest


@pytest.fixture
def diag_url() -> str:
    base = os.environ.get("CAM_HUB_URL")
    if not base:
        pytest.fail("CAM_HUB_URL must name the hub's base URL; run scripts/test-python-clients.sh")
    return base.rstrip("/") + "/diag"
