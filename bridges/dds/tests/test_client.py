"""the SDK (cam_sim) as the bridge uses it, against the real hub: Hello, typed topics, refusals that name the field."""

import asyncio
from typing import Any

import pytest

from conftest import run
from inbox import Inbox

from cam_sim import CamClient, HubError, HubUnavailable


def state(seq: int) -> dict[str, Any]:
    return {"id": "cl-1", "seq": seq, "t": seq * 0.1, "position": [1.0, 2.0, 3.0 + seq], "velocity": [0.0, 0.0, 1.0],
            "attitude": [0.0, 0.0, 0.0], "mode": "hold"}


def test_hello_subscribe_publish_and_refusals(hub: str) -> None:
    async def body() -> None:
        statuses: list[str] = []
        owner = await CamClient.connect(hub, "py-owner-1", "external", "Python owner")
        watcher = CamClient(hub, "py-watch-1", "external")
        watcher.on_status(statuses.append)
        watcher.start()
        await watcher.wait_connected(30)
        inbox = Inbox(watcher, ["AgentAnnouncement", "AgentState"])
        try:
            assert owner.world is not None and owner.world["origin"]["lat"] == pytest.approx(37.7786)
            assert abs(owner.hub_now() - await owner.time()) < 2_000
            snapshot = await watcher.subscribe(["AgentAnnouncement", "AgentState"])
            assert {"world", "hubTime", "agents", "zones", "convoys", "operations"} <= set(snapshot)

            reply = await owner.announce({"id": "cl-1", "type": "quadrotor", "ownerId": "py-owner-1",
                                          "ownerKind": "external", "name": "Client quad", "state": state(0)})
            assert reply["epoch"] >= 1
            assert (await inbox.wait("AgentAnnouncement", {"id": "cl-1"}))["epoch"] == reply["epoch"]
            owner.publish_states([state(1), state(2)])  # one batch, the newest state per agent
            assert (await inbox.wait("AgentState", {"id": "cl-1", "seq": 2}))["position"] == [1.0, 2.0, 5.0]

            with pytest.raises(HubError, match=r"AgentState: position"):
                await owner.invoke("PublishState", dict(state(3), position=[1.0, 2.0]))
            with pytest.raises(HubError, match=r"AgentState: position\.1"):  # NaN goes out as null
                await owner.invoke("PublishState", dict(state(3), position=[1.0, float("nan"), 2.0]))
            with pytest.raises(HubError, match=r"NoFlyZone: area\.radius"):
                await owner.publish_no_fly_zone({"id": "z-bad", "active": True,
                                                 "area": {"kind": "circle", "center": {"lat": 1.0, "lon": 2.0}, "radius": -1}})
            with pytest.raises(ValueError, match="unknown topic 'Nope'"):
                watcher.on("Nope", print)  # type: ignore[arg-type]
            assert statuses[-1] == "connected"
        finally:
            await owner.close()
            await watcher.close()
        assert statuses[-1] == "disconnected"
        with pytest.raises(HubUnavailable):
            await owner.send_command({"agentId": "cl-1", "issuedBy": "x", "command": {"kind": "land"}})

    run(body())


def test_connect_to_a_hub_that_is_down_fails_clearly() -> None:
    async def body() -> None:
        with pytest.raises(HubUnavailable, match=r"could not connect to http://127\.0\.0\.1:9/hub within"):
            await CamClient.connect("http://127.0.0.1:9/hub", "py-none", connect_timeout=1.0)

    run(body())


def test_an_owner_token_the_hub_issues_is_offered_in_every_later_hello(hub: str) -> None:
    client = CamClient("http://127.0.0.1:9/hub", "py-token-1", "external", "Token")
    assert "ownerToken" not in client.hello()
    client.welcomed({"protocolVersion": 1, "connectionId": "c1", "world": {"name": "w", "origin": {"lat": 0.0, "lon": 0.0}},
                     "hubTime": 0, "ownerToken": "s3cret"})
    assert client.hello()["ownerToken"] == "s3cret" and client.connection_id == "c1"
    client.welcomed({"protocolVersion": 1, "connectionId": "c2", "world": {"name": "w", "origin": {"lat": 0.0, "lon": 0.0}},
                     "hubTime": 0})
    assert client.hello()["ownerToken"] == "s3cret"  # a Welcome without one keeps the one we hold

    async def body() -> None:
        real = await CamClient.connect(hub, "py-token-2", "external", "Token")
        try:
            assert real.welcome is not None and real.owner_token == real.welcome.get("ownerToken")
        finally:
            await real.close()

    run(body())
