"""The bridge against a hub that is down, comes up, goes away and comes back; and a domain with no readers."""

import asyncio
from typing import Any

from conftest import run
from inbox import Inbox
from procs import Peer, domain_for, free_port, start_bridge, start_hub

from cam_sim import CamClient


def state(agent_id: str, seq: int) -> dict[str, Any]:
    return {"id": agent_id, "seq": seq, "t": seq * 0.1, "position": [float(seq), 2.0, 30.0], "velocity": [1.0, 0.0, 0.0],
            "attitude": [0.0, 0.0, 0.0], "mode": "hold"}


async def appears(url: str, owner: str, agent_id: str, timeout: float = 20.0) -> dict[str, Any]:
    """Connects a SignalR client and waits until the hub knows `agent_id`; returns its announcement."""
    client = await CamClient.connect(url, owner, "tab", owner)
    inbox = Inbox(client, ["AgentAnnouncement"])
    try:
        snapshot = await client.subscribe(["AgentAnnouncement"])
        for agent in snapshot["agents"]:
            if agent["announcement"]["id"] == agent_id:
                return agent["announcement"]
        return await inbox.wait("AgentAnnouncement", {"id": agent_id}, timeout)
    finally:
        await client.close()


def test_hub_down_at_start_then_restarted_and_a_domain_without_readers() -> None:
    port = free_port()
    url = f"http://127.0.0.1:{port}/hub"
    domain = domain_for(211)
    bridge = start_bridge(url, domain, "--stats-interval", "0.3")
    hub = peer = None
    try:
        bridge.wait_line(r"cam\.client: hub \S+: connect to \S+: .*reconnecting in", 20)
        assert bridge.alive()

        hub, _ = start_hub(port)
        bridge.wait_line(r"connected to \S+ as dds-bridge", 30)

        async def hub_agent_without_dds_readers_then_a_late_joiner() -> Peer:
            tab = await CamClient.connect(url, "tab-res-1", "tab", "Tab")
            try:
                await tab.announce({"id": "hub-res-1", "type": "vtol", "ownerId": "tab-res-1", "ownerKind": "tab",
                                    "name": "Hub agent", "state": state("hub-res-1", 0)})
                tab.publish_state(state("hub-res-1", 1))
                mark = bridge.mark()
                await asyncio.to_thread(bridge.wait_line, r"counters .*'to_dds': [2-9]", 15, mark)
                assert bridge.alive()
                # A DDS participant that joins late still learns the agent (transient-local announcements).
                late = await asyncio.to_thread(Peer, domain)
                seen = await asyncio.to_thread(late.wait, "AgentAnnouncement", {"id": "hub-res-1"})
                assert seen["ownerId"] == "tab-res-1"
                return late
            finally:
                await tab.close()

        peer = run(hub_agent_without_dds_readers_then_a_late_joiner())

        peer.write("AgentAnnouncement", {"id": "dds-res-1", "type": "quadrotor", "ownerId": "aeon", "ownerKind": "external",
                                         "name": "DDS quad", "state": state("dds-res-1", 0)})
        assert run(appears(url, "tab-res-2", "dds-res-1"))["ownerKind"] == "bridge"

        mark = bridge.mark()
        hub.stop()
        bridge.wait_line(r"reconnecting in", 20, mark)
        assert bridge.alive()

        hub, _ = start_hub(port)
        bridge.wait_line(r"connected to \S+ as dds-bridge", 30, mark)
        # The new hub knows nothing; the bridge announces its DDS vehicle again.
        assert run(appears(url, "tab-res-3", "dds-res-1"))["ownerKind"] == "bridge"
    finally:
        for proc in (peer, hub, bridge):
            if proc is not None:
                proc.stop()
