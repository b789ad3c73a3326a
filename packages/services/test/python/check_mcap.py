"""Reads a CAM recording with the reference Python reader (CRCs checked) and validates every message against
the JSON Schema its channel carries. Prints a JSON summary on stdout; exits 1 on the first problem."""
import json
import sys

from jsonschema import Draft202012Validator
from mcap.reader import make_reader


def inline_refs(schema: dict) -> dict:
    """The same schema with every local `#/$defs/...` reference replaced by the definition (allOf with the
    reference's own keywords). Validation means the same; resolving references was most of the time spent."""
    defs = schema.get("$defs", {})

    def walk(node, depth=0):
        if depth > 64:
            raise ValueError("schema references nest too deeply (recursive?)")
        if isinstance(node, list):
            return [walk(x, depth) for x in node]
        if not isinstance(node, dict):
            return node
        ref = node.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/$defs/"):
            target = walk(defs[ref[len("#/$defs/"):]], depth + 1)
            rest = {k: walk(v, depth) for k, v in node.items() if k != "$ref"}
            return {"allOf": [target], **rest} if rest else target
        return {k: walk(v, depth) for k, v in node.items() if k != "$defs"}

    return walk(schema)


def main(path: str) -> int:
    counts: dict[str, int] = {}
    validators: dict[int, Draft202012Validator] = {}
    last_log_time = -1
    monotonic = True
    invalid: list[str] = []
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        header = reader.get_header()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is None or schema.encoding != "jsonschema" or channel.message_encoding != "json":
                invalid.append(f"{channel.topic}: schema encoding {schema and schema.encoding}, message encoding {channel.message_encoding}")
                continue
            if schema.id not in validators:
                doc = json.loads(schema.data)
                Draft202012Validator.check_schema(doc)
                validators[schema.id] = Draft202012Validator(inline_refs(doc))
            value = json.loads(message.data)
            validator = validators[schema.id]
            if not validator.is_valid(value) and len(invalid) < 10:
                error = next(validator.iter_errors(value))
                invalid.append(f"{channel.topic} #{message.sequence}: {error.message}")
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if message.log_time < last_log_time:
                monotonic = False
            last_log_time = message.log_time
        attachments = [a.name for a in reader.iter_attachments()]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    stats = summary.statistics if summary else None
    out = {
        "profile": header.profile,
        "counts": counts,
        "monotonic": monotonic,
        "invalid": invalid,
        "chunks": stats.chunk_count if stats else None,
        "compression": sorted({c.compression for c in summary.chunk_indexes}) if summary else [],
        "statisticsCounts": {summary.channels[cid].topic: n for cid, n in stats.channel_message_counts.items()} if stats else {},
        "attachments": attachments,
        "metadata": metadata,
    }
    print(json.dumps(out))
    return 1 if invalid or not monotonic else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
