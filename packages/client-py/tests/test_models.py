"""The generated models against the protocol's JSON Schema files, and the generator on a protocol with a topic
this SDK has never seen (so a topic another branch adds gets a type, a handler and a method by regenerating)."""

import importlib.util
import json
import shutil
import subprocess
import typing
from pathlib import Path
from types import ModuleType

from hubproc import REPO

from cam_sim import models

SCHEMA_DIR = REPO / "packages/protocol/schema"
GENERATOR = "packages/protocol/scripts/python-models.ts"


def schema(name: str) -> dict[str, typing.Any]:
    return json.loads((SCHEMA_DIR / f"{name}.schema.json").read_text())


def test_every_topic_and_method_of_the_index_has_its_type() -> None:
    index = json.loads((SCHEMA_DIR / "index.json").read_text())
    assert models.PROTOCOL_VERSION == index["protocolVersion"]
    assert list(models.TOPICS) == list(index["topics"]) == list(typing.get_args(models.TopicName))
    for topic, file in index["topics"].items():
        doc = json.loads((SCHEMA_DIR / file).read_text())
        cls = models.TOPIC_TYPES[topic]
        assert cls.__name__ == doc["title"]
        assert set(cls.__annotations__) == set(doc["properties"]), topic
        assert cls.__required_keys__ == set(doc.get("required", [])), topic  # input schemas: exactly
        assert hasattr(models.TopicHandlers, "on_" + "".join("_" + c.lower() if c.isupper() else c for c in topic).lstrip("_"))
    assert list(models.METHODS) == list(index["methods"])
    for method, spec in index["methods"].items():
        argument, result = models.METHODS[method]
        for file, cls in ((spec["argument"], argument), (spec["result"], result)):
            assert (file is None) == (cls is None), method
            if file is not None:
                assert getattr(cls, "__name__", None) == json.loads((SCHEMA_DIR / file).read_text())["title"] or \
                    cls is models.HubTime, method


def test_variants_enumerations_and_shared_definitions() -> None:
    commands = typing.get_args(models.Command)
    kinds = {typing.get_args(c.__annotations__["kind"])[0] for c in commands}
    assert kinds == {v["properties"]["kind"]["const"] for v in schema("AgentCommand")["$defs"]["Command"]["oneOf"]}
    assert models.WaypointsCommand.__optional_keys__ == {"tolerance", "speed", "loop"}
    assert set(typing.get_args(models.OwnerKind)) == set(schema("Hello")["$defs"]["OwnerKind"]["enum"])
    # NoFlyZone: floor has a default, so the output form (in WorldSnapshot) requires it; the merged type does not.
    assert "floor" in models.NoFlyZone.__optional_keys__
    assert models.HubTime is int


def test_the_generator_handles_a_topic_it_has_never_seen(tmp_path: Path) -> None:
    schemas = tmp_path / "schema"
    shutil.copytree(SCHEMA_DIR, schemas)
    (schemas / "Skyport.schema.json").write_text(json.dumps({
        "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "Skyport", "description": "a pad that says \"hold\"",
        "type": "object",
        "properties": {
            "id": {"type": "string"},
            "from": {"description": "a key Python cannot write in a class body", "type": "number"},
            "pads": {"type": "array", "items": {"type": "object", "properties": {"n": {"type": "integer"}},
                                               "required": ["n"]}},
            "status": {"$ref": "#/$defs/SkyportGate"},
            "shape": {"oneOf": [
                {"type": "object", "properties": {"kind": {"const": "round"}, "r": {"type": "number"}},
                 "required": ["kind", "r"]},
                {"type": "object", "properties": {"kind": {"const": "square"}, "side": {"type": "number"}},
                 "required": ["kind", "side"]}]},
        },
        "required": ["id", "pads"],
        "$defs": {"SkyportGate": {"type": "string", "enum": ["open", "closed"]}},
    }))
    index = json.loads((schemas / "index.json").read_text())
    index["topics"]["Skyport"] = "Skyport.schema.json"
    index["methods"]["PublishSkyport"] = {"argument": "Skyport.schema.json", "result": None}
    index["schemas"].append({"name": "Skyport", "file": "Skyport.schema.json", "io": "input",
                             "role": "topic Skyport"})
    (schemas / "index.json").write_text(json.dumps(index))
    out = tmp_path / "models_next.py"
    done = subprocess.run(["node", "--import", "tsx", GENERATOR, "--schema-dir", str(schemas), "--out", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr

    spec = importlib.util.spec_from_file_location("models_next", out)
    assert spec is not None and spec.loader is not None
    module: ModuleType = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    skyport = module.TOPIC_TYPES["Skyport"]
    assert skyport.__required_keys__ == {"id", "pads"} and "from" in skyport.__optional_keys__
    assert set(typing.get_args(module.SkyportGate)) == {"open", "closed"}
    (shape,) = typing.get_args(skyport.__annotations__["shape"])  # NotRequired[Union[...]]
    assert {c.__name__ for c in typing.get_args(shape)} == {"RoundSkyportShape", "SquareSkyportShape"}
    assert module.SkyportPadsItem.__required_keys__ == {"n"}
    assert module.METHODS["PublishSkyport"] == (skyport, None)
    assert skyport.__doc__ == 'a pad that says "hold"'  # a quote at the end of a docstring
    assert hasattr(module.TopicHandlers, "on_skyport") and hasattr(module.HubMethods, "publish_skyport")

    sent: list[typing.Any] = []

    async def invoke(*args: typing.Any) -> None:
        sent.append(args)

    import asyncio

    asyncio.run(module.HubMethods(invoke).publish_skyport({"id": "v1", "pads": []}))
    assert sent == [("PublishSkyport", {"id": "v1", "pads": []})]


def test_frame_bytes_are_text_or_bytes() -> None:
    # base64 text over JSON, bin (bytes) over MessagePack: the generated type names both.
    frame_schema = schema("AgentStateFrame")
    ref = frame_schema["properties"]["frame"]["$ref"].split("/")[-1]
    assert frame_schema["$defs"][ref]["contentEncoding"] == "base64"
    assert set(typing.get_args(models.FrameBytes)) == {str, bytes}
    assert typing.get_type_hints(models.AgentStateFrame)["frame"] == models.FrameBytes
