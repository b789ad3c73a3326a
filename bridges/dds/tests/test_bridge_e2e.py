"""End to end: a real hub, the bridge CLI, SignalR clients (the SDK, cam_sim, over pysignalr)
and a separate DDS participant process (dds_peer.py, its own IdlStructs, cyclonedds directly)."""

import asyncio
from typing import Any

from conftest import run
from inbox import Inbox, same
from procs import Peer

from cam_sim import CamClient

ALL = ["AgentAnnouncement", "AgentState", "AgentRemoved", "OwnershipChanged", "NoFlyZone", "SarOperation", "ConvoyPlan"]


def state(agent_id: str, seq: int, position: list[float], **extra: Any) -> dict[str, Any]:
    return {"id": agent_id, "seq": seq, "t": seq * 0.1, "position": position, "velocity": [1.5, -0.25, 0.125],
            "attitude": [0.01, -0.02, 1.5707963267948966], "mode": "hold", **extra}


async def thread(fn: Any, *args: Any, **kwargs: Any) -> Any:
    return await asyncio.to_thread(fn, *args, **kwargs)


def test_hub_agents_and_states_appear_on_dds_with_units_unchanged(hub: str, peer: Any) -> None:
    async def body() -> None:
        owner = await CamClient.connect(hub, "tab-e2e-1", "tab", "Tab 1")
        try:
            first = state("vtol-e2e-1", 0, [-1500.25, 600.5, 120.0])
            announcement = {"id": "vtol-e2e-1", "type": "vtol", "ownerId": "tab-e2e-1", "ownerKind": "tab",
                            "name": "VTOL one", "state": first}
            epoch = (await owner.announce(announcement))["epoch"]
            seen = await thread(peer.wait, "AgentAnnouncement", {"id": "vtol-e2e-1"})
            same(seen, dict(announcement, epoch=epoch))

            last = None
            for seq in range(1, 6):
                last = state("vtol-e2e-1", seq, [-1500.25 + seq * 2.5, 600.5 - seq, 120.0 + seq / 8], epoch=epoch)
                owner.publish_state(last)
                await asyncio.sleep(0.02)
            seen = await thread(peer.wait, "AgentState", {"id": "vtol-e2e-1", "seq": 5})
            same(seen, last)
        finally:
            await owner.close()

    run(body())


def test_dds_waypoint_command_reaches_the_owner_exactly(hub: str, peer: Any) -> None:
    async def body() -> None:
        owner = await CamClient.connect(hub, "tab-e2e-2", "tab", "Tab 2")
        inbox = Inbox(owner, ["AgentCommand"])
        try:
            await owner.announce({"id": "vtol-e2e-2", "type": "vtol", "ownerId": "tab-e2e-2", "ownerKind": "tab",
                                  "name": "VTOL two", "state": state("vtol-e2e-2", 0, [10.0, 20.0, 0.0])})
            await thread(peer.wait, "AgentAnnouncement", {"id": "vtol-e2e-2"})
            command = {"agentId": "vtol-e2e-2", "issuedBy": "aeon-mission", "commandId": "cmd-dds-1",
                       "command": {"kind": "waypoints", "waypoints": [[-1500.0, 600.25, 120.0], [650.5, -300.0, 80.0]],
                                   "speed": 25.5, "tolerance": 10.0, "loop": False}}
            await thread(peer.write, "AgentCommand", command)
            received = await inbox.wait("AgentCommand", {"commandId": "cmd-dds-1"})
            # issuedBy is the hub's: the bridge's ownerId, not what the DDS sample said.
            assert {**received, "issuedBy": command["issuedBy"]} == command and received["issuedBy"].startswith("dds-bridge-")
            assert received["command"]["waypoints"][0] == [-1500.0, 600.25, 120.0]  # metres ENU, untouched

            # Commands issued on SignalR reach DDS; the hub's echo of the DDS command did not come back.
            marker = {"agentId": "vtol-e2e-2", "issuedBy": "tab-e2e-2", "commandId": "cmd-marker",
                      "command": {"kind": "hold", "position": [1.0, 2.0, 3.0]}}
            await owner.send_command(marker)
            same(await thread(peer.wait, "AgentCommand", {"commandId": "cmd-marker"}), marker)
            assert await thread(peer.count, "AgentCommand", {"commandId": "cmd-dds-1"}) == 0
        finally:
            await owner.close()

    run(body())


def test_dds_no_fly_zone_reaches_signalr_clients_and_is_not_echoed(hub: str, peer: Any) -> None:
    async def body() -> None:
        watcher = await CamClient.connect(hub, "tab-e2e-3", "tab", "Watcher")
        inbox = Inbox(watcher, ["NoFlyZone"])
        try:
            await watcher.subscribe(["NoFlyZone"])
            zone = {"id": "zone-from-dds", "area": {"kind": "circle", "center": {"lat": 37.775, "lon": -122.385, "alt": 4.5},
                                                    "radius": 400.0},
                    "floor": 0.0, "ceiling": 300.0, "active": True, "reason": "SAR in progress", "issuedBy": "aeon-sar"}
            await thread(peer.write, "NoFlyZone", zone)
            received = await inbox.wait("NoFlyZone", {"id": "zone-from-dds"})
            # issuedBy is the hub's: the bridge's ownerId, not what the DDS sample said.
            assert {**received, "issuedBy": zone["issuedBy"]} == zone and received["issuedBy"].startswith("dds-bridge-")

            # A later zone from SignalR crosses to DDS; had the bridge echoed the first, it would be there before it.
            marker = {"id": "zone-marker", "area": {"kind": "polygon", "points": [
                {"lat": 37.7795, "lon": -122.3905}, {"lat": 37.7795, "lon": -122.388}, {"lat": 37.7776, "lon": -122.388}]},
                "floor": 10.0, "ceiling": 900.0, "active": True}
            await watcher.publish_no_fly_zone(marker)
            seen = await thread(peer.wait, "NoFlyZone", {"id": "zone-marker"})
            same(seen, dict(marker, issuedBy="tab-e2e-3"))  # the hub sets issuedBy from the sender
            assert await thread(peer.count, "NoFlyZone", {"id": "zone-from-dds"}) == 0
        finally:
            await watcher.close()

    run(body())


def test_dds_vehicle_is_owned_through_the_bridge_and_commanded_from_signalr(hub: str, peer: Any) -> None:
    async def body() -> None:
        tab = await CamClient.connect(hub, "tab-e2e-4", "tab", "Tab 4")
        inbox = Inbox(tab, ["AgentAnnouncement", "AgentState"])
        try:
            await tab.subscribe(["AgentAnnouncement", "AgentState"])
            first = state("dds-quad-1", 0, [5.0, 6.0, 0.0])
            await thread(peer.write, "AgentAnnouncement", {"id": "dds-quad-1", "type": "quadrotor", "ownerId": "aeon-sim",
                                                           "ownerKind": "external", "name": "AEON quad", "state": first})
            announced = await inbox.wait("AgentAnnouncement", {"id": "dds-quad-1"})
            assert announced["ownerKind"] == "bridge" and announced["ownerId"].startswith("dds-bridge-")
            assert announced["type"] == "quadrotor" and announced["name"] == "AEON quad"
            same({k: v for k, v in first.items()}, announced["state"])

            for seq in range(1, 4):
                await thread(peer.write, "AgentState", state("dds-quad-1", seq, [5.0 + seq, 6.0, 10.0 * seq]))
            received = await inbox.wait("AgentState", {"id": "dds-quad-1", "seq": 3})
            expected = state("dds-quad-1", 3, [8.0, 6.0, 30.0])
            for name in ("id", "seq", "t", "position", "velocity", "attitude", "mode"):
                assert received[name] == expected[name], name

            command = {"agentId": "dds-quad-1", "issuedBy": "tab-e2e-4", "commandId": "cmd-tab-1",
                       "command": {"kind": "velocity", "velocity": [3.0, -1.5, 0.5]}}
            await tab.send_command(command)
            seen = await thread(peer.wait, "AgentCommand", {"commandId": "cmd-tab-1"})
            same(seen, command)
            # The hub's echo of the vehicle's own states is not written back to DDS.
            assert await thread(peer.count, "AgentState", {"id": "dds-quad-1"}) == 0
            assert await thread(peer.count, "AgentAnnouncement", {"id": "dds-quad-1"}) == 0
        finally:
            await tab.close()

    run(body())


def test_bad_dds_samples_are_logged_with_the_field_and_dropped(hub: str, peer: Any, bridge: Any) -> None:
    async def body() -> None:
        owner = await CamClient.connect(hub, "tab-e2e-5", "tab", "Tab 5")
        inbox = Inbox(owner, ["AgentCommand"])
        try:
            await owner.announce({"id": "vtol-e2e-5", "type": "vtol", "ownerId": "tab-e2e-5", "ownerKind": "tab",
                                  "name": "VTOL five", "state": state("vtol-e2e-5", 0, [0.0, 0.0, 0.0])})
            await thread(peer.wait, "AgentAnnouncement", {"id": "vtol-e2e-5"})

            mark = bridge.mark()
            await thread(peer.write, "AgentState", state("dds-never-announced", 1, [0.0, 0.0, 0.0]))
            await thread(bridge.wait_line, r"AgentState: id: agent dds-never-announced was not announced", 15, mark)

            await thread(peer.write, "AgentCommand", {"agentId": "vtol-e2e-5", "issuedBy": "aeon", "commandId": "bad-1",
                                                      "command": {"kind": "velocity", "velocity": [1.0, "NaN", 0.0]}})
            await thread(bridge.wait_line, r"DDS sample dropped: AgentCommand: command\.velocity\.1: must be a finite number", 15, mark)

            await thread(peer.write, "AgentCommand", {"agentId": "vtol-e2e-5", "issuedBy": "aeon", "commandId": "bad-2",
                                                      "command": {"kind": "takeoff"}})
            await thread(bridge.wait_line, r"AgentCommand: command\.altitude: required for kind 'takeoff'", 15, mark)

            await thread(peer.write, "AgentCommand", {"agentId": "vtol-e2e-5", "issuedBy": "aeon", "commandId": "bad-3",
                                                      "command": {"kind": "takeoff", "altitude": -5.0}})
            await thread(bridge.wait_line, r"refused by the hub: AgentCommand: command\.altitude", 15, mark)

            await thread(peer.write, "NoFlyZone", {"id": "bad zone", "area": {"kind": "circle", "radius": 5.0,
                                                   "center": {"lat": 137.0, "lon": 0.0}}, "floor": 0.0, "ceiling": 10.0,
                                                   "active": True})
            await thread(bridge.wait_line, r"refused by the hub: NoFlyZone: \S*(id|area)", 15, mark)

            await thread(peer.write, "AgentCommand", {"agentId": "no-such-agent", "issuedBy": "aeon", "commandId": "bad-4",
                                                      "command": {"kind": "land"}})
            await thread(bridge.wait_line, r"refused by the hub: AgentCommand: agentId: no agent 'no-such-agent'", 15, mark)

            # Still running, and good samples still cross.
            good = {"agentId": "vtol-e2e-5", "issuedBy": "aeon", "commandId": "good-1", "command": {"kind": "land"}}
            await thread(peer.write, "AgentCommand", good)
            received = await inbox.wait("AgentCommand", {"commandId": "good-1"})
            # issuedBy is the hub's: the bridge's ownerId, not what the DDS sample said.
            assert {**received, "issuedBy": good["issuedBy"]} == good and received["issuedBy"].startswith("dds-bridge-")
            assert [m["commandId"] for m in inbox.messages["AgentCommand"]] == ["good-1"]
            assert bridge.alive()
        finally:
            await owner.close()

    run(body())


def test_dds_sar_operation_reaches_signalr_clients(hub: str, peer: Any) -> None:
    async def body() -> None:
        watcher = await CamClient.connect(hub, "tab-e2e-7", "tab", "SAR watcher")
        inbox = Inbox(watcher, ["SarOperation"])
        try:
            await watcher.subscribe(["SarOperation"])
            now = float(int(watcher.hub_now()))
            operation = {"id": "sar-from-dds", "name": "Pier 39 search", "status": "active", "start": now,
                         "end": now + 900_000.0, "units": ["sar-q1", "sar-q2"], "coverage": 0.25, "issuedBy": "aeon-sar",
                         "area": {"kind": "polygon", "points": [{"lat": 37.8087, "lon": -122.4098, "alt": 2.0},
                                                                {"lat": 37.8087, "lon": -122.4080},
                                                                {"lat": 37.8075, "lon": -122.4089}]}}
            await thread(peer.write, "SarOperation", operation)
            received = await inbox.wait("SarOperation", {"id": "sar-from-dds"})
            # issuedBy is the hub's: the bridge's ownerId, not what the DDS sample said.
            assert {**received, "issuedBy": operation["issuedBy"]} == operation and received["issuedBy"].startswith("dds-bridge-")
        finally:
            await watcher.close()

    run(body())


def test_removals_cross_both_ways_and_removed_agents_are_disposed(hub: str, peer: Any, domain: int) -> None:
    async def body() -> None:
        tab = await CamClient.connect(hub, "tab-e2e-8", "tab", "Tab 8")
        inbox = Inbox(tab, ["AgentAnnouncement", "AgentRemoved"])
        late = None
        try:
            await tab.subscribe(["AgentAnnouncement", "AgentRemoved"])
            for agent_id in ("vtol-e2e-8", "vtol-e2e-9"):
                await tab.announce({"id": agent_id, "type": "vtol", "ownerId": "tab-e2e-8", "ownerKind": "tab",
                                    "name": agent_id, "state": state(agent_id, 0, [0.0, 0.0, 0.0])})
                await thread(peer.wait, "AgentAnnouncement", {"id": agent_id})
            await tab.remove_agent({"id": "vtol-e2e-8", "reason": "removed"})
            removed = await thread(peer.wait, "AgentRemoved", {"id": "vtol-e2e-8"})
            assert removed["reason"] == "removed"

            # A reader that joins now learns vtol-e2e-9 but not the removed vtol-e2e-8.
            late = await thread(Peer, domain)
            await thread(late.wait, "AgentAnnouncement", {"id": "vtol-e2e-9"})
            assert await thread(late.count, "AgentAnnouncement", {"id": "vtol-e2e-8"}) == 0

            # A vehicle owned on DDS, removed on DDS, leaves the hub.
            await thread(peer.write, "AgentAnnouncement", {"id": "dds-quad-2", "type": "quadrotor", "ownerId": "aeon-sim",
                                                           "ownerKind": "external", "name": "AEON quad 2",
                                                           "state": state("dds-quad-2", 0, [1.0, 1.0, 0.0])})
            await inbox.wait("AgentAnnouncement", {"id": "dds-quad-2"})
            await thread(peer.write, "AgentRemoved", {"id": "dds-quad-2", "reason": "removed", "by": "aeon-sim"})
            gone = await inbox.wait("AgentRemoved", {"id": "dds-quad-2"})
            assert gone["reason"] == "removed"
            snapshot = await tab.get_snapshot()
            assert "dds-quad-2" not in {a["announcement"]["id"] for a in snapshot["agents"]}

            # Disposing the announcement instance on DDS removes the vehicle as well.
            quad3 = {"id": "dds-quad-3", "type": "quadrotor", "ownerId": "aeon-sim", "ownerKind": "external",
                     "name": "AEON quad 3", "state": state("dds-quad-3", 0, [2.0, 2.0, 0.0])}
            await thread(peer.write, "AgentAnnouncement", quad3)
            await inbox.wait("AgentAnnouncement", {"id": "dds-quad-3"})
            reply = await thread(peer.call, "dispose", topic="AgentAnnouncement", sample=quad3)
            assert reply["ok"], reply
            assert (await inbox.wait("AgentRemoved", {"id": "dds-quad-3"}))["reason"] == "removed"

            # So does the end of the DDS process that wrote it: its writers go away (at the latest when its
            # DDS lease, 10 s by default, expires); Cyclone reports such instances disposed.
            await thread(late.write, "AgentAnnouncement", dict(quad3, id="dds-quad-4", name="AEON quad 4",
                                                                   state=state("dds-quad-4", 0, [3.0, 3.0, 0.0])))
            await inbox.wait("AgentAnnouncement", {"id": "dds-quad-4"})
            await thread(late.stop)
            late = None
            assert (await inbox.wait("AgentRemoved", {"id": "dds-quad-4"}, 40))["reason"] in ("removed", "owner-left")
        finally:
            if late is not None:
                await thread(late.stop)
            await tab.close()

    run(body())


def test_convoy_plans_cross_both_ways(hub: str, peer: Any) -> None:
    async def body() -> None:
        planner = await CamClient.connect(hub, "tab-e2e-10", "tab", "Planner")
        inbox = Inbox(planner, ["ConvoyPlan"])
        try:
            await planner.subscribe(["ConvoyPlan"])
            plan = {"id": "convoy-from-dds", "leaderId": "v-1", "members": ["v-1", "v-2", "v-3"],
                    "nominalRoute": [[-2500.0, 0.0, 300.0], [2500.0, 0.0, 300.0]],
                    "route": [[-2500.0, 0.0, 300.0], [0.0, 450.5, 300.0], [2500.0, 0.0, 300.0]], "revision": 2,
                    "params": {"beta": 0.8, "sigma": 120.0, "spacing": 40.0, "minSeparation": 15.0}, "speed": 40.0,
                    "status": "rerouted", "avoiding": ["zone-from-dds"]}
            await thread(peer.write, "ConvoyPlan", plan)
            assert await inbox.wait("ConvoyPlan", {"id": "convoy-from-dds"}) == plan

            from_hub = dict(plan, id="convoy-from-hub", status="enroute", revision=0, route=plan["nominalRoute"])
            del from_hub["avoiding"]
            await planner.publish_convoy_plan(from_hub)
            same(await thread(peer.wait, "ConvoyPlan", {"id": "convoy-from-hub"}), from_hub)
            assert await thread(peer.count, "ConvoyPlan", {"id": "convoy-from-dds"}) == 0  # not echoed

            # The links between members and who hears whom, both ways, through the hub's validation.
            graph = {"kind": "edges", "edges": [["v-1", "v-2"], ["v-2", "v-3"]]}
            comms = {"delay": 0.2, "jitter": 0.05, "range": 900.0, "rate": 5.0, "predict": True, "seed": 7,
                     "loss": {"kind": "gilbert-elliott", "p": 0.05, "r": 0.5, "lossBad": 0.9},
                     "noise": {"position": 1.5, "velocity": 0.0},
                     "byType": {"quadrotor": {"loss": {"kind": "independent", "p": 0.2}}}}
            linked = dict(plan, id="convoy-linked-dds", params=dict(plan["params"], coupling="sum", graph=graph),
                          comms=comms)
            await thread(peer.write, "ConvoyPlan", linked)
            assert await inbox.wait("ConvoyPlan", {"id": "convoy-linked-dds"}) == linked
            linked_hub = dict(linked, id="convoy-linked-hub", params=dict(linked["params"], graph={"kind": "nearest", "k": 2}))
            await planner.publish_convoy_plan(linked_hub)
            same(await thread(peer.wait, "ConvoyPlan", {"id": "convoy-linked-hub"}), linked_hub)
            assert await thread(peer.count, "ConvoyPlan", {"id": "convoy-linked-dds"}) == 0  # not echoed
        finally:
            await planner.close()

    run(body())
