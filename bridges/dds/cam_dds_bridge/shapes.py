"""A plain description of each IdlStruct member's type, read from the struct's type hints.

convert.py walks these to translate messages, and the tests walk them to compare the IdlStructs
with the protocol's JSON Schema and with idl/cam.idl.
"""

import typing
from dataclasses import dataclass
from functools import lru_cache

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as idl


@dataclass(frozen=True)
class Shape:
    """kind: 'struct' | 'float' | 'int' | 'bool' | 'str' | 'array' | 'sequence'."""

    kind: str
    struct: type | None = None  # kind 'struct'
    element: "Shape | None" = None  # kinds 'array' and 'sequence'
    length: int | None = None  # array length, sequence or string bound (None: unbounded)
    idl_name: str = ""  # 'float64', 'uint32', 'string<128>', ...


@dataclass(frozen=True)
class Member:
    name: str
    shape: Shape
    optional: bool
    key: bool


def _shape(hint: typing.Any) -> Shape:
    # Once cyclonedds has built a type's serializer, element types may be stored normalised:
    # the annotation object itself (array[float64, 3]) or a primitive's name ('float64').
    if isinstance(hint, (str, idl.array, idl.sequence, idl.bounded_str)):
        hint = typing.Annotated[typing.Any, hint]
    if isinstance(hint, type) and issubclass(hint, IdlStruct):
        return Shape("struct", struct=hint, idl_name=hint.__idl_typename__)
    if hint is bool:
        return Shape("bool", idl_name="boolean")
    if hint is str:
        return Shape("str", idl_name="string")
    if typing.get_origin(hint) is typing.Annotated:
        _base, meta = typing.get_args(hint)[:2]
        if isinstance(meta, str):
            if meta.startswith("float"):
                return Shape("float", idl_name=meta)
            return Shape("int", idl_name=meta)
        if isinstance(meta, idl.bounded_str):
            return Shape("str", length=meta.max_length, idl_name=f"string<{meta.max_length}>")
        if isinstance(meta, idl.array):
            element = _shape(meta.subtype)
            return Shape("array", element=element, length=meta.length, idl_name=f"{element.idl_name}[{meta.length}]")
        if isinstance(meta, idl.sequence):
            element = _shape(meta.subtype)
            bound = f", {meta.max_length}" if meta.max_length else ""
            return Shape("sequence", element=element, length=meta.max_length, idl_name=f"sequence<{element.idl_name}{bound}>")
    raise TypeError(f"unsupported IDL member type {hint!r}")


@lru_cache(maxsize=None)
def members(cls: type) -> tuple[Member, ...]:
    hints = typing.get_type_hints(cls, include_extras=True)
    keys = set(getattr(cls, "__idl_annotations__", {}).get("keylist", []) or [])
    field_annotations = getattr(cls, "__idl_field_annotations__", {})
    result = []
    for name, hint in hints.items():
        if name.startswith("_"):
            continue
        optional = False
        if typing.get_origin(hint) is typing.Union:
            args = [a for a in typing.get_args(hint) if a is not type(None)]
            hint, optional = args[0], True
        is_key = name in keys or field_annotations.get(name, {}).get("key", False)
        result.append(Member(name, _shape(hint), optional, bool(is_key)))
    return tuple(result)
