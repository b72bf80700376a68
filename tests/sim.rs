//! `swarmcam sim` against real ROS 1 (issue 41): a rospy client (`tests/ros/sim_client.py`,
//! under /usr/bin/python3) drives one rover through the world, a killed client and a restarted
//! master, bad options; and, where `../shared/basecode` is, the Swarmathon base code's own
//! `behaviours` nodes driving three rovers through swarmcam's camera.
//!
//! Its own test binary (the simulator paces itself to the wall clock, and the base code's
//! start delay is wall-clock time); the tests here take turns.

mod ros_common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use ros_common::*;
use serde_json::Value;

/// Starts `swarmcam sim` with `args` (and `--summary DIR/summary.json`), its standard error into
/// `DIR/sim.log`.
fn start_sim(port: u16, dir: &Path, args: &[&str]) -> Proc {
    let mut cmd = swarmcam();
    cmd.arg("sim")
        .args(args)
        .arg("--summary")
        .arg(dir.join("summary.json"))
        .stdout(std::fs::File::create(dir.join("sim.out")).expect("sim stdout"))
        .stderr(std::fs::File::create(dir.join("sim.log")).expect("sim log"));
    ros_env(&mut cmd, port, dir);
    Proc::start("swarmcam sim", &mut cmd)
}

/// Runs the rospy client's `scenario` for `rover` and returns what it wrote.
fn client(port: u16, dir: &Path, rover: &str, scenario: &[&str]) -> Value {
    let mut cmd = Command::new("/usr/bin/python3");
    cmd.arg(root().join("tests/ros/sim_client.py"))
        .arg(dir)
        .arg(rover)
        .args(scenario);
    ros_env(&mut cmd, port, dir);
    let status = cmd.status().expect("run tests/ros/sim_client.py");
    assert!(status.success(), "sim_client.py {scenario:?} failed");
    let text = std::fs::read_to_string(dir.join(format!("{}.json", scenario[0])))
        .expect("the client's JSON");
    serde_json::from_str(&text).expect("client JSON")
}

/// Starts the client's endless `drive` scenario in the background.
fn start_driver(port: u16, dir: &Path, rover: &str) -> Proc {
    let mut cmd = Command::new("/usr/bin/python3");
    cmd.arg(root().join("tests/ros/sim_client.py"))
        .arg(dir)
        .arg(rover)
        .arg("drive")
        .stderr(Stdio::null());
    ros_env(&mut cmd, port, dir);
    Proc::start("sim_client.py drive", &mut cmd)
}

fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary JSON")
}

/// Sets /use_sim_time on the master before any client starts (the sim sets it too).
fn use_sim_time(port: u16, dir: &Path) {
    let mut cmd = Command::new("rosparam");
    cmd.args(["set", "/use_sim_time", "true"]);
    ros_env(&mut cmd, port, dir);
    assert!(cmd.status().expect("rosparam").success());
}

/// The centre sonar's true distance to the +x wall (`wall_m` from the centre) of a rover at
/// `(x, y, heading)`: the nearest of its three rays (0 and +-0.478 rad), from 0.15 m ahead.
fn centre_sonar_to_wall(x: f64, y: f64, h: f64, wall_m: f64) -> f64 {
    let (ox, oy) = (x + 0.15 * h.cos(), y + 0.15 * h.sin());
    [-0.478f64, 0.0, 0.478]
        .iter()
        .map(|s| {
            let a = h + s;
            let tx = if a.cos() > 1e-9 {
                (wall_m - ox) / a.cos()
            } else {
                f64::INFINITY
            };
            let ty = if a.sin().abs() > 1e-9 {
                (wall_m * a.sin().signum() - oy) / a.sin()
            } else {
                f64::INFINITY
            };
            tx.min(ty)
        })
        .fold(f64::INFINITY, f64::min)
}

/// One rover, one cube: the client drives onto it (odometry against the kinematics), takes it
/// (the centre sonar sees it raised), carries it onto the plate and lets go (the score goes from
/// 0 to 1), faces a wall (the centre sonar against the analytic distance), and a NaN command is
/// refused with one line while the rover stops.
#[test]
fn a_rospy_client_drives_a_rover_through_the_world() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp_dir("sim-carry");
    let port = free_port();
    let _master = start_master(port, &dir);
    use_sim_time(port, &dir);
    let scene = root().join("tests/data/sim_carry.toml");
    let mut sim = start_sim(
        port,
        &dir,
        &[
            "--rovers",
            "achilles",
            "--scene",
            scene.to_str().unwrap(),
            "--odometry",
            "ideal",
            "--mode",
            "manual",
            "--minutes",
            "1.5",
            "--camera-rate-hz",
            "2",
            "--record",
            dir.join("run.mcap").to_str().unwrap(),
        ],
    );
    let r = client(port, &dir, "achilles", &["carry"]);
    let f = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k} in {r}"));
    // 3 s at 39 PWM: 0.1 m/s by sbridge's conversion; ideal odometry says what the truth did.
    let expect = 0.1 * 3.0;
    assert!((f("truth_moved_m") - expect).abs() < 0.1 * 0.15, "{r}");
    assert!((f("odom_moved_m") - f("truth_moved_m")).abs() < 1e-6, "{r}");
    assert!(f("centre_sonar_lifted_m") < 0.12, "{r}");
    assert_eq!(
        (f("score_before_release"), f("score_after_release")),
        (0.0, 1.0),
        "{r}"
    );
    let w = &r["facing_wall"];
    let (x, y, h) = (f64w(w, "x"), f64w(w, "y"), f64w(w, "heading"));
    let analytic = centre_sonar_to_wall(x, y, h, 2.0);
    // The plugin's noise is 0.005 m; ten readings averaged.
    assert!(
        (f64w(w, "sonar_mean") - analytic).abs() < 0.01,
        "{w} vs {analytic}"
    );
    assert!(f("moved_after_nan_m") < 1e-3, "{r}");
    sim.signal("-INT");
    assert!(sim.wait(Duration::from_secs(20)).success());
    let log = read_to_string(&dir.join("sim.log"));
    let refused: Vec<&str> = log.lines().filter(|l| l.contains("refused")).collect();
    assert_eq!(refused.len(), 1, "{log}");
    assert!(refused[0].contains("driveControl.left NaN"), "{log}");
    let s = summary(&dir);
    let rover = &s["rovers"][0];
    assert_eq!(rover["pickups_tried"], 1, "{s}");
    assert_eq!(rover["cubes_lifted"], 1, "{s}");
    assert_eq!(rover["delivered"], 1, "{s}");
    assert_eq!(s["score"], 1, "{s}");
    assert!(rover["frames"].as_u64().unwrap() > 10, "{s}");
    check_track(rover, 2.0, f64w(&s, "simulated_s"));
    check_releases(rover, 2.0, f64w(&s, "simulated_s"));
    let release = &rover["releases"][0];
    assert!(release["on_zone"].as_bool().unwrap(), "{s}");
    // The zone: the home plate's 1 m square at the centre.
    assert!(
        f64w(release, "x_m").abs() < 0.5 && f64w(release, "y_m").abs() < 0.5,
        "{s}"
    );
    check_recording(&dir.join("run.mcap"), &s);
}

/// A rover's releases in the summary: one for each cube it let go (never more than the pick-ups
/// it tried), in time order within the run, each held a while and at rest inside the walls
/// `half_m` from the centre; as many on the zone as it delivered.
fn check_releases(r: &Value, half_m: f64, simulated_s: f64) {
    let releases = r["releases"].as_array().expect("releases");
    assert!(
        releases.len() as u64 <= r["pickups_tried"].as_u64().unwrap(),
        "{r}"
    );
    let mut last = 0.0;
    for e in releases {
        let (t, held) = (f64w(e, "t_s"), f64w(e, "held_s"));
        assert!(
            t >= last && t <= simulated_s && held > 0.0 && held <= t,
            "{r}"
        );
        assert!(
            f64w(e, "x_m").abs() < half_m && f64w(e, "y_m").abs() < half_m,
            "{r}"
        );
        last = t;
    }
    let on_zone = releases.iter().filter(|e| e["on_zone"] == true).count();
    assert_eq!(on_zone as u64, r["delivered"].as_u64().unwrap(), "{r}");
}

/// A rover's track in the summary: a point every 10 simulated seconds from its start pose to its
/// final one, every point inside the walls `half_m` from the centre, and its chords no longer in
/// all than the distance the world says it drove.
fn check_track(r: &Value, half_m: f64, simulated_s: f64) {
    let track: Vec<[f64; 3]> = serde_json::from_value(r["track"].clone()).expect("track");
    let at = |p: &Value| [f64w(p, "x_m"), f64w(p, "y_m")];
    let near = |a: [f64; 3], b: [f64; 2]| (a[1] - b[0]).hypot(a[2] - b[1]) < 0.01;
    let (first, last) = (track[0], track[track.len() - 1]);
    assert!(first[0] == 0.0 && near(first, at(&r["start_pose"])), "{r}");
    assert!(near(last, at(&r["final_pose"])), "{r}");
    assert!((last[0] - simulated_s).abs() < 0.01, "{r}");
    let mut chords = 0.0;
    for w in track.windows(2) {
        let dt = w[1][0] - w[0][0];
        assert!(dt > 0.0 && dt <= 10.0 + 1e-9, "{r}");
        chords += (w[1][1] - w[0][1]).hypot(w[1][2] - w[0][2]);
    }
    assert_eq!(
        track.len() as f64,
        ((simulated_s - 1e-6) / 10.0).ceil() + 1.0,
        "{r}"
    );
    assert!(
        track
            .iter()
            .all(|p| p[1].abs() < half_m && p[2].abs() < half_m),
        "{r}"
    );
    assert!(
        chords <= f64w(r, "distance_m") + 0.01 * track.len() as f64,
        "{r}"
    );
}

/// The recording, read by Python's MCAP readers: every topic at its rate over the simulated
/// time, /clock growing, and the score's 0 and 1.
fn check_recording(mcap: &Path, s: &Value) {
    let out = Command::new(mcap_python())
        .arg(root().join("tests/ros/read_sim_mcap.py"))
        .arg(mcap)
        .output()
        .expect("run read_sim_mcap.py");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(m["profile"], "ros1", "{m}");
    assert_eq!(m["clock_grows"], true, "{m}");
    let seconds = s["simulated_s"].as_f64().unwrap();
    let count = |t: &str| m["counts"][t].as_f64().unwrap_or(0.0);
    let near = |t: &str, hz: f64| {
        let n = count(t);
        assert!(
            (n - hz * seconds).abs() <= 0.02 * hz * seconds + 2.0,
            "{t}: {n} for {seconds} s: {m}"
        );
    };
    near("/clock", 100.0);
    near("/tf", 100.0);
    near("/achilles/odom/filtered", 10.0);
    near("/achilles/odom/ekf", 10.0);
    near("/achilles/ground_truth", 10.0);
    near("/achilles/imu", 10.0);
    near("/achilles/sonarCenter", 5.0);
    near("/achilles/sonarLeft", 5.0);
    near("/achilles/camera/image", 2.0);
    near("/achilles/targets", 2.0);
    assert_eq!(
        m["schemas"]["/achilles/sonarCenter"], "sensor_msgs/Range",
        "{m}"
    );
    assert_eq!(m["scores"], serde_json::json!(["0", "1"]), "{m}");
}

fn f64w(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"))
}

/// Whether the rover moved over the last `seconds` of simulated time of `track`.
fn moved_in_last(track: &Value, seconds: f64) -> f64 {
    let t = track["track"].as_array().expect("track");
    let last = t.last().expect("a pose");
    let end = last[3].as_f64().unwrap();
    let first = t
        .iter()
        .find(|p| p[3].as_f64().unwrap() >= end - seconds)
        .expect("a pose in the window");
    let d = |k: usize| last[k].as_f64().unwrap() - first[k].as_f64().unwrap();
    d(0).hypot(d(1))
}

/// A client killed mid-drive: the watchdog stops its rover within a second; a new client drives
/// it again. The master killed and started again: the simulator registers anew and goes on, and
/// says so once.
#[test]
fn a_killed_client_and_a_restarted_master_are_survived() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp_dir("sim-restarts");
    let port = free_port();
    let master = start_master(port, &dir);
    use_sim_time(port, &dir);
    let mut sim = start_sim(
        port,
        &dir,
        &[
            "--rovers",
            "ajax",
            "--targets",
            "model",
            "--mode",
            "manual",
            "--minutes",
            "10",
        ],
    );
    let driver = start_driver(port, &dir, "ajax");
    let moving = client(port, &dir, "ajax", &["watch", "3"]);
    assert!(moved_in_last(&moving, 1.0) > 0.1, "{moving}");
    driver.signal("-KILL");
    drop(driver);
    std::thread::sleep(Duration::from_millis(1500));
    let stopped = client(port, &dir, "ajax", &["watch", "2"]);
    assert!(moved_in_last(&stopped, 1.0) < 1e-6, "{stopped}");
    let driver = start_driver(port, &dir, "ajax");
    let again = client(port, &dir, "ajax", &["watch", "3"]);
    assert!(moved_in_last(&again, 1.0) > 0.1, "{again}");
    driver.stop();
    master.stop();
    std::thread::sleep(Duration::from_secs(2));
    let _master = start_master(port, &dir);
    let after = client(port, &dir, "ajax", &["watch", "4"]);
    assert!(!after["track"].as_array().unwrap().is_empty(), "{after}");
    sim.signal("-INT");
    assert!(sim.wait(Duration::from_secs(20)).success());
    let log = read_to_string(&dir.join("sim.log"));
    assert_eq!(log.matches("lost the ROS master").count(), 1, "{log}");
    let s = summary(&dir);
    assert_eq!(s["sessions"], 2, "{s}");
    assert!(
        s["rovers"][0]["watchdog_stops"].as_u64().unwrap() >= 1,
        "{s}"
    );
}

/// `--wall-time`: stamps from the wall clock, no `/clock`, `/use_sim_time` false.
#[test]
fn wall_time_stamps_by_the_wall_clock() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp_dir("sim-wall");
    let port = free_port();
    let _master = start_master(port, &dir);
    let mut sim = start_sim(
        port,
        &dir,
        &[
            "--rovers",
            "hector",
            "--targets",
            "model",
            "--wall-time",
            "--minutes",
            "5",
        ],
    );
    let w = client(port, &dir, "hector", &["watch", "2"]);
    let track = w["track"].as_array().expect("track");
    assert!(track.len() > 5, "{w}");
    for p in track {
        let (stamp, wall) = (p[3].as_f64().unwrap(), p[4].as_f64().unwrap());
        assert!((wall - stamp).abs() < 1.0, "stamp {stamp} read at {wall}");
    }
    let mut get = Command::new("rosparam");
    get.args(["get", "/use_sim_time"]);
    ros_env(&mut get, port, &dir);
    let out = get.output().expect("rosparam get");
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "false");
    let mut topics = Command::new("rostopic");
    topics.arg("list");
    ros_env(&mut topics, port, &dir);
    let list = String::from_utf8_lossy(&topics.output().expect("rostopic list").stdout).to_string();
    assert!(
        list.contains("/hector/odom/filtered") && !list.contains("/clock"),
        "{list}"
    );
    sim.signal("-INT");
    assert!(sim.wait(Duration::from_secs(20)).success());
}

#[test]
fn bad_sim_options_get_one_line() {
    let dir = temp_dir("sim-bad");
    let cases: [(&[&str], &str); 7] = [
        (&["--rovers", "a/b"], "`a/b` is not a ROS name"),
        (&["--rovers", "a,a"], "named twice"),
        (&["--rovers", "a", "--minutes", "-1"], "--minutes -1"),
        (
            &["--rovers", "a", "--real-time-factor", "fast"],
            "--real-time-factor `fast`",
        ),
        (
            &["--rovers", "a", "--camera-rate-hz", "0"],
            "--camera-rate-hz 0",
        ),
        (&["--rovers", "a", "--summary", "x.txt"], "--summary"),
        (
            &["--rovers", "a", "--scene", "/nonexistent/arena.toml"],
            "/nonexistent/arena.toml",
        ),
    ];
    for (args, expect) in cases {
        let out = swarmcam()
            .arg("sim")
            .args(args)
            .current_dir(&dir)
            .env("ROS_MASTER_URI", "http://127.0.0.1:9")
            .output()
            .expect("run swarmcam sim");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// The base code as a team would point swarmcam at it: `../shared/basecode` (CI and developers
/// have it), built under target/basecode/ws.
fn basecode() -> Option<PathBuf> {
    let p = root().join("../shared/basecode");
    if p.join("src/behaviours").is_dir() {
        Some(p)
    } else {
        println!(
            "skipped: {} is missing (the base code's behaviours node); the sim's other tests ran",
            p.display()
        );
        None
    }
}

/// Three of the base code's own `behaviours` nodes, unmodified, and `swarmcam sim` in a 5 m
/// arena indoors for 2.5 simulated minutes: every rover drives, none leaves the arena, the
/// sonars turn them before the walls, the camera's targets reach them, pick-ups are tried and a
/// cube reaches the collection zone (the plate is the official simulator's collection disk:
/// with the 28-tag ring the base code's drop-off never finds itself inside; see docs/sim.md).
#[test]
fn the_base_codes_rovers_search_through_swarmcams_camera() {
    let Some(src) = basecode() else { return };
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let ws = root().join("target/basecode/ws");
    let built = Command::new(root().join("scripts/ensure-basecode-build"))
        .arg(&src)
        .arg(&ws)
        .status()
        .expect("scripts/ensure-basecode-build");
    assert!(
        built.success(),
        "the base code did not build: see {}/build.log",
        ws.display()
    );
    let dir = temp_dir("sim-basecode");
    let port = free_port();
    let _master = start_master(port, &dir);
    use_sim_time(port, &dir);
    let scene = root().join("tests/data/sim_basecode.toml");
    let mut sim = start_sim(
        port,
        &dir,
        &[
            "--rovers",
            "achilles,aeneas,ajax",
            "--scene",
            scene.to_str().unwrap(),
            "--minutes",
            "2.5",
        ],
    );
    let mut nodes = Vec::new();
    for name in ["achilles", "aeneas", "ajax"] {
        let mut cmd = Command::new(ws.join("devel/lib/behaviours/behaviours"));
        cmd.arg(name)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.join(format!("{name}.log"))).expect("log"));
        ros_env(&mut cmd, port, &dir);
        nodes.push(Proc::start("behaviours", &mut cmd));
    }
    assert!(
        sim.wait(Duration::from_secs(400)).success(),
        "{}",
        read_to_string(&dir.join("sim.log"))
    );
    drop(nodes);
    let s = summary(&dir);
    let rovers = s["rovers"].as_array().expect("rovers");
    let tried: u64 = rovers
        .iter()
        .map(|r| r["pickups_tried"].as_u64().unwrap())
        .sum();
    for r in rovers {
        assert!(r["distance_m"].as_f64().unwrap() > 2.0, "{r}");
        assert!(r["drive_commands"].as_u64().unwrap() > 500, "{r}");
        assert!(r["targets"].as_u64().unwrap() > 0, "{r}");
        // The walls stand 1.2 m beyond the starts: the rovers meet them only if the sonars fail.
        assert_eq!(r["wall_collisions"], 0, "{r}");
        let p = &r["final_pose"];
        assert!(
            f64w(p, "x_m").abs() < 2.5 && f64w(p, "y_m").abs() < 2.5,
            "{r}"
        );
        check_track(r, 2.5, f64w(&s, "simulated_s"));
        check_releases(r, 2.5, f64w(&s, "simulated_s"));
    }
    assert!(tried >= 1, "{s}");
    assert!(s["score"].as_u64().unwrap() >= 1, "{s}");
}

/// `scripts/sim-figures table` on three runs written as `run` writes them: each group's mean and
/// sample standard deviation, worked by hand; a summary without its inputs is refused in one
/// line naming the file.
#[test]
fn the_figure_table_gives_each_groups_mean_and_sd() {
    let dir = temp_dir("sim-figures");
    let write = |name: &str, seed: u64, delivered: [u64; 3], score: u64, pace: &str| {
        let rovers: Vec<Value> = delivered
            .iter()
            .map(|&d| {
                serde_json::json!({"delivered": d, "pickups_tried": 2 * d, "cubes_lifted": d,
                                   "drive_commands": 17100})
            })
            .collect();
        // 17,100 commands in the 1,800 s after the start delay: 9.5 a second.
        let s = serde_json::json!({
            "rovers": rovers, "score": score, "real_time_factor": 1.25, "simulated_s": 1830.0,
            "inputs": {"layout": "clustered", "lighting": "indoor", "seed": seed,
                       "targets": "camera", "odometry": "drift", "minutes": 30.0,
                       "real_time_factor": pace},
        });
        std::fs::write(dir.join(format!("{name}.json")), s.to_string()).expect("write");
    };
    // Delivered 6, 9, 12: mean 9, sd 3. Scores 10, 20, 30: mean 20, sd 10.
    write("clustered-indoor-seed0", 0, [1, 2, 3], 10, "max");
    write("clustered-indoor-seed1", 1, [3, 3, 3], 20, "max");
    write("clustered-indoor-seed2", 2, [4, 4, 4], 30, "max");
    // Another pace is another row.
    write("clustered-indoor-seed3-x1", 3, [1, 1, 1], 5, "1");
    let table = |dir: &Path| {
        Command::new(root().join("scripts/sim-figures"))
            .args(["table", "--no-trial", "--runs"])
            .arg(dir)
            .output()
            .expect("run scripts/sim-figures")
    };
    let out = table(&dir);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| clustered"))
        .collect();
    assert_eq!(rows.len(), 2, "{text}");
    assert!(
        rows.iter().any(|r| r.contains("| 1 | 1 (3) | 3.0 | 5.0 |")),
        "{text}"
    );
    let row = rows
        .iter()
        .find(|l| l.contains("| max |"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        row.contains(
            "| max | 3 (0,1,2) | 9.0 ± 3.0 | 20.0 ± 10.0 | 18.0 ± 6.0 | 9.0 ± 3.0 | 1.25 | 9.50 |"
        ),
        "{row}"
    );
    assert!(row.ends_with("| 7.2 |"), "{row}");
    std::fs::write(dir.join("stray.json"), "{}").expect("write");
    let out = table(&dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("stray.json") && err.contains("inputs"),
        "{err}"
    );
}
