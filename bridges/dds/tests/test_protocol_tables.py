"""The literal, kind and default tables come from the protocol's JSON Schema: a literal or a variant
kind added to the protocol crosses the bridge with no change to it, and a missing schema is a clear
error. (Each case imports the bridge in a fresh interpreter, the tables being read at import.)"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from cam_dds_bridge.convert import DEFAULTS, LITERALS, VARIANTS
from cam_dds_bridge.protocol import ENV, load_tables, schema_dir

CONVERT = """
import json, sys
from cam_dds_bridge.convert import to_message, to_struct
topic, message = sys.argv[1], json.loads(sys.argv[2])
sample = to_struct(topic, message)
print(json.dumps(to_message(topic, type(sample).deserialize(sample.serialize()))))
"""


def run(directory: Path, topic: str, message: dict) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, **{ENV: str(directory)})
    return subprocess.run([sys.executable, "-c", CONVERT, topic, json.dumps(message)], env=env, capture_output=True,
                          text=True, timeout=60)


def edit(directory: Path, topic: str, definition: str, change) -> None:  # type: ignore[no-untyped-def]
    path = directory / f"{topic}.schema.json"
    schema = json.loads(path.read_text())
    change(schema["$defs"][definition])
    path.write_text(json.dumps(schema))


def test_the_tables_are_the_schemas() -> None:
    tables = load_tables(schema_dir())
    assert (tables.literals, tables.variants, tables.defaults) == (LITERALS, VARIANTS, DEFAULTS)
    assert LITERALS[("cam::ConvoyParams", "coupling")] == {"sum", "mean"}
    assert VARIANTS["cam::ConvoyGraph"]["nearest"] == ({"k"}, {"k"})
    assert DEFAULTS[("cam::NoFlyZone", "ceiling")] == 1000


def test_a_literal_and_a_kind_added_to_the_protocol_cross_unchanged(tmp_path: Path) -> None:
    directory = tmp_path / "schema"
    shutil.copytree(schema_dir(), directory)
    removed = {"id": "a1", "reason": "dissolved"}
    refused = run(directory, "AgentRemoved", removed)
    assert refused.returncode != 0 and "AgentRemoved: reason: must be one of" in refused.stderr

    edit(directory, "AgentRemoved", "RemovalReason", lambda d: d["enum"].append("dissolved"))
    edit(directory, "ConvoyPlan", "ConvoyGraph", lambda d: d["oneOf"].append(
        {"type": "object", "properties": {"kind": {"type": "string", "const": "ring"}}, "required": ["kind"]}))
    crossed = run(directory, "AgentRemoved", removed)
    assert crossed.returncode == 0, crossed.stderr
    assert json.loads(crossed.stdout) == removed
    plan = {"id": "c", "leaderId": "v-1", "members": ["v-1"], "nominalRoute": [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
            "route": [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], "revision": 0, "speed": 5.0, "status": "forming",
            "params": {"beta": 1.0, "sigma": 1.0, "spacing": 1.0, "minSeparation": 1.0, "graph": {"kind": "ring"}}}
    crossed = run(directory, "ConvoyPlan", plan)
    assert crossed.returncode == 0, crossed.stderr
    assert json.loads(crossed.stdout) == plan


def test_a_missing_schema_is_a_clear_error(tmp_path: Path) -> None:
    failed = run(tmp_path, "AgentRemoved", {"id": "a1", "reason": "removed"})
    assert failed.returncode != 0
    assert f"{tmp_path / 'AgentAnnouncement.schema.json'}: missing" in failed.stderr and ENV in failed.stderr
