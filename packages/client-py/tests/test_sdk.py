"""The SDK against a real hub (tokens required, anonymous = viewer): connect, roles, reconnect with the owner token,
typed round trips of every topic over JSON and MessagePack, refusals that name the field, rows for analysis."""

import asyncio
import json
from pathlib import Path
from typing import Any

import pytest

from conftest import run
from hubproc import REPO, token
from inbox import Inbox

from cam_sim import CLIENT_METHODS, METHODS, TOPICS, CamClient, HubError, HubUnavailable
from cam_sim.analysis import StateStream, snapshot_rows, to_frame

SCHEMA_DIR = REPO / "packages/protocol/schema"
PROTOCOLS = ["json", "messagepack"]


def state(agent: str, seq: int, x: float = 1.5) -> dict[str, Any]:
    return {"id": agent, "seq": seq, "t": seq * 0.1, "position": [x, 2.25, 30.0 + seq], "velocity": [0.5, 0.0, 1.0],
            "attitude": [0.0, 0.0, 0.25], "mode": "hold"}


def announcement(agent: str, owner: str) -> dict[str, Any]:
    return {"id": agent, "type": "quadrotor", "ownerId": owner, "ownerKind": "external", "name": f"SDK {agent}",
            "state": state(agent, 0)}


def examples(topic: str) -> list[Any]:
    doc = json.loads((SCHEMA_DIR / f"{topic}.schema.json").read_text())
    return list(doc.get("examples", []))


def test_connect_with_a_token_says_hello_and_measures_the_hub_clock(hub: str) -> None:
    async def body() -> None:
        async with CamClient(hub, "sdk-connect", name="SDK", access_token=token("pilot")) as cam:
            assert cam.status == "connected" and cam.connected
            assert cam.world is not None and cam.world["origin"]["lat"] == pytest.approx(37.7786)
            assert cam.welcome is not None and cam.owner_token == cam.welcome["ownerToken"]
            assert abs(cam.hub_now() - await cam.time()) < 2_000  # loopback: offset well under the round trip bound
            snapshot = await cam.get_snapshot()
            assert {"world", "hubTime", "agents", "zones", "convoys", "operations"} <= set(snapshot)
        assert cam.status == "disconnected"
        with pytest.raises(HubUnavailable, match="SendCommand: not connected"):
            await cam.send_command({"agentId": "x", "issuedBy": "sdk-connect", "command": {"kind": "land"}})

    run(body())


def test_roles_a_viewer_is_refused_a_pilot_method_and_a_bad_token_the_connection(hub: str) -> None:
    async def body() -> None:
        async with CamClient(hub, "sdk-viewer", access_token=token("viewer")) as viewer:
            await viewer.subscribe(["AgentState"])  # any role may watch
            with pytest.raises(HubError) as refused:
                await viewer.announce(announcement("sdk-v-1", "sdk-viewer"))
            assert refused.value.subject == "Announce" and "needs one of the roles" in refused.value.problem
            assert "(you have: viewer)" in str(refused.value)
            with pytest.raises(HubError, match=r"SendCommand: needs one of the roles pilot, operator, service"):
                await viewer.send_command({"agentId": "sdk-v-1", "issuedBy": "sdk-viewer", "command": {"kind": "land"}})
        with pytest.raises(HubError, match=r"Hello: ownerKind: 'service' needs role service"):
            await CamClient.connect(hub, "sdk-not-a-service", "service", access_token=token("pilot"), reconnect=False)
        with pytest.raises(HubUnavailable, match=r"could not connect .*: the hub refused the connection \(401\): \S+"):
            await CamClient.connect(hub, "sdk-forged", access_token=token("operator", secret="x" * 40),
                                    reconnect=False, connect_timeout=5)

    run(body())


def test_reconnect_presents_the_owner_token_and_keeps_the_agents(hub: str) -> None:
    async def body() -> None:
        pilot = await CamClient.connect(hub, "sdk-owner", access_token=token("pilot"), seed=1, backoff_initial=0.05)
        watcher = await CamClient.connect(hub, "sdk-owner-watch", access_token=token("viewer"))
        inbox = Inbox(watcher, ["AgentState"])
        snapshots: list[Any] = []
        pilot.on_snapshot(snapshots.append)
        refusals: list[Any] = []
        pilot.on_states_refused(refusals.append)
        try:
            await watcher.subscribe(["AgentState"])
            await pilot.subscribe(["AgentCommand"])
            assert (await pilot.announce(announcement("sdk-o-1", "sdk-owner")))["epoch"] >= 1
            first_token, first_connection = pilot.owner_token, pilot.connection_id
            assert first_token

            # The owner id is bound: another principal is refused, and so is a caller without a token (anonymous)
            # who does not present the owner token, each naming the field.
            with pytest.raises(HubError) as other:
                await CamClient.connect(hub, "sdk-owner", access_token=token("pilot", sub="someone-else"),
                                        reconnect=False)
            assert (other.value.subject, other.value.field) == ("Hello", "ownerId")
            with pytest.raises(HubError) as tokenless:
                await CamClient.connect(hub, "sdk-owner", access_token="", reconnect=False)
            assert (tokenless.value.subject, tokenless.value.field) == ("Hello", "ownerToken")
            assert "present its ownerToken" in tokenless.value.problem
            async with CamClient(hub, "sdk-owner", access_token="", owner_token=first_token, reconnect=False) as proof:
                assert proof.owner_token == first_token  # the token proves the id without credentials

            # Cut the socket: the client reconnects by itself, presents the token and subscribes again.
            assert pilot._sr is not None
            ws = pilot._sr._transport._ws  # type: ignore[attr-defined]
            await ws.close()
            for _ in range(200):
                if pilot.connects >= 2 and pilot.connected:
                    break
                await asyncio.sleep(0.05)
            assert pilot.connects == 2 and pilot.connection_id != first_connection
            assert pilot.hello()["ownerToken"] == first_token and len(snapshots) == 2
            assert [a["announcement"]["id"] for a in snapshots[-1]["agents"]] == ["sdk-o-1"]  # held meanwhile
            # Still the agent's owner: the owner announces it again on the new connection and flies on.
            assert (await pilot.announce(announcement("sdk-o-1", "sdk-owner")))["epoch"] >= 1
            pilot.publish_state(state("sdk-o-1", 7))
            assert refusals == []
            assert (await inbox.wait("AgentState", {"id": "sdk-o-1", "seq": 7}))["position"][2] == 37.0
        finally:
            await pilot.close()
            await watcher.close()

    run(body())


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_typed_round_trips_of_every_topic(hub: str, protocol: str) -> None:
    """Each topic, sent by one client, arrives at another typed as sent (the hub may add defaults)."""
    owner_id, agent = f"sdk-rt-{protocol}", f"sdk-rt-{protocol}-1"

    async def body() -> None:
        owner = await CamClient.connect(hub, owner_id, access_token=token("pilot"), protocol=protocol)
        ops = await CamClient.connect(hub, f"sdk-ops-{protocol}", access_token=token("operator", "service"),
                                      protocol=protocol)
        watcher = await CamClient.connect(hub, f"sdk-rt-watch-{protocol}", access_token=token("viewer"),
                                          protocol=protocol)
        batched = await CamClient.connect(hub, f"sdk-rt-batch-{protocol}", access_token=token("viewer"),
                                          protocol=protocol)
        compact = await CamClient.connect(hub, f"sdk-rt-compact-{protocol}", access_token=token("viewer"),
                                          protocol=protocol)
        inbox, batches = Inbox(watcher, list(TOPICS)), Inbox(batched, ["AgentStateBatch"])
        frames = Inbox(compact, ["AgentStateFrame"])
        typed: list[str] = []
        watcher.on_agent_state(lambda s: typed.append(s["id"]))
        seen: set[str] = set()
        try:
            await watcher.subscribe(list(TOPICS))
            await batched.subscribe(["AgentState"], batched=True)
            await compact.subscribe(["AgentAnnouncement", "AgentState"], encoding="compact")
            await owner.subscribe(["AgentCommand"])
            owner_commands = Inbox(owner, ["AgentCommand"])

            ann = announcement(agent, owner_id)
            await owner.announce(ann)
            got = await inbox.wait("AgentAnnouncement", {"id": agent})
            assert contains_all(got, ann) and isinstance(got["epoch"], int)
            seen.add("AgentAnnouncement")

            await owner.hub.publish_state(state(agent, 1))
            assert (await inbox.wait("AgentState", {"id": agent, "seq": 1}))["position"] == [1.5, 2.25, 31.0]
            assert agent in typed
            seen.add("AgentState")
            frame = compact.frames.decode((await frames.wait("AgentStateFrame", {}))["frame"])
            assert frame is not None and frame.count == 1  # the values of state() are exact in float32
            assert {k: v for k, v in frame.state(0).items() if k != "epoch"} == state(agent, 1)
            seen.add("AgentStateFrame")
            owner.publish_states([state(agent, 2), state(agent, 3)])  # one loop turn: the newest only
            batch = await batches.wait("AgentStateBatch", {"states": [{"id": agent, "seq": 3}]})
            assert batch["states"][0]["velocity"] == [0.5, 0.0, 1.0]
            seen.add("AgentStateBatch")

            command = {"agentId": agent, "issuedBy": f"sdk-ops-{protocol}", "commandId": "c-1",
                       "command": {"kind": "waypoints", "waypoints": [[10.0, 20.5, 40.0]], "speed": 5.0}}
            await ops.send_command(command)
            assert contains_all(await owner_commands.wait("AgentCommand", {"commandId": "c-1"}), command)
            assert contains_all(await inbox.wait("AgentCommand", {"commandId": "c-1"}), command)
            seen.add("AgentCommand")

            # Every topic a hub method relays, with the schema's own examples (new topics get in by themselves).
            for method, (argument, _result) in METHODS.items():
                topic = getattr(argument, "__name__", None)
                # Publish* and Request* methods relay their topic (RequestVertiportSlot -> VertiportSlotRequest).
                if not method.startswith(("Publish", "Request")) or topic not in TOPICS or topic in seen:
                    continue
                for example in examples(topic):
                    await ops.invoke(method, example)
                    sent = {k: v for k, v in example.items() if k != "issuedBy"}  # the hub may set it to the caller
                    got = await inbox.wait(topic, sent)
                    assert got.get("issuedBy", ops.owner_id) in (ops.owner_id, example.get("issuedBy"))
                seen.add(topic)

            # A hand-off: the owner leaves, a worker adopts (client method AdoptAgents), everyone sees OwnershipChanged.
            worker = await CamClient.connect(hub, f"sdk-worker-{protocol}", "worker", access_token=token("worker"),
                                             capacity=10, protocol=protocol)
            adopt = Inbox(worker, list(CLIENT_METHODS))
            try:
                await owner.close()
                adopted = await adopt.wait("AdoptAgents", {})
                assert agent in json.dumps(adopted)
                moved = await inbox.wait("OwnershipChanged", {"id": agent, "ownerId": f"sdk-worker-{protocol}"})
                assert moved["ownerKind"] == "worker" and moved["previousOwnerId"] == owner_id
                seen.add("OwnershipChanged")
                await worker.remove_agent({"id": agent, "reason": "removed"})
                assert (await inbox.wait("AgentRemoved", {"id": agent}))["reason"] == "removed"
                seen.add("AgentRemoved")
            finally:
                await worker.close()
            assert seen == set(TOPICS), f"topics without a round trip: {set(TOPICS) - seen}"
        finally:
            for client in (owner, ops, watcher, batched, compact):
                await client.close()

    run(body(), timeout=90)


def contains_all(got: Any, want: Any) -> bool:
    from inbox import contains

    return contains(got, want)


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_refusals_name_the_field(hub: str, protocol: str) -> None:
    async def body() -> None:
        async with CamClient(hub, f"sdk-bad-{protocol}", access_token=token("pilot", "operator"),
                             protocol=protocol) as cam:
            await cam.announce(announcement(f"sdk-bad-{protocol}-1", f"sdk-bad-{protocol}"))
            with pytest.raises(HubError) as nan:  # NaN: null in JSON, a float in MessagePack; refused either way
                await cam.hub.publish_state(dict(state(f"sdk-bad-{protocol}-1", 1), position=[1.0, float("nan"), 2.0]))
            assert (nan.value.subject, nan.value.field) == ("AgentState", "position.1")
            with pytest.raises(HubError) as radius:
                await cam.publish_no_fly_zone({"id": "z-bad", "active": True,
                                               "area": {"kind": "circle", "center": {"lat": 1.0, "lon": 2.0}, "radius": -1}})
            assert (radius.value.subject, radius.value.field) == ("NoFlyZone", "area.radius")
        with pytest.raises(ValueError, match="unknown topic 'Nope'"):
            cam.on("Nope", print)
        with pytest.raises(ValueError, match="protocol: 'xml' is not a hub protocol"):
            CamClient(hub, "x", protocol="xml")  # type: ignore[arg-type]

    run(body())


def test_rows_for_pandas_from_the_snapshot_and_the_live_stream(hub: str) -> None:
    async def body() -> None:
        owner = await CamClient.connect(hub, "sdk-rows", access_token=token("pilot"), protocol="messagepack")
        watcher = await CamClient.connect(hub, "sdk-rows-watch", access_token=token("viewer"))
        stream = StateStream(watcher)
        try:
            await watcher.subscribe(["AgentState"], batched=True)
            await owner.announce(announcement("sdk-rows-1", "sdk-rows"))
            for seq in range(1, 6):
                owner.publish_state(state("sdk-rows-1", seq, x=float(seq)))
                await asyncio.sleep(0)  # one batch per turn
            for _ in range(100):
                if any(r["seq"] == 5 for r in stream.rows):
                    break
                await asyncio.sleep(0.05)
            mine = [r for r in stream.rows if r["id"] == "sdk-rows-1"]
            assert [r["seq"] for r in mine] == [1, 2, 3, 4, 5] and mine[-1]["x"] == 5.0
            frame = stream.frame()
            assert list(frame.columns[:6]) == ["id", "seq", "t", "x", "y", "z"]
            assert frame[frame["id"] == "sdk-rows-1"]["x"].tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
            rows = snapshot_rows(await watcher.get_snapshot())
            row = next(r for r in rows if r["id"] == "sdk-rows-1")
            assert row["seq"] == 5 and row["type"] == "quadrotor" and row["ownerId"] == "sdk-rows"
            assert to_frame(rows).set_index("id").loc["sdk-rows-1", "z"] == 35.0
        finally:
            stream.close()
            await owner.close()
            await watcher.close()

    run(body())


def test_a_fleet_flies_its_own_agents_by_the_commands_it_gets_and_survives_a_reconnect(hub: str) -> None:
    from cam_sim.fleet import Fleet

    async def body() -> None:
        pilot = await CamClient.connect(hub, "sdk-fleet", access_token=token("pilot"), backoff_initial=0.05,
                                        protocol="messagepack")
        ops = await CamClient.connect(hub, "sdk-fleet-ops", access_token=token("operator"))
        watcher = await CamClient.connect(hub, "sdk-fleet-watch", access_token=token("viewer"))
        last: dict[str, Any] = {}
        watcher.on_agent_state(lambda s: last.__setitem__(s["id"], s))
        fleet = Fleet(pilot, rate=20)
        try:
            await watcher.subscribe(["AgentState"])
            await fleet.add("sdk-f-1", "quadrotor", [0.0, 0.0, 30.0])
            fleet.start()
            await ops.send_command({"agentId": "sdk-f-1", "issuedBy": "sdk-fleet-ops",
                                    "command": {"kind": "waypoints", "waypoints": [[24.0, 0.0, 30.0]], "speed": 8}})

            async def until(check: Any, what: str, timeout: float = 20.0) -> None:
                for _ in range(int(timeout / 0.05)):
                    if check():
                        return
                    await asyncio.sleep(0.05)
                raise AssertionError(f"{what} within {timeout} s; last state {last.get('sdk-f-1')}")

            await until(lambda: last.get("sdk-f-1", {}).get("mode") == "waypoint"
                        and 0 < last["sdk-f-1"]["velocity"][0] <= 8.0 + 1e-6, "flying east at most 8 m/s")
            assert pilot._sr is not None
            await pilot._sr._transport._ws.close()  # type: ignore[attr-defined]
            await until(lambda: pilot.connects == 2 and pilot.connected, "reconnected")
            seq = last["sdk-f-1"]["seq"]
            await until(lambda: last["sdk-f-1"]["seq"] > seq + 5, "states again after the reconnect")
            await until(lambda: last["sdk-f-1"]["mode"] == "hold"
                        and abs(last["sdk-f-1"]["position"][0] - 24.0) < 5.0, "holding at the waypoint")
        finally:
            await fleet.stop()
            for client in (pilot, ops, watcher):
                await client.close()

    run(body())
