"""The bridge's DDS side in one process: QoS match a plain participant, and it never hears itself."""

import asyncio
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from procs import domain_for

from cam_dds_bridge.dds import DdsSide
from cam_dds_bridge.types import AgentAnnouncement, AgentState, NoFlyZone, GeoArea, GeoPoint

STATE = AgentState(id="q1", seq=1, t=0.1, position=[1.0, 2.0, 3.0], velocity=[0.0, 0.0, 0.0],
                   attitude=[0.0, 0.0, 0.0], mode="hold")


def take_until(reader: DataReader, count: int, timeout: float = 10.0) -> list:
    got: list = []
    deadline = time.monotonic() + timeout
    while len(got) < count and time.monotonic() < deadline:
        got += [s for s in reader.take(N=64) if getattr(s, "sample_info", None) is None or s.sample_info.valid_data]
        time.sleep(0.01)
    return got


def test_late_joiner_gets_announcements_and_zones_but_the_bridge_never_hears_itself() -> None:
    async def body() -> None:
        heard: list[tuple[str, object]] = []
        side = DdsSide(domain_for(101), lambda topic, sample: heard.append((topic, sample)))
        try:
            announcement = AgentAnnouncement(id="q1", type="quadrotor", ownerId="o", ownerKind="tab", name="Q",
                                             state=STATE)
            zone = NoFlyZone(id="z1", area=GeoArea(kind="circle", center=GeoPoint(lat=37.0, lon=-122.0), radius=50.0),
                             floor=0.0, ceiling=100.0, active=True)
            side.write("AgentAnnouncement", announcement)
            side.write("NoFlyZone", zone)
            side.write("AgentState", STATE)

            # A participant that joins after the writes (transient-local on announcements and zones).
            other = DomainParticipant(side.domain_id)
            latched = Qos(Policy.Reliability.Reliable(max_blocking_time=0), Policy.Durability.TransientLocal,
                          Policy.History.KeepLast(8))
            ann_reader = DataReader(other, Topic(other, "cam/AgentAnnouncement", AgentAnnouncement), latched)
            zone_reader = DataReader(other, Topic(other, "cam/NoFlyZone", NoFlyZone), latched)
            got = await asyncio.to_thread(take_until, ann_reader, 1)
            assert got and got[0].id == "q1" and got[0].state.position == [1.0, 2.0, 3.0]
            got = await asyncio.to_thread(take_until, zone_reader, 1)
            assert got and got[0].area.radius == 50.0

            # Its writes reach the bridge's side; the bridge's own writes never did.
            writer = DataWriter(other, Topic(other, "cam/AgentState", AgentState), Qos(Policy.Reliability.BestEffort))
            deadline = time.monotonic() + 10
            while not heard and time.monotonic() < deadline:
                writer.write(AgentState(id="q2", seq=5, t=0.5, position=[0.0, 0.0, 9.0], velocity=[0.0, 0.0, 0.0],
                                        attitude=[0.0, 0.0, 0.0], mode="land"))
                await asyncio.sleep(0.05)
            assert heard, "the bridge's reader never matched a plain best-effort writer"
            assert {(topic, sample.id) for topic, sample in heard} == {("AgentState", "q2")}
        finally:
            side.close()

    asyncio.run(asyncio.wait_for(body(), 30))
