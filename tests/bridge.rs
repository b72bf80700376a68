//! `swarmcam bridge` against a real server on loopback (issue 6): protocol round trips, bad
//! lines, a client that disconnects mid-request, eight concurrent clients with their own robots,
//! standard input and output, and the Python example client; and replay (issue 6). Trials and
//! the visibility model are in `trials`.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};

use base64::Engine;
use serde_json::{json, Value};

/// A bridge listening on a free loopback port.
struct Server {
    child: Child,
    addr: String,
}

impl Server {
    fn start() -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
            .args(["bridge", "--listen", "127.0.0.1:0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start the bridge");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr = line
            .trim()
            .rsplit(' ')
            .next()
            .expect("an address")
            .to_string();
        assert!(line.contains("listening on 127.0.0.1:"), "{line}");
        Server { child, addr }
    }

    fn connect(&self) -> Client {
        let s = TcpStream::connect(&self.addr).unwrap();
        Client {
            reader: BufReader::new(s.try_clone().unwrap()),
            writer: s,
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

struct Client {
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

impl Client {
    fn send_raw(&mut self, line: &[u8]) -> Value {
        self.writer.write_all(line).unwrap();
        self.writer.write_all(b"\n").unwrap();
        let mut reply = String::new();
        self.reader.read_line(&mut reply).unwrap();
        serde_json::from_str(&reply).unwrap_or_else(|e| panic!("{e}: {reply}"))
    }

    fn call(&mut self, request: Value) -> Value {
        self.send_raw(request.to_string().as_bytes())
    }
}

fn frame(id: u64, robot: &str, x: f64, y: f64, heading: f64) -> Value {
    json!({"id": id, "op": "frame", "robot": robot,
           "pose": {"x_m": x, "y_m": y, "heading_deg": heading}, "speed_mps": 0.0, "turn_degps": 0.0})
}

/// One cube 0.45 m ahead of a rover at the origin facing +x, indoors.
const ONE_CUBE: &str = "[[cube]]\nposition_m = [0.55, 0.0]\n";

#[test]
fn issue_6_protocol_round_trips_and_bad_lines() {
    let server = Server::start();
    let mut c = server.connect();
    let info = c.call(json!({"id": "info", "op": "camera_info"}));
    assert_eq!(
        (info["id"].as_str(), info["ok"].as_bool()),
        (Some("info"), Some(true))
    );
    assert_eq!(info["camera_info"]["width"], 320);
    assert_eq!(info["camera_info"]["distortion_model"], "plumb_bob");
    assert_eq!(info["camera_info"]["K"].as_array().unwrap().len(), 9);

    let loaded = c.call(json!({"id": 1, "op": "load_scene", "scene": ONE_CUBE}));
    assert_eq!(loaded["cubes"], 1, "{loaded}");
    let r = c.call(frame(2, "achilles", 0.0, 0.0, 0.0));
    assert_eq!(
        (r["id"].as_u64(), r["ok"].as_bool()),
        (Some(2), Some(true)),
        "{r}"
    );
    let png = base64::engine::general_purpose::STANDARD
        .decode(r["image_png_base64"].as_str().unwrap())
        .unwrap();
    let img = image::load_from_memory(&png).unwrap();
    assert_eq!((img.width(), img.height()), (320, 240));
    let targets = r["targets"].as_array().unwrap();
    assert!(!targets.is_empty(), "no targets: {r}");
    assert!(targets
        .iter()
        .all(|t| t["id"] == 0 && t["corners_px"].as_array().unwrap().len() == 4));
    // The tag map puts the cube where it is: the face towards the rover (centre 0.525 m ahead)
    // within 3 cm; every sighting within 10 cm of the cube (a top face, 0.05 m up, mapped at
    // the side faces' 0.025 m, lands a few centimetres beyond it).
    let tags = r["tags_world"].as_array().unwrap();
    let off = |t: &Value, x0: f64| {
        let (x, y) = (t["x_m"].as_f64().unwrap(), t["y_m"].as_f64().unwrap());
        ((x - x0).powi(2) + y * y).sqrt()
    };
    assert!(tags.iter().any(|t| off(t, 0.525) < 0.03), "{tags:?}");
    assert!(tags.iter().all(|t| off(t, 0.55) < 0.10), "{tags:?}");

    // Bad lines answer errors; the connection stays usable.
    for (line, needle) in [
        (&b"{not json"[..], "not JSON"),
        (b"{\"id\": 5, \"op\": \"teleport\"}", "unknown op"),
        (
            b"{\"id\": 6, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": \"far\"}}",
            "pose",
        ),
        (
            b"{\"id\": 7, \"op\": \"load_scene\", \"scene\": \"[arena]\\nsize = 3\\n\"}",
            "size",
        ),
        // A turn rate out of range is named as it was written, not in 301 digits.
        (
            b"{\"id\": 9, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 0, \"y_m\": 0, \"heading_deg\": 0}, \"turn_degps\": 1e300}",
            "`turn_degps` = 1e300: use",
        ),
        (
            b"{\"id\": 11, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 0, \"y_m\": 0, \"heading_deg\": 0}, \"deblur\": \"yes\"}",
            "\"deblur\" must be true or false",
        ),
    ] {
        let r = c.send_raw(line);
        assert_eq!(r["ok"], false, "{r}");
        assert!(r["error"].as_str().unwrap().contains(needle), "{r}");
    }
    // Issue 22: turning at 90 deg/s the cube's tags smear past reading; `"deblur": true`
    // detects on the frame deblurred from the request's motion, and reads them.
    let mut turning = |deblur: bool| {
        let mut f = frame(12, "deblurred", 0.0, 0.0, 0.0);
        f["turn_degps"] = json!(90.0);
        f["deblur"] = json!(deblur);
        let r = c.call(f);
        assert_eq!(r["ok"], true, "{r}");
        r["targets"].as_array().unwrap().len()
    };
    let (blurred, deblurred) = (turning(false), turning(true));
    assert!(
        deblurred > blurred,
        "{blurred} targets as taken, {deblurred} deblurred"
    );
    let long = format!(
        "{{\"id\": 8, \"op\": \"camera_info\", \"pad\": \"{}\"}}",
        "x".repeat(1 << 20)
    );
    let r = c.send_raw(long.as_bytes());
    assert!(r["error"].as_str().unwrap().contains("refused"), "{r}");
    let r = c.call(json!({"id": 9, "op": "reset"}));
    assert_eq!(r["ok"], true);
    // After a reset the robot's map is empty again and the scene is the default arena.
    let r = c.call(frame(10, "achilles", 0.8, -3.05, 90.0));
    assert_eq!(r["ok"], true);
    assert!(r["tags_world"]
        .as_array()
        .unwrap()
        .iter()
        .all(|t| t["sightings"] == 1));

    // A client that sends a request and goes away costs nothing: the next one is served.
    {
        let mut gone = TcpStream::connect(&server.addr).unwrap();
        gone.write_all(frame(11, "ghost", 0.0, 0.0, 0.0).to_string().as_bytes())
            .unwrap();
        gone.write_all(b"\n").unwrap();
    }
    let r = c.call(frame(12, "achilles", 0.8, -3.05, 90.0));
    assert_eq!(
        (r["id"].as_u64(), r["ok"].as_bool()),
        (Some(12), Some(true))
    );
}

#[test]
fn issue_6_eight_clients_each_with_its_robot() {
    let server = Server::start();
    let addr = server.addr.clone();
    // Each robot at its own pile view; ids interleave across clients, and the render thread
    // renders the requests waiting together in one submission (issue 19).
    let pose = |k: u64| (0.8, -3.05, 90.0 + k as f64);
    let handles: Vec<_> = (0..8)
        .map(|k| {
            let addr = addr.clone();
            std::thread::spawn(move || {
                let s = TcpStream::connect(&addr).unwrap();
                let mut c = Client {
                    reader: BufReader::new(s.try_clone().unwrap()),
                    writer: s,
                };
                let robot = format!("rover{k}");
                let mut last = Value::Null;
                for i in 0..3 {
                    let (x, y, h) = pose(k);
                    let r = c.call(frame(100 * k + i, &robot, x, y, h));
                    assert_eq!(r["id"].as_u64(), Some(100 * k + i), "{r}");
                    assert_eq!(r["ok"], true, "{r}");
                    last = r;
                }
                last
            })
        })
        .collect();
    let mut alone = server.connect();
    for (k, h) in handles.into_iter().enumerate() {
        let last = h.join().unwrap();
        // Three frames from one pose: every mapped tag seen three times, by this robot alone.
        let tags = last["tags_world"].as_array().unwrap();
        assert!(!tags.is_empty());
        assert!(tags.iter().all(|t| t["sightings"] == 3), "{tags:?}");
        // The image is the one the same request gives alone (a still's noise is seed 0).
        let (x, y, h) = pose(k as u64);
        let r = alone.call(frame(900 + k as u64, "alone", x, y, h));
        assert_eq!(r["ok"], true, "{r}");
        assert!(
            r["image_png_base64"] == last["image_png_base64"],
            "robot {k}: its frame differs from the same request alone"
        );
    }
}

#[test]
fn issue_6_stdio_and_the_python_client() {
    // A loaded machine compiles the first frame's shaders slowly: allow more than the
    // default 30 s a request.
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["bridge", "--stdio", "--timeout-s", "300"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "{}", json!({"id": 1, "op": "camera_info"})).unwrap();
    writeln!(stdin, "{}", frame(2, "a", 0.8, -3.05, 90.0)).unwrap();
    writeln!(stdin, "nonsense").unwrap();
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let replies: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(replies.len(), 3);
    assert_eq!(
        (replies[0]["id"].as_u64(), replies[1]["ok"].as_bool()),
        (Some(1), Some(true))
    );
    assert_eq!(
        (replies[2]["id"].clone(), replies[2]["ok"].as_bool()),
        (Value::Null, Some(false))
    );

    let dir = std::env::temp_dir().join(format!("swarmcam-drive-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sim-bridge/examples/drive_rover.py"
    );
    let o = Command::new("python3")
        .arg(script)
        .args([
            "--swarmcam",
            env!("CARGO_BIN_EXE_swarmcam"),
            "--frames",
            "4",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("tag map:"), "{stdout}");
    for k in 0..4 {
        let p = dir.join(format!("frame_{k:03}.png"));
        let img = image::open(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(img.width(), 320);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `swarmcam replay`: a recorded trajectory rendered a frame every 1/fps seconds, each frame's
/// labels at the interpolated pose with the recorded motion.
#[test]
fn issue_6_replay_a_trajectory() {
    let dir = std::env::temp_dir().join(format!("swarmcam-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let traj = dir.with_extension("jsonl");
    std::fs::write(
        &traj,
        "{\"t\": 0, \"x\": 1.308, \"y\": 0, \"heading\": 180}\n{\"t\": 2, \"x\": 0.908, \"y\": 0, \"heading\": 180}\n{\"t\": 3, \"x\": 0.908, \"y\": 0, \"heading\": 210}\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["replay", "--fps", "2", "--trajectory"])
        .arg(&traj)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let label = |k: u32| -> Value {
        serde_json::from_slice(&std::fs::read(dir.join(format!("frame_{k:06}.json"))).unwrap())
            .unwrap()
    };
    assert!(dir.join("frame_000006.png").exists() && !dir.join("frame_000007.png").exists());
    let l1 = label(1);
    assert!(
        (l1["pose"]["x_m"].as_f64().unwrap() - 1.208).abs() < 1e-9,
        "{}",
        l1["pose"]
    );
    assert!((l1["shot"]["speed_mps"].as_f64().unwrap() - 0.2).abs() < 1e-9);
    let l5 = label(5);
    assert!((l5["pose"]["heading_deg"].as_f64().unwrap() - 195.0).abs() < 1e-9);
    assert!(
        (l5["shot"]["turn_degps"].as_f64().unwrap() - 30.0).abs() < 1e-6,
        "{}",
        l5["shot"]
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&traj);
}
