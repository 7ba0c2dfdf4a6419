#!/usr/bin/env python3
"""Reads a helfand recording (MCAP) without helfand: prints the run description and the number of
collisions. Needs `pip install mcap mcap-ros2-support`.

    python3 examples/read_recording.py recordings/run.mcap [--json]

The collision batches are decoded twice, as a check of recordings/FORMAT.md: generically with
mcap-ros2-support (from the ros2msg schema stored in the file), and by hand with `struct` at the
byte offsets FORMAT.md gives.
"""
import json
import struct
import sys
from array import array

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def decode_batch(payload):
    """A /helfand/collisions payload (CDR) -> (first_event, arrays), at the offsets of FORMAT.md.
    Offsets count from the byte after the 4-byte CDR header; n is the number of events."""
    first_event, n = struct.unpack_from("<QI", payload, 4)

    def column(code, offset, size):
        a = array(code)  # native little-endian on x86 and ARM
        a.frombytes(payload[4 + offset: 4 + offset + size * n])
        return a

    return first_event, {
        "time": column("d", 16, 8),
        "i": column("I", 20 + 8 * n, 4),
        "j": column("I", 24 + 12 * n, 4),
        "r_x": column("d", 32 + 16 * n, 8),
        "r_y": column("d", 40 + 24 * n, 8),
        # velocity change of disk i: dv_i = dv_factor * (r_x, r_y); disk j gets -dv_i
        "dv_factor": column("d", 48 + 32 * n, 8),
    }


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if len(args) != 1:
        sys.exit("usage: read_recording.py FILE.mcap [--json]")
    with open(args[0], "rb") as f:
        reader = make_reader(f)
        ros2 = DecoderFactory()
        decoders = {}
        header = reader.get_header()
        if header.profile != "helfand":
            sys.exit(f"{args[0]}: not a helfand recording (profile {header.profile!r})")
        description = None
        collisions = 0
        snapshots = 0
        next_event = None
        for schema, channel, message in reader.iter_messages(
            topics=["/helfand/run", "/helfand/collisions", "/helfand/snapshot"]
        ):
            if channel.topic == "/helfand/run":
                description = json.loads(message.data)
            elif channel.topic == "/helfand/snapshot":
                snapshots += 1
            else:
                if channel.id not in decoders:
                    decoders[channel.id] = ros2.decoder_for(channel.message_encoding, schema)
                decoded = decoders[channel.id](message.data)
                n = len(decoded.time)
                # by hand, at the offsets of FORMAT.md: must agree with the generic decoder
                first_event, columns = decode_batch(message.data)
                assert first_event == decoded.first_event
                for name, values in columns.items():
                    assert list(values) == list(getattr(decoded, name)), name
                if next_event is not None and first_event != next_event:
                    sys.exit(f"events {next_event}..{first_event} are missing")
                next_event = first_event + n
                collisions += n
    if description is None:
        sys.exit(f"{args[0]}: no run description")
    if "--json" in sys.argv:
        print(json.dumps({"description": description, "collisions": collisions,
                          "snapshots": snapshots}))
    else:
        print("run description:")
        for key, value in description.items():
            print(f"  {key}: {value}")
        print(f"collisions: {collisions}")
        print(f"snapshots: {snapshots}")


if __name__ == "__main__":
    main()
