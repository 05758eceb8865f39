"""How small could a run's MCAP be with another encoding of its per-step signals?

Decodes every message of the flightbench topics of FILE (an MCAP written by
`flightbench run NAME --mcap FILE`), flattens each message to its scalar fields, and
re-encodes the same values as protobuf-like records (one tag byte, then the value as a
double, a float or a bool) under several choices, compressed as the writer compresses
(zstd level 1, chunks of CHUNK bytes). STATES lists the closed-loop state paths, one per
line (`flightbench show states`); they are the fields that must stay bit-exact doubles.

Usage: python3 reencode_sizes.py FILE STATES [--chunk BYTES]

Prints, per choice, the raw and compressed payload size, then the same with every topic
compressed on its own (what grouping a topic's messages inside a chunk could gain). Message
record headers and indexes are not included.
"""

import argparse
import struct
import sys

import zstandard
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

TOPICS = ("/plant/", "/control/", "/reference", "/metrics")


def flatten(prefix, msg, out):
    for fd, val in msg.ListFields():
        name = prefix + fd.name
        if fd.type == fd.TYPE_MESSAGE:
            items = enumerate(val) if fd.is_repeated else [(None, val)]
            for i, v in items:
                flatten(name + ("" if i is None else f"[{i}]") + ".", v, out)
        elif fd.is_repeated:
            out.extend((f"{name}[{i}]", v, fd.type) for i, v in enumerate(val))
        else:
            out.append((name, val, fd.type))


def read_steps(path):
    steps = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic.startswith(TOPICS):
                fields = []
                flatten(channel.topic + ".", decoded, fields)
                steps.append((channel.topic, message.log_time, fields))
    return steps


def encode(steps, choose):
    """Raw and zstd-1 compressed size of `steps` with `choose(name, is_state) -> d|f|None`."""
    blob = bytearray()
    for _, t, fields in steps:
        blob += struct.pack("<Q", t)
        for name, value, kind in fields:
            if kind == 8:  # TYPE_BOOL
                blob += b"\x08" + bytes([int(bool(value))])
                continue
            c = choose(name)
            if c == "d":
                blob += b"\x09" + struct.pack("<d", float(value))
            elif c == "f":
                blob += b"\x0d" + struct.pack("<f", float(value))
    return blob


def compressed(blob, chunk):
    z = zstandard.ZstdCompressor(level=1)
    return sum(len(z.compress(bytes(blob[i : i + chunk]))) for i in range(0, len(blob), chunk))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("states")
    ap.add_argument("--chunk", type=int, default=4 << 20)
    args = ap.parse_args()
    with open(args.states) as f:
        states = set(f.read().split())
    steps = read_steps(args.file)
    if not steps:
        sys.exit(f"{args.file}: no flightbench messages")
    missing = states - {n for _, _, fields in steps for n, _, _ in fields}
    if missing:
        sys.exit(f"{args.states}: {len(missing)} state paths not in {args.file}, e.g. {sorted(missing)[0]}")

    def is_deg(name):
        return "_deg" in name

    choices = [
        ("every field a double (as written)", lambda n: "d"),
        ("degree copies as float", lambda n: "f" if is_deg(n) else "d"),
        ("states double, every other signal float", lambda n: "d" if n in states else "f"),
        (
            "states double, degree copies dropped, the rest float",
            lambda n: "d" if n in states else (None if is_deg(n) else "f"),
        ),
        ("every field a float", lambda n: "f"),
    ]
    topics = sorted({t for t, _, _ in steps})
    print(f"{args.file}: {len(steps)} messages on {len(topics)} topics, chunks of {args.chunk} bytes")
    for label, choose in choices:
        blob = encode(steps, choose)
        together = compressed(blob, args.chunk)
        apart = sum(
            compressed(encode([s for s in steps if s[0] == t], choose), args.chunk) for t in topics
        )
        print(
            f"{label}: raw {len(blob) / 1e6:.2f} MB, zstd-1 {together / 1e6:.2f} MB "
            f"(each topic on its own: {apart / 1e6:.2f} MB)"
        )


if __name__ == "__main__":
    main()
