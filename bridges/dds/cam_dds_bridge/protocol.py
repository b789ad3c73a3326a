"""The protocol's value tables, read from its JSON Schema export at import time.

The IDL and the IdlStructs decide which members DDS carries. Which values a member may take (the
literals of an enumeration), which members each kind of a variant sets, and what an absent member
defaults to belong to the protocol, so they are read from its schema files rather than kept by
hand: a literal or a variant kind added to the protocol crosses the bridge with no change here. A
new member still needs the IDL and types.py; tests/test_schema_drift.py fails until it is carried.

The schema directory is `CAM_PROTOCOL_SCHEMA_DIR` if set, else packages/protocol/schema of the
repository this package sits in.
"""

import copy
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .shapes import Shape, members
from .types import TOPIC_TYPES

ENV = "CAM_PROTOCOL_SCHEMA_DIR"
REPO_SCHEMA_DIR = Path(__file__).resolve().parents[3] / "packages" / "protocol" / "schema"

Node = dict[str, Any]
#: kind -> (members that kind may set, members it must set), `kind` itself left out.
KindTable = dict[str, tuple[frozenset[str], frozenset[str]]]


class ProtocolSchemaError(RuntimeError):
    """The schema files are missing or say two different things about one DDS member."""


@dataclass
class Tables:
    #: (IDL type name, member) -> the literal values of a string member.
    literals: dict[tuple[str, str], frozenset[str]] = field(default_factory=dict)
    #: IDL type name of a variant struct -> its kind table.
    variants: dict[str, KindTable] = field(default_factory=dict)
    #: (IDL type name, member) -> the value the protocol gives a required DDS member when absent.
    defaults: dict[tuple[str, str], Any] = field(default_factory=dict)


def schema_dir() -> Path:
    configured = os.environ.get(ENV)
    return Path(configured) if configured else REPO_SCHEMA_DIR


def load_tables(directory: Path | None = None) -> Tables:
    """Walks every topic's schema alongside its IdlStruct and collects the tables."""
    directory = directory or schema_dir()
    tables = Tables()
    for topic, cls in TOPIC_TYPES.items():
        path = directory / f"{topic}.schema.json"
        try:
            root = json.loads(path.read_text())
        except FileNotFoundError:
            raise ProtocolSchemaError(
                f"{path}: missing; the bridge reads the protocol's JSON Schema (generate it with "
                f"`npm run generate -w @cam/protocol`, or point {ENV} at its directory)") from None
        except (OSError, ValueError) as exc:
            raise ProtocolSchemaError(f"{path}: unreadable: {exc}") from None
        _walk_struct(root, root, cls, tables, topic)
    return tables


def resolve(root: Node, node: Node) -> Node:
    """`node` with its local `$ref`s replaced by the definitions (sibling keywords kept)."""
    while "$ref" in node:
        ref = node["$ref"]
        if not ref.startswith("#/$defs/"):
            raise ProtocolSchemaError(f"unsupported $ref {ref}")
        merged = dict(root["$defs"][ref.split("/")[-1]])
        merged.update({k: v for k, v in node.items() if k != "$ref"})
        node = merged
    return node


def _put(table: dict[Any, Any], key: Any, value: Any, where: str) -> None:
    if key in table and table[key] != value:
        raise ProtocolSchemaError(f"{where}: the schema files disagree ({table[key]!r} and {value!r})")
    table[key] = value


def _walk_struct(root: Node, node: Node, cls: type, tables: Tables, where: str) -> None:
    node = resolve(root, node)
    typename = cls.__idl_typename__  # type: ignore[attr-defined]
    by_name = {m.name: m for m in members(cls)}
    branches = node.get("oneOf") or node.get("anyOf")
    if branches:
        kinds: KindTable = {}
        for branch in branches:
            branch = resolve(root, branch)
            props = branch.get("properties", {})
            kind = resolve(root, props.get("kind", {})).get("const")
            if not isinstance(kind, str):
                raise ProtocolSchemaError(f"{where}: a variant branch without a constant `kind`")
            kinds[kind] = (frozenset(props) - {"kind"}, frozenset(branch.get("required", [])) - {"kind"})
            for name, prop in props.items():
                if name != "kind" and name in by_name:
                    _walk_value(root, prop, by_name[name].shape, tables, f"{where}.{name}")
        _put(tables.variants, typename, kinds, where)
        _put(tables.literals, (typename, "kind"), frozenset(kinds), f"{where}.kind")
        return
    for name, prop in node.get("properties", {}).items():
        member = by_name.get(name)
        if member is None:
            continue  # not carried on DDS (the drift test names it)
        resolved = resolve(root, prop)
        if "enum" in resolved:
            _put(tables.literals, (typename, name), frozenset(resolved["enum"]), f"{where}.{name}")
        elif "const" in resolved:
            _put(tables.literals, (typename, name), frozenset([resolved["const"]]), f"{where}.{name}")
        if "default" in resolved and not member.optional:
            _put(tables.defaults, (typename, name), copy.deepcopy(resolved["default"]), f"{where}.{name}")
        _walk_value(root, prop, member.shape, tables, f"{where}.{name}")


def _walk_value(root: Node, node: Node, shape: Shape, tables: Tables, where: str) -> None:
    node = resolve(root, node)
    if shape.kind == "struct":
        assert shape.struct is not None
        _walk_struct(root, node, shape.struct, tables, where)
    elif shape.kind in ("array", "sequence") and shape.element is not None:
        items = node.get("prefixItems") or ([node["items"]] if isinstance(node.get("items"), dict) else [])
        for item in items:
            _walk_value(root, item, shape.element, tables, f"{where}[]")
