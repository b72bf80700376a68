#!/usr/bin/env python3
"""Drives a Swarmie along a path through the swarmcam bridge and saves its camera frames.

Standard library only. Either starts a bridge itself (--swarmcam PATH: runs
`PATH bridge --listen 127.0.0.1:0` and reads the address it prints) or connects to one
(--connect HOST:PORT). The rover starts at --start X,Y,HEADING and drives an arc at --speed m/s
turning --turn deg/s, one frame every --dt seconds; each frame is a `frame` request, its image
is saved as OUT/frame_NNN.png, and a line per frame reports the tags the detection core read.
At the end it prints the robot's tag map. Exits 1 on any error reply.
"""

import argparse
import base64
import json
import math
import os
import socket
import subprocess
import sys


class Bridge:
    """One connection: a JSON request a line, a JSON reply a line."""

    def __init__(self, host, port):
        self.sock = socket.create_connection((host, port), timeout=60)
        self.file = self.sock.makefile("rwb")
        self.next_id = 1

    def call(self, op, **fields):
        request = {"id": self.next_id, "op": op, **fields}
        self.next_id += 1
        self.file.write((json.dumps(request) + "\n").encode())
        self.file.flush()
        line = self.file.readline()
        if not line:
            raise RuntimeError("the bridge closed the connection")
        reply = json.loads(line)
        if reply.get("id") != request["id"]:
            raise RuntimeError(f"reply {reply.get('id')} to request {request['id']}")
        if not reply.get("ok"):
            raise RuntimeError(f"{op}: {reply.get('error')}")
        return reply

    def close(self):
        self.file.close()
        self.sock.close()


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--swarmcam", help="the swarmcam binary: start a bridge")
    where.add_argument("--connect", help="HOST:PORT of a running bridge")
    p.add_argument("--out", required=True, help="folder for the frames")
    p.add_argument("--robot", default="achilles")
    p.add_argument("--frames", type=int, default=10)
    p.add_argument("--start", default="1.308,0,180", help="X,Y,HEADING_DEG")
    p.add_argument("--speed", type=float, default=0.2, help="m/s")
    p.add_argument("--turn", type=float, default=15.0, help="deg/s")
    p.add_argument("--dt", type=float, default=0.5, help="seconds between frames")
    args = p.parse_args()

    server = None
    if args.swarmcam:
        server = subprocess.Popen(
            [args.swarmcam, "bridge", "--listen", "127.0.0.1:0"],
            stdout=subprocess.PIPE,
            text=True,
        )
        first = server.stdout.readline().strip()
        if "listening on" not in first:
            raise SystemExit(f"the bridge did not start: {first!r}")
        host, port = first.rsplit(" ", 1)[1].rsplit(":", 1)
    else:
        host, port = args.connect.rsplit(":", 1)
    os.makedirs(args.out, exist_ok=True)
    bridge = Bridge(host, int(port))
    try:
        info = bridge.call("camera_info")["camera_info"]
        print(f"camera {info['width']}x{info['height']} {info['distortion_model']}")
        x, y, heading = (float(v) for v in args.start.split(","))
        for k in range(args.frames):
            reply = bridge.call(
                "frame",
                robot=args.robot,
                pose={"x_m": x, "y_m": y, "heading_deg": heading},
                speed_mps=args.speed,
                turn_degps=args.turn,
            )
            path = os.path.join(args.out, f"frame_{k:03d}.png")
            with open(path, "wb") as f:
                f.write(base64.b64decode(reply["image_png_base64"]))
            ids = sorted(t["id"] for t in reply["targets"])
            print(f"frame {k}: pose ({x:.3f}, {y:.3f}, {heading:.1f}) {len(ids)} tags {ids} -> {path}")
            # Drive the arc for dt: exact integration of the unicycle.
            w = math.radians(args.turn)
            th = math.radians(heading)
            if abs(w) < 1e-9:
                x += args.speed * args.dt * math.cos(th)
                y += args.speed * args.dt * math.sin(th)
            else:
                x += args.speed / w * (math.sin(th + w * args.dt) - math.sin(th))
                y += args.speed / w * (math.cos(th) - math.cos(th + w * args.dt))
            heading += args.turn * args.dt
        tags = reply["tags_world"] if args.frames else []
        print(f"tag map: {len(tags)} tags")
        for t in tags:
            print(f"  id {t['id']} at ({t['x_m']:.3f}, {t['y_m']:.3f}), {t['sightings']} sightings")
    except RuntimeError as e:
        print(f"drive_rover: error: {e}", file=sys.stderr)
        return 1
    finally:
        bridge.close()
        if server:
            server.terminate()
            server.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
