"""idl/cam.idl and cam_dds_bridge/types.py describe the same types: names, order, types, keys, optionals,
extensibility. (The IDL is what DDS users in C, C++ or Java compile; the IdlStructs are what the bridge
puts on the wire, so a difference would make samples unreadable on one side.)"""

import re
from pathlib import Path

from cam_dds_bridge.shapes import members
from cam_dds_bridge.types import TOPIC_TYPES

IDL = Path(__file__).resolve().parents[1] / "idl" / "cam.idl"
PRIMITIVES = {"double": "float64", "uint32": "uint32", "uint64": "uint64", "boolean": "boolean", "string": "string"}


def parse_idl(text: str) -> tuple[dict[str, list[tuple[str, str, bool, bool]]], dict[str, str]]:
    text = re.sub(r"//[^\n]*", "", text)
    typedefs: dict[str, str] = {}
    for target, name, dims in re.findall(r"typedef\s+([\w<>, ]+?)\s+(\w+)(\[\d+\])?\s*;", text):
        typedefs[name] = normalise(target, typedefs) + (dims or "")
    structs: dict[str, list[tuple[str, str, bool, bool]]] = {}
    extensibility: dict[str, str] = {}
    for ext, name, body in re.findall(r"(@\w+)?\s*struct\s+(\w+)\s*\{(.*?)\};", text, re.S):
        extensibility[name] = ext.lstrip("@") or "final"
        fields = []
        for decl in [d.strip() for d in body.split(";") if d.strip()]:
            annotations = re.findall(r"@(\w+)", decl)
            decl = re.sub(r"@\w+\s*", "", decl).strip()
            found = re.match(r"(.+?)\s+(\w+)(\[\d+\])?$", decl)
            assert found, f"cannot read IDL member {decl!r} of {name}"
            type_text, member, dims = found.groups()
            fields.append((member, normalise(type_text, typedefs) + (dims or ""), "optional" in annotations,
                           "key" in annotations))
        structs[name] = fields
    return structs, extensibility


def normalise(type_text: str, typedefs: dict[str, str]) -> str:
    type_text = type_text.strip()
    seq = re.match(r"sequence<\s*(\w+)\s*(?:,\s*(\d+))?\s*>$", type_text)
    if seq:
        inner = normalise(seq.group(1), typedefs)
        return f"sequence<{inner}, {seq.group(2)}>" if seq.group(2) else f"sequence<{inner}>"
    if type_text in typedefs:
        return typedefs[type_text]
    if type_text.startswith("string<"):
        return type_text.replace(" ", "")
    return PRIMITIVES.get(type_text, f"cam::{type_text}")


def reachable_structs() -> dict[str, type]:
    """Every IdlStruct the topics use, nested ones (and those inside sequences) included."""
    found: dict[str, type] = {}
    todo = list(TOPIC_TYPES.values())
    while todo:
        cls = todo.pop()
        if cls.__name__ in found:
            continue
        found[cls.__name__] = cls
        for member in members(cls):
            shape = member.shape
            while shape.element is not None:
                shape = shape.element
            if shape.struct is not None:
                todo.append(shape.struct)
    return found


def test_idl_and_idl_structs_agree() -> None:
    structs, extensibility = parse_idl(IDL.read_text())
    classes = reachable_structs()
    assert set(structs) == set(classes), f"IDL only {set(structs) - set(classes)}, Python only {set(classes) - set(structs)}"
    for name, fields in structs.items():
        cls = classes[name]
        python = [(m.name, m.shape.idl_name, m.optional, m.key) for m in members(cls)]
        assert fields == python, f"{name}:\n IDL    {fields}\n Python {python}"
        assert cls.__idl_typename__ == f"cam::{name}"  # type: ignore[attr-defined]
        assert extensibility[name] == cls.__idl_annotations__.get("extensibility"), name  # type: ignore[attr-defined]


def test_parser_sees_every_member() -> None:
    structs, _ = parse_idl(IDL.read_text())
    assert [f[0] for f in structs["AgentState"]] == ["id", "seq", "t", "position", "velocity", "attitude", "mode", "epoch"]
    assert ("waypoints", "sequence<float64[3], 1000>", True, False) in structs["Command"]
    assert ("edges", "sequence<string<128>[2], 40000>", True, False) in structs["ConvoyGraph"]
    assert {"GeoPoint", "HazardCellMotion", "ConvoyGraph", "CommsLoss", "CommsNoise", "CommsByType"} <= set(reachable_structs())
