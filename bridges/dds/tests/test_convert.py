"""Unit tests of message <-> IdlStruct conversion: the errors name topic, field and problem."""

import json
import math

import jsonschema
import pytest

from cam_dds_bridge.convert import ConversionError, to_message, to_struct
from cam_dds_bridge.protocol import schema_dir
from cam_dds_bridge.types import AgentCommand, AgentState, Command, ConvoyPlan, GeoArea, GeoPoint, NoFlyZone

STATE = {"id": "a1", "seq": 7, "t": 0.7, "position": [1.0, 2.0, 3.5], "velocity": [0.0, 0.5, 0.0],
         "attitude": [0.0, 0.0, 3.14], "mode": "hold"}


def test_state_round_trip_keeps_every_number() -> None:
    sample = to_struct("AgentState", dict(STATE, epoch=3))
    assert isinstance(sample, AgentState) and sample.epoch == 3
    assert to_message("AgentState", AgentState.deserialize(sample.serialize())) == dict(STATE, epoch=3)


def test_absent_optionals_stay_absent() -> None:
    assert "epoch" not in to_message("AgentState", to_struct("AgentState", STATE))


@pytest.mark.parametrize("message,error", [
    (dict(STATE, position=[1.0, 2.0]), "AgentState: position: must have exactly 3 items"),
    (dict(STATE, position=[1.0, 2.0, "x"]), "AgentState: position.2: must be a finite number"),
    (dict(STATE, seq=-1), "AgentState: seq: must be non-negative"),
    (dict(STATE, seq=1.5), "AgentState: seq: must be an integer"),
    (dict(STATE, mode="cruise"), "AgentState: mode: must be one of"),
    ({k: v for k, v in STATE.items() if k != "t"}, "AgentState: t: required"),
    ("not an object", "AgentState: (message): must be an object"),
])
def test_bad_messages_name_the_field(message: object, error: str) -> None:
    with pytest.raises(ConversionError) as caught:
        to_struct("AgentState", message)
    assert str(caught.value).startswith(error)


def test_variant_members_must_belong_to_the_kind() -> None:
    with pytest.raises(ConversionError, match=r"AgentCommand: command\.velocity: not a member of kind 'land'"):
        to_message("AgentCommand", AgentCommand(agentId="a1", issuedBy="x",
                                                command=Command(kind="land", velocity=[1.0, 0.0, 0.0])))
    with pytest.raises(ConversionError, match=r"NoFlyZone: area\.radius: required for kind 'circle'"):
        to_message("NoFlyZone", NoFlyZone(id="z", floor=0.0, ceiling=10.0, active=True,
                                          area=GeoArea(kind="circle", center=GeoPoint(lat=1.0, lon=2.0))))


def test_nan_from_dds_is_refused() -> None:
    sample = AgentState(id="a1", seq=1, t=0.0, position=[0.0, math.nan, 0.0], velocity=[0.0, 0.0, 0.0],
                        attitude=[0.0, 0.0, 0.0], mode="hold")
    with pytest.raises(ConversionError, match=r"AgentState: position\.1: must be a finite number"):
        to_message("AgentState", sample)


def test_protocol_defaults_fill_absent_members() -> None:
    zone = {"id": "z", "area": {"kind": "circle", "center": {"lat": 1.0, "lon": 2.0}, "radius": 5.0}, "active": True}
    sample = to_struct("NoFlyZone", zone)
    assert (sample.floor, sample.ceiling) == (0.0, 1000.0)


def test_unknown_topic_and_too_long_strings() -> None:
    with pytest.raises(ConversionError, match="Nope: no DDS type"):
        to_struct("Nope", {})
    with pytest.raises(ConversionError, match=r"AgentState: id: longer than 128 bytes"):
        to_struct("AgentState", dict(STATE, id="a" * 129))


HAZARD_ZONE = {"id": "hazard-storm-1", "area": {"kind": "circle", "center": {"lat": 37.78, "lon": -122.39}, "radius": 300.0},
               "floor": 0.0, "ceiling": 1000.0, "active": True,
               "cell": {"center": {"lat": 37.785, "lon": -122.389}, "velocity": [0.0, -10.0, 0.0], "radius": 300.0,
                        "at": 1797400000000, "until": 1797400300000}}


def test_hazard_zone_keeps_its_moving_cell() -> None:
    sample = to_struct("NoFlyZone", HAZARD_ZONE)
    assert isinstance(sample, NoFlyZone) and sample.cell is not None and sample.cell.until == 1797400300000
    assert to_message("NoFlyZone", NoFlyZone.deserialize(sample.serialize())) == HAZARD_ZONE
    without = {k: v for k, v in HAZARD_ZONE.items() if k != "cell"}
    assert "cell" not in to_message("NoFlyZone", to_struct("NoFlyZone", without))


CONVOY = {"id": "convoy-bay", "leaderId": "v-1", "members": ["v-1", "v-2", "v-3"],
          "nominalRoute": [[0.0, 0.0, 100.0], [500.0, 0.0, 100.0]], "route": [[0.0, 0.0, 100.0], [500.0, 0.0, 100.0]],
          "revision": 2, "speed": 20.0, "status": "enroute",
          "params": {"beta": 0.8, "sigma": 120.0, "spacing": 40.0, "minSeparation": 15.0, "coupling": "sum",
                     "graph": {"kind": "edges", "edges": [["v-1", "v-2"], ["v-2", "v-3"]]}},
          "comms": {"delay": 0.2, "jitter": 0.05, "range": 800.0, "rate": 5.0, "predict": True, "seed": 4294967295,
                    "loss": {"kind": "gilbert-elliott", "p": 0.05, "r": 0.5, "lossGood": 0.01, "lossBad": 0.9},
                    "noise": {"position": 1.5, "velocity": 0.1},
                    "byType": {"quadrotor": {"delay": 0.5, "loss": {"kind": "independent", "p": 0.2}},
                               "vtol": {"noise": {"position": 3.0, "velocity": 0.0}}}}}


def round_trip(topic: str, message: dict) -> dict:
    sample = to_struct(topic, message)
    return to_message(topic, type(sample).deserialize(sample.serialize()))


def test_convoy_plan_keeps_comms_and_graph_through_cdr() -> None:
    schema = json.loads((schema_dir() / "ConvoyPlan.schema.json").read_text())
    jsonschema.Draft202012Validator(schema).validate(CONVOY)  # a plan the hub accepts
    sample = to_struct("ConvoyPlan", CONVOY)
    assert isinstance(sample, ConvoyPlan) and sample.comms is not None and sample.comms.seed == 4294967295
    assert sample.params.graph is not None and sample.params.graph.edges == [["v-1", "v-2"], ["v-2", "v-3"]]
    assert round_trip("ConvoyPlan", CONVOY) == CONVOY


@pytest.mark.parametrize("graph", [{"kind": "all"}, {"kind": "leader"}, {"kind": "chain"}, {"kind": "nearest", "k": 3},
                                   {"kind": "edges", "edges": []}])
def test_every_graph_kind_crosses(graph: dict) -> None:
    plan = dict(CONVOY, params=dict(CONVOY["params"], graph=graph))
    assert round_trip("ConvoyPlan", plan)["params"]["graph"] == graph


def test_absent_comms_graph_and_coupling_stay_absent_and_noise_takes_its_defaults() -> None:
    params = {k: v for k, v in CONVOY["params"].items() if k not in ("graph", "coupling")}
    plan = {k: v for k, v in dict(CONVOY, params=params).items() if k != "comms"}
    back = round_trip("ConvoyPlan", plan)
    assert "comms" not in back and set(back["params"]) == {"beta", "sigma", "spacing", "minSeparation"}
    assert round_trip("ConvoyPlan", dict(plan, comms={})) == dict(plan, comms={})
    # zod's .default(0): DDS holds the value the hub would fill in.
    assert round_trip("ConvoyPlan", dict(plan, comms={"noise": {"position": 2.0}}))["comms"] == \
        {"noise": {"position": 2.0, "velocity": 0.0}}


@pytest.mark.parametrize("change,error", [
    ({"params": dict(CONVOY["params"], graph={"kind": "nearest", "k": 2, "edges": []})},
     "ConvoyPlan: params.graph.edges: not a member of kind 'nearest'"),
    ({"params": dict(CONVOY["params"], graph={"kind": "nearest"})}, "ConvoyPlan: params.graph.k: required for kind 'nearest'"),
    ({"params": dict(CONVOY["params"], graph={"kind": "ring"})}, "ConvoyPlan: params.graph.kind: must be one of all, chain"),
    ({"params": dict(CONVOY["params"], coupling="max")}, "ConvoyPlan: params.coupling: must be one of mean, sum"),
    ({"params": dict(CONVOY["params"], graph={"kind": "edges", "edges": [["v-1"]]})},
     "ConvoyPlan: params.graph.edges.0: must have exactly 2 items"),
    ({"comms": {"loss": {"kind": "independent", "p": 0.1, "r": 0.5}}}, "ConvoyPlan: comms.loss.r: not a member of kind 'independent'"),
    ({"comms": {"loss": {"kind": "gilbert-elliott", "p": 0.1}}}, "ConvoyPlan: comms.loss.r: required for kind 'gilbert-elliott'"),
    ({"comms": {"seed": 2**32}}, "ConvoyPlan: comms.seed: does not fit in 32 bits"),
    ({"comms": {"byType": {"vtol": {"delay": math.inf}}}}, "ConvoyPlan: comms.byType.vtol.delay: must be a finite number"),
])
def test_bad_convoy_comms_and_graphs_name_the_field(change: dict, error: str) -> None:
    with pytest.raises(ConversionError) as caught:
        to_struct("ConvoyPlan", dict(CONVOY, **change))
    assert str(caught.value).startswith(error)


def test_replay_owner_kind_crosses_and_unknown_owner_kinds_are_refused() -> None:
    announcement = {"id": "a1", "type": "vtol", "ownerId": "replay-1", "ownerKind": "replay", "name": "A1", "state": STATE}
    assert round_trip("AgentAnnouncement", announcement) == announcement
    change = {"id": "a1", "ownerId": "replay-1", "ownerKind": "replay", "epoch": 4, "reason": "assigned"}
    assert round_trip("OwnershipChanged", change) == change
    with pytest.raises(ConversionError, match=r"AgentAnnouncement: ownerKind: must be one of"):
        to_struct("AgentAnnouncement", dict(announcement, ownerKind="robot"))
