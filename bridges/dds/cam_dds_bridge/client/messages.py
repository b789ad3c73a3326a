"""TypedDicts mirroring the protocol's topics (packages/protocol). Messages travel as plain dicts.

Units: positions metres and velocities metres per second in the local ENU frame [east, north, up]
around the world origin; attitude [roll, pitch, yaw] in radians; lat/lon in WGS84 degrees; hub
times in milliseconds since the Unix epoch.
"""

from typing import Literal, NotRequired, TypedDict, Union

PROTOCOL_VERSION = 1

Vec3 = list[float]  # [east, north, up] or [roll, pitch, yaw]
VehicleType = Literal["vtol", "quadrotor"]
OwnerKind = Literal["tab", "worker", "service", "bridge", "external", "replay"]
FlightMode = Literal["landed", "takeoff", "hold", "waypoint", "velocity", "attitude", "land", "convoy"]

TopicName = Literal[
    "AgentAnnouncement",
    "AgentState",
    "AgentStateBatch",
    "AgentCommand",
    "AgentRemoved",
    "OwnershipChanged",
    "NoFlyZone",
    "SarOperation",
    "ConvoyPlan",
]
TOPICS: tuple[str, ...] = (
    "AgentAnnouncement",
    "AgentState",
    "AgentStateBatch",
    "AgentCommand",
    "AgentRemoved",
    "OwnershipChanged",
    "NoFlyZone",
    "SarOperation",
    "ConvoyPlan",
)


class GeoPoint(TypedDict):
    lat: float
    lon: float
    alt: NotRequired[float]


class CircleArea(TypedDict):
    kind: Literal["circle"]
    center: GeoPoint
    radius: float


class PolygonArea(TypedDict):
    kind: Literal["polygon"]
    points: list[GeoPoint]


GeoArea = Union[CircleArea, PolygonArea]


class AgentState(TypedDict):
    id: str
    seq: int
    t: float
    position: Vec3
    velocity: Vec3
    attitude: Vec3
    mode: FlightMode
    epoch: NotRequired[int]


class AgentStateBatch(TypedDict):
    states: list[AgentState]


class AgentAnnouncement(TypedDict):
    id: str
    type: VehicleType
    ownerId: str
    ownerKind: OwnerKind
    name: str
    state: AgentState
    epoch: NotRequired[int]


class HoldCommand(TypedDict):
    kind: Literal["hold"]
    position: NotRequired[Vec3]


class TakeoffCommand(TypedDict):
    kind: Literal["takeoff"]
    altitude: float


class LandCommand(TypedDict):
    kind: Literal["land"]


class WaypointsCommand(TypedDict):
    kind: Literal["waypoints"]
    waypoints: list[Vec3]
    tolerance: NotRequired[float]
    speed: NotRequired[float]
    loop: NotRequired[bool]


class VelocityCommand(TypedDict):
    kind: Literal["velocity"]
    velocity: Vec3


class AttitudeCommand(TypedDict):
    kind: Literal["attitude"]
    attitude: Vec3
    climbRate: NotRequired[float]


class ConvoyCommand(TypedDict):
    kind: Literal["convoy"]
    convoyId: str


Command = Union[
    HoldCommand, TakeoffCommand, LandCommand, WaypointsCommand, VelocityCommand, AttitudeCommand, ConvoyCommand
]


class AgentCommand(TypedDict):
    agentId: str
    command: Command
    issuedBy: str
    commandId: NotRequired[str]


class AgentRemoved(TypedDict):
    id: str
    reason: Literal["removed", "operator", "owner-left"]
    by: NotRequired[str]


class OwnershipChanged(TypedDict):
    id: str
    ownerId: str
    ownerKind: OwnerKind
    epoch: int
    previousOwnerId: NotRequired[str]
    reason: Literal["owner-left", "reclaimed", "worker-left", "assigned"]


class HazardCellMotion(TypedDict):
    center: GeoPoint
    velocity: Vec3
    radius: float
    at: int
    until: int


class NoFlyZone(TypedDict):
    id: str
    area: GeoArea
    floor: NotRequired[float]
    ceiling: NotRequired[float]
    active: bool
    reason: NotRequired[str]
    issuedBy: NotRequired[str]
    cell: NotRequired[HazardCellMotion]


class SarOperation(TypedDict):
    id: str
    name: str
    area: GeoArea
    status: Literal["announced", "active", "ended"]
    start: NotRequired[float]
    end: NotRequired[float]
    units: NotRequired[list[str]]
    coverage: NotRequired[float]
    issuedBy: NotRequired[str]


class GraphAll(TypedDict):
    kind: Literal["all"]


class GraphLeader(TypedDict):
    kind: Literal["leader"]


class GraphChain(TypedDict):
    kind: Literal["chain"]


class GraphNearest(TypedDict):
    kind: Literal["nearest"]
    k: int


class GraphEdges(TypedDict):
    kind: Literal["edges"]
    edges: list[list[str]]  # [from, to]: `to` hears `from`


ConvoyGraph = Union[GraphAll, GraphLeader, GraphChain, GraphNearest, GraphEdges]


class ConvoyParams(TypedDict):
    beta: float
    sigma: float
    spacing: float
    minSeparation: float
    coupling: NotRequired[Literal["sum", "mean"]]
    graph: NotRequired[ConvoyGraph]


class IndependentLoss(TypedDict):
    kind: Literal["independent"]
    p: float


class GilbertElliottLoss(TypedDict):
    kind: Literal["gilbert-elliott"]
    p: float
    r: float
    lossGood: NotRequired[float]
    lossBad: NotRequired[float]


CommsLoss = Union[IndependentLoss, GilbertElliottLoss]


class CommsNoise(TypedDict):
    position: NotRequired[float]
    velocity: NotRequired[float]


class CommsModel(TypedDict):
    delay: NotRequired[float]
    jitter: NotRequired[float]
    loss: NotRequired[CommsLoss]
    range: NotRequired[float]
    rate: NotRequired[float]
    noise: NotRequired[CommsNoise]
    predict: NotRequired[bool]


class CommsByType(TypedDict):
    vtol: NotRequired[CommsModel]
    quadrotor: NotRequired[CommsModel]


class ConvoyComms(CommsModel):
    seed: NotRequired[int]
    byType: NotRequired[CommsByType]


class ConvoyPlan(TypedDict):
    id: str
    leaderId: str
    members: list[str]
    nominalRoute: list[Vec3]
    route: list[Vec3]
    revision: int
    params: ConvoyParams
    speed: float
    status: Literal["forming", "enroute", "rerouted", "arrived", "disbanded"]
    avoiding: NotRequired[list[str]]
    comms: NotRequired[ConvoyComms]


class WorldDescription(TypedDict):
    name: str
    origin: GeoPoint


class Welcome(TypedDict):
    protocolVersion: int
    connectionId: str
    world: WorldDescription
    hubTime: int
    ownerToken: str


class AgentSnapshot(TypedDict):
    announcement: AgentAnnouncement
    state: AgentState
    command: NotRequired[Command]
    epoch: int


class WorldSnapshot(TypedDict):
    world: WorldDescription
    hubTime: int
    agents: list[AgentSnapshot]
    zones: list[NoFlyZone]
    convoys: list[ConvoyPlan]
    operations: list[SarOperation]


class Subscription(TypedDict):
    topics: list[TopicName]
    agentIds: NotRequired[list[str]]
    batched: NotRequired[bool]
