"""Independent check of a flightbench MCAP file with the Python `mcap` and
`mcap-protobuf-support` packages.

Usage: read_mcap.py FILE EXPECTED_JSON

Verifies the chunk and data-section CRCs (linear pass) and the summary CRC, decodes every
message with the protobuf schema embedded in the file (indexed pass), checks counts against the
summary and the expected values, and prints a JSON report. Any failure exits 1.
"""

import json
import re
import struct
import sys
import zlib

from mcap.reader import make_reader
from mcap.records import Footer
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

MAGIC = b"\x89MCAP0\r\n"
FOOTER_LEN = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc


def fail(msg):
    print(f"read_mcap.py: {msg}", file=sys.stderr)
    sys.exit(1)


def check_summary_crc(data):
    footer_at = len(data) - len(MAGIC) - FOOTER_LEN
    if data[-len(MAGIC):] != MAGIC or data[footer_at] != 0x02:
        fail("no footer before the end magic")
    summary_start, _offset_start, crc = struct.unpack_from("<QQI", data, footer_at + 9)
    if crc == 0 or summary_start == 0:
        fail("the file has no summary CRC")
    actual = zlib.crc32(data[summary_start : len(data) - len(MAGIC) - 4])
    if actual != crc:
        fail(f"summary CRC {actual:#x} != {crc:#x}")


def value(msg, path):
    """Value of `.a.b[i]` (message-path fields) in a decoded protobuf message."""
    cur = msg
    for part in path.split("."):
        m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
        if not m:
            fail(f"bad path segment {part!r}")
        cur = getattr(cur, m.group(1))
        if m.group(2) is not None:
            cur = cur[int(m.group(2))]
    return float(cur)


def main():
    if len(sys.argv) != 3:
        fail("usage: read_mcap.py FILE EXPECTED_JSON")
    path, expected_path = sys.argv[1], sys.argv[2]
    with open(expected_path) as f:
        expected = json.load(f)
    with open(path, "rb") as f:
        data = f.read()

    # Linear pass: chunk CRCs and the data-section CRC.
    linear = 0
    footers = 0
    with open(path, "rb") as f:
        for record in StreamReader(f, validate_crcs=True).records:
            if type(record).__name__ == "Message":
                linear += 1
            if isinstance(record, Footer):
                footers += 1
    if footers != 1:
        fail("no footer record")
    check_summary_crc(data)

    # Indexed pass: decode every message with its embedded schema.
    checks = {(c["path"].split(".", 1)[0], c["log_time_ns"]): [] for c in expected["checks"]}
    for c in expected["checks"]:
        checks[(c["path"].split(".", 1)[0], c["log_time_ns"])].append(c)
    passed = 0
    decoded = 0
    counts = {}
    last_log = None
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            fail("no summary statistics")
        for schema, channel, message, proto in reader.iter_decoded_messages(log_time_order=False):
            if schema is None or schema.encoding != "protobuf":
                fail(f"{channel.topic}: not a protobuf schema")
            if proto.DESCRIPTOR.full_name != schema.name:
                fail(f"{channel.topic}: decoded as {proto.DESCRIPTOR.full_name}, schema {schema.name}")
            if message.log_time != message.publish_time:
                fail(f"{channel.topic}: log_time != publish_time")
            decoded += 1
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/log":
                last_log = proto.message
            for c in checks.get((channel.topic, message.log_time), []):
                got = value(proto, c["path"].split(".", 1)[1])
                if got != c["value"]:
                    fail(f"{c['path']} at {c['log_time_ns']} ns: decoded {got!r}, Rust {c['value']!r}")
                passed += 1
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]

    stats = summary.statistics
    if not (decoded == linear == stats.message_count == expected["message_count"]):
        fail(f"counts differ: decoded {decoded}, linear {linear}, statistics {stats.message_count}, "
             f"Rust {expected['message_count']}")
    if counts != expected["topic_counts"]:
        fail(f"per-topic counts {counts} != {expected['topic_counts']}")
    if passed != len(expected["checks"]):
        fail(f"only {passed} of {len(expected['checks'])} checks found their message")
    if last_log is None or not last_log.startswith(expected["last_log_prefix"]):
        fail(f"last log {last_log!r}")
    if metadata.get("flightbench.provenance", {}).get("scenario") != expected["metadata_scenario"]:
        fail(f"provenance metadata {metadata}")
    if sorted(attachments) != ["airframe.toml", "scenario.toml"]:
        fail(f"attachments {attachments}")
    print(json.dumps({"reader": "python-mcap", "crc_validated": True, "decoded": decoded,
                      "checks_passed": passed}))


if __name__ == "__main__":
    main()
