//! The bridge's tests: requests and replies on a stream, and the TCP server's bounds.

use super::*;

/// A backend that "sees" one tag 0.5 m ahead of the robot and returns a fixed image.
struct Fake;

impl Backend for Fake {
    fn frame(&self, r: &FrameRequest, _: Duration) -> Result<FrameOutput> {
        let ahead = r.pose.position() + DVec2::from_angle(r.pose.heading_rad) * 0.5;
        Ok(FrameOutput {
            png: vec![1, 2, 3],
            targets: vec![Target {
                id: 0,
                center_px: [160.0, 120.0],
                corners_px: [
                    [150.0, 130.0],
                    [170.0, 130.0],
                    [170.0, 110.0],
                    [150.0, 110.0],
                ],
            }],
            sightings: vec![Sighting {
                id: 0,
                world_m: ahead,
            }],
        })
    }
    fn load_scene(&self, toml: &str, _: Duration) -> Result<usize> {
        if toml.contains("bad") {
            Err(Error::Backend("scene: bad".into()))
        } else {
            Ok(3)
        }
    }
    fn reset_scene(&self, _: Duration) -> Result<()> {
        Ok(())
    }
    fn camera(&self) -> CameraModel {
        CameraModel::swarmie()
    }
}

fn reply(b: &Bridge<Fake>, line: &str) -> Value {
    serde_json::from_str(&b.handle_line(line.as_bytes())).unwrap()
}

#[test]
fn frames_echo_ids_and_keep_a_map_per_robot() {
    let b = Bridge::new(Fake, Limits::default());
    let frame = |id: u32, robot: &str, x: f64| {
        format!(
            "{{\"id\": {id}, \"op\": \"frame\", \"robot\": \"{robot}\", \"pose\": {{\"x_m\": {x}, \"y_m\": 0, \"heading_deg\": 0}}}}"
        )
    };
    let r = reply(&b, &frame(7, "achilles", 0.0));
    assert_eq!((r["id"].as_u64(), r["ok"].as_bool()), (Some(7), Some(true)));
    assert_eq!(r["image_png_base64"], "AQID");
    assert_eq!(r["targets"][0]["center_px"][0], 160.0);
    assert_eq!(r["tags_world"][0]["x_m"], 0.5);
    // The same tag again merges; another robot has its own map.
    let r = reply(&b, &frame(8, "achilles", 0.01));
    assert_eq!(r["tags_world"].as_array().unwrap().len(), 1);
    assert_eq!(r["tags_world"][0]["sightings"], 2);
    let r = reply(&b, &frame(9, "aeneas", 3.0));
    assert_eq!(r["tags_world"].as_array().unwrap().len(), 1);
    assert_eq!(r["tags_world"][0]["x_m"], 3.5);
    // Reset one robot, then all.
    reply(
        &b,
        "{\"id\": 10, \"op\": \"reset\", \"robot\": \"achilles\"}",
    );
    let r = reply(&b, &frame(11, "achilles", 0.0));
    assert_eq!(r["tags_world"][0]["sightings"], 1);
    let r = reply(&b, "{\"id\": \"s\", \"op\": \"camera_info\"}");
    assert_eq!(r["id"], "s");
    assert_eq!(r["camera_info"]["width"], 320);
    assert_eq!(r["camera_info"]["D"].as_array().unwrap().len(), 5);
}

#[test]
fn bad_requests_answer_errors() {
    let b = Bridge::new(Fake, Limits::default());
    for (line, needle) in [
        ("not json", "not JSON"),
        ("[1, 2]", "JSON object"),
        ("{\"id\": 1}", "missing \"op\""),
        ("{\"id\": 2, \"op\": \"fly\"}", "unknown op `fly`"),
        ("{\"id\": 3, \"op\": \"frame\", \"pose\": {\"x_m\": 0, \"y_m\": 0, \"heading_deg\": 0}}", "\"robot\""),
        ("{\"id\": 4, \"op\": \"frame\", \"robot\": \"a\"}", "\"pose\""),
        ("{\"id\": 5, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 0, \"y_m\": 0}}", "heading_deg"),
        ("{\"id\": 6, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 1e9, \"y_m\": 0, \"heading_deg\": 0}}", "10 km"),
        ("{\"id\": 7, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 0, \"y_m\": 0, \"heading_deg\": 0}, \"speed_mps\": \"fast\"}", "speed_mps"),
        ("{\"id\": 8, \"op\": \"load_scene\"}", "\"scene\""),
        ("{\"id\": 9, \"op\": \"load_scene\", \"scene\": \"bad\"}", "scene: bad"),
        ("{\"id\": 10, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 0, \"y_m\": 0, \"heading_deg\": 0}, \"turn_deg_per_s\": 30}", "unknown key \"turn_deg_per_s\" for frame: use \"robot\""),
        ("{\"id\": 11, \"op\": \"camera_info\", \"robot\": \"a\"}", "unknown key \"robot\": camera_info takes only"),
        ("{\"id\": 12, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 0, \"y_m\": 0, \"heading_deg\": 0}, \"turn_degps\": 1e9}", "frame: `turn_degps` = 1000000000: use a finite turn rate"),
        ("{\"id\": 13, \"op\": \"frame\", \"robot\": \"a\", \"pose\": {\"x_m\": 0, \"y_m\": 0, \"heading_deg\": 0}, \"speed_mps\": -6}", "frame: `speed_mps` = -6"),
    ] {
        let r = reply(&b, line);
        assert_eq!(r["ok"], false, "{line}");
        assert!(r["error"].as_str().unwrap().contains(needle), "{line}: {r}");
    }
    assert_eq!(reply(&b, "{\"id\": 2, \"op\": \"fly\"}")["id"], 2);
}

#[test]
fn long_lines_are_refused_and_the_stream_goes_on() {
    let b = Bridge::new(
        Fake,
        Limits {
            max_line_bytes: 64,
            ..Limits::default()
        },
    );
    let long = format!(
        "{{\"id\": 1, \"op\": \"camera_info\", \"pad\": \"{}\"}}",
        "x".repeat(200)
    );
    let input = format!(
        "{long}\n\n{{\"id\": 2, \"op\": \"camera_info\"}}\n{{\"id\": 3, \"op\": \"reset\"}}"
    );
    let mut out = Vec::new();
    b.serve_stream(input.as_bytes(), &mut out).unwrap();
    let replies: Vec<Value> = String::from_utf8(out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(replies.len(), 3);
    assert!(replies[0]["error"]
        .as_str()
        .unwrap()
        .contains("over 64 bytes"));
    assert_eq!(
        (replies[1]["id"].as_u64(), replies[1]["ok"].as_bool()),
        (Some(2), Some(true))
    );
    assert_eq!(replies[2]["id"], 3);
}

/// A client that never reads its replies is cut off after the write timeout, while another
/// client is answered meanwhile.
#[test]
fn a_client_that_never_reads_is_closed_and_stalls_no_other() {
    use std::io::{BufRead, BufReader, Write};
    use std::net::{TcpListener, TcpStream};
    use std::sync::Arc;
    use std::time::{Duration, Instant};

    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let bridge = Arc::new(Bridge::new(
        Fake,
        Limits {
            write_timeout: Duration::from_secs(1),
            ..Limits::default()
        },
    ));
    std::thread::spawn(move || bridge.serve_tcp(listener));
    // The silent reader: requests as fast as it can write them, replies never read.
    let deaf = TcpStream::connect(addr).unwrap();
    deaf.set_write_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let flood = std::thread::spawn(move || {
        let mut deaf = deaf;
        let line = b"{\"id\": 1, \"op\": \"camera_info\"}\n".repeat(1000);
        let t0 = Instant::now();
        loop {
            if let Err(e) = deaf.write_all(&line) {
                return (e.kind(), t0.elapsed());
            }
        }
    });
    // Meanwhile another client's requests are answered at once.
    std::thread::sleep(Duration::from_millis(300));
    let mut other = TcpStream::connect(addr).unwrap();
    other
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut replies = BufReader::new(other.try_clone().unwrap());
    for id in 0..20 {
        writeln!(other, "{{\"id\": {id}, \"op\": \"camera_info\"}}").unwrap();
        let mut reply = String::new();
        replies.read_line(&mut reply).unwrap();
        let v: Value = serde_json::from_str(&reply).unwrap();
        assert_eq!(v["id"], id, "{reply}");
    }
    // The silent one is cut off: its writes fail with a reset or a broken pipe, not its own
    // 20 s timeout.
    let (kind, after) = flood.join().unwrap();
    assert!(
        !matches!(
            kind,
            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
        ),
        "the server never closed the silent client ({kind:?} after {after:?})"
    );
    assert!(
        after < Duration::from_secs(15),
        "closed only after {after:?}"
    );
}
