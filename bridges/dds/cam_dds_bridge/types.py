"""IdlStructs matching idl/cam.idl member for member (names, order, types, keys, optionals).

Member names are those of the protocol's JSON messages, so converting a message is a walk over
the same names (see convert.py). tests/test_idl_matches_structs.py keeps this file and the IDL in step.
"""

from dataclasses import dataclass
from typing import Any, Optional

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as idl
from cyclonedds.idl.annotations import appendable, key

from . import fast_state

Vec3 = idl.array[idl.float64, 3]
Id = idl.bounded_str[128]
Kind = idl.bounded_str[16]


@appendable
@dataclass(kw_only=True)
class GeoPoint(IdlStruct, typename="cam::GeoPoint"):
    lat: idl.float64
    lon: idl.float64
    alt: Optional[idl.float64] = None


@appendable
@dataclass(kw_only=True)
class GeoArea(IdlStruct, typename="cam::GeoArea"):
    kind: Kind
    center: Optional[GeoPoint] = None
    radius: Optional[idl.float64] = None
    points: Optional[idl.sequence[GeoPoint, 256]] = None


@appendable
@dataclass(kw_only=True)
class AgentState(IdlStruct, typename="cam::AgentState"):
    id: Id
    key("id")
    seq: idl.uint32
    t: idl.float64
    position: Vec3
    velocity: Vec3
    attitude: Vec3
    mode: Kind
    epoch: Optional[idl.uint32] = None

    # The bulk of the traffic: a hand-written codec producing the same bytes (see fast_state.py).
    def serialize(self, buffer: Any = None, endianness: Any = None, use_version_2: Optional[bool] = None) -> bytes:
        if buffer is None and endianness is None and use_version_2 is not False:
            return fast_state.encode(self)
        return super().serialize(buffer, endianness, use_version_2)

    @classmethod
    def deserialize(cls, data: bytes, has_header: bool = True, use_version_2: Optional[bool] = None) -> "AgentState":
        if has_header and use_version_2 is not False and bytes(data[:2]) == fast_state.HEADER[:2]:
            return fast_state.decode(cls, data)
        return super().deserialize(data, has_header, use_version_2)


@appendable
@dataclass(kw_only=True)
class AgentAnnouncement(IdlStruct, typename="cam::AgentAnnouncement"):
    id: Id
    key("id")
    type: Kind
    ownerId: Id
    ownerKind: Kind
    name: idl.bounded_str[320]
    state: AgentState
    epoch: Optional[idl.uint32] = None


@appendable
@dataclass(kw_only=True)
class Command(IdlStruct, typename="cam::Command"):
    kind: Kind
    position: Optional[Vec3] = None
    altitude: Optional[idl.float64] = None
    waypoints: Optional[idl.sequence[Vec3, 1000]] = None
    tolerance: Optional[idl.float64] = None
    speed: Optional[idl.float64] = None
    loop: Optional[bool] = None
    velocity: Optional[Vec3] = None
    attitude: Optional[Vec3] = None
    climbRate: Optional[idl.float64] = None
    convoyId: Optional[Id] = None


@appendable
@dataclass(kw_only=True)
class AgentCommand(IdlStruct, typename="cam::AgentCommand"):
    agentId: Id
    key("agentId")
    command: Command
    issuedBy: Id
    commandId: Optional[Id] = None


@appendable
@dataclass(kw_only=True)
class AgentRemoved(IdlStruct, typename="cam::AgentRemoved"):
    id: Id
    key("id")
    reason: Kind
    by: Optional[Id] = None


@appendable
@dataclass(kw_only=True)
class OwnershipChanged(IdlStruct, typename="cam::OwnershipChanged"):
    id: Id
    key("id")
    ownerId: Id
    ownerKind: Kind
    epoch: idl.uint32
    previousOwnerId: Optional[Id] = None
    reason: Kind


@appendable
@dataclass(kw_only=True)
class HazardCellMotion(IdlStruct, typename="cam::HazardCellMotion"):
    center: GeoPoint
    velocity: Vec3
    radius: idl.float64
    at: idl.uint64
    until: idl.uint64


@appendable
@dataclass(kw_only=True)
class NoFlyZone(IdlStruct, typename="cam::NoFlyZone"):
    id: Id
    key("id")
    area: GeoArea
    floor: idl.float64
    ceiling: idl.float64
    active: bool
    reason: Optional[idl.bounded_str[800]] = None
    issuedBy: Optional[Id] = None
    cell: Optional[HazardCellMotion] = None


@appendable
@dataclass(kw_only=True)
class SarOperation(IdlStruct, typename="cam::SarOperation"):
    id: Id
    key("id")
    name: idl.bounded_str[480]
    area: GeoArea
    status: Kind
    start: Optional[idl.float64] = None
    end: Optional[idl.float64] = None
    units: Optional[idl.sequence[Id, 64]] = None
    coverage: Optional[idl.float64] = None
    issuedBy: Optional[Id] = None


#: A directed edge [from, to] of a convoy graph.
IdPair = idl.array[Id, 2]


@appendable
@dataclass(kw_only=True)
class ConvoyGraph(IdlStruct, typename="cam::ConvoyGraph"):
    kind: Kind
    k: Optional[idl.uint32] = None
    edges: Optional[idl.sequence[IdPair, 40000]] = None


@appendable
@dataclass(kw_only=True)
class ConvoyParams(IdlStruct, typename="cam::ConvoyParams"):
    beta: idl.float64
    sigma: idl.float64
    spacing: idl.float64
    minSeparation: idl.float64
    coupling: Optional[Kind] = None
    graph: Optional[ConvoyGraph] = None


@appendable
@dataclass(kw_only=True)
class CommsLoss(IdlStruct, typename="cam::CommsLoss"):
    kind: Kind
    p: Optional[idl.float64] = None
    r: Optional[idl.float64] = None
    lossGood: Optional[idl.float64] = None
    lossBad: Optional[idl.float64] = None


@appendable
@dataclass(kw_only=True)
class CommsNoise(IdlStruct, typename="cam::CommsNoise"):
    position: idl.float64
    velocity: idl.float64


@appendable
@dataclass(kw_only=True)
class CommsModel(IdlStruct, typename="cam::CommsModel"):
    delay: Optional[idl.float64] = None
    jitter: Optional[idl.float64] = None
    loss: Optional[CommsLoss] = None
    range: Optional[idl.float64] = None
    rate: Optional[idl.float64] = None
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
    # CommsModel's members, then the convoy-wide ones.
    delay: Optional[idl.float64] = None
    jitter: Optional[idl.float64] = None
    loss: Optional[CommsLoss] = None
    range: Optional[idl.float64] = None
    rate: Optional[idl.float64] = None
    noise: Optional[CommsNoise] = None
    predict: Optional[bool] = None
    seed: Optional[idl.uint32] = None
    byType: Optional[CommsByType] = None


@appendable
@dataclass(kw_only=True)
class ConvoyPlan(IdlStruct, typename="cam::ConvoyPlan"):
    id: Id
    key("id")
    leaderId: Id
    members: idl.sequence[Id, 200]
    nominalRoute: idl.sequence[Vec3, 1000]
    route: idl.sequence[Vec3, 1000]
    revision: idl.uint32
    params: ConvoyParams
    speed: idl.float64
    status: Kind
    avoiding: Optional[idl.sequence[Id]] = None
    comms: Optional[ConvoyComms] = None


#: Top-level structs, one per DDS topic, by protocol topic name.
TOPIC_TYPES: dict[str, type[IdlStruct]] = {
    "AgentAnnouncement": AgentAnnouncement,
    "AgentState": AgentState,
    "AgentCommand": AgentCommand,
    "AgentRemoved": AgentRemoved,
    "OwnershipChanged": OwnershipChanged,
    "NoFlyZone": NoFlyZone,
    "SarOperation": SarOperation,
    "ConvoyPlan": ConvoyPlan,
}
