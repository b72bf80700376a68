"""The ROS side of swarmcam's ROS tests, under Debian's /usr/bin/python3 (rospy).

`probe.py OUT ROVERS SECONDS [--nan-after S | --sim-clock T0]`: a node that publishes nav_msgs/Odometry for each
rover on /<rover>/ground_truth at 20 Hz (a fixed pose each, set by POSES below; the second
rover drives and turns), and records what swarmcam publishes on /<rover>/camera/image,
/<rover>/camera/info, /<rover>/targets and /tf for SECONDS after the first image: OUT/summary.json
(every message's header, sizes and fields, the tags' ids, arrival times) and
OUT/<rover>_<seq>.rgb (the image bytes of the first few frames). With --nan-after S, rover
0's odometry is NaN from S seconds to S + 1 second after the first image, then good again.
With --sim-clock T0, it also publishes /clock: T0 seconds plus the wall time since it started.
"""
import json
import math
import os
import struct
import sys
import time

import rospy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image
from rospy.msg import AnyMsg

# x, y, heading (deg), speed (m/s), turn (deg/s) of each rover, in the default arena.
POSES = [(0.0, 0.0, 0.0, 0.0, 0.0), (1.3, 4.7, 90.0, 0.1, 10.0)]
KEEP_IMAGES = 3


def odometry(pose, stamp, nan=False):
    x, y, heading, speed, turn = pose
    m = Odometry()
    m.header.stamp = stamp
    m.header.frame_id = "map"
    m.pose.pose.position.x = float("nan") if nan else x
    m.pose.pose.position.y = y
    h = math.radians(heading)
    m.pose.pose.orientation.z = math.sin(h / 2)
    m.pose.pose.orientation.w = math.cos(h / 2)
    m.twist.twist.linear.x = speed
    m.twist.twist.angular.z = math.radians(turn)
    return m


def main():
    out, rovers, seconds = sys.argv[1], sys.argv[2].split(","), float(sys.argv[3])
    flag = sys.argv[4] if len(sys.argv) > 5 else None
    nan_after = float(sys.argv[5]) if flag == "--nan-after" else None
    sim_clock = float(sys.argv[5]) if flag == "--sim-clock" else None
    os.makedirs(out, exist_ok=True)
    rospy.init_node("swarmcam_probe", anonymous=True, disable_signals=True)
    sent = {r: [] for r in rovers}  # (stamp, pose) of each odometry message
    got = {r: {"images": [], "infos": [], "targets": []} for r in rovers}
    first = []

    def on_image(rover):
        def f(m):
            now = time.time()
            if not first:
                first.append(now)
            if now - first[0] > seconds:
                return
            rec = got[rover]["images"]
            rec.append({
                "seq": m.header.seq, "stamp": m.header.stamp.to_nsec(),
                "frame_id": m.header.frame_id, "encoding": m.encoding,
                "width": m.width, "height": m.height, "step": m.step,
                "bytes": len(m.data), "arrived": now,
            })
            if len(rec) <= KEEP_IMAGES:
                with open(os.path.join(out, "%s_%d.rgb" % (rover, m.header.seq)), "wb") as fh:
                    fh.write(m.data)
        return f

    def on_info(rover):
        def f(m):
            got[rover]["infos"].append({
                "seq": m.header.seq, "stamp": m.header.stamp.to_nsec(),
                "frame_id": m.header.frame_id, "width": m.width, "height": m.height,
                "distortion_model": m.distortion_model, "D": list(m.D), "K": list(m.K),
            })
        return f

    def on_targets(rover):
        def f(m):
            # apriltags_ros is not packaged: read the detections by hand from the raw bytes
            # (uint32 count, then per detection int32 id, float64 size, PoseStamped).
            got[rover]["targets"].append({"md5": m._connection_header["md5sum"],
                                          "type": m._connection_header["type"],
                                          "bytes": len(m._buff), "ids": parse_ids(m._buff)})
        return f

    tf = []

    def on_tf(m):
        if len(tf) < 50:
            tf.extend(parse_tf(m._buff))

    subs = [rospy.Subscriber("/tf", AnyMsg, on_tf, queue_size=50)]
    for r in rovers:
        subs.append(rospy.Subscriber("/%s/camera/image" % r, Image, on_image(r), queue_size=20))
        subs.append(rospy.Subscriber("/%s/camera/info" % r, CameraInfo, on_info(r), queue_size=20))
        subs.append(rospy.Subscriber("/%s/targets" % r, AnyMsg, on_targets(r), queue_size=20))
    pubs = [rospy.Publisher("/%s/ground_truth" % r, Odometry, queue_size=10) for r in rovers]
    clock = rospy.Publisher("/clock", Clock, queue_size=10) if sim_clock is not None else None
    start = time.time()
    while True:
        now = time.time()
        if first and now - first[0] > seconds + 0.5:
            break
        if not first and now - start > 60:
            break
        stamp = rospy.Time.from_sec(now)
        if clock is not None:
            clock.publish(Clock(clock=rospy.Time.from_sec(sim_clock + now - start)))
        for i, (r, p) in enumerate(zip(rovers, pubs)):
            nan = (i == 0 and nan_after is not None and first
                   and nan_after <= now - first[0] < nan_after + 1.0)
            pose = POSES[i % len(POSES)]
            p.publish(odometry(pose, stamp, nan))
            if not nan:
                sent[r].append((stamp.to_nsec(), pose))
        time.sleep(0.05)
    summary = {"rovers": rovers, "first": first[0] if first else None, "seconds": seconds,
               "got": got, "poses": {r: POSES[i % len(POSES)] for i, r in enumerate(rovers)},
               "sent": {r: len(v) for r, v in sent.items()}, "tf": tf,
               "sent_stamps": {r: [s for s, _ in v] for r, v in sent.items()}}
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(summary, fh)
    rospy.signal_shutdown("done")


def parse_tf(buff):
    """tf2_msgs/TFMessage from its bytes: each transform's frames, translation, rotation."""
    (n,) = struct.unpack_from("<I", buff, 0)
    off, out = 4, []
    for _ in range(n):
        off += 12  # seq, stamp
        parent, off = read_string(buff, off)
        child, off = read_string(buff, off)
        values = struct.unpack_from("<7d", buff, off)
        off += 56
        out.append({"parent": parent, "child": child, "translation": values[:3],
                    "rotation": values[3:]})
    return out


def read_string(buff, off):
    (n,) = struct.unpack_from("<I", buff, off)
    return buff[off + 4:off + 4 + n].decode(), off + 4 + n


def parse_ids(buff):
    (n,) = struct.unpack_from("<I", buff, 0)
    off, ids = 4, []
    for _ in range(n):
        (tag_id,) = struct.unpack_from("<i", buff, off)
        off += 4 + 8  # id, size
        # PoseStamped: Header (seq, stamp sec, nsec, frame_id string), then 7 float64.
        off += 12
        (flen,) = struct.unpack_from("<I", buff, off)
        off += 4 + flen + 7 * 8
        ids.append(tag_id)
    return ids


if __name__ == "__main__":
    main()
