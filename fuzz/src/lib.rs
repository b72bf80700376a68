//! What must hold for every input a user or a client hands swarmcam, one function an input: each
//! takes arbitrary bytes, feeds them to the parser or server swarmcam uses, and panics when an
//! invariant breaks (a panic inside swarmcam is a failure too). The fuzz targets in
//! `fuzz_targets/` call them under libFuzzer (`scripts/fuzz`); the integration tests
//! (`tests/fuzz_corpus.rs`) call them on every committed corpus file on the stable toolchain, so
//! a crash saved into `fuzz/corpus/TARGET/` is a regression test from then on. No GPU here.

use std::path::Path;
use std::time::Duration;

use glam::DVec2;
use serde_json::Value;

use swarmcam_core::camera::CameraModel;
use swarmcam_core::dataset::DatasetFile;
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::FrameLabels;
use swarmcam_core::scene::SceneFile;
use swarmcam_core::score::Requirement;
use swarmcam_sim_bridge::bridge::{Backend, Bridge, FrameOutput, FrameRequest, Limits, Sighting};
use swarmcam_sim_bridge::trajectory::Trajectory;
use swarmcam_sim_bridge::world::odometry::OdometryModel;
use swarmcam_sim_bridge::world::swarm::{Swarm, SwarmConfig};
use swarmcam_sim_bridge::world::BODY_RADIUS_M;

/// A check: panics where an invariant breaks.
pub type Check = fn(&[u8]);

/// Every check, by the name of its fuzz target and corpus folder.
pub const TARGETS: [(&str, Check); 9] = [
    ("scene_toml", scene_toml),
    ("camera_info_yaml", camera_info_yaml),
    ("dataset_config", dataset_config),
    ("trajectory", trajectory),
    ("bridge_request", bridge_request),
    ("labels_json", labels_json),
    ("detect_image", detect_image),
    ("rover_commands", rover_commands),
    ("require_expr", require_expr),
];

/// A scene file: parses or is refused; a scene that validates, written back as `scene
/// --print-default` writes scenes, parses to the same file and the same scene.
pub fn scene_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.toml");
    let file = match SceneFile::from_toml(text, path) {
        Ok(file) => file,
        Err(e) => return one_line(&e, "fuzz.toml"),
    };
    let scene = match file.validate("fuzz.toml") {
        Ok(scene) => scene,
        Err(e) => return one_line(&e, "fuzz.toml"),
    };
    let again = SceneFile::from_toml(&file.to_toml(), path)
        .unwrap_or_else(|e| panic!("a valid scene's TOML does not parse: {e}"));
    assert_eq!(
        again, file,
        "the scene file changed on its way through TOML"
    );
    let scene_again = again
        .validate("fuzz.toml")
        .unwrap_or_else(|e| panic!("a valid scene written back does not validate: {e}"));
    assert_eq!(scene_again, scene);
}

/// A ROS `camera_info` YAML file: parses or is refused; a camera that parses, written back as
/// `swarmcam camera --print` writes it, parses to the same camera, and its field of view and a
/// ray through each corner of the image are numbers or errors.
pub fn camera_info_yaml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.yaml");
    let cam = match CameraModel::from_camera_info_str(text, path) {
        Ok(cam) => cam,
        Err(e) => return one_line(&e, "fuzz.yaml"),
    };
    let again = CameraModel::from_camera_info_str(&cam.to_camera_info_yaml(), path)
        .unwrap_or_else(|e| panic!("a camera's own YAML does not parse: {e}"));
    // The file gives the pitch in degrees: radians to degrees and back can move it by a unit in
    // its last place (some radians are no degree's image); nothing else may change.
    let mut pitched = again.clone();
    pitched.mount.pitch_rad = cam.mount.pitch_rad;
    assert_eq!(pitched, cam, "the camera changed on its way through YAML");
    let moved = (again.mount.pitch_rad - cam.mount.pitch_rad).abs();
    assert!(
        moved <= 2.0 * f64::EPSILON * cam.mount.pitch_rad.abs().max(1.0),
        "the pitch moved by {moved} rad through YAML"
    );
    if let Ok(fov) = cam.field_of_view_rad() {
        assert!(fov.is_finite(), "field of view {fov}");
    }
    let s = cam.size();
    for px in [DVec2::ZERO, s, DVec2::new(s.x, 0.0), s / 2.0] {
        if let Ok(ray) = cam.ray(px) {
            assert!(ray.is_finite(), "ray {ray} through {px}");
        }
    }
}

/// A dataset config: parses or is refused; one that validates, written back, parses to the same
/// config.
pub fn dataset_config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.toml");
    let file = match DatasetFile::from_toml(text, path) {
        Ok(file) => file,
        Err(e) => return one_line(&e, "fuzz.toml"),
    };
    let config = match file.clone().validate("fuzz.toml") {
        Ok(config) => config,
        Err(e) => return one_line(&e, "fuzz.toml"),
    };
    let again = DatasetFile::from_toml(&file.to_toml(), path)
        .unwrap_or_else(|e| panic!("a valid config's TOML does not parse: {e}"));
    assert_eq!(again, file, "the config changed on its way through TOML");
    let config_again = again
        .validate("fuzz.toml")
        .unwrap_or_else(|e| panic!("a valid config written back does not validate: {e}"));
    assert_eq!(config_again, config);
}

/// A trajectory file (CSV or JSON lines): parses or is refused; a parsed one has samples in
/// time order, and its pose at any time is finite.
pub fn trajectory(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let traj = match Trajectory::parse(text, "fuzz.csv") {
        Ok(traj) => traj,
        Err(e) => return one_line(&e, "fuzz.csv"),
    };
    assert!(!traj.samples.is_empty(), "a trajectory without samples");
    for pair in traj.samples.windows(2) {
        assert!(pair[0].t_s <= pair[1].t_s, "samples out of time order");
    }
    let (t0, t1) = (
        traj.samples[0].t_s,
        traj.samples[traj.samples.len() - 1].t_s,
    );
    for t in [t0 - 1.0, t0, (t0 + t1) / 2.0, t1, t1 + 1.0] {
        let s = traj.at(t);
        let p = s.pose;
        assert!(
            p.x_m.is_finite()
                && p.y_m.is_finite()
                && p.heading_rad.is_finite()
                && s.speed_mps.is_finite()
                && s.turn_radps.is_finite(),
            "sample at {t} s: {s:?}"
        );
    }
}

/// A backend that renders nothing: it maps one sighting a frame and loads scenes as `swarmcam
/// bridge` does (parsed and validated).
struct Blind;

impl Backend for Blind {
    fn frame(&self, r: &FrameRequest, _: Duration) -> swarmcam_sim_bridge::Result<FrameOutput> {
        // No detections: a sighting where the request's motion would put a tag, so that the
        // robot's map takes whatever numbers the request carried.
        let ahead = DVec2::new(r.speed_mps, r.turn_degps.to_radians());
        Ok(FrameOutput {
            png: Vec::new(),
            targets: Vec::new(),
            sightings: vec![Sighting {
                id: 0,
                world_m: r.pose.position() + ahead,
            }],
        })
    }

    fn load_scene(&self, toml: &str, _: Duration) -> swarmcam_sim_bridge::Result<usize> {
        let scene = SceneFile::from_toml(toml, Path::new("load_scene"))
            .and_then(|f| f.validate("load_scene"))
            .map_err(|e| swarmcam_sim_bridge::Error::Backend(Box::new(e)))?;
        Ok(scene.cubes.len())
    }

    fn reset_scene(&self, _: Duration) -> swarmcam_sim_bridge::Result<()> {
        Ok(())
    }

    fn camera(&self) -> CameraModel {
        CameraModel::swarmie()
    }
}

/// The bridge's request lines (the bytes split at newlines, as a connection sends them): each
/// answers one line, a JSON object with `ok`, echoing the request's `id` where it has one.
pub fn bridge_request(data: &[u8]) {
    let bridge = Bridge::new(Blind, Limits::default());
    for line in data.split(|&b| b == b'\n') {
        let reply = bridge.handle_line(line);
        assert!(
            !reply.contains('\n'),
            "a reply of more than a line: {reply}"
        );
        let v: Value = serde_json::from_str(&reply)
            .unwrap_or_else(|e| panic!("the reply is not JSON ({e}): {reply}"));
        assert!(v["ok"].is_boolean(), "a reply without ok: {reply}");
        if v["ok"] == Value::Bool(false) {
            assert!(
                v["error"].is_string(),
                "an error without its message: {reply}"
            );
        }
        if let Ok(Value::Object(request)) = serde_json::from_slice::<Value>(line) {
            if let Some(id) = request.get("id") {
                assert_eq!(&v["id"], id, "the reply's id is not the request's");
            }
        }
    }
}

/// Whether two JSON trees hold the same values, numbers within a few units in their last place
/// (serde_json reads a float to within one).
fn same_json(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => match (x.as_f64(), y.as_f64()) {
            (Some(x), Some(y)) => x == y || (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
            _ => x == y,
        },
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same_json(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, p)| y.get(k).is_some_and(|q| same_json(p, q)))
        }
        _ => a == b,
    }
}

/// A frame's labels (as `overlay`, `score` and `dataset merge` read them): parse or are refused;
/// labels that parse, written back, parse to the same labels.
pub fn labels_json(data: &[u8]) {
    let de = &mut serde_json::Deserializer::from_slice(data);
    let Ok(labels) = serde_path_to_error::deserialize::<_, FrameLabels>(de) else {
        return;
    };
    let text = serde_json::to_string(&labels).expect("labels serialise");
    let again: FrameLabels = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("labels written back do not parse ({e}): {text}"));
    let (a, b) = (
        serde_json::to_value(&labels).expect("labels serialise"),
        serde_json::to_value(&again).expect("labels serialise"),
    );
    assert!(
        same_json(&a, &b),
        "the labels changed on their way through JSON"
    );
}

/// Images over this many pixels are not read here (a decoder's allocation limit, not the
/// detector's: `detect` reads them, slowly).
const MAX_DETECT_PIXELS: u64 = 1 << 20;

/// An image file into `detect`: decoded as `swarmcam detect` decodes it (the image crate,
/// format guessed from the bytes, as 8-bit RGB), or refused; a decoded image's detections have
/// tag36h11 ids and finite corners.
pub fn detect_image(data: &[u8]) {
    let Ok(reader) = image::ImageReader::new(std::io::Cursor::new(data)).with_guessed_format()
    else {
        return;
    };
    let Ok((w, h)) = reader.into_dimensions() else {
        return;
    };
    if u64::from(w) * u64::from(h) > MAX_DETECT_PIXELS {
        return;
    }
    let Ok(img) = image::load_from_memory(data) else {
        return;
    };
    let rgb = img.to_rgb8();
    let gray = GrayImage::from_rgb(rgb.width(), rgb.height(), rgb.as_raw())
        .unwrap_or_else(|e| panic!("a decoded {w} x {h} image is not a frame: {e}"));
    let config = DetectorConfig {
        threads: 1,
        ..DetectorConfig::default()
    };
    let mut detector = Detector::new(&config).expect("the default detector");
    for d in detector.detect(&gray) {
        assert!(d.id < 587, "tag36h11 has 587 ids, read {}", d.id);
        assert!(
            d.corners_px.iter().flatten().all(|v| v.is_finite()),
            "corners {:?}",
            d.corners_px
        );
    }
}

/// The commands the simulator's ROS clients send (`driveControl` as `swarmie_msgs/Skid`,
/// `fingerAngle/cmd` and `wristAngle/cmd` as `std_msgs/Float32`), any values, NaN and infinity
/// among them, to three rovers among cubes, with the world stepped between them: every rover
/// stays inside the walls, out of the others' bodies, at a finite pose, and every cube on the
/// ground inside the walls. Ten bytes a command: what (drive, finger, wrist or steps), which
/// rover, then two little-endian `f32`s (left and right; the joint angle; steps of 10 ms).
pub fn rover_commands(data: &[u8]) {
    let arena_m = 15.0;
    let starts = swarmcam_core::scene::rover_start_poses(3);
    // A pile in each rover's way, and one cube against a wall.
    let mut cubes: Vec<DVec2> = starts
        .iter()
        .flat_map(|p| {
            let ahead = p.position() + DVec2::from_angle(p.heading_rad) * 0.4;
            [
                ahead,
                ahead + DVec2::new(0.06, 0.0),
                ahead + DVec2::new(0.0, 0.06),
            ]
        })
        .collect();
    cubes.push(DVec2::new(7.4, 0.0));
    let mut world = Swarm::new(&SwarmConfig {
        arena_m,
        cubes,
        starts,
        odometry: OdometryModel::default(),
        home_m: Some(DVec2::ZERO),
        seed: 7,
    });
    for chunk in data.chunks_exact(10) {
        let i = usize::from(chunk[1]) % world.rovers.len();
        let a = f32::from_le_bytes([chunk[2], chunk[3], chunk[4], chunk[5]]);
        let b = f32::from_le_bytes([chunk[6], chunk[7], chunk[8], chunk[9]]);
        match chunk[0] % 4 {
            0 => refused_when_not_finite(world.command_drive(i, a, b).is_err(), &[a, b]),
            1 => refused_when_not_finite(world.command_finger(i, a).is_err(), &[a]),
            2 => refused_when_not_finite(world.command_wrist(i, a).is_err(), &[a]),
            _ => {
                for _ in 0..(chunk[2] % 100) {
                    world.step(0.01);
                }
            }
        }
        world.step(0.01);
        check_world(&world, arena_m);
    }
}

fn refused_when_not_finite(refused: bool, values: &[f32]) {
    let finite = values.iter().all(|v| v.is_finite());
    assert_eq!(refused, !finite, "command {values:?}: refused {refused}");
}

fn check_world(world: &Swarm, arena_m: f64) {
    let wall = arena_m / 2.0 - BODY_RADIUS_M + 1e-9;
    for (i, r) in world.rovers.iter().enumerate() {
        let p = r.pose;
        assert!(
            p.x_m.is_finite() && p.y_m.is_finite() && p.heading_rad.is_finite(),
            "rover {i} at {p:?}"
        );
        assert!(
            p.x_m.abs() <= wall && p.y_m.abs() <= wall,
            "rover {i} through a wall: {p:?}"
        );
        for (j, o) in world.rovers.iter().enumerate().skip(i + 1) {
            let d = p.position().distance(o.pose.position());
            assert!(
                d >= 2.0 * BODY_RADIUS_M - 1e-9,
                "rovers {i} and {j} {d} m apart"
            );
        }
    }
    let half = arena_m / 2.0;
    for (c, at) in world.cubes.at.iter().enumerate() {
        if world.cubes.alive[c] {
            assert!(
                at.is_finite() && at.x.abs() <= half && at.y.abs() <= half,
                "cube {c} at {at}"
            );
        }
    }
}

/// A `score --require` expression: parses or is refused with one line; one that parses has a
/// finite bound and parses again from its own text to the same requirement.
pub fn require_expr(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let req = match Requirement::parse(text) {
        Ok(req) => req,
        Err(e) => return one_line(&e, "--require"),
    };
    assert!(req.bound.is_finite(), "{text:?}: bound {}", req.bound);
    let again = Requirement::parse(&req.text).unwrap_or_else(|e| {
        panic!(
            "{text:?} as its own text {:?} does not parse: {e}",
            req.text
        )
    });
    assert_eq!(again, req);
}

/// An error's message is one line (the first thing a user sees of bad input), and names
/// `what`: the file, flag or key.
fn one_line(e: &dyn std::fmt::Display, what: &str) {
    let message = e.to_string();
    assert!(
        !message.contains('\n'),
        "an error of more than one line: {message:?}"
    );
    assert!(
        message.contains(what),
        "an error not naming {what}: {message:?}"
    );
}
