"""The bridge's DDS participant: one topic, writer and reader per CAM topic.

Samples arrive on Cyclone's listener threads; the listener only wakes the asyncio loop, which
takes the samples and hands them on, so all bridge state lives on one thread.
"""

import asyncio
import logging
import threading
from collections.abc import Callable

from cyclonedds._clayer import ddspy_write
from cyclonedds.core import DDSException, Listener
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from .qos import reader_qos, topic_name, writer_qos
from .types import TOPIC_TYPES

log = logging.getLogger("cam.dds")

# Topics a DDS participant may write for the hub (OwnershipChanged is the hub's alone).
INBOUND = ("AgentAnnouncement", "AgentState", "AgentCommand", "AgentRemoved", "NoFlyZone", "SarOperation", "ConvoyPlan")

SampleHandler = Callable[[str, IdlStruct], None]
# (topic, key-only sample, disposed): an instance was disposed, or (False) lost all its writers.
GoneHandler = Callable[[str, IdlStruct, bool], None]
NOT_ALIVE_DISPOSED, NOT_ALIVE_NO_WRITERS = 32, 64  # DDS instance states


class DdsSide:
    def __init__(self, domain_id: int, on_sample: SampleHandler, *, state_reliable: bool = False,
                 on_gone: GoneHandler | None = None, loop: asyncio.AbstractEventLoop | None = None) -> None:
        self.domain_id = domain_id
        self._loop = loop or asyncio.get_running_loop()
        self._on_sample = on_sample
        self._on_gone = on_gone
        self.participant = DomainParticipant(domain_id)
        self.topics: dict[str, Topic] = {}
        self.writers: dict[str, DataWriter] = {}
        self.readers: dict[str, DataReader] = {}
        self._woken: dict[str, bool] = {}
        self._lock = threading.Lock()
        self.written = 0
        self.taken = 0
        for name, cls in TOPIC_TYPES.items():
            topic = Topic(self.participant, topic_name(name), cls)
            self.topics[name] = topic
            self.writers[name] = DataWriter(self.participant, topic, writer_qos(name, state_reliable))
        for name in INBOUND:
            self._woken[name] = False
            listener = Listener(on_data_available=self._make_wake(name))
            self.readers[name] = DataReader(self.participant, self.topics[name], reader_qos(name), listener=listener)

    def write(self, topic: str, sample: IdlStruct) -> None:
        self.writers[topic].write(sample)
        self.written += 1

    def write_cdr(self, topic: str, data: bytes) -> None:
        """Writes an already serialised sample (XCDR2 with its encapsulation header)."""
        writer = self.writers[topic]
        if len(data) % 4:
            data += b"\x00" * (4 - len(data) % 4)
        result = ddspy_write(writer._ref, data)
        if result < 0:
            raise DDSException(result, f"writing a {topic} sample")
        self.written += 1

    def dispose(self, topic: str, sample: IdlStruct) -> None:
        """Disposes the instance of `sample`'s key, so late joiners no longer get it."""
        self.writers[topic].dispose(sample)

    def close(self) -> None:
        for reader in self.readers.values():
            reader.set_listener(Listener())
        # Deleting the participant deletes its readers and writers.
        del self.readers, self.writers, self.topics
        del self.participant

    def _make_wake(self, topic: str) -> Callable[[DataReader], None]:
        def wake(_reader: DataReader) -> None:
            with self._lock:
                if self._woken[topic]:
                    return
                self._woken[topic] = True
            try:
                self._loop.call_soon_threadsafe(self._drain, topic)
            except RuntimeError:  # the loop is closed: the bridge is stopping
                pass

        return wake

    def _drain(self, topic: str) -> None:
        with self._lock:
            self._woken[topic] = False
        reader = self.readers.get(topic)
        if reader is None:
            return
        while True:
            samples = reader.take(N=256)
            if not samples:
                return
            for sample in samples:
                info = getattr(sample, "sample_info", None)
                try:
                    if info is not None and not info.valid_data:
                        # No data: the instance was disposed or lost its writers.
                        state = info.instance_state
                        if self._on_gone is not None and state in (NOT_ALIVE_DISPOSED, NOT_ALIVE_NO_WRITERS):
                            self._on_gone(topic, sample.key_sample, state == NOT_ALIVE_DISPOSED)
                        continue
                    self.taken += 1
                    self._on_sample(topic, sample)
                except Exception:
                    log.exception("%s: handling a DDS sample failed", topic)
