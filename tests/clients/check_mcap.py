#!/usr/bin/env python3
"""Read a strapnav recording with the official MCAP Python reader and check it independently.

    python3 tests/clients/check_mcap.py RUN.mcap --foxglove DIR [--sample N]

Every message is decoded as JSON; each of the first N per channel (all of them on the
Foxglove channels) is validated with `jsonschema` against the schema the file carries, and the
Foxglove messages also against Foxglove's own published schemas in DIR (LocationFix.json,
PoseInFrame.json). Prints one JSON object: the channels (schema name and encoding, message
encoding, count), the metadata, the attachments, and the invalid messages (count, first error).
"""

import argparse
import json
import sys
from pathlib import Path

import jsonschema
from mcap.reader import make_reader

FOXGLOVE = {"foxglove.LocationFix": "LocationFix.json", "foxglove.PoseInFrame": "PoseInFrame.json"}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("mcap")
    ap.add_argument("--foxglove", required=True)
    ap.add_argument("--sample", type=int, default=200)
    a = ap.parse_args()
    theirs = {name: json.loads((Path(a.foxglove) / f).read_text()) for name, f in FOXGLOVE.items()}
    channels, validators, invalid, first = {}, {}, 0, None
    with open(a.mcap, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            channels[ch.topic] = {
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "message_encoding": ch.message_encoding,
                "count": 0,
                "validated": 0,
            }
            own = json.loads(schema.data)
            checks = [jsonschema.validators.validator_for(own)(own)]
            if schema.name in theirs:
                checks.append(jsonschema.Draft202012Validator(theirs[schema.name]))
            validators[ch.topic] = checks
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [x.name for x in reader.iter_attachments()]
        f.seek(0)
        for _schema, ch, msg in make_reader(f).iter_messages():
            c = channels[ch.topic]
            c["count"] += 1
            if c["count"] > a.sample and c["schema"] not in theirs:
                continue
            try:
                obj = json.loads(msg.data)
                for v in validators[ch.topic]:
                    v.validate(obj)
                c["validated"] += 1
            except (ValueError, jsonschema.ValidationError) as e:
                invalid += 1
                first = first or f"{ch.topic} at {msg.log_time}: {str(e)[:300]}"
    print(json.dumps({
        "channels": channels,
        "metadata": metadata,
        "attachments": attachments,
        "invalid": invalid,
        "first_invalid": first,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
