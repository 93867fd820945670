"""Open every MCAP file given on the command line with the official Python reader (`pip install
mcap mcap-protobuf-support`), check that the topics the README documents are there, and decode
every message: JSON channels with `json`, Foxglove's protobuf channels with the official
protobuf decoder against the schema embedded in the file."""
import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

DOCUMENTED = ["/tf", "/reference/pose", "/scene", "/state", "/reference", "/command",
              "/environment", "/metrics", "/events"]

ok = True
proto = DecoderFactory()
for path in sys.argv[1:]:
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[proto])
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding == "json":
                json.loads(message.data)
            else:
                decoder = proto.decoder_for(channel.message_encoding, schema)
                assert decoder is not None, f"{path}: no decoder for {channel.topic}"
                decoder(message.data)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        summary = reader.get_summary()
    # A team's log (the cooperative family) has no single vehicle's /command: every vehicle's
    # command is in /cooperative.
    expected = [t for t in DOCUMENTED if not (t == "/command" and "/cooperative" in counts)]
    missing = [t for t in expected if t not in counts]
    print(f"{path}: {sum(counts.values())} messages on {len(counts)} topics"
          f"{', missing ' + ', '.join(missing) if missing else ''}"
          f"{'' if summary is not None else ', NO SUMMARY'}")
    ok = ok and not missing and summary is not None
sys.exit(0 if ok else 1)
