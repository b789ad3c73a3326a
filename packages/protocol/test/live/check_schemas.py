"""Checks the exported JSON Schema files with the reference Python implementation (jsonschema):
each file is a valid draft 2020-12 schema, and every example it carries passes it."""

import json
import sys
from pathlib import Path

from jsonschema import Draft202012Validator

SCHEMA_DIR = Path(__file__).resolve().parents[2] / "schema"


def main() -> int:
    failures = 0
    index = json.loads((SCHEMA_DIR / "index.json").read_text())
    for entry in index["schemas"]:
        path = SCHEMA_DIR / entry["file"]
        schema = json.loads(path.read_text())
        try:
            Draft202012Validator.check_schema(schema)
            validator = Draft202012Validator(schema)
            examples = schema.get("examples", [])
            assert examples, "no examples"
            for example in examples:
                validator.validate(example)
            print(f"ok   {entry['file']}: valid draft 2020-12, {len(examples)} example(s) pass")
        except Exception as error:  # report every file, then fail
            failures += 1
            print(f"FAIL {entry['file']}: {error}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
