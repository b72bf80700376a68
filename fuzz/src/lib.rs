//! What must hold for every input a user or a client hands swarmcam, one function an input: each
//! takes arbitrary bytes, feeds them to the parser or server swarmcam uses, and panics when an
//! invariant breaks (a panic inside swarmcam is a failure too). The fuzz targets in
//! `fuzz_targets/` call them under libFuzzer (`scripts/fuzz`); the integration tests
//! (`tests/fuzz_corpus.rs`) call them on every committed corpus file on the stable toolchain, so
//! a crash saved into `fuzz/corpus/TARGET/` is a regression test from then on. No GPU here.

use std::path::Path;
use std::time::Duration;

use glam::{DMat3, DQuat, DVec2, EulerRot};
use serde_json::Value;

use swarmcam_core::camera::CameraModel;
use swarmcam_core::dataset::DatasetFile;
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::FrameLabels;
use swarmcam_core::odometry::{
    pose_and_motion, OdometryFields, TwistAxes, MAX_POSITION_M, MAX_SPEED_MPS, MAX_TURN_DEGPS,
};
use swarmcam_core::scene::SceneFile;
use swarmcam_core::score::{parse_detection_line, Requirement, ScoredDetection};
use swarmcam_sim_bridge::bridge::{Backend, Bridge, FrameOutput, FrameRequest, Limits, Sighting};
use swarmcam_sim_bridge::trajectory::Trajectory;
use swarmcam_sim_bridge::world::odometry::OdometryModel;
use swarmcam_sim_bridge::world::swarm::{Swarm, SwarmConfig};
use swarmcam_sim_bridge::world::BODY_RADIUS_M;

/// A check: panics where an invariant breaks.
pub type Check = fn(&[u8]);

/// Every check, by the name of its fuzz target and corpus folder.
pub const TARGETS: [(&str, Check); 11] = [
    ("scene_toml", scene_toml),
    ("camera_info_yaml", camera_info_yaml),
    ("dataset_config", dataset_config),
    ("trajectory", trajectory),
    ("bridge_request", bridge_request),
    ("labels_json", labels_json),
    ("detect_image", detect_image),
    ("rover_commands", rover_commands),
    ("require_expr", require_expr),
    ("odometry", odometry),
    ("detections_jsonl", detections_jsonl),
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

/// Reads a number for the odometry check: a tag byte, then either a whole `f64` (any bit
/// pattern: NaN, infinities, subnormals, the largest values) or, more often, a small
/// fixed-point value (thousandths, within about 33) of the kind a rover sends.
fn take_number(data: &mut &[u8]) -> Option<f64> {
    let (&tag, rest) = data.split_first()?;
    if tag % 4 == 0 {
        let (bytes, rest) = rest.split_first_chunk::<8>()?;
        *data = rest;
        Some(f64::from_le_bytes(*bytes))
    } else {
        let (bytes, rest) = rest.split_first_chunk::<2>()?;
        *data = rest;
        Some(f64::from(i16::from_le_bytes(*bytes)) / 1000.0)
    }
}

/// A `nav_msgs/Odometry` as `swarmcam ros` follows it (its position, orientation and twist):
/// the pose and motion, or a one-line refusal exactly where a field is not finite (the first
/// such field named) or out of bounds; a pose's heading is glam's yaw of the orientation, its
/// forward speed the twist's component along the heading for a world-frame twist.
pub fn odometry(data: &[u8]) {
    let Some((&axes_byte, mut rest)) = data.split_first() else {
        return;
    };
    let mut v = [0.0; 10];
    for x in &mut v {
        match take_number(&mut rest) {
            Some(n) => *x = n,
            None => return,
        }
    }
    let fields = OdometryFields {
        position: [v[0], v[1], v[2]],
        orientation: [v[3], v[4], v[5], v[6]],
        linear: [v[7], v[8]],
        angular_z: v[9],
    };
    let axes = if axes_byte % 2 == 0 {
        TwistAxes::Body
    } else {
        TwistAxes::World
    };
    let read = pose_and_motion(&fields, axes);
    let names = [
        "pose.position.x",
        "pose.position.y",
        "pose.position.z",
        "pose.orientation.x",
        "pose.orientation.y",
        "pose.orientation.z",
        "pose.orientation.w",
        "twist.linear.x",
        "twist.linear.y",
        "twist.angular.z",
    ];
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        let e = read.expect_err("a non-finite field was taken");
        return one_line(&e, names[k]);
    }
    let [qx, qy, qz, qw] = fields.orientation;
    let norm = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
    let in_bounds = v[0].abs() <= MAX_POSITION_M
        && v[1].abs() <= MAX_POSITION_M
        && (0.5..=2.0).contains(&norm)
        && v[9].to_degrees().abs() <= MAX_TURN_DEGPS;
    let r = match read {
        Ok(r) => r,
        Err(e) => {
            // Out of bounds, or a forward speed over the limit.
            let slow = v[7].hypot(v[8]) <= MAX_SPEED_MPS;
            assert!(!(in_bounds && slow), "refused within bounds: {e}");
            return one_line(&e, "");
        }
    };
    assert!(in_bounds, "taken out of bounds: {fields:?}");
    assert_eq!((r.pose.x_m, r.pose.y_m), (v[0], v[1]));
    assert!(r.pose.heading_rad.abs() <= std::f64::consts::PI);
    assert!(r.speed_mps.abs() <= MAX_SPEED_MPS && r.turn_degps == v[9].to_degrees());
    let q = DQuat::from_xyzw(qx, qy, qz, qw).normalize();
    let (yaw, pitch, _) = q.to_euler(EulerRot::ZYX);
    // Near a pitch of 90 degrees the yaw is not defined.
    if pitch.abs() < 1.5 {
        let d = (r.pose.heading_rad - yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(
            d.abs() < 1e-6,
            "heading {} against glam's yaw {yaw}",
            r.pose.heading_rad
        );
    }
    let want = match axes {
        TwistAxes::Body => v[7],
        TwistAxes::World => {
            let h = r.pose.heading_rad;
            v[7] * h.cos() + v[8] * h.sin()
        }
    };
    assert!((r.speed_mps - want).abs() <= 1e-12 * (1.0 + want.abs()));
}

/// A detector's JSON-lines detections file (as `swarmcam score --detections` and a detector
/// command's replies give them): each line parses to a detection or is refused in one line; a
/// detection's corners are finite and moved by exactly the pixel convention's difference, its
/// pose a rotation, and the detection written back as a line parses to the same detection.
pub fn detections_jsonl(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let (image, frame, det) = match parse_detection_line(line, 0.5) {
            Ok(parsed) => parsed,
            Err(e) => {
                one_line(&e, "");
                assert!(!e.is_empty(), "an empty refusal of {line:?}");
                continue;
            }
        };
        // One JSON value and nothing after it (an ignored key's number is only scanned, so
        // `1e400` there passes: it is not read).
        assert!(
            serde_json::from_str::<serde::de::IgnoredAny>(line).is_ok(),
            "a line that is not one JSON value was taken: {line:?}"
        );
        assert!(det.corners_px.iter().flatten().all(|c| c.is_finite()));
        let (_, _, at_zero) = parse_detection_line(line, 0.0).expect("parsed once, parses again");
        for (a, b) in at_zero
            .corners_px
            .iter()
            .flatten()
            .zip(det.corners_px.iter().flatten())
        {
            assert_eq!(
                *a,
                *b + 0.5,
                "corners not moved by the convention's half pixel"
            );
        }
        if let Some(p) = &det.pose_camera {
            let off = (p.r.transpose() * p.r - DMat3::IDENTITY).to_cols_array();
            assert!(off.iter().all(|v| v.abs() < 1e-3) && p.r.determinant() > 0.0);
        }
        let again = line_of(image.as_deref(), frame, &det);
        let (image2, frame2, det2) = parse_detection_line(&again, 0.5)
            .unwrap_or_else(|e| panic!("a detection written back is refused ({e}): {again}"));
        assert_eq!((image2, frame2), (image, frame));
        assert_eq!(det2.id, det.id);
        assert_eq!(det2.corners_px, det.corners_px);
        assert_eq!(det2.family, det.family);
        assert_eq!(det2.score.map(f64::to_bits), det.score.map(f64::to_bits));
        match (&det2.pose_camera, &det.pose_camera) {
            (Some(a), Some(b)) => assert_eq!((a.r, a.t_m), (b.r, b.t_m)),
            (a, b) => assert_eq!(a.is_some(), b.is_some()),
        }
    }
}

/// A detection as a detections-file line (docs/detectors.md), its pose as `R` and `t_m`.
fn line_of(image: Option<&str>, frame: Option<u64>, d: &ScoredDetection) -> String {
    let mut line = serde_json::json!({ "id": d.id, "corners_px": d.corners_px });
    let o = line.as_object_mut().expect("an object");
    if let Some(image) = image {
        o.insert("image".into(), image.into());
    }
    if let Some(frame) = frame {
        o.insert("frame".into(), frame.into());
    }
    if let Some(family) = &d.family {
        o.insert("family".into(), family.clone().into());
    }
    if let Some(score) = d.score {
        o.insert("score".into(), score.into());
    }
    if let Some(p) = &d.pose_camera {
        let r = p.r.transpose().to_cols_array_2d();
        o.insert(
            "pose_camera".into(),
            serde_json::json!({ "R": r, "t_m": p.t_m.to_array() }),
        );
    }
    line.to_string()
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
