"""The SignalR <-> DDS bridge.

Hub to DDS: every announcement, state, removal, ownership change, command the hub gives the
bridge, and every world event, is written on its DDS topic (see qos.py). DDS to hub: commands,
world events and removals written by DDS participants are sent to the hub, which validates them
like any other client's; announcements and states written on DDS make the bridge the hub-side
owner of those agents (ownerKind 'bridge'), so a vehicle simulated in a DDS framework appears in
every browser.

No loops: the bridge's readers ignore its own participant's writers (Cyclone's IgnoreLocal), so
nothing it writes to DDS comes back; and the hub's echo of something that came from DDS (the
states and announcements of agents owned through the bridge, a zone, operation, plan or command
the bridge just published) is recognised and not written to DDS again.
"""

import asyncio
import json
import logging
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from cyclonedds.idl import IdlStruct

from cam_sim import CamClient, HubError, HubUnavailable
from .convert import ConversionError, state_cdr, to_message, to_struct
from .dds import DdsSide
from .types import AgentState

log = logging.getLogger("cam.bridge")

HUB_TOPICS = ["AgentAnnouncement", "AgentState", "AgentRemoved", "OwnershipChanged", "NoFlyZone", "SarOperation",
              "ConvoyPlan", "AgentCommand"]
EVENTS = ("NoFlyZone", "SarOperation", "ConvoyPlan")


def canonical(topic: str, message: Any) -> str:
    """One text per meaning: through the IdlStruct and back, so defaults and 1 vs 1.0 agree.

    issuedBy is blanked: the hub sets it from the sender (the bridge), so its echo differs there."""
    if isinstance(message, dict) and "issuedBy" in message:
        message = dict(message, issuedBy="-")
    try:
        return json.dumps(to_message(topic, to_struct(topic, message)), sort_keys=True)
    except ConversionError:
        return json.dumps(message, sort_keys=True, default=str)


class RecentSet:
    """A bounded set of recently seen texts (echo detection for commands)."""

    def __init__(self, capacity: int = 1024) -> None:
        self._items: OrderedDict[str, None] = OrderedDict()
        self._capacity = capacity

    def add(self, item: str) -> None:
        self._items[item] = None
        self._items.move_to_end(item)
        while len(self._items) > self._capacity:
            self._items.popitem(last=False)

    def pop(self, item: str) -> bool:
        return self._items.pop(item, False) is None


class QuietLog:
    """Warnings that a flood of identical bad samples would repeat: the first one is logged at once,
    repeats at most once per `interval` seconds, with how many were left out."""

    def __init__(self, logger: logging.Logger, interval: float = 5.0, capacity: int = 256) -> None:
        self._log = logger
        self._interval = interval
        self._seen: OrderedDict[str, tuple[float, int]] = OrderedDict()
        self._capacity = capacity

    def warning(self, text: str) -> None:
        now = time.monotonic()
        last, skipped = self._seen.get(text, (None, 0))
        if last is not None and now - last < self._interval:
            self._seen[text] = (last, skipped + 1)
            return
        self._seen[text] = (now, 0)
        self._seen.move_to_end(text)
        while len(self._seen) > self._capacity:
            self._seen.popitem(last=False)
        self._log.warning("%s%s", text, f" ({skipped} more like this left out)" if skipped else "")


class Bridge:
    def __init__(self, hub_url: str, domain_id: int, *, owner_id: str | None = None, name: str | None = None,
                 state_reliable: bool = False, client: CamClient | None = None) -> None:
        self.hub_url = hub_url
        self.domain_id = domain_id
        self.owner_id = owner_id or f"dds-bridge-{domain_id}"
        self.client = client or CamClient(hub_url, self.owner_id, "bridge", name or f"DDS bridge (domain {domain_id})")
        self.state_reliable = state_reliable
        self.dds: DdsSide | None = None
        # Agents owned on DDS and announced to the hub by this bridge: id -> (announcement, epoch).
        self.dds_owned: dict[str, dict[str, Any]] = {}
        self._announcing: dict[str, dict[str, Any] | None] = {}  # id -> newest state held until announced
        self._gone_while_announcing: dict[str, bool] = {}  # id -> disposed (else: lost its writer)
        # Hub agents written to DDS, for disposing them: id -> announcement sample.
        self._hub_agents: dict[str, IdlStruct] = {}
        self._from_dds_events: dict[tuple[str, str], str] = {}
        self._from_dds_commands = RecentSet()
        self._tasks: set[asyncio.Task[Any]] = set()
        self._quiet = QuietLog(log)
        self.counters: dict[str, int] = {"to_dds": 0, "to_hub": 0, "echo_dropped": 0, "invalid_dds": 0,
                                         "invalid_hub": 0, "refused_by_hub": 0}

    # ---- lifecycle --------------------------------------------------------------------------

    async def start(self) -> None:
        self.dds = DdsSide(self.domain_id, self._on_dds_sample, state_reliable=self.state_reliable,
                           on_gone=self._on_dds_gone)
        for topic in HUB_TOPICS:
            self.client.on(topic, self._hub_handler(topic))  # type: ignore[arg-type]
        self.client.on("AgentStateBatch", self._on_hub_state_batch)
        self.client.on_snapshot(self._on_snapshot)
        self.client.on_status(lambda status: log.info("hub %s: %s", self.hub_url, status))
        await self.client.keep_subscribed(HUB_TOPICS, batched=True)  # type: ignore[arg-type]
        self.client.start()
        log.info("bridging %s and DDS domain %d as %s", self.hub_url, self.domain_id, self.owner_id)

    async def stop(self) -> None:
        for task in list(self._tasks):
            task.cancel()
        await self.client.close()
        if self.dds is not None:
            self.dds.close()
            self.dds = None

    # ---- hub -> DDS -------------------------------------------------------------------------

    def _hub_handler(self, topic: str) -> Callable[[Any], None]:
        def handle(message: Any) -> None:
            if topic == "AgentState":
                self._state_to_dds(message)
            elif topic == "AgentAnnouncement":
                self._announcement_to_dds(message)
            elif topic == "AgentRemoved":
                self._removed_to_dds(message)
            elif topic == "OwnershipChanged":
                self._ownership_to_dds(message)
            elif topic == "AgentCommand":
                self._command_to_dds(message)
            else:
                self._event_to_dds(topic, message)

        return handle

    def _write(self, topic: str, message: Any) -> IdlStruct | None:
        if self.dds is None:
            return None
        try:
            sample = to_struct(topic, message)
        except ConversionError as exc:
            self.counters["invalid_hub"] += 1
            self._quiet.warning(f"from the hub, not written to DDS: {exc}")
            return None
        self.dds.write(topic, sample)
        self.counters["to_dds"] += 1
        return sample

    def _state_to_dds(self, state: Any) -> None:
        if isinstance(state, dict) and state.get("id") in self.dds_owned:
            self.counters["echo_dropped"] += 1  # DDS readers have it from the vehicle itself
            return
        data = state_cdr(state)
        if data is None or self.dds is None:
            self._write("AgentState", state)  # the generic path, which names what is wrong
            return
        self.dds.write_cdr("AgentState", data)
        self.counters["to_dds"] += 1

    def _on_hub_state_batch(self, batch: Any) -> None:
        for state in batch.get("states", []) if isinstance(batch, dict) else []:
            self._state_to_dds(state)

    def _announcement_to_dds(self, announcement: Any) -> None:
        agent_id = announcement.get("id") if isinstance(announcement, dict) else None
        if agent_id in self.dds_owned or agent_id in self._announcing:
            self.counters["echo_dropped"] += 1
            return
        sample = self._write("AgentAnnouncement", announcement)
        if sample is not None:
            self._hub_agents[agent_id] = sample

    def _removed_to_dds(self, removed: Any) -> None:
        agent_id = removed.get("id") if isinstance(removed, dict) else None
        owned = self.dds_owned.pop(agent_id, None)
        if owned is not None and owned.get("removing"):
            self.counters["echo_dropped"] += 1  # the DDS participant removed it itself
            return
        self._write("AgentRemoved", removed)
        self._dispose_agent(agent_id)

    def _dispose_agent(self, agent_id: Any) -> None:
        """The agent left: readers drop its announcement and state instances; late joiners never see it."""
        sample = self._hub_agents.pop(agent_id, None)
        if sample is not None and self.dds is not None:
            self.dds.dispose("AgentAnnouncement", sample)
            self.dds.dispose("AgentState", AgentState(id=agent_id, seq=0, t=0.0, position=[0.0, 0.0, 0.0],
                                                      velocity=[0.0, 0.0, 0.0], attitude=[0.0, 0.0, 0.0], mode="landed"))

    def _ownership_to_dds(self, change: Any) -> None:
        self._write("OwnershipChanged", change)
        if not isinstance(change, dict):
            return
        agent_id = change.get("id")
        if agent_id in self.dds_owned and change.get("ownerId") != self.owner_id:
            log.warning("agent %s, announced over DDS, now belongs to %s", agent_id, change.get("ownerId"))
            del self.dds_owned[agent_id]
        previous = self._hub_agents.get(agent_id)
        if previous is not None and self.dds is not None:
            announcement = to_message("AgentAnnouncement", previous)
            announcement.update(ownerId=change["ownerId"], ownerKind=change["ownerKind"], epoch=change["epoch"])
            sample = self._write("AgentAnnouncement", announcement)
            if sample is not None:
                self._hub_agents[agent_id] = sample

    def _command_to_dds(self, command: Any) -> None:
        if self._from_dds_commands.pop(canonical("AgentCommand", command)):
            self.counters["echo_dropped"] += 1
            return
        self._write("AgentCommand", command)

    def _event_to_dds(self, topic: str, event: Any) -> None:
        key = (topic, event.get("id") if isinstance(event, dict) else None)
        mine = self._from_dds_events.get(key)  # type: ignore[arg-type]
        if mine is not None and mine == canonical(topic, event):
            self.counters["echo_dropped"] += 1
            return
        self._from_dds_events.pop(key, None)  # type: ignore[arg-type]
        self._write(topic, event)

    def _on_snapshot(self, snapshot: Any) -> None:
        """After every (re)connect: write the world as the hub has it, and restore our own agents."""
        live = set()
        for agent in snapshot.get("agents", []):
            announcement = dict(agent["announcement"], epoch=agent.get("epoch", agent["announcement"].get("epoch")))
            live.add(announcement["id"])
            if announcement["id"] in self.dds_owned:
                continue
            self._announcement_to_dds(announcement)
            self._state_to_dds(agent["state"])
        for agent_id in [a for a in self._hub_agents if a not in live]:
            self._dispose_agent(agent_id)
        for topic, key in (("NoFlyZone", "zones"), ("ConvoyPlan", "convoys"), ("SarOperation", "operations")):
            for event in snapshot.get(key, []):
                self._event_to_dds(topic, event)
        lost = [agent_id for agent_id in self.dds_owned if agent_id not in live]
        for agent_id in lost:  # the hub restarted or dropped them: announce them again
            owned = self.dds_owned.pop(agent_id)
            self._spawn(self._announce(owned["announcement"], owned.get("state")))

    # ---- DDS -> hub -------------------------------------------------------------------------

    def _on_dds_sample(self, topic: str, sample: IdlStruct) -> None:
        try:
            message = to_message(topic, sample)
        except ConversionError as exc:
            self.counters["invalid_dds"] += 1
            self._quiet.warning(f"DDS sample dropped: {exc}")
            return
        if topic == "AgentState":
            self._dds_state(message)
        elif topic == "AgentAnnouncement":
            self._spawn(self._announce(message, message.get("state")))
        elif topic == "AgentCommand":
            self._from_dds_commands.add(canonical(topic, message))
            self._spawn(self._to_hub(topic, self.client.send_command(message), message))
        elif topic == "AgentRemoved":
            owned = self.dds_owned.get(message["id"])
            if owned is not None:
                owned["removing"] = True
            self._spawn(self._to_hub(topic, self.client.remove_agent(message), message))
        elif topic in EVENTS:
            self._from_dds_events[(topic, message["id"])] = canonical(topic, message)
            publish = {"NoFlyZone": self.client.publish_no_fly_zone, "SarOperation": self.client.publish_sar_operation,
                       "ConvoyPlan": self.client.publish_convoy_plan}[topic]
            self._spawn(self._to_hub(topic, publish(message), message))

    def _on_dds_gone(self, topic: str, key_sample: Any, disposed: bool) -> None:
        """A DDS vehicle's announcement was disposed, or its writer went away: it leaves the hub too."""
        agent_id = getattr(key_sample, "id", None)
        if topic != "AgentAnnouncement":
            return
        if agent_id in self._announcing:
            self._gone_while_announcing[agent_id] = disposed  # removed once the hub has it
            return
        if agent_id in self.dds_owned:
            self._remove_dds_owned(agent_id, disposed)

    def _remove_dds_owned(self, agent_id: str, disposed: bool) -> None:
        self.dds_owned[agent_id]["removing"] = True
        reason = "removed" if disposed else "owner-left"
        log.info("agent %s %s on DDS: removing it from the hub", agent_id, "disposed" if disposed else "lost its writer")
        removed = {"id": agent_id, "reason": reason, "by": self.owner_id}
        self._spawn(self._to_hub("AgentRemoved", self.client.remove_agent(removed), removed))  # type: ignore[arg-type]

    def _dds_state(self, state: dict[str, Any]) -> None:
        agent_id = state["id"]
        if agent_id in self._announcing:
            self._announcing[agent_id] = state  # sent once the announcement is accepted
            return
        owned = self.dds_owned.get(agent_id)
        if owned is None:
            self.counters["invalid_dds"] += 1
            self._quiet.warning(f"DDS sample dropped: AgentState: id: agent {agent_id} was not announced on DDS "
                                "(write cam/AgentAnnouncement first)")
            return
        if "epoch" not in state and owned.get("epoch") is not None:
            state["epoch"] = owned["epoch"]
        owned["state"] = state
        self.client.publish_state(state)  # type: ignore[arg-type]
        self.counters["to_hub"] += 1

    async def _announce(self, announcement: dict[str, Any], state: dict[str, Any] | None) -> None:
        agent_id = announcement["id"]
        # The hub-side owner is this bridge, whatever the DDS participant wrote.
        announcement = dict(announcement, ownerId=self.owner_id, ownerKind="bridge")
        announcement.pop("epoch", None)
        if state is not None:
            announcement["state"] = state
        self._announcing[agent_id] = None
        try:
            reply = await self.client.announce(announcement)  # type: ignore[arg-type]
        except (HubError, HubUnavailable) as exc:
            self._announcing.pop(agent_id, None)
            self._gone_while_announcing.pop(agent_id, None)
            self.counters["refused_by_hub"] += 1
            log.warning("AgentAnnouncement of %s not accepted: %s", agent_id, exc)
            return
        held = self._announcing.pop(agent_id, None)
        epoch = reply.get("epoch") if isinstance(reply, dict) else None
        self.dds_owned[agent_id] = {"announcement": announcement, "epoch": epoch, "state": state}
        self._hub_agents.pop(agent_id, None)
        self.counters["to_hub"] += 1
        log.info("agent %s announced for DDS (epoch %s)", agent_id, epoch)
        gone = self._gone_while_announcing.pop(agent_id, None)
        if gone is not None:  # disposed, or its writer left, before the hub answered
            self._remove_dds_owned(agent_id, gone)
            return
        if held is not None:
            self._dds_state(held)

    async def _to_hub(self, topic: str, call: Any, message: dict[str, Any]) -> None:
        try:
            await call
            self.counters["to_hub"] += 1
        except HubError as exc:
            self.counters["refused_by_hub"] += 1
            self._quiet.warning(f"DDS sample refused by the hub: {exc}")
            self._forget(topic, message)
        except HubUnavailable as exc:
            log.warning("DDS sample not delivered (%s): %s", topic, exc)
            self._forget(topic, message)

    def _forget(self, topic: str, message: dict[str, Any]) -> None:
        if topic in EVENTS:
            self._from_dds_events.pop((topic, message.get("id")), None)  # type: ignore[arg-type]
        elif topic == "AgentCommand":
            self._from_dds_commands.pop(canonical(topic, message))
        elif topic == "AgentRemoved":
            owned = self.dds_owned.get(message.get("id"))  # type: ignore[arg-type]
            if owned is not None:
                owned.pop("removing", None)

    def _spawn(self, coro: Any) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)
