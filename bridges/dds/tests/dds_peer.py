"""A DDS participant that knows nothing of the bridge: its own IdlStructs, written from idl/cam.idl.

The tests drive it over stdin/stdout, one JSON object per line:
  {"op": "write", "topic": "AgentCommand", "sample": {...}}        -> {"ok": true}
  {"op": "dispose", "topic": "AgentAnnouncement", "sample": {...}}  -> {"ok": true}
  {"op": "wait", "topic": "AgentState", "match": {"id": "a1", "seq": 3}, "timeout": 10}
        -> {"ok": true, "sample": {...}} for the first sample received whose fields equal `match`
     (optional "near": {"field": "position", "point": [x, y, z], "within": metres})
  {"op": "count", "topic": "NoFlyZone", "match": {"id": "z1"}}      -> {"ok": true, "count": n}
  {"op": "samples", "topic": "AgentState"}                          -> {"ok": true, "samples": [...]}
Samples are plain dicts with the IDL member names; absent optionals are null. Its readers ignore
its own writers, so everything it sees came from another participant (the bridge).
"""

import dataclasses
import json
import math
import sys
import threading
import time
import typing
from dataclasses import dataclass
from typing import Any, Optional

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as T
from cyclonedds.idl.annotations import appendable, key
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

V3 = T.array[T.float64, 3]
S16 = T.bounded_str[16]
S128 = T.bounded_str[128]


@appendable
@dataclass(kw_only=True)
class GeoPoint(IdlStruct, typename="cam::GeoPoint"):
    lat: T.float64
    lon: T.float64
    alt: Optional[T.float64] = None


@appendable
@dataclass(kw_only=True)
class GeoArea(IdlStruct, typename="cam::GeoArea"):
    kind: S16
    center: Optional[GeoPoint] = None
    radius: Optional[T.float64] = None
    points: Optional[T.sequence[GeoPoint, 256]] = None


@appendable
@dataclass(kw_only=True)
class AgentState(IdlStruct, typename="cam::AgentState"):
    id: S128
    key("id")
    seq: T.uint32
    t: T.float64
    position: V3
    velocity: V3
    attitude: V3
    mode: S16
    epoch: Optional[T.uint32] = None


@appendable
@dataclass(kw_only=True)
class AgentAnnouncement(IdlStruct, typename="cam::AgentAnnouncement"):
    id: S128
    key("id")
    type: S16
    ownerId: S128
    ownerKind: S16
    name: T.bounded_str[320]
    state: AgentState
    epoch: Optional[T.uint32] = None


@appendable
@dataclass(kw_only=True)
class Command(IdlStruct, typename="cam::Command"):
    kind: S16
    position: Optional[V3] = None
    altitude: Optional[T.float64] = None
    waypoints: Optional[T.sequence[V3, 1000]] = None
    tolerance: Optional[T.float64] = None
    speed: Optional[T.float64] = None
    loop: Optional[bool] = None
    velocity: Optional[V3] = None
    attitude: Optional[V3] = None
    climbRate: Optional[T.float64] = None
    convoyId: Optional[S128] = None


@appendable
@dataclass(kw_only=True)
class AgentCommand(IdlStruct, typename="cam::AgentCommand"):
    agentId: S128
    key("agentId")
    command: Command
    issuedBy: S128
    commandId: Optional[S128] = None


@appendable
@dataclass(kw_only=True)
class AgentRemoved(IdlStruct, typename="cam::AgentRemoved"):
    id: S128
    key("id")
    reason: S16
    by: Optional[S128] = None


@appendable
@dataclass(kw_only=True)
class NoFlyZone(IdlStruct, typename="cam::NoFlyZone"):
    id: S128
    key("id")
    area: GeoArea
    floor: T.float64
    ceiling: T.float64
    active: bool
    reason: Optional[T.bounded_str[800]] = None
    issuedBy: Optional[S128] = None


@appendable
@dataclass(kw_only=True)
class SarOperation(IdlStruct, typename="cam::SarOperation"):
    id: S128
    key("id")
    name: T.bounded_str[480]
    area: GeoArea
    status: S16
    start: Optional[T.float64] = None
    end: Optional[T.float64] = None
    units: Optional[T.sequence[S128, 64]] = None
    coverage: Optional[T.float64] = None
    issuedBy: Optional[S128] = None


@appendable
@dataclass(kw_only=True)
class ConvoyGraph(IdlStruct, typename="cam::ConvoyGraph"):
    kind: S16
    k: Optional[T.uint32] = None
    edges: Optional[T.sequence[T.array[S128, 2], 40000]] = None


@appendable
@dataclass(kw_only=True)
class ConvoyParams(IdlStruct, typename="cam::ConvoyParams"):
    beta: T.float64
    sigma: T.float64
    spacing: T.float64
    minSeparation: T.float64
    coupling: Optional[S16] = None
    graph: Optional[ConvoyGraph] = None


@appendable
@dataclass(kw_only=True)
class CommsLoss(IdlStruct, typename="cam::CommsLoss"):
    kind: S16
    p: Optional[T.float64] = None
    r: Optional[T.float64] = None
    lossGood: Optional[T.float64] = None
    lossBad: Optional[T.float64] = None


@appendable
@dataclass(kw_only=True)
class CommsNoise(IdlStruct, typename="cam::CommsNoise"):
    position: T.float64
    velocity: T.float64


@appendable
@dataclass(kw_only=True)
class CommsModel(IdlStruct, typename="cam::CommsModel"):
    delay: Optional[T.float64] = None
    jitter: Optional[T.float64] = None
    loss: Optional[CommsLoss] = None
    range: Optional[T.float64] = None
    rate: Optional[T.float64] = None
    noise: Optional[CommsNoise] = None
    predict: Optional[bool] = None


@appendable
@dataclass(kw_only=True)
class CommsByType(IdlStruct, typename="cam::CommsByType"):
    vtol: Optional[CommsModel] = None
    quadrotor: Optional[CommsModel] = None


@appendable
@dataclass(kw_only=True)
class ConvoyComms(IdlStruct, typename="cam::ConvoyComms"):
    delay: Optional[T.float64] = None
    jitter: Optional[T.float64] = None
    loss: Optional[CommsLoss] = None
    range: Optional[T.float64] = None
    rate: Optional[T.float64] = None
    noise: Optional[CommsNoise] = None
    predict: Optional[bool] = None
    seed: Optional[T.uint32] = None
    byType: Optional[CommsByType] = None


@appendable
@dataclass(kw_only=True)
class ConvoyPlan(IdlStruct, typename="cam::ConvoyPlan"):
    id: S128
    key("id")
    leaderId: S128
    members: T.sequence[S128, 200]
    nominalRoute: T.sequence[V3, 1000]
    route: T.sequence[V3, 1000]
    revision: T.uint32
    params: ConvoyParams
    speed: T.float64
    status: S16
    avoiding: Optional[T.sequence[S128]] = None
    comms: Optional[ConvoyComms] = None


TYPES = {"AgentState": AgentState, "AgentAnnouncement": AgentAnnouncement, "AgentCommand": AgentCommand,
         "AgentRemoved": AgentRemoved, "NoFlyZone": NoFlyZone, "SarOperation": SarOperation, "ConvoyPlan": ConvoyPlan}


def build(topic: str, fields: dict[str, Any]) -> IdlStruct:
    # JSON cannot carry NaN; the tests spell it "NaN" to send a bad sample on purpose.
    return make(TYPES[topic], _nan(dict(fields)))


def make(cls: type, fields: dict[str, Any]) -> IdlStruct:
    """The struct from a plain dict, nested structs (also inside sequences) built from their dicts."""
    hints = typing.get_type_hints(cls, include_extras=True)
    out = {}
    for name, value in fields.items():
        struct = _struct_in(hints[name])
        if struct is not None and isinstance(value, dict):
            value = make(struct, value)
        elif struct is not None and isinstance(value, list):
            value = [make(struct, v) if isinstance(v, dict) else v for v in value]
        out[name] = value
    return cls(**out)


def _struct_in(hint: Any) -> type | None:
    """The IdlStruct a member holds, directly, as an optional or as a sequence's element."""
    for candidate in (hint, *typing.get_args(hint)):
        meta = getattr(candidate, "__metadata__", None)
        if meta and isinstance(meta[0], T.sequence) and isinstance(meta[0].subtype, type):
            candidate = meta[0].subtype
        if isinstance(candidate, type) and issubclass(candidate, IdlStruct):
            return candidate
    return None


def _nan(value: Any) -> Any:
    if value == "NaN":
        return math.nan
    if isinstance(value, list):
        return [_nan(v) for v in value]
    if isinstance(value, dict):
        return {k: _nan(v) for k, v in value.items()}
    return value


def plain(sample: IdlStruct) -> dict[str, Any]:
    return dataclasses.asdict(sample)


def matches(sample: dict[str, Any], match: dict[str, Any], near: dict[str, Any] | None = None) -> bool:
    if not all(sample.get(k) == v for k, v in match.items()):
        return False
    if near is None:
        return True
    value = sample.get(near["field"]) or []
    return len(value) == len(near["point"]) and math.dist(value, near["point"]) <= near["within"]


def main() -> None:
    domain = int(sys.argv[1])
    participant = DomainParticipant(domain)
    reliable = Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
    latched = {"AgentAnnouncement", "NoFlyZone", "SarOperation", "ConvoyPlan"}
    readers: dict[str, DataReader] = {}
    writers: dict[str, DataWriter] = {}
    received: dict[str, list[dict[str, Any]]] = {name: [] for name in TYPES}
    lock = threading.Condition()
    for name, cls in TYPES.items():
        topic = Topic(participant, "cam/" + name, cls)
        if name == "AgentState":
            wq = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))
            rq = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(64), Policy.IgnoreLocal.Participant)
        else:
            durability = Policy.Durability.TransientLocal if name in latched else Policy.Durability.Volatile
            wq = Qos(reliable, durability, Policy.History.KeepLast(8))
            rq = Qos(reliable, durability, Policy.History.KeepLast(64), Policy.IgnoreLocal.Participant)
        writers[name] = DataWriter(participant, topic, wq)
        readers[name] = DataReader(participant, topic, rq)

    def pump() -> None:
        while True:
            got = False
            for name, reader in readers.items():
                for sample in reader.take(N=256):
                    info = getattr(sample, "sample_info", None)
                    if info is not None and not info.valid_data:
                        continue
                    got = True
                    with lock:
                        received[name].append(plain(sample))
                        lock.notify_all()
            if not got:
                time.sleep(0.002)

    threading.Thread(target=pump, daemon=True).start()
    print(json.dumps({"ready": True, "domain": domain}), flush=True)

    for line in sys.stdin:
        if not line.strip():
            continue
        request = json.loads(line)
        op, topic = request["op"], request.get("topic")
        try:
            if op == "write":
                writers[topic].write(build(topic, request["sample"]))
                reply: dict[str, Any] = {"ok": True}
            elif op == "dispose":
                writers[topic].dispose(build(topic, request["sample"]))
                reply = {"ok": True}
            elif op == "wait":
                deadline = time.monotonic() + float(request.get("timeout", 10))
                found = None
                with lock:
                    while found is None:
                        found = next((s for s in received[topic]
                                      if matches(s, request.get("match", {}), request.get("near"))), None)
                        left = deadline - time.monotonic()
                        if found is not None or left <= 0:
                            break
                        lock.wait(left)
                reply = {"ok": True, "sample": found} if found else {"ok": False, "error": f"no {topic} matching {request.get('match')}"}
            elif op == "count":
                with lock:
                    reply = {"ok": True, "count": sum(1 for s in received[topic] if matches(s, request.get("match", {})))}
            elif op == "samples":
                with lock:
                    reply = {"ok": True, "samples": list(received[topic])}
            else:
                reply = {"ok": False, "error": f"unknown op {op}"}
        except Exception as exc:  # report, keep serving
            reply = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        print(json.dumps(reply), flush=True)


if __name__ == "__main__":
    main()
