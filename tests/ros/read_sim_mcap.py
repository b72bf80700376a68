"""Reads a `swarmcam sim --record` MCAP file with Python's own readers, for tests/sim.rs.

`read_sim_mcap.py FILE.mcap`: decodes every message with mcap-ros1-support's decoder and prints
a JSON summary: the profile, messages per topic, each topic's schema, the first and last
/clock, whether /clock only grows, and the scores published.
"""
import json
import sys

from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory


def main():
    decoders = DecoderFactory()
    cache = {}
    counts, schemas, clock, scores = {}, {}, [], []
    with open(sys.argv[1], "rb") as fh:
        reader = make_reader(fh)
        profile = reader.get_header().profile
        for schema, channel, message in reader.iter_messages():
            key = schema.id
            if key not in cache:
                cache[key] = decoders.decoder_for(channel.message_encoding, schema)
            msg = cache[key](message.data)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name
            if channel.topic == "/clock":
                clock.append(msg.clock.secs + msg.clock.nsecs * 1e-9)
            elif channel.topic == "/collectionZone/score":
                scores.append(msg.data)
    print(json.dumps({
        "profile": profile,
        "counts": counts,
        "schemas": schemas,
        "clock": [clock[0], clock[-1]] if clock else [],
        "clock_grows": all(b > a for a, b in zip(clock, clock[1:])),
        "scores": sorted(set(scores)),
    }))


if __name__ == "__main__":
    main()
