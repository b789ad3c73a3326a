"""Unit tests of message <-> IdlStruct conversion: the errors name topic, field and problem."""

import math

import pytest

from cam_dds_bridge.convert import ConversionError, to_message, to_struct
from cam_dds_bridge.types import AgentCommand, AgentState, Command, GeoArea, GeoPoint, NoFlyZone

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
