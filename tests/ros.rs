//! `swarmcam ros` against real ROS 1 (issue 18): Debian's roscore, rospy (under
//! /usr/bin/python3, `tests/ros/probe.py`), `rosbag record` and `rosbag info`; and the MCAP
//! recordings of `replay` and `dataset` read by Python's `mcap` and `mcap-ros1-support`
//! (`tests/ros/read_mcap.py`). `scripts/ensure-ros` installs ROS; `scripts/ensure-python` the
//! MCAP readers.
//!
//! Its own test binary, so that the node's rate is measured with no other test rendering
//! beside it; the tests here take turns too. Every process is stopped by its PID, on free
//! loopback ports.

mod ros_common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use ros_common::*;
use serde_json::Value;

/// Starts `swarmcam ros` with `args`, its standard error into `log`.
fn start_node(port: u16, home: &Path, args: &[&str], log: &Path) -> Proc {
    let mut cmd = swarmcam();
    cmd.arg("ros")
        .args(args)
        .stdout(std::fs::File::create(log.with_extension("out")).expect("node stdout"))
        .stderr(std::fs::File::create(log).expect("node log"));
    ros_env(&mut cmd, port, home);
    Proc::start("swarmcam ros", &mut cmd)
}

/// Runs the rospy probe: odometry for `rovers`, and what comes back for `seconds`.
fn probe(port: u16, home: &Path, out: &Path, rovers: &str, seconds: f64, extra: &[&str]) -> Value {
    let mut cmd = Command::new("/usr/bin/python3");
    cmd.arg(root().join("tests/ros/probe.py"))
        .arg(out)
        .arg(rovers)
        .arg(seconds.to_string())
        .args(extra);
    ros_env(&mut cmd, port, home);
    let status = cmd
        .status()
        .expect("run /usr/bin/python3 tests/ros/probe.py");
    assert!(status.success(), "probe.py failed");
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary JSON")
}

/// Runs `cmd` and fails the test, with its standard error, unless it succeeds.
fn succeed(cmd: &mut Command) {
    let out = cmd.output().expect("run swarmcam");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// What `swarmcam render` writes for rover `pose` = [x, y, heading, speed, turn] and `seed`:
/// the RGB bytes and the labels.
fn render_like_the_cli(dir: &Path, pose: &Value, seed: u64, name: &str) -> (Vec<u8>, Value) {
    let png = dir.join(format!("{name}.png"));
    let labels = dir.join(format!("{name}.json"));
    let p: Vec<f64> = pose.as_array().expect("pose").iter().map(f).collect();
    succeed(
        swarmcam()
            .args(["render", "--pose", &format!("{},{},{}", p[0], p[1], p[2])])
            .args(["--speed", &p[3].to_string(), "--turn", &p[4].to_string()])
            .args(["--seed", &seed.to_string(), "--lighting", "indoor"])
            .arg("--out")
            .arg(&png)
            .arg("--labels")
            .arg(&labels),
    );
    let rgb = image::open(&png).expect("PNG").to_rgb8().into_raw();
    let labels = serde_json::from_str(&std::fs::read_to_string(&labels).expect("labels"))
        .expect("labels JSON");
    (rgb, labels)
}

#[test]
fn the_node_serves_two_rovers_as_the_cli_renders_them() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp_dir("serve");
    let port = free_port();
    let master = start_master(port, &dir);
    let log = dir.join("node.log");
    let mut node = start_node(
        port,
        &dir,
        // Indoors, as the report's runs: in the default arena's sun the webcam washes the tags
        // out (its Fig. 7), and a frame may show none to detect.
        &[
            "--rovers",
            "a,b",
            "--rate-hz",
            "5",
            "--publish-tf",
            "--lighting",
            "indoor",
        ],
        &log,
    );
    // rosbag records the node's topics while the probe drives.
    let bag = dir.join("run.bag");
    let mut rec = Command::new("rosbag");
    rec.args(["record", "-O"])
        .arg(&bag)
        .args([
            "/a/camera/image",
            "/a/camera/info",
            "/a/targets",
            "/b/camera/image",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    ros_env(&mut rec, port, &dir);
    let recorder = Proc::start("rosbag record", &mut rec);
    // Rover a's odometry is NaN for a second in the middle: skipped, then served again.
    let s = probe(
        port,
        &dir,
        &dir.join("probe"),
        "a,b",
        6.0,
        &["--nan-after", "2"],
    );
    recorder.signal("-INT");
    let mut recorder = recorder;
    recorder.wait(Duration::from_secs(20));
    assert!(node.alive(), "the node died: {}", read_to_string(&log));
    node.signal("-INT");
    let status = node.wait(Duration::from_secs(20));
    assert!(
        status.success(),
        "node exit {status}: {}",
        read_to_string(&log)
    );
    master.stop();

    let log_text = read_to_string(&log);
    let warnings: Vec<&str> = log_text
        .lines()
        .filter(|l| l.contains("skipped odometry of a"))
        .collect();
    assert_eq!(
        warnings.len(),
        1,
        "one warning for a's NaN second: {log_text}"
    );
    assert!(
        warnings[0].contains("pose.position.x is NaN"),
        "{}",
        warnings[0]
    );
    let closing = read_to_string(&log.with_extension("out"));
    assert!(closing.starts_with("ros: stopped after"), "{closing}");

    for (i, rover) in ["a", "b"].iter().enumerate() {
        check_rover(&s, &dir, rover, i);
    }
    // Home plate tags ahead of a, resource cubes (id 0) ahead of b.
    assert!(got_targets(&s, "a").contains(&256));
    assert!(got_targets(&s, "b").contains(&0));

    check_camera_tf(&s);
    check_bag(&bag);
    std::fs::remove_dir_all(&dir).ok();
}

/// One rover's images, camera infos and targets in the probe's summary `s`: layout, frames,
/// stamps, the rate, the bytes of `swarmcam render` and the labelled tags.
fn check_rover(s: &Value, dir: &Path, rover: &str, i: usize) {
    let got = &s["got"][rover];
    let images = got["images"].as_array().expect("images");
    assert!(
        images.len() >= 20,
        "{rover}: {} images in 6 s",
        images.len()
    );
    let sent: Vec<u64> = s["sent_stamps"][rover]
        .as_array()
        .expect("stamps")
        .iter()
        .map(|v| v.as_u64().expect("stamp"))
        .collect();
    let infos = got["infos"].as_array().expect("infos");
    for im in images {
        assert_eq!(im["encoding"], "rgb8");
        assert_eq!(
            (im["width"].as_u64(), im["height"].as_u64()),
            (Some(320), Some(240))
        );
        assert_eq!(im["step"].as_u64(), Some(960));
        assert_eq!(im["bytes"].as_u64(), Some(320 * 240 * 3));
        assert_eq!(im["frame_id"], format!("{rover}/camera_link"));
        let stamp = im["stamp"].as_u64().expect("stamp");
        assert!(
            sent.contains(&stamp),
            "{rover}: stamp {stamp} is no odometry's"
        );
        // Its camera info has the same stamp and frame.
        let info = infos
            .iter()
            .find(|c| c["seq"] == im["seq"])
            .unwrap_or_else(|| panic!("{rover}: no camera info for seq {}", im["seq"]));
        assert_eq!(info["stamp"].as_u64(), Some(stamp));
        assert_eq!(info["frame_id"], im["frame_id"]);
    }
    let info = &infos[0];
    assert_eq!(info["distortion_model"], "plumb_bob");
    assert_eq!(info["D"].as_array().map(Vec::len), Some(5));
    // The rate: arrivals over the window, never 10 % over 5 Hz; under only where the machine
    // cannot render the two rovers' 10 frames a second (4.1 Hz was seen with two camera-in-
    // the-loop trials running beside the tests on 2 cores), so at least 3 Hz.
    let t: Vec<f64> = images.iter().map(|im| f(&im["arrived"])).collect();
    let rate = (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]);
    assert!(
        (3.0..=5.5).contains(&rate),
        "{rover}: {rate:.2} images/s at --rate-hz 5"
    );

    // Byte for byte what `swarmcam render` writes for the pose, motion and seed; the
    // targets are labelled tags.
    let pose = &s["poses"][rover];
    let mut checked = 0;
    for im in images.iter().take(3) {
        let seq = im["seq"].as_u64().expect("seq");
        let seed = seq * 2 + i as u64;
        let got = std::fs::read(dir.join("probe").join(format!("{rover}_{seq}.rgb")))
            .expect("kept image");
        let (want, labels) = render_like_the_cli(dir, pose, seed, &format!("{rover}_{seq}"));
        assert!(
            got == want,
            "{rover} seq {seq}: the image differs from swarmcam render"
        );
        let labelled: Vec<u64> = labels["tags"]
            .as_array()
            .expect("tags")
            .iter()
            .map(|t| t["id"].as_u64().expect("id"))
            .collect();
        let targets = got_targets(s, rover);
        assert!(!targets.is_empty(), "{rover}: no tags detected");
        for id in &targets {
            assert!(
                labelled.contains(id),
                "{rover}: target {id} not among {labelled:?}"
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 3);
    let t = &got["targets"][0];
    assert_eq!(t["type"], "apriltags_ros/AprilTagDetectionArray");
    assert_eq!(t["md5"], "93c0a301ed9e6633dc34b8117d49ebd4");
}

/// The camera's transform on /tf: the lens 0.195 m up, the optical axis pitched down.
fn check_camera_tf(s: &Value) {
    let tf = s["tf"].as_array().expect("tf");
    let t = tf
        .iter()
        .find(|t| t["parent"] == "b/base_link")
        .expect("b's transform on /tf");
    assert_eq!(t["child"], "b/camera_link");
    let camera = swarmcam_core::CameraModel::preset("swarmie").expect("camera");
    let tr: Vec<f64> = t["translation"]
        .as_array()
        .expect("xyz")
        .iter()
        .map(f)
        .collect();
    let m = &camera.mount;
    assert!((tr[0] - m.forward_m).abs() < 1e-12 && (tr[1] - m.left_m).abs() < 1e-12);
    assert!((tr[2] - 0.195).abs() < 1e-9, "lens height {}", tr[2]);
    let q: Vec<f64> = t["rotation"]
        .as_array()
        .expect("xyzw")
        .iter()
        .map(f)
        .collect();
    let q = glam::DQuat::from_xyzw(q[0], q[1], q[2], q[3]);
    let axis = q * glam::DVec3::Z;
    let p = m.pitch_rad;
    assert!(
        (axis - glam::DVec3::new(p.cos(), 0.0, -p.sin())).length() < 1e-9,
        "{axis}"
    );
}

/// The bag, by ROS's own `rosbag info`: every recorded topic with its type and messages.
fn check_bag(bag: &Path) {
    let info = Command::new("rosbag")
        .args(["info"])
        .arg(bag)
        .output()
        .expect("rosbag info");
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&info.stderr)
    );
    for (topic, kind) in [
        ("/a/camera/image", "sensor_msgs/Image"),
        ("/a/camera/info", "sensor_msgs/CameraInfo"),
        ("/a/targets", "apriltags_ros/AprilTagDetectionArray"),
        ("/b/camera/image", "sensor_msgs/Image"),
    ] {
        let line = text
            .lines()
            .find(|l| l.contains(topic) && !l.contains(&format!("{topic}/")))
            .unwrap_or_else(|| panic!("{topic} not in rosbag info:\n{text}"));
        let count: u64 = line
            .split_whitespace()
            .find_map(|w| w.parse().ok())
            .unwrap_or(0);
        assert!(count >= 5, "{topic}: {line}");
        assert!(line.contains(kind), "{line}");
    }
}

/// Every tag id in a rover's targets.
fn got_targets(s: &Value, rover: &str) -> Vec<u64> {
    let mut ids: Vec<u64> = s["got"][rover]["targets"]
        .as_array()
        .expect("targets")
        .iter()
        .flat_map(|t| t["ids"].as_array().cloned().unwrap_or_default())
        .map(|v| v.as_u64().expect("id"))
        .collect();
    ids.sort_unstable();
    ids.dedup();
    ids
}

#[test]
fn the_node_waits_for_the_master_and_comes_back_after_a_restart() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp_dir("restart");
    let port = free_port();
    let log = dir.join("node.log");
    // No master yet: the node says so and waits.
    let mut node = start_node(port, &dir, &["--rovers", "a", "--rate-hz", "5"], &log);
    std::thread::sleep(Duration::from_secs(3));
    assert!(node.alive(), "{}", read_to_string(&log));
    assert!(
        read_to_string(&log).contains(&format!(
            "cannot reach the ROS master at http://127.0.0.1:{port}"
        )),
        "{}",
        read_to_string(&log)
    );
    let master = start_master(port, &dir);
    let s = probe(port, &dir, &dir.join("before"), "a", 2.0, &[]);
    assert!(s["got"]["a"]["images"].as_array().map_or(0, Vec::len) >= 5);
    // The master goes away: the node says so and keeps running.
    master.stop();
    std::thread::sleep(Duration::from_secs(3));
    assert!(node.alive(), "{}", read_to_string(&log));
    assert!(
        read_to_string(&log).contains("lost the ROS master"),
        "{}",
        read_to_string(&log)
    );
    // A new master knows nothing of the node: it registers again, and a new subscriber
    // gets images.
    let master = start_master(port, &dir);
    let s = probe(port, &dir, &dir.join("after"), "a", 2.0, &[]);
    let images = s["got"]["a"]["images"].as_array().map_or(0, Vec::len);
    assert!(
        images >= 5,
        "{images} images after the restart: {}",
        read_to_string(&log)
    );
    node.signal("-TERM");
    let status = node.wait(Duration::from_secs(20));
    assert!(
        status.success(),
        "exit {status} on SIGTERM: {}",
        read_to_string(&log)
    );
    let closing = read_to_string(&log.with_extension("out"));
    assert!(closing.contains("2 registration(s)"), "{closing}");
    master.stop();
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn under_sim_time_the_node_stamps_by_the_clock() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp_dir("sim-time");
    let port = free_port();
    let master = start_master(port, &dir);
    let mut set = Command::new("/usr/bin/python3");
    set.args([
        "-c",
        "import rosgraph; rosgraph.Master('/swarmcam_test').setParam('/use_sim_time', True)",
    ]);
    ros_env(&mut set, port, &dir);
    assert!(set.status().expect("set /use_sim_time").success());
    let log = dir.join("node.log");
    // Rover c never gets odometry: it publishes nothing.
    let mut node = start_node(port, &dir, &["--rovers", "a,c", "--rate-hz", "5"], &log);
    let s = probe(
        port,
        &dir,
        &dir.join("probe"),
        "a",
        2.0,
        &["--sim-clock", "1000"],
    );
    node.signal("-INT");
    assert!(
        node.wait(Duration::from_secs(20)).success(),
        "{}",
        read_to_string(&log)
    );
    master.stop();
    assert!(
        read_to_string(&log).contains("stamped by /clock"),
        "{}",
        read_to_string(&log)
    );
    let closing = read_to_string(&log.with_extension("out"));
    assert!(closing.contains(", c 0;"), "{closing}");
    let images = s["got"]["a"]["images"].as_array().expect("images");
    assert!(images.len() >= 5, "{} images", images.len());
    for im in images {
        // The simulated clock (1000 s and a few), not the odometry's wall-clock stamps.
        let t = im["stamp"].as_u64().expect("stamp") as f64 * 1e-9;
        assert!(
            (1000.0..1100.0).contains(&t),
            "stamp {t} s is not the clock's"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn roslaunch_starts_the_node_with_its_remaps() {
    // docs/ros.md's launch snippet: a package on ROS_PACKAGE_PATH holding the binary, the node
    // started by roslaunch (which also starts the master), its topics remapped.
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp_dir("launch");
    let pkg = dir.join("pkgs/swarmcam_launch");
    std::fs::create_dir_all(&pkg).expect("package folder");
    std::fs::write(
        pkg.join("package.xml"),
        "<?xml version=\"1.0\"?>\n<package format=\"2\"><name>swarmcam_launch</name>\
         <version>0.1.0</version><description>swarmcam</description>\
         <maintainer email=\"swarmcam@example.org\">swarmcam</maintainer>\
         <license>MIT</license></package>\n",
    )
    .expect("package.xml");
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_swarmcam"), pkg.join("swarmcam"))
        .expect("link the binary");
    // Rover a's camera, its odometry and its topics moved under b's names.
    let launch = dir.join("swarmcam.launch");
    std::fs::write(
        &launch,
        r#"<launch>
  <node name="swarmcam" pkg="swarmcam_launch" type="swarmcam" output="screen"
        args="ros --rovers a --rate-hz 5">
    <remap from="/a/ground_truth" to="/b/ground_truth"/>
    <remap from="/a/camera/image" to="/b/camera/image"/>
    <remap from="/a/camera/info" to="/b/camera/info"/>
    <remap from="/a/targets" to="/b/targets"/>
  </node>
</launch>
"#,
    )
    .expect("launch file");
    let port = free_port();
    let mut cmd = Command::new("roslaunch");
    cmd.args(["-p", &port.to_string()])
        .arg(&launch)
        .env("ROS_PACKAGE_PATH", dir.join("pkgs"))
        .stdout(std::fs::File::create(dir.join("roslaunch.log")).expect("log"))
        .stderr(Stdio::null());
    ros_env(&mut cmd, port, &dir);
    let launched = Proc::start("roslaunch", &mut cmd);
    let s = probe(port, &dir, &dir.join("probe"), "b", 2.0, &[]);
    launched.stop();
    let log = read_to_string(&dir.join("roslaunch.log"));
    let images = s["got"]["b"]["images"].as_array().expect("images");
    assert!(
        images.len() >= 5,
        "{} images through the remaps: {log}",
        images.len()
    );
    // They are rover a's camera: its frame id.
    assert_eq!(images[0]["frame_id"], "a/camera_link");
    assert!(!s["got"]["b"]["infos"].as_array().expect("infos").is_empty());
    assert!(log.contains("ros: stopped after"), "{log}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_node_arguments_get_one_line() {
    for (args, want) in [
        (vec!["--rovers", "a/b"], "`a/b` is not a ROS name"),
        (vec!["--rovers", "a", "--rate-hz", "0"], "--rate-hz 0"),
        (vec!["--rovers", "a,b", "--pose-topic", "/odom"], "{rover}"),
        (
            vec!["--rovers", "a", "--jpeg-quality", "0"],
            "`--jpeg-quality` = 0",
        ),
        (
            vec!["--rovers", "a", "stray"],
            "`stray`: not an option or a ROS remapping",
        ),
    ] {
        let out = swarmcam()
            .arg("ros")
            .args(&args)
            .output()
            .expect("swarmcam ros");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| !l.contains("XDG_RUNTIME_DIR"))
            .collect();
        assert_eq!(lines.len(), 1, "{args:?}: {err}");
        assert!(lines[0].contains(want), "{args:?}: {err}");
    }
}

/// The Python with `mcap` and `mcap-ros1-support`.
/// Decodes `mcap` with Python's readers and compares its images with the PNGs in `pngs`
/// (`read_mcap.py` prints a JSON summary).
fn read_mcap(mcap: &Path, pngs: &Path, rover: &str) -> Value {
    let out = Command::new(mcap_python())
        .arg(root().join("tests/ros/read_mcap.py"))
        .arg(mcap)
        .arg(pngs)
        .arg(rover)
        .output()
        .expect("read_mcap.py");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("read_mcap.py's JSON")
}

#[test]
fn replay_writes_an_mcap_that_python_decodes_to_its_pngs() {
    let dir = temp_dir("replay-mcap");
    let traj = dir.join("t.csv");
    std::fs::write(&traj, "t,x,y,heading\n0,0,0,0\n1,0.2,0,10\n").expect("trajectory");
    let mcap = dir.join("run.mcap");
    succeed(
        swarmcam()
            .args(["replay", "--trajectory"])
            .arg(&traj)
            .arg("--out")
            .arg(dir.join("frames"))
            .arg("--mcap")
            .arg(&mcap)
            .args(["--fps", "4", "--rover", "achilles"]),
    );
    let s = read_mcap(&mcap, &dir.join("frames"), "achilles");
    assert_eq!(s["profile"], "ros1");
    assert_eq!(s["images"].as_u64(), Some(5), "{s}");
    assert_eq!(s["infos"].as_u64(), Some(5));
    assert_eq!(s["labels"].as_u64(), Some(5));
    assert_eq!(s["matching_pngs"].as_u64(), Some(5), "{s}");
    assert_eq!(
        s["schemas"]["/achilles/camera/image"],
        "ros1msg sensor_msgs/Image"
    );
    assert_eq!(
        s["schemas"]["/achilles/camera/labels"],
        "jsonschema swarmcam/FrameLabels"
    );
    // The stamps are the trajectory's times at 4 frames a second.
    assert_eq!(
        s["stamps_ns"],
        serde_json::json!([0, 250000000, 500000000, 750000000, 1000000000])
    );

    // Only an MCAP (no --out); a bad path leaves nothing.
    let only = dir.join("only.mcap");
    succeed(
        swarmcam()
            .args(["replay", "--trajectory"])
            .arg(&traj)
            .arg("--mcap")
            .arg(&only),
    );
    assert!(std::fs::metadata(&only)
        .map(|m| m.len() > 0)
        .unwrap_or(false));
    let out = swarmcam()
        .args(["replay", "--trajectory"])
        .arg(&traj)
        .arg("--mcap")
        .arg(dir.join("run.png"))
        .output()
        .expect("replay");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--mcap"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn dataset_writes_an_mcap_of_its_frames() {
    let dir = temp_dir("dataset-mcap");
    let out = swarmcam()
        .args([
            "dataset", "--count", "3", "--jobs", "1", "--quiet", "--mcap", "--out",
        ])
        .arg(dir.join("ds"))
        .output()
        .expect("dataset");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = read_mcap(
        &dir.join("ds/frames.mcap"),
        &dir.join("ds/images"),
        "swarmie",
    );
    assert_eq!(s["images"].as_u64(), Some(3), "{s}");
    assert_eq!(s["matching_pngs"].as_u64(), Some(3), "{s}");
    assert_eq!(s["labels"].as_u64(), Some(3));
    std::fs::remove_dir_all(&dir).ok();
}
