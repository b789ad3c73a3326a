"""Recordings as rows: a headless `cam run --record` of the crossing scenario, read back with the SDK's helpers."""

import subprocess
from pathlib import Path

import pytest

from hubproc import REPO

from cam_sim.analysis import recording_messages, recording_rows, to_frame


def test_a_recorded_run_as_rows_for_pandas(tmp_path: Path) -> None:
    mcap = tmp_path / "run.mcap"
    done = subprocess.run(["node", "packages/services/bin/cam.mjs", "run", "scenarios/quad-crossing.json", "--quiet",
                           "--record", str(mcap), "--out", str(tmp_path / "report.json")],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = recording_rows(mcap)
    frame = to_frame(rows)
    assert sorted(frame["id"].unique()) == sorted([f"east-{i}" for i in range(1, 6)] + [f"north-{i}" for i in range(1, 6)])
    assert {"log_time", "id", "seq", "t", "x", "y", "z", "vx", "vy", "vz", "mode"} <= set(frame.columns)
    assert frame["log_time"].is_monotonic_increasing

    # The closest approach of a crossing pair, from the rows, is the report's (both: 0 m at t = 15 s).
    pair = frame[frame["id"].isin(["east-3", "north-3"])].pivot_table(index="log_time", columns="id", values=["x", "y", "z"])
    distance = ((pair["x"]["east-3"] - pair["x"]["north-3"]) ** 2 + (pair["y"]["east-3"] - pair["y"]["north-3"]) ** 2
                + (pair["z"]["east-3"] - pair["z"]["north-3"]) ** 2) ** 0.5
    assert distance.min() == pytest.approx(0.0, abs=0.5)
    assert distance.idxmin() == pytest.approx(15.0, abs=0.2)

    announced = [(topic, m["id"]) for topic, _t, m in recording_messages(mcap, ["AgentAnnouncement"])]
    assert len(announced) == 10 and {t for t, _ in announced} == {"AgentAnnouncement"}
    other = recording_rows(mcap, "AgentAnnouncement")  # other topics: dotted keys
    assert {"log_time", "id", "type", "state.position.0"} <= set(other[0]) and other[0]["type"] == "quadrotor"
