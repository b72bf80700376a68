"""The ROS soaks of `scripts/soak` (issue 43): `swarmcam sim`, and the `swarmcam ros` camera node,
each with six rovers for --minutes simulated minutes, drivers and camera subscribers coming and
going, and the ROS master restarted --master-restarts times.

The soak itself is not a ROS node: it starts Debian's roscore and the servers, sets
/use_sim_time over the master's XML-RPC API, and runs its clients as processes of their own under
/usr/bin/python3 (rospy imports only there): this file again, as `_driver` and `_viewer`.

- A driver drives one rover (/NAME/driveControl, swarmie_msgs/Skid at 10 Hz; now and then the
  gripper, and now and then a NaN command that must be refused), lives 20 to 120 s of wall time
  and exits, or is killed with SIGKILL; the soak starts another after a pause.
- A viewer subscribes to the camera images of some rovers and to /clock for 15 to 60 s: a frame's
  latency is the wall time from the clock reaching the frame's stamp to the frame's arrival; a
  frame missed is a gap in a rover's stamps of more than one camera period while subscribed.
- At each third of the run (by the simulated time the viewers saw) the master is killed and
  started again; the clients are killed and started again with it (rospy does not register anew
  with a new master; the servers do).
"""

import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
ROS_PYTHON = "/usr/bin/python3"
NAMES = ["ajax", "aeneas", "achilles", "hector", "paris", "priam", "nestor", "helen"]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def percentile(xs, q):
    if not xs:
        return None
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


class Master:
    """Debian's roscore on a port of its own, with /use_sim_time set."""

    def __init__(self, port, out):
        self.port, self.out, self.proc, self.starts = port, out, None, 0

    @property
    def uri(self):
        return f"http://127.0.0.1:{self.port}"

    def start(self):
        self.starts += 1
        log = open(os.path.join(self.out, f"roscore-{self.starts}.log"), "w")
        self.proc = subprocess.Popen(["roscore", "-p", str(self.port)], stdout=log,
                                     stderr=subprocess.STDOUT, start_new_session=True)
        proxy = xmlrpc.client.ServerProxy(self.uri)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                proxy.setParam("/soak", "/use_sim_time", True)
                return
            except OSError:
                time.sleep(0.2)
        raise RuntimeError(f"roscore on port {self.port} did not start (see {log.name})")

    def stop(self):
        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


class Clients:
    """The drivers (one slot a rover) and viewers (--viewers slots), started again as they end."""

    def __init__(self, args, names, env, out, rng):
        self.args, self.names, self.env, self.out, self.rng = args, names, env, out, rng
        self.drivers = {n: None for n in names}
        self.viewers = [None] * args.viewers
        self.next_start = {}
        self.count = 0
        self.reports = []
        self.started = {"drivers": 0, "viewers": 0}
        self.killed = 0

    def spawn(self, role, argv):
        self.count += 1
        log = open(os.path.join(self.out, "clients.log"), "a")
        p = subprocess.Popen([ROS_PYTHON, os.path.join(HERE, "soak_ros.py"), role] + argv,
                             env=self.env, stdout=log, stderr=subprocess.STDOUT)
        self.started[role.strip("_") + "s"] += 1
        return p

    def tick(self):
        now = time.monotonic()
        for n, p in self.drivers.items():
            if p is not None and p.poll() is None:
                # Now and then a driver vanishes: killed mid-drive.
                if self.rng.random() < 0.002:
                    p.kill()
                    self.killed += 1
                continue
            if p is not None:
                self.drivers[n] = None
                self.next_start[("d", n)] = now + self.rng.uniform(0.5, 4.0)
            if now >= self.next_start.get(("d", n), 0):
                seed = self.rng.randrange(1 << 30)
                life = self.rng.uniform(20, 120)
                self.drivers[n] = self.spawn("_driver", [n, str(seed), f"{life:.1f}"])
        for k, p in enumerate(self.viewers):
            if p is not None and p.poll() is None:
                continue
            if p is not None:
                self.viewers[k] = None
                self.collect(p.report)
                self.next_start[("v", k)] = now + self.rng.uniform(0.5, 5.0)
            if now >= self.next_start.get(("v", k), 0):
                watched = self.rng.sample(self.names, self.rng.randint(1, len(self.names)))
                life = self.rng.uniform(15, 60)
                self.count += 1
                report = os.path.join(self.out, f"viewer-{self.count}.json")
                p = self.spawn("_viewer", [report, f"{life:.1f}", str(self.args.rate_hz)] + watched)
                p.report = report
                self.viewers[k] = p

    def collect(self, path):
        try:
            with open(path) as f:
                self.reports.append(json.load(f))
        except (OSError, ValueError):
            self.reports.append({"unreadable": path})

    def stop_all(self):
        for p in list(self.drivers.values()) + self.viewers:
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 10
        for p in list(self.drivers.values()) + self.viewers:
            if p is None:
                continue
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for k, p in enumerate(self.viewers):
            if p is not None:
                self.collect(p.report)
        self.drivers = {n: None for n in self.names}
        self.viewers = [None] * len(self.viewers)

    def simulated_s(self):
        """The latest simulated time a viewer saw."""
        return max((r.get("last_clock_s") or 0 for r in self.reports), default=0)


def start_servers(args, names, env, out, binary):
    """The processes the soak watches: the simulator, and for `ros` the camera node."""
    sim_args = [binary, "sim", "--rovers", ",".join(names), "--minutes", str(args.minutes),
                "--summary", os.path.join(out, "summary.json"), "--mode", "manual",
                "--seed", str(args.seed)]
    servers = {}
    if args.server == "sim":
        sim_args += ["--real-time-factor", args.real_time_factor,
                     "--camera-rate-hz", str(args.rate_hz)]
    else:
        sim_args += ["--real-time-factor", args.real_time_factor, "--targets", "model"]
    servers["sim"] = subprocess.Popen(sim_args, env=env, stdout=open(os.path.join(out, "sim.out"), "w"),
                                      stderr=open(os.path.join(out, "sim.log"), "w"))
    if args.server == "ros":
        servers["ros"] = subprocess.Popen(
            [binary, "ros", "--rovers", ",".join(names), "--rate-hz", str(args.rate_hz)],
            env=env, stdout=open(os.path.join(out, "ros.out"), "w"),
            stderr=open(os.path.join(out, "ros.log"), "w"))
    return servers


def soak_ros(args, binary, fail):
    if not os.path.exists(ROS_PYTHON) or subprocess.run(
            [ROS_PYTHON, "-c", "import rospy"], capture_output=True).returncode != 0:
        fail("rospy does not import under /usr/bin/python3: run scripts/ensure-ros first")
    out = args.out or os.path.join(ROOT, "target", "soak", args.server)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    rng = random.Random(args.seed)
    names = NAMES[:args.rovers]
    master = Master(free_port(), out)
    env = dict(os.environ, ROS_MASTER_URI=master.uri, ROS_HOSTNAME="127.0.0.1",
               ROS_LOG_DIR=os.path.join(out, "roslog"))
    master.start()
    servers = start_servers(args, names, env, out, binary)
    clients = Clients(args, names, env, out, rng)
    memory = {k: [] for k in servers}
    restarts = []
    t0 = time.monotonic()
    last_sample = 0
    while servers["sim"].poll() is None:
        clients.tick()
        now = time.monotonic()
        if now - last_sample >= 2:
            last_sample = now
            for k, p in servers.items():
                mb = rss_mb(p.pid)
                if mb is not None:
                    memory[k].append((round(now - t0, 1), round(mb, 1)))
        due = (len(restarts) + 1) * args.minutes * 60 / (args.master_restarts + 1)
        if len(restarts) < args.master_restarts and clients.simulated_s() >= due:
            clients.stop_all()
            master.stop()
            time.sleep(3)
            master.start()
            restarts.append({"wall_s": round(time.monotonic() - t0, 1),
                             "simulated_s": round(clients.simulated_s(), 1)})
        time.sleep(0.2)
    wall_s = time.monotonic() - t0
    clients.stop_all()
    codes = {"sim": servers["sim"].returncode}
    if "ros" in servers:
        servers["ros"].send_signal(signal.SIGINT)
        try:
            codes["ros"] = servers["ros"].wait(timeout=20)
        except subprocess.TimeoutExpired:
            servers["ros"].kill()
            codes["ros"] = "killed after 20 s"
    master.stop()
    return report(args, names, out, clients, memory, restarts, codes, wall_s)


def log_lines(out, name):
    try:
        with open(os.path.join(out, name)) as f:
            return f.read().splitlines()
    except OSError:
        return []


def error_kind(message):
    """An error's kind: its message up to the first quote, colon or digit."""
    for i, c in enumerate(message):
        if c in "`\"':0123456789(":
            return message[:i].strip() or message[:20]
    return message[:40]


def warning_kinds(lines):
    """A server's standard error lines, counted by kind (after the program's name)."""
    kinds = {}
    for line in lines:
        kind = error_kind(line.split(": ", 1)[1] if ": " in line else line)[:80]
        kinds[kind] = kinds.get(kind, 0) + 1
    return dict(sorted(kinds.items(), key=lambda kv: -kv[1]))


def report(args, names, out, clients, memory, restarts, codes, wall_s):
    lat = [x for r in clients.reports for x in r.get("latencies_s", [])]
    frames_seen = sum(r.get("frames", 0) for r in clients.reports)
    missed = sum(r.get("missed", 0) for r in clients.reports)
    try:
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
    except (OSError, ValueError):
        summary = {}
    servers_log = {k: log_lines(out, f"{k}.log") for k in codes}
    panics = [l for lines in servers_log.values() for l in lines if "panicked" in l]
    simulated = summary.get("simulated_s", 0)
    rendered = sum(r.get("frames", 0) for r in summary.get("rovers", []))
    mem = {k: {"start": v[min(len(v) - 1, 5)][1] if v else None,
               "end": v[-1][1] if v else None,
               "max": max(m for _, m in v) if v else None} for k, v in memory.items()}
    result = {
        "server": args.server, "rovers": len(names), "minutes": args.minutes,
        "real_time_factor": args.real_time_factor, "camera_rate_hz": args.rate_hz,
        "wall_s": round(wall_s, 1), "simulated_s": simulated,
        "sessions": summary.get("sessions"), "master_restarts": restarts,
        "clients_started": clients.started, "drivers_killed": clients.killed,
        "viewer_reports": len(clients.reports),
        "frames_rendered_by_sim": rendered if args.server == "sim" else None,
        "frames_received_by_viewers": frames_seen,
        "frames_missed_by_viewers": missed,
        "latency_s": {"p50": percentile(lat, 0.5), "p99": percentile(lat, 0.99),
                      "max": max(lat) if lat else None},
        "drive_commands": sum(r.get("drive_commands", 0) for r in summary.get("rovers", [])),
        "refused_commands": sum(r.get("refused_commands", 0) for r in summary.get("rovers", [])),
        "watchdog_stops": sum(r.get("watchdog_stops", 0) for r in summary.get("rovers", [])),
        "warnings_by_kind": {k: warning_kinds(v) for k, v in servers_log.items()},
        "rss_mb": mem, "memory_samples": memory,
        "exit_codes": codes, "panics": panics,
    }
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")
    ms = lambda v: "-" if v is None else f"{1000 * v:.0f} ms"
    m = "; ".join(f"{k} {v['start'] or 0:.0f} -> {v['end'] or 0:.0f} MB (max {v['max'] or 0:.0f})"
                  for k, v in mem.items())
    print(f"soak {args.server}: {len(names)} rovers, {simulated:.0f} simulated s in {wall_s:.0f} "
          f"wall s, {len(restarts)} master restarts, sessions {summary.get('sessions')}; "
          f"clients started {clients.started}, {clients.killed} drivers killed; frames: "
          + (f"{rendered} rendered, " if args.server == "sim" else "")
          + f"{frames_seen} received by viewers, {missed} missed; latency p50 "
          f"{ms(result['latency_s']['p50'])}, p99 {ms(result['latency_s']['p99'])}, max "
          f"{ms(result['latency_s']['max'])}; memory {m}; exit {codes}; panics {len(panics)}")
    for k, kinds in result["warnings_by_kind"].items():
        for kind, count in kinds.items():
            print(f"  {k} {count:6d}  {kind}")
    ok = not panics and codes.get("sim") == 0 and codes.get("ros", 0) == 0
    return 0 if ok else 1


# The clients, run as `/usr/bin/python3 scripts/soak_ros.py _driver|_viewer ...`.

def driver(name, seed, seconds):
    import rospy
    from std_msgs.msg import Float32
    sys.path.insert(0, os.path.join(ROOT, "tests", "ros"))
    from sim_client import Skid

    rng = random.Random(int(seed))
    rospy.init_node(f"soak_driver_{name}", anonymous=True, disable_signals=True)
    drive = rospy.Publisher(f"/{name}/driveControl", Skid, queue_size=10)
    finger = rospy.Publisher(f"/{name}/fingerAngle/cmd", Float32, queue_size=10)
    wrist = rospy.Publisher(f"/{name}/wristAngle/cmd", Float32, queue_size=10)
    end = time.monotonic() + float(seconds)
    left = right = 0.0
    change = 0
    while time.monotonic() < end and not rospy.is_shutdown():
        now = time.monotonic()
        if now >= change:
            change = now + rng.uniform(1, 4)
            kind = rng.random()
            if kind < 0.5:
                left = right = rng.uniform(40, 120)
            elif kind < 0.8:
                left = rng.uniform(-120, 120)
                right = -left
            elif kind < 0.97:
                left = right = 0.0
            else:
                # Half a second of NaN commands: each must be refused, the rover stopped.
                left, right = float("nan"), 0.0
                change = now + 0.5
            if rng.random() < 0.3:
                finger.publish(Float32(rng.uniform(0, 1.6)))
                wrist.publish(Float32(rng.uniform(0, 1.2)))
        drive.publish(Skid(left, right))
        time.sleep(0.1)
    rospy.signal_shutdown("done")


def viewer(out, seconds, rate_hz, *names):
    import rospy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image

    period = 1.0 / float(rate_hz)
    clock_wall = {}
    state = {"last_clock_s": None, "frames": 0, "missed": 0, "latencies_s": []}
    last_stamp = {}

    def on_clock(m):
        t = m.clock.to_sec()
        clock_wall[round(t, 6)] = time.monotonic()
        state["last_clock_s"] = t

    def on_image(name):
        def f(m):
            arrived = time.monotonic()
            t = m.header.stamp.to_sec()
            state["frames"] += 1
            at = clock_wall.get(round(t, 6))
            if at is not None:
                state["latencies_s"].append(arrived - at)
            prev = last_stamp.get(name)
            if prev is not None and t - prev > 1.5 * period:
                state["missed"] += int(round((t - prev) / period)) - 1
            last_stamp[name] = t
        return f

    rospy.init_node("soak_viewer", anonymous=True, disable_signals=True)
    rospy.Subscriber("/clock", Clock, on_clock, queue_size=100)
    for n in names:
        rospy.Subscriber(f"/{n}/camera/image", Image, on_image(n), queue_size=10,
                         buff_size=1 << 22)
    end = time.monotonic() + float(seconds)
    try:
        while time.monotonic() < end and not rospy.is_shutdown():
            time.sleep(0.2)
            # Keep the clock's last minute only.
            if len(clock_wall) > 20000:
                for k in sorted(clock_wall)[:10000]:
                    del clock_wall[k]
    except KeyboardInterrupt:
        pass
    state["watched"] = list(names)
    with open(out + ".tmp", "w") as f:
        json.dump(state, f)
    os.replace(out + ".tmp", out)
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    role = sys.argv[1]
    if role == "_driver":
        try:
            driver(*sys.argv[2:])
        except KeyboardInterrupt:
            pass
    elif role == "_viewer":
        viewer(*sys.argv[2:])
    else:
        sys.exit(f"soak_ros.py: {role}: run scripts/soak, not this file")
