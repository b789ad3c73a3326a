"""A waypoint command written on DDS moves a vehicle flown by the simulation (packages/sim's AgentHost,
run live by `cam run --hub`), and the DDS reader sees it fly there, in the ENU frame, heading east of north."""

import json
import math
import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from procs import REPO, Peer, Proc

SCENARIO = {"name": "dds sim owner", "seed": 1, "duration": 300, "world": {"origin": {"lat": 37.7786, "lon": -122.3893}},
            "agents": [{"id": "sim-q1", "type": "quadrotor", "position": [0, 0, 50], "mode": "hold"}]}


@pytest.fixture(scope="module")
def sim_owner(hub: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Proc]:
    scenario = Path(tmp_path_factory.mktemp("scenario")) / "scenario.json"
    scenario.write_text(json.dumps(SCENARIO))
    proc = Proc(["node", "packages/services/bin/cam.mjs", "run", str(scenario), "--hub", hub], dict(os.environ), REPO,
                "cam run")
    try:
        yield proc
    finally:
        proc.stop()


def test_dds_waypoint_command_moves_a_simulated_vehicle(peer: Peer, sim_owner: Proc) -> None:
    announced = peer.wait("AgentAnnouncement", {"id": "sim-q1"}, 60)
    assert announced["type"] == "quadrotor" and announced["state"]["position"] == [0.0, 0.0, 50.0]
    start = peer.wait("AgentState", {"id": "sim-q1", "mode": "hold"}, 30)

    target = [60.0, 40.0, 50.0]
    peer.write("AgentCommand", {"agentId": "sim-q1", "issuedBy": "aeon-nav", "commandId": "dds-wp-1",
                                "command": {"kind": "waypoints", "waypoints": [target], "speed": 8.0}})
    on_the_way = peer.wait("AgentState", {"id": "sim-q1", "mode": "waypoint"}, 30)
    heading = math.atan2(target[1] - start["position"][1], target[0] - start["position"][0])
    arrived = peer.wait("AgentState", {"id": "sim-q1"}, 90, near={"field": "position", "point": target, "within": 6.0})
    assert arrived["seq"] > on_the_way["seq"] > start["seq"]
    # Yaw is measured from east, counter-clockwise: flying to (+60 E, +40 N) means yaw ~ atan2(40, 60).
    assert abs(arrived["attitude"][2] - heading) < 0.1, (arrived["attitude"], heading)
    assert sim_owner.alive()
