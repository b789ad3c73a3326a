"""The IdlStructs against the protocol's JSON Schema (packages/protocol/schema), so they cannot drift.

1. Every property of every topic schema has a member of the same name and a compatible type in the
   IdlStruct (and no member is extra); required-ness matches (optional <-> @optional), enumerations
   match the bridge's literal sets, and variant shapes (oneOf by kind) match the kind table.
2. Every example in a schema goes through the IdlStruct, CDR bytes and back, into a message that the
   schema accepts and that equals the example (with the protocol's defaults filled in).

The literal, kind and default tables are read from the same schema by cam_dds_bridge/protocol.py;
what this file guards is the part kept by hand: the IDL and the IdlStructs.
"""

import copy
import json
from dataclasses import dataclass
from typing import Any, Optional

import jsonschema
import pytest
from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as idl

from cam_dds_bridge import types

from cam_dds_bridge.convert import DEFAULTS, LITERALS, VARIANTS, to_message, to_struct
from cam_dds_bridge.protocol import schema_dir
from cam_dds_bridge.shapes import Shape, members
from cam_dds_bridge.types import TOPIC_TYPES

SCHEMA_DIR = schema_dir()  # the directory the bridge reads its tables from (CAM_PROTOCOL_SCHEMA_DIR)



# (topic, field) of schema fields that name state of one hub process (compact-frame handles): not bridged.
HUB_PROCESS_FIELDS = {("AgentAnnouncement", "handle")}

def load(topic: str) -> dict[str, Any]:
    path = SCHEMA_DIR / f"{topic}.schema.json"
    assert path.exists(), f"{path} is missing: the protocol's JSON Schema export must be generated"
    return json.loads(path.read_text())


def resolve(root: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in node:
        ref = node["$ref"]
        assert ref.startswith("#/$defs/"), ref
        merged = dict(root["$defs"][ref.split("/")[-1]])
        merged.update({k: v for k, v in node.items() if k != "$ref"})
        node = merged
    return node


def check_value(root: dict[str, Any], node: dict[str, Any], shape: Shape, where: str) -> None:
    node = resolve(root, node)
    if "oneOf" in node or "anyOf" in node or node.get("type") == "object":
        assert shape.kind == "struct", f"{where}: schema object, IDL {shape.idl_name}"
        assert shape.struct is not None
        check_struct(root, node, shape.struct, where)
        return
    kind = node.get("type")
    if "enum" in node or "const" in node:
        assert shape.kind == "str", f"{where}: schema enumeration, IDL {shape.idl_name}"
        values = node.get("enum", [node.get("const")])
        longest = max(len(str(v).encode()) for v in values)
        assert shape.length is None or longest <= shape.length, \
            f"{where}: a literal of {longest} bytes does not fit IDL {shape.idl_name}"
        return
    if kind == "number":
        assert shape.kind == "float", f"{where}: schema number, IDL {shape.idl_name}"
    elif kind == "integer":
        assert shape.kind == "int", f"{where}: schema integer, IDL {shape.idl_name}"
        if shape.idl_name.startswith("uint"):
            low = node.get("minimum", node.get("exclusiveMinimum"))
            assert low is not None and low >= 0, f"{where}: unsigned in IDL but may be negative in the schema"
    elif kind == "boolean":
        assert shape.kind == "bool", f"{where}: schema boolean, IDL {shape.idl_name}"
    elif kind == "string":
        assert shape.kind == "str", f"{where}: schema string, IDL {shape.idl_name}"
        if "maxLength" in node and shape.length is not None:
            ascii_only = node.get("pattern") == "^[A-Za-z0-9._:@-]+$"
            need = node["maxLength"] * (1 if ascii_only else 4)  # bounds are UTF-8 bytes
            assert shape.length >= need, f"{where}: IDL bound {shape.length} < {need} bytes"
    elif kind == "array":
        assert shape.element is not None, f"{where}: schema array, IDL {shape.idl_name}"
        if "prefixItems" in node:
            assert shape.kind == "array", f"{where}: schema tuple, IDL {shape.idl_name}"
            assert shape.length == len(node["prefixItems"]) == node.get("maxItems"), where
            for index, item in enumerate(node["prefixItems"]):
                check_value(root, item, shape.element, f"{where}.{index}")
        else:
            assert shape.kind == "sequence", f"{where}: schema array, IDL {shape.idl_name}"
            if shape.length is not None:
                assert "maxItems" in node and node["maxItems"] <= shape.length, \
                    f"{where}: schema allows {node.get('maxItems', 'unbounded')} items, IDL {shape.length}"
            check_value(root, node["items"], shape.element, f"{where}[]")
    else:
        pytest.fail(f"{where}: schema type {kind!r} not handled")


def check_struct(root: dict[str, Any], node: dict[str, Any], cls: type, where: str) -> None:
    node = resolve(root, node)
    typename = cls.__idl_typename__  # type: ignore[attr-defined]
    by_name = {m.name: m for m in members(cls)}
    branches = node.get("oneOf") or node.get("anyOf")
    if branches:
        # A variant: one struct with `kind` and the union of the branches' members, all @optional.
        assert "kind" in by_name and not by_name["kind"].optional, f"{where}: variant struct needs a kind member"
        kinds = {}
        for branch in branches:
            branch = resolve(root, branch)
            kind = branch["properties"]["kind"]["const"]
            props = set(branch["properties"]) - {"kind"}
            required = set(branch.get("required", [])) - {"kind"}
            kinds[kind] = (frozenset(props), frozenset(required))
            for name, prop in branch["properties"].items():
                if name == "kind":
                    continue
                assert name in by_name, f"{where}.{name} (kind {kind}): no IDL member"
                assert by_name[name].optional, f"{where}.{name}: variant members must be @optional"
                check_value(root, prop, by_name[name].shape, f"{where}.{name}")
        assert VARIANTS[typename] == kinds, f"{where}: kind table differs from the schema"
        assert LITERALS[(typename, "kind")] == set(kinds), f"{where}: kinds differ"
        union = set().union(*(p for p, _ in kinds.values())) | {"kind"}
        assert set(by_name) == union, f"{where}: IDL members {sorted(set(by_name) - union)} not in any kind"
        return
    # Fields that name state of one hub process (a compact-frame handle) are not carried to DDS.
    props = {k: v for k, v in node["properties"].items() if (where, k) not in HUB_PROCESS_FIELDS}
    required = set(node.get("required", []))
    assert set(props) == set(by_name), (
        f"{where}: schema only {sorted(set(props) - set(by_name))}, IDL only {sorted(set(by_name) - set(props))}")
    for name, prop in props.items():
        member = by_name[name]
        prop_resolved = resolve(root, prop)
        if name in required:
            assert not member.optional, f"{where}.{name}: required in the schema, @optional in IDL"
        elif "default" in prop_resolved:
            # A protocol default is a plain DDS member that holds it when the message leaves it out.
            assert not member.optional, f"{where}.{name}: has a default in the schema, @optional in IDL"
            assert DEFAULTS.get((typename, name)) == prop_resolved["default"], f"{where}.{name}: default differs"
        else:
            assert member.optional, f"{where}.{name}: optional in the schema, required in IDL"
        check_value(root, prop, member.shape, f"{where}.{name}")
        if "enum" in prop_resolved:
            assert LITERALS.get((typename, name)) == set(prop_resolved["enum"]), f"{where}.{name}: values differ"


@pytest.mark.parametrize("topic", sorted(TOPIC_TYPES))
def test_idl_struct_matches_schema(topic: str) -> None:
    schema = load(topic)
    check_struct(schema, schema, TOPIC_TYPES[topic], topic)
    keys = [m.name for m in members(TOPIC_TYPES[topic]) if m.key]
    assert keys == (["agentId"] if topic == "AgentCommand" else ["id"]), f"{topic}: keys {keys}"


def test_every_dds_topic_has_a_schema_and_every_schema_topic_a_dds_topic() -> None:
    index = json.loads((SCHEMA_DIR / "index.json").read_text())
    # AgentStateBatch is a SignalR packaging of AgentState; on DDS each state is its own sample.
    # ConflictAdvisory (one message per detection cycle, no key) is not bridged to DDS yet.
    # Nor are the vertiport topics (Vertiport, VertiportSlotRequest, VertiportSlot); AgentStateFrame is a compact
    # SignalR packaging of AgentState (the bridge subscribes to JSON states).
    not_bridged = {"AgentStateBatch", "AgentStateFrame", "ConflictAdvisory", "Vertiport", "VertiportSlotRequest", "VertiportSlot"}
    assert set(index["topics"]) - not_bridged == set(TOPIC_TYPES)


def _examples() -> list[tuple[str, int]]:
    cases = []
    for topic in sorted(TOPIC_TYPES):
        for index, _ in enumerate(load(topic).get("examples", [])):
            cases.append((topic, index))
    return cases


@pytest.mark.parametrize("topic,index", _examples())
def test_schema_example_round_trips_through_cdr(topic: str, index: int) -> None:
    schema = load(topic)
    example = schema["examples"][index]
    jsonschema.Draft202012Validator(schema).validate(example)
    sample = to_struct(topic, example)
    wire = sample.serialize()
    back = to_message(topic, type(sample).deserialize(wire))
    jsonschema.Draft202012Validator(schema).validate(back)
    assert back == with_defaults(type(sample), example)


def with_defaults(cls: type, message: Any) -> Any:
    """`message` with the protocol's defaults filled in wherever a member is absent, at any depth."""
    if not isinstance(message, dict):
        return message
    out = dict(message)
    for member in members(cls):
        default = DEFAULTS.get((cls.__idl_typename__, member.name))  # type: ignore[attr-defined]
        if member.name not in out and default is not None:
            out[member.name] = default
        shape = member.shape.element if member.shape.kind in ("array", "sequence") else member.shape
        if member.name in out and shape is not None and shape.kind == "struct":
            value = out[member.name]
            out[member.name] = ([with_defaults(shape.struct, v) for v in value] if isinstance(value, list)
                                else with_defaults(shape.struct, value))  # type: ignore[arg-type]
    return out


def test_every_topic_has_an_example() -> None:
    missing = [topic for topic in TOPIC_TYPES if not load(topic).get("examples")]
    assert not missing, f"schemas without examples: {missing}"


# ---- the check itself fails where it must -----------------------------------------------------


@dataclass(kw_only=True)
class ConvoyPlanWithoutComms(IdlStruct, typename="cam::ConvoyPlan"):
    id: idl.bounded_str[128]
    leaderId: idl.bounded_str[128]
    members: idl.sequence[idl.bounded_str[128], 200]
    nominalRoute: idl.sequence[idl.array[idl.float64, 3], 1000]
    route: idl.sequence[idl.array[idl.float64, 3], 1000]
    revision: idl.uint32
    params: types.ConvoyParams
    speed: idl.float64
    status: idl.bounded_str[16]
    avoiding: Optional[idl.sequence[idl.bounded_str[128]]] = None


def test_a_schema_property_missing_from_the_idl_fails_the_check() -> None:
    schema = load("ConvoyPlan")
    with pytest.raises(AssertionError, match=r"ConvoyPlan: schema only \['comms'\], IDL only \[\]"):
        check_struct(schema, schema, ConvoyPlanWithoutComms, "ConvoyPlan")


def test_a_literal_too_long_for_its_bound_fails_the_check() -> None:
    schema = copy.deepcopy(load("AgentRemoved"))
    reason = schema["properties"]["reason"]  # a $ref or inline, whichever the export chose
    target = schema["$defs"][reason["$ref"].split("/")[-1]] if "$ref" in reason else reason
    target["enum"].append("x" * 17)
    with pytest.raises(AssertionError, match=r"AgentRemoved\.reason: a literal of 17 bytes does not fit IDL string<16>"):
        check_struct(schema, schema, types.AgentRemoved, "AgentRemoved")
