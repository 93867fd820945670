"""Open every MCAP file given on the command line with the official Python reader (`pip install
mcap`) and check that the topics the README documents are there and every message is JSON."""
import json
import sys

from mcap.reader import make_reader

DOCUMENTED = ["/tf", "/pose", "/reference/pose", "/scene", "/state", "/reference", "/command",
              "/environment", "/metrics", "/events"]

ok = True
for path in sys.argv[1:]:
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            json.loads(message.data)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        summary = reader.get_summary()
    missing = [t for t in DOCUMENTED if t not in counts]
    print(f"{path}: {sum(counts.values())} messages on {len(counts)} topics"
          f"{', missing ' + ', '.join(missing) if missing else ''}"
          f"{'' if summary is not None else ', NO SUMMARY'}")
    ok = ok and not missing and summary is not None
sys.exit(0 if ok else 1)
