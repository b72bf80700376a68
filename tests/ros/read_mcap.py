"""Reads a swarmcam MCAP file with Python's own readers, for swarmcam's ROS tests.

`read_mcap.py FILE.mcap PNG_DIR ROVER`: decodes every message (ros1 channels with
mcap-ros1-support's decoder, json channels with json), checks each image's layout, and
compares the k-th image on /ROVER/camera/image with the k-th PNG in PNG_DIR (sorted by
name). Prints a JSON summary: the profile, message counts, schema of each topic, the image
stamps and how many images equal their PNG.
"""
import json
import os
import sys

from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory
from PIL import Image


def main():
    path, png_dir, rover = sys.argv[1], sys.argv[2], sys.argv[3]
    pngs = sorted(f for f in os.listdir(png_dir) if f.endswith(".png"))
    decoders = DecoderFactory()
    cache = {}
    counts = {"images": 0, "infos": 0, "labels": 0, "matching_pngs": 0}
    schemas, stamps = {}, []
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        profile = reader.get_header().profile
        for schema, channel, message in reader.iter_messages():
            schemas[channel.topic] = "%s %s" % (schema.encoding, schema.name)
            if channel.message_encoding == "json":
                labels = json.loads(message.data)
                assert "tags" in labels and "pose" in labels, labels.keys()
                counts["labels"] += 1
                continue
            assert channel.message_encoding == "ros1", channel.message_encoding
            if schema.id not in cache:
                cache[schema.id] = decoders.decoder_for(channel.message_encoding, schema)
            msg = cache[schema.id](message.data)
            if channel.topic == "/%s/camera/image" % rover:
                assert msg.encoding == "rgb8" and msg.step == 3 * msg.width, msg.encoding
                assert msg.header.frame_id == "%s/camera_link" % rover, msg.header.frame_id
                stamp = msg.header.stamp.secs * 10**9 + msg.header.stamp.nsecs
                assert stamp == message.log_time, (stamp, message.log_time)
                png = Image.open(os.path.join(png_dir, pngs[counts["images"]])).convert("RGB")
                if png.size == (msg.width, msg.height) and png.tobytes() == bytes(msg.data):
                    counts["matching_pngs"] += 1
                stamps.append(stamp)
                counts["images"] += 1
            elif channel.topic == "/%s/camera/info" % rover:
                assert msg.distortion_model == "plumb_bob" and len(msg.K) == 9
                counts["infos"] += 1
    print(json.dumps(dict(counts, profile=profile, schemas=schemas, stamps_ns=stamps)))


if __name__ == "__main__":
    main()
