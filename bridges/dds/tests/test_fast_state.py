"""The AgentState fast paths (hand-written CDR codec, conversion) agree with the generic ones."""

import math
import random
from typing import Any

import pytest
from cyclonedds.idl import IdlStruct

from cam_dds_bridge import convert
from cam_dds_bridge.convert import ConversionError, to_message, to_struct
from cam_dds_bridge.types import AgentState

MODES = sorted(convert.LITERALS[("cam::AgentState", "mode")])


def random_state(rng: random.Random) -> AgentState:
    ident = "".join(rng.choice("abz09.-_:@") for _ in range(rng.randint(1, 128)))
    return AgentState(id=ident, seq=rng.randint(0, 2**32 - 1), t=rng.uniform(0, 1e7),
                      position=[rng.uniform(-5e4, 5e4) for _ in range(3)], velocity=[rng.uniform(-150, 150) for _ in range(3)],
                      attitude=[rng.uniform(-math.pi, math.pi) for _ in range(3)], mode=rng.choice(MODES),
                      epoch=rng.choice([None, rng.randint(0, 2**32 - 1)]))


def test_codec_writes_the_bytes_cyclonedds_writes_and_reads_them_back() -> None:
    rng = random.Random(20261213)
    for _ in range(500):
        state = random_state(rng)
        fast = state.serialize()
        assert fast == IdlStruct.serialize(state)
        assert AgentState.deserialize(fast) == state
        assert AgentState.__idl__.deserialize(fast) == state  # type: ignore[attr-defined]


def test_codec_reads_a_newer_writer_with_an_extra_member() -> None:
    state = random_state(random.Random(3))
    data = bytearray(state.serialize())
    data += b"\x00\x00\x00\x2a"  # an appended member this version does not know
    data[4:8] = (int.from_bytes(data[4:8], "little") + 4).to_bytes(4, "little")
    assert AgentState.deserialize(bytes(data)) == state


def generic_to_struct(message: Any) -> Any:
    return convert._struct_from_json("AgentState", [], AgentState, message)


def mutate(rng: random.Random, message: dict[str, Any]) -> dict[str, Any]:
    bad = dict(message)
    choice = rng.randrange(8)
    if choice == 0:
        bad["position"] = [1.0, 2.0]
    elif choice == 1:
        bad["velocity"] = [1.0, float("inf"), 0.0]
    elif choice == 2:
        bad["seq"] = -1
    elif choice == 3:
        bad["mode"] = "cruise"
    elif choice == 4:
        bad["attitude"] = [0.0, True, 0.0]
    elif choice == 5:
        del bad["t"]
    elif choice == 6:
        bad["epoch"] = 1.5
    else:
        bad["id"] = "é" * 100
    return bad


def test_conversion_fast_path_equals_the_generic_walk_and_its_errors() -> None:
    rng = random.Random(7)
    for _ in range(300):
        message = convert._struct_to_json("AgentState", [], random_state(rng))
        assert to_struct("AgentState", message) == generic_to_struct(message)
        assert to_message("AgentState", to_struct("AgentState", message)) == message
        bad = mutate(rng, message)
        with pytest.raises(ConversionError) as fast_error:
            to_struct("AgentState", bad)
        with pytest.raises(ConversionError) as generic_error:
            generic_to_struct(bad)
        assert str(fast_error.value) == str(generic_error.value)


def test_state_cdr_from_a_message_equals_the_struct_bytes() -> None:
    rng = random.Random(11)
    for _ in range(200):
        message = convert._struct_to_json("AgentState", [], random_state(rng))
        assert convert.state_cdr(message) == IdlStruct.serialize(to_struct("AgentState", message))
        assert convert.state_cdr(mutate(rng, message)) is None
