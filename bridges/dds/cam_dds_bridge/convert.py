"""Protocol messages (JSON-shaped dicts) to IdlStructs and back.

Both directions are a walk over the same member names (types.py mirrors the JSON messages). An
optional member that is absent in JSON is None in DDS and the other way round. Checks here are the
ones a DDS sample can fail that JSON cannot (NaN, a kind with the members of another kind, a value
outside the protocol's literals); ranges, identifier syntax and the rest are validated by the hub,
like for any other client. Every error names the topic, the field path and the problem, in the
hub's style: ``AgentState: position.2: must be a finite number``.
"""

import math
from typing import Any

from cyclonedds.idl import IdlStruct

from .protocol import load_tables
from .shapes import Member, Shape, members
from . import fast_state
from .types import TOPIC_TYPES, AgentState

Json = dict[str, Any]


class ConversionError(ValueError):
    """A message or sample that does not fit its topic; the text names topic, field and problem."""


# The protocol's literal values, variant kind tables and defaults, read from its JSON Schema (see
# protocol.py), so new literals and kinds need no change here.
_TABLES = load_tables()
#: (IDL type name, member) -> the literal values of a member DDS carries as a string.
LITERALS: dict[tuple[str, str], frozenset[str]] = _TABLES.literals
#: Variant structs: for each kind, the members it may set (beyond `kind`) and those it must set.
VARIANTS: dict[str, dict[str, tuple[frozenset[str], frozenset[str]]]] = _TABLES.variants
#: Defaults the protocol applies when a member is absent (zod .default()); DDS holds them.
DEFAULTS: dict[tuple[str, str], Any] = _TABLES.defaults


def _fail(topic: str, path: list[str], problem: str) -> ConversionError:
    where = ".".join(path) if path else "(message)"
    return ConversionError(f"{topic}: {where}: {problem}")


def _typename(cls: type) -> str:
    return cls.__idl_typename__  # type: ignore[attr-defined]


def _check_variant(topic: str, path: list[str], cls: type, present: set[str], kind: Any) -> None:
    variants = VARIANTS.get(_typename(cls))
    if variants is None or kind not in variants:
        return
    allowed, required = variants[kind]
    for name in sorted(present - allowed - {"kind"}):
        raise _fail(topic, path + [name], f"not a member of kind '{kind}'")
    for name in sorted(required - present):
        raise _fail(topic, path + [name], f"required for kind '{kind}'")


def _check_literal(topic: str, path: list[str], cls: type, name: str, value: Any) -> None:
    allowed = LITERALS.get((_typename(cls), name))
    if allowed is not None and value not in allowed:
        raise _fail(topic, path, f"must be one of {', '.join(sorted(allowed))}")


# ---- JSON -> IdlStruct ----------------------------------------------------------------------


def to_struct(topic: str, message: Any) -> IdlStruct:
    """Converts a protocol message of `topic` to its IdlStruct; raises ConversionError."""
    if topic == "AgentState":
        fast = _state_from_json(message)
        if fast is not None:
            return fast
    cls = TOPIC_TYPES.get(topic)
    if cls is None:
        raise ConversionError(f"{topic}: no DDS type for this topic")
    return _struct_from_json(topic, [], cls, message)


def _struct_from_json(topic: str, path: list[str], cls: type, value: Any) -> IdlStruct:
    if not isinstance(value, dict):
        raise _fail(topic, path, "must be an object")
    name_of = _typename(cls)
    kwargs: dict[str, Any] = {}
    present = {k for k, v in value.items() if v is not None}
    for member in members(cls):
        raw = value.get(member.name)
        if raw is None:
            default = DEFAULTS.get((name_of, member.name))
            if default is not None:
                raw = default
            elif member.optional:
                kwargs[member.name] = None
                continue
            else:
                raise _fail(topic, path + [member.name], "required")
        kwargs[member.name] = _from_json(topic, path + [member.name], member.shape, raw)
        if member.shape.kind == "str":
            _check_literal(topic, path + [member.name], cls, member.name, raw)
    _check_variant(topic, path, cls, present, value.get("kind"))
    return cls(**kwargs)


def _from_json(topic: str, path: list[str], shape: Shape, value: Any) -> Any:
    kind = shape.kind
    if kind == "struct":
        assert shape.struct is not None
        return _struct_from_json(topic, path, shape.struct, value)
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise _fail(topic, path, "must be a finite number")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
            raise _fail(topic, path, "must be an integer")
        ivalue = int(value)
        if shape.idl_name.startswith("uint") and ivalue < 0:
            raise _fail(topic, path, "must be non-negative")
        if shape.idl_name.endswith("32") and abs(ivalue) >= 2**32:
            raise _fail(topic, path, "does not fit in 32 bits")
        return ivalue
    if kind == "bool":
        if not isinstance(value, bool):
            raise _fail(topic, path, "must be a boolean")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise _fail(topic, path, "must be a string")
        if shape.length is not None and len(value.encode()) > shape.length:
            raise _fail(topic, path, f"longer than {shape.length} bytes")
        return value
    if kind in ("array", "sequence"):
        if not isinstance(value, (list, tuple)):
            raise _fail(topic, path, "must be an array")
        if kind == "array" and len(value) != shape.length:
            raise _fail(topic, path, f"must have exactly {shape.length} items")
        if kind == "sequence" and shape.length is not None and len(value) > shape.length:
            raise _fail(topic, path, f"must have at most {shape.length} items")
        assert shape.element is not None
        return [_from_json(topic, path + [str(i)], shape.element, item) for i, item in enumerate(value)]
    raise _fail(topic, path, f"unsupported shape {kind}")


# ---- IdlStruct -> JSON ----------------------------------------------------------------------


def to_message(topic: str, sample: IdlStruct) -> Json:
    """Converts a DDS sample of `topic` to a protocol message; raises ConversionError."""
    if topic == "AgentState" and type(sample) is AgentState:
        fast = _state_to_json(sample)
        if fast is not None:
            return fast
    cls = TOPIC_TYPES.get(topic)
    if cls is None:
        raise ConversionError(f"{topic}: no DDS type for this topic")
    if not isinstance(sample, cls):
        raise ConversionError(f"{topic}: (message): expected a {cls.__name__} sample")
    return _struct_to_json(topic, [], sample)


def _struct_to_json(topic: str, path: list[str], sample: IdlStruct) -> Json:
    cls = type(sample)
    out: Json = {}
    for member in members(cls):
        value = getattr(sample, member.name)
        if value is None:
            if member.optional:
                continue
            raise _fail(topic, path + [member.name], "required")
        out[member.name] = _to_json(topic, path + [member.name], member, member.shape, value)
        if member.shape.kind == "str":
            _check_literal(topic, path + [member.name], cls, member.name, value)
    _check_variant(topic, path, cls, set(out), out.get("kind"))
    return out


def _to_json(topic: str, path: list[str], member: Member, shape: Shape, value: Any) -> Any:
    kind = shape.kind
    if kind == "struct":
        return _struct_to_json(topic, path, value)
    if kind == "float":
        if not math.isfinite(value):
            raise _fail(topic, path, "must be a finite number")
        return float(value)
    if kind in ("array", "sequence"):
        assert shape.element is not None
        return [_to_json(topic, path + [str(i)], member, shape.element, item) for i, item in enumerate(value)]
    return value


# ---- AgentState fast paths ------------------------------------------------------------------
# States are the bulk of the traffic. These handle the well-formed case in a few microseconds and
# return None for anything else, which then takes the generic walk above (and its error text).

_STATE_KEYS = frozenset(["id", "seq", "t", "position", "velocity", "attitude", "mode", "epoch"])
_MODES = LITERALS[("cam::AgentState", "mode")]
_isfinite = math.isfinite


def _vector(value: Any) -> list[float] | None:
    if type(value) is not list or len(value) != 3:
        return None
    out = []
    for item in value:
        if type(item) is float:
            if not _isfinite(item):
                return None
            out.append(item)
        elif type(item) is int:
            out.append(float(item))
        else:
            return None
    return out


def _state_fields(message: Any) -> tuple[Any, ...] | None:
    """The members of a well-formed AgentState message, floats as floats; None for anything else."""
    if type(message) is not dict or not _STATE_KEYS.issuperset(message):
        return None
    ident, seq, t, mode, epoch = (message.get("id"), message.get("seq"), message.get("t"), message.get("mode"),
                                  message.get("epoch"))
    if type(ident) is not str or len(ident) > 128 or (not ident.isascii() and len(ident.encode()) > 128):
        return None
    if type(seq) is not int or not 0 <= seq < 2**32 or mode not in _MODES:
        return None
    if type(t) is int:
        t = float(t)
    elif type(t) is not float or not _isfinite(t):
        return None
    if epoch is not None and (type(epoch) is not int or not 0 <= epoch < 2**32):
        return None
    position, velocity, attitude = (_vector(message.get("position")), _vector(message.get("velocity")),
                                    _vector(message.get("attitude")))
    if position is None or velocity is None or attitude is None:
        return None
    return ident, seq, t, position, velocity, attitude, mode, epoch


def _state_from_json(message: Any) -> AgentState | None:
    fields = _state_fields(message)
    if fields is None:
        return None
    ident, seq, t, position, velocity, attitude, mode, epoch = fields
    return AgentState(id=ident, seq=seq, t=t, position=position, velocity=velocity, attitude=attitude, mode=mode,
                      epoch=epoch)


def state_cdr(message: Any) -> bytes | None:
    """CDR bytes of a well-formed AgentState message, without building an IdlStruct; None otherwise
    (then to_struct gives the error)."""
    fields = _state_fields(message)
    return None if fields is None else fast_state.pack(*fields)


def _state_to_json(sample: AgentState) -> Json | None:
    numbers = [sample.t, *sample.position, *sample.velocity, *sample.attitude]
    if len(numbers) != 10 or not all(_isfinite(x) for x in numbers) or sample.mode not in _MODES:
        return None
    out: Json = {"id": sample.id, "seq": sample.seq, "t": float(sample.t), "position": [float(x) for x in sample.position],
                 "velocity": [float(x) for x in sample.velocity], "attitude": [float(x) for x in sample.attitude],
                 "mode": sample.mode}
    if sample.epoch is not None:
        out["epoch"] = sample.epoch
    return out
