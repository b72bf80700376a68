"""A rospy client of `swarmcam sim` for its tests, under Debian's /usr/bin/python3.

`sim_client.py OUT ROVER SCENARIO`, SCENARIO one of:
- `carry`: drives ROVER by /ROVER/driveControl and its gripper by /ROVER/fingerAngle/cmd and
  /ROVER/wristAngle/cmd, on simulated time: forward at 0.1 m/s onto the cube ahead (odometry
  against the kinematics), closes the fingers on it and lifts it (the centre sonar sees it),
  carries it onto the collection zone and lets go (the score goes up), turns to face the +x wall
  (the centre sonar against the analytic distance), then sends a NaN command (the rover stops).
- `drive`: forward at 0.2 m/s until killed.
- `watch SECONDS`: records /ROVER/ground_truth for SECONDS of wall time (x, y, yaw, stamp, and
  the wall time it was read).
Writes OUT/SCENARIO.json with what it measured.

swarmie_msgs/Skid is defined here from its .msg (two float32): rospy has no generated
package for it without a catkin build, and the sum must match the simulator's.
"""
import json
import math
import struct
import sys
import time

import genpy
import rospy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Range
from std_msgs.msg import Float32, String


class Skid(genpy.Message):
    _md5sum = "3a927990ab5d5c3d628e2d52b8533e52"
    _type = "swarmie_msgs/Skid"
    _has_header = False
    _full_text = "float32 left\nfloat32 right\n"
    __slots__ = ["left", "right"]
    _slot_types = ["float32", "float32"]

    def __init__(self, left=0.0, right=0.0):
        self.left, self.right = left, right

    def serialize(self, buff):
        buff.write(struct.pack("<ff", self.left, self.right))

    def deserialize(self, s):
        self.left, self.right = struct.unpack("<ff", s[:8])
        return self


def yaw(q):
    return 2.0 * math.atan2(q.z, q.w)


class Rover:
    def __init__(self, name):
        self.name = name
        self.latest = {}
        self.score = []
        for topic, kind in [("odom/filtered", Odometry), ("ground_truth", Odometry),
                            ("sonarCenter", Range)]:
            rospy.Subscriber("/%s/%s" % (name, topic), kind, self.keep(topic))
        rospy.Subscriber("/collectionZone/score", String, lambda m: self.score.append(int(m.data)))
        self.drive = rospy.Publisher("/%s/driveControl" % name, Skid, queue_size=10)
        self.finger = rospy.Publisher("/%s/fingerAngle/cmd" % name, Float32, queue_size=1, latch=True)
        self.wrist = rospy.Publisher("/%s/wristAngle/cmd" % name, Float32, queue_size=1, latch=True)

    def keep(self, topic):
        def f(m):
            self.latest[topic] = m
        return f

    def wait_for(self, topic):
        while topic not in self.latest and not rospy.is_shutdown():
            time.sleep(0.01)
        return self.latest[topic]

    def hold(self, left, right, seconds):
        """Sends (left, right) at 10 Hz of simulated time for `seconds` simulated seconds."""
        end = rospy.get_time() + seconds
        rate = rospy.Rate(10)
        while rospy.get_time() < end and not rospy.is_shutdown():
            self.drive.publish(Skid(left, right))
            rate.sleep()

    def pose(self, topic):
        m = self.wait_for(topic)
        p = m.pose.pose
        return [p.position.x, p.position.y, yaw(p.orientation), m.header.stamp.to_sec()]


def carry(r, out):
    res = {}
    r.wait_for("odom/filtered")
    r.wait_for("ground_truth")
    r.wrist.publish(Float32(1.25))
    r.finger.publish(Float32(math.pi / 2))
    r.hold(0, 0, 1.0)
    a, ta = r.pose("odom/filtered"), r.pose("ground_truth")
    r.hold(39, 39, 3.0)
    r.hold(0, 0, 0.5)
    b, tb = r.pose("odom/filtered"), r.pose("ground_truth")
    res["odom_moved_m"] = math.hypot(b[0] - a[0], b[1] - a[1])
    res["truth_moved_m"] = math.hypot(tb[0] - ta[0], tb[1] - ta[1])
    res["commanded_mps"] = 39.0 / 390.0
    res["truth_heading_rad"] = tb[2]
    r.finger.publish(Float32(0.0))
    r.hold(0, 0, 1.0)
    r.wrist.publish(Float32(0.0))
    r.hold(0, 0, 1.5)
    res["centre_sonar_lifted_m"] = r.wait_for("sonarCenter").range
    r.hold(78, 78, 4.0)
    r.hold(0, 0, 0.5)
    res["score_before_release"] = r.score[-1] if r.score else None
    r.finger.publish(Float32(math.pi / 2))
    r.hold(0, 0, 1.5)
    res["score_after_release"] = r.score[-1] if r.score else None
    # Back out, then turn on the spot to face +x (heading 0).
    r.hold(-78, -78, 2.0)
    for _ in range(400):
        h = r.pose("ground_truth")[2]
        if abs(math.atan2(math.sin(h), math.cos(h))) < 0.02:
            break
        r.hold(-30, 30, 0.1)
    r.hold(0, 0, 1.0)
    x, y, h, _ = r.pose("ground_truth")
    sonar = []
    for _ in range(10):
        before = r.latest.get("sonarCenter")
        while r.latest.get("sonarCenter") is before:
            time.sleep(0.01)
        sonar.append(r.latest["sonarCenter"].range)
    res["facing_wall"] = {"x": x, "y": y, "heading": h, "sonar_mean": sum(sonar) / len(sonar)}
    # A NaN command: refused, and the rover stops.
    r.hold(78, 78, 0.5)
    r.hold(float("nan"), 78, 0.5)
    c = r.pose("ground_truth")
    r.hold(0, 0, 0.0)
    time.sleep(0.3)
    d = r.pose("ground_truth")
    res["moved_after_nan_m"] = math.hypot(d[0] - c[0], d[1] - c[1])
    return res


def watch(r, seconds):
    track = []
    end = time.time() + seconds
    while time.time() < end:
        p = r.pose("ground_truth")
        if not track or track[-1][3] != p[3]:
            track.append(p + [time.time()])
        time.sleep(0.05)
    return {"track": track}


def main():
    out, name, scenario = sys.argv[1], sys.argv[2], sys.argv[3]
    rospy.init_node("sim_client_" + scenario, anonymous=True, disable_signals=True)
    r = Rover(name)
    time.sleep(0.5)
    if scenario == "carry":
        res = carry(r, out)
    elif scenario == "drive":
        r.wait_for("ground_truth")
        while not rospy.is_shutdown():
            r.hold(78, 78, 1.0)
        return
    else:
        res = watch(r, float(sys.argv[4]))
    with open("%s/%s.json" % (out, scenario), "w") as f:
        json.dump(res, f, indent=1)
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
