import logging

import pytest

from cam_dds_bridge.bridge import QuietLog


def test_a_flood_of_the_same_warning_is_logged_once_per_interval(caplog: pytest.LogCaptureFixture,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    now = [100.0]
    monkeypatch.setattr("cam_dds_bridge.bridge.time.monotonic", lambda: now[0])
    quiet = QuietLog(logging.getLogger("test.quiet"), interval=5.0)
    with caplog.at_level(logging.WARNING, logger="test.quiet"):
        for _ in range(1000):
            quiet.warning("DDS sample dropped: AgentState: position.2: must be a finite number")
        quiet.warning("DDS sample dropped: AgentCommand: command.kind: must be one of ...")
        now[0] += 5.0
        quiet.warning("DDS sample dropped: AgentState: position.2: must be a finite number")
    assert [r.getMessage() for r in caplog.records] == [
        "DDS sample dropped: AgentState: position.2: must be a finite number",
        "DDS sample dropped: AgentCommand: command.kind: must be one of ...",
        "DDS sample dropped: AgentState: position.2: must be a finite number (999 more like this left out)",
    ]
