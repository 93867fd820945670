#!/usr/bin/env python3
"""Compare two MCAP logs topic by topic: every message of every topic in BEFORE must be in AFTER,
byte for byte, at the same log time and in the same order. Topics only in AFTER are reported as
new (allowed). Exit 0 when nothing that existed before changed, 1 otherwise.

    python3 .ci/compare_logs.py before.mcap after.mcap [more pairs ...]
"""
import sys
from collections import defaultdict

from mcap.reader import make_reader


def messages(path):
    by_topic = defaultdict(list)
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            by_topic[channel.topic].append((message.log_time, bytes(message.data)))
    return by_topic


def compare(before, after):
    a, b = messages(before), messages(after)
    ok = True
    for topic in sorted(a):
        if topic not in b:
            print(f"  {topic}: missing after ({len(a[topic])} messages before)")
            ok = False
        elif a[topic] != b[topic]:
            n = sum(1 for x, y in zip(a[topic], b[topic]) if x != y)
            print(f"  {topic}: differs ({len(a[topic])} before, {len(b[topic])} after, {n} unequal)")
            ok = False
        else:
            print(f"  {topic}: {len(a[topic])} messages, identical")
    for topic in sorted(set(b) - set(a)):
        print(f"  {topic}: new ({len(b[topic])} messages)")
    return ok


def main(argv):
    if len(argv) < 2 or len(argv) % 2:
        print(__doc__)
        return 2
    ok = True
    for before, after in zip(argv[0::2], argv[1::2]):
        print(f"{before} -> {after}")
        ok &= compare(before, after)
    print("every message of every topic that existed before is byte-identical" if ok else "LOGS DIFFER")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
