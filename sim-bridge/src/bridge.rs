//! The live bridge: one JSON object a line in, one a line out, every reply echoing the
//! request's `id`. Operations:
//!
//! - `frame`: `{"id": 1, "op": "frame", "robot": "achilles", "pose": {"x_m": 0, "y_m": 0,
//!   "heading_deg": 0}, "speed_mps": 0.0, "turn_degps": 0.0}` answers `{"id": 1, "ok": true,
//!   "image_png_base64": "...", "targets": [...], "tags_world": [...]}`: the camera frame, the
//!   detection core's detections shaped like the base code's `targets` topic (`id`,
//!   `center_px`, `corners_px`), and the robot's tag map so far, each robot its own; with
//!   `"deblur": true` the detections are of the frame deblurred from the request's motion
//!   (`swarmcam_core::deblur`; the image is the frame as the camera took it);
//! - `load_scene` (`"scene"`: a scene file's TOML text), `reset` (forget every robot's map, or
//!   one robot's with `"robot"`, and go back to the starting scene) and `camera_info` (the
//!   camera as ROS `sensor_msgs/CameraInfo` fields).
//!
//! A malformed or unknown request answers `{"id": ..., "ok": false, "error": "..."}` and the
//! connection stays usable; so does a key its op does not take, by name. A line over
//! [`Limits::max_line_bytes`] is refused (and skipped to its end); a connection silent for
//! longer than [`Limits::read_timeout`] is closed, and so is one that leaves its replies unread
//! for [`Limits::write_timeout`] (one line on standard error says so); a request the backend
//! cannot answer within [`Limits::request_timeout`] answers an error. A client that disconnects
//! mid-request costs nothing but the work already started. Every connection has a thread of its
//! own, up to [`Limits::max_clients`].

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use base64::Engine;
use glam::DVec2;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use swarmcam_core::map::{MappedTag, TagMap};
use swarmcam_core::motion::Motion;
use swarmcam_core::{CameraModel, Pose2};

use crate::{Error, Result};

/// One tag the detection core found, as the base code's `targets` topic carries it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// tag36h11 id.
    pub id: u32,
    /// Centre, pixels (AprilTag convention).
    pub center_px: [f64; 2],
    /// Corners, AprilTag's order.
    pub corners_px: [[f64; 2]; 4],
}

/// A detection placed on the ground, in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sighting {
    /// tag36h11 id.
    pub id: u32,
    /// World position.
    pub world_m: DVec2,
}

/// A `frame` request.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameRequest {
    /// The robot's name.
    pub robot: String,
    /// Its base link at the frame's time.
    pub pose: Pose2,
    /// Forward speed during the exposure.
    pub speed_mps: f64,
    /// Turn rate during the exposure, deg/s counter-clockwise.
    pub turn_degps: f64,
    /// Detect on the frame deblurred from this motion and the shot's exposure.
    pub deblur: bool,
}

/// What the backend makes of a frame request.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameOutput {
    /// The camera image as PNG.
    pub png: Vec<u8>,
    /// The detections.
    pub targets: Vec<Target>,
    /// The detections mapped to the world.
    pub sightings: Vec<Sighting>,
}

/// What renders and detects: supplied by the caller (the `swarmcam bridge` command plugs in
/// the renderer and the detection core). An error's message is the reply's one line.
pub trait Backend: Send + Sync {
    /// Renders, detects and maps one frame, giving up after `timeout`.
    fn frame(&self, request: &FrameRequest, timeout: Duration) -> Result<FrameOutput>;
    /// Replaces the scene with one from TOML text; returns its cube count.
    fn load_scene(&self, toml: &str, timeout: Duration) -> Result<usize>;
    /// Goes back to the starting scene.
    fn reset_scene(&self, timeout: Duration) -> Result<()>;
    /// The camera.
    fn camera(&self) -> CameraModel;
}

/// The bridge's bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Longest request line (1 MiB).
    pub max_line_bytes: usize,
    /// How long one request may take.
    pub request_timeout: Duration,
    /// How long a connection may send nothing (between requests or inside one) before it is
    /// closed.
    pub read_timeout: Duration,
    /// How long a reply may wait for its client to read it (the socket's buffers full) before
    /// the connection is closed: a client that never reads its replies holds one connection's
    /// thread that long, and nothing else.
    pub write_timeout: Duration,
    /// Connections served at once; more are answered with an error and closed.
    pub max_clients: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_line_bytes: 1 << 20,
            request_timeout: Duration::from_secs(30),
            read_timeout: Duration::from_secs(120),
            write_timeout: Duration::from_secs(30),
            max_clients: 64,
        }
    }
}

/// The ROS `sensor_msgs/CameraInfo` fields of a camera.
pub fn camera_info(cam: &CameraModel) -> Value {
    let k = &cam.intrinsics;
    let p = &cam.projection;
    let d = &cam.distortion;
    json!({
        "header": {"frame_id": "camera"},
        "height": cam.resolution.height,
        "width": cam.resolution.width,
        "distortion_model": "plumb_bob",
        "D": [d.k1, d.k2, d.p1, d.p2, d.k3],
        "K": [k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0],
        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "P": [p.fx_px, 0.0, p.cx_px, 0.0, 0.0, p.fy_px, p.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": false},
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseField {
    x_m: f64,
    y_m: f64,
    heading_deg: f64,
}

/// The bridge: a backend and every robot's tag map.
pub struct Bridge<B: Backend> {
    backend: B,
    maps: Mutex<HashMap<String, TagMap>>,
    limits: Limits,
    clients: AtomicUsize,
}

/// The keys each op takes besides `id` and `op`: any other is refused by name (a misspelt
/// `turn_degps` would otherwise be a still frame, silently).
const OP_KEYS: [(&str, &[&str]); 4] = [
    (
        "frame",
        &["robot", "pose", "speed_mps", "turn_degps", "deblur"],
    ),
    ("load_scene", &["scene"]),
    ("reset", &["robot"]),
    ("camera_info", &[]),
];

/// An error naming the first key of `obj` that `op` does not take.
fn check_keys(op: &str, obj: &serde_json::Map<String, Value>) -> Result<()> {
    let Some((_, keys)) = OP_KEYS.iter().find(|(o, _)| *o == op) else {
        return Ok(());
    };
    match obj
        .keys()
        .find(|k| !matches!(k.as_str(), "id" | "op") && !keys.contains(&k.as_str()))
    {
        None => Ok(()),
        Some(k) if keys.is_empty() => Err(bad(format!(
            "unknown key \"{k}\": {op} takes only \"id\" and \"op\""
        ))),
        Some(k) => Err(bad(format!(
            "unknown key \"{k}\" for {op}: use {}",
            keys.iter()
                .map(|k| format!("\"{k}\""))
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// A request not of the protocol's form.
fn bad(message: impl Into<String>) -> Error {
    Error::BadRequest(message.into())
}

fn error_reply(id: &Value, message: impl std::fmt::Display) -> String {
    let message = swarmcam_core::error::compact_numbers(&message.to_string());
    json!({"id": id, "ok": false, "error": message}).to_string()
}

impl<B: Backend> Bridge<B> {
    /// A bridge over `backend`.
    pub fn new(backend: B, limits: Limits) -> Self {
        Bridge {
            backend,
            maps: Mutex::new(HashMap::new()),
            limits,
            clients: AtomicUsize::new(0),
        }
    }

    fn maps(&self) -> std::sync::MutexGuard<'_, HashMap<String, TagMap>> {
        self.maps.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Answers one request line (without its newline) with one reply line.
    pub fn handle_line(&self, line: &[u8]) -> String {
        let v: Value = match serde_json::from_slice(line) {
            Ok(v) => v,
            Err(e) => return error_reply(&Value::Null, format!("not JSON: {e}")),
        };
        let id = v.get("id").cloned().unwrap_or(Value::Null);
        let Some(obj) = v.as_object() else {
            return error_reply(&id, "a request is a JSON object with \"id\" and \"op\"");
        };
        let Some(op) = obj.get("op").and_then(Value::as_str) else {
            return error_reply(
                &id,
                "missing \"op\": use frame, load_scene, reset or camera_info",
            );
        };
        if let Err(e) = check_keys(op, obj) {
            return error_reply(&id, e);
        }
        let t = self.limits.request_timeout;
        let result: Result<Value> = match op {
            "frame" => self.frame(obj, t),
            "load_scene" => match obj.get("scene").and_then(Value::as_str) {
                Some(text) => self
                    .backend
                    .load_scene(text, t)
                    .map(|n| json!({"cubes": n})),
                None => Err(bad("load_scene needs \"scene\": a scene file's TOML text")),
            },
            "reset" => match obj.get("robot") {
                Some(Value::String(r)) => {
                    self.maps().remove(r);
                    Ok(json!({}))
                }
                None => {
                    self.maps().clear();
                    self.backend.reset_scene(t).map(|_| json!({}))
                }
                Some(_) => Err(bad("\"robot\" must be a string")),
            },
            "camera_info" => Ok(json!({"camera_info": camera_info(&self.backend.camera())})),
            other => Err(bad(format!(
                "unknown op `{other}`: use frame, load_scene, reset or camera_info"
            ))),
        };
        match result {
            Ok(Value::Object(mut fields)) => {
                let mut reply = serde_json::Map::new();
                reply.insert("id".into(), id);
                reply.insert("ok".into(), Value::Bool(true));
                reply.append(&mut fields);
                Value::Object(reply).to_string()
            }
            Ok(_) => error_reply(&id, "internal: a reply that is not an object"),
            Err(e) => error_reply(&id, e),
        }
    }

    fn frame(&self, obj: &serde_json::Map<String, Value>, timeout: Duration) -> Result<Value> {
        let robot = match obj.get("robot") {
            Some(Value::String(s)) if !s.is_empty() && s.len() <= 256 => s.clone(),
            Some(_) => return Err(bad("\"robot\" must be a name of 1 to 256 characters")),
            None => return Err(bad("frame needs \"robot\": the robot's name")),
        };
        let pose: PoseField = serde_json::from_value(
            obj.get("pose")
                .cloned()
                .ok_or_else(|| bad("frame needs \"pose\": {\"x_m\", \"y_m\", \"heading_deg\"}"))?,
        )
        .map_err(|e| {
            bad(format!(
                "\"pose\": {e}; give {{\"x_m\", \"y_m\", \"heading_deg\"}}"
            ))
        })?;
        if ![pose.x_m, pose.y_m, pose.heading_deg]
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 10_000.0)
        {
            return Err(bad(
                "\"pose\": give finite numbers within 10 km of the origin",
            ));
        }
        let number = |key: &str| -> Result<f64> {
            match obj.get(key) {
                None => Ok(0.0),
                Some(v) => v
                    .as_f64()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad(format!("\"{key}\" must be a finite number"))),
            }
        };
        let (speed_mps, turn_degps) = (number("speed_mps")?, number("turn_degps")?);
        // The renderer's limits, named by this request's keys.
        Motion::new(speed_mps, 0.0).map_err(|e| e.rekeyed("frame", "speed_mps"))?;
        Motion::new(0.0, turn_degps).map_err(|e| e.rekeyed("frame", "turn_degps"))?;
        let deblur = match obj.get("deblur") {
            None => false,
            Some(v) => v
                .as_bool()
                .ok_or_else(|| bad("\"deblur\" must be true or false"))?,
        };
        let request = FrameRequest {
            robot: robot.clone(),
            pose: Pose2::new_deg(pose.x_m, pose.y_m, pose.heading_deg),
            speed_mps,
            turn_degps,
            deblur,
        };
        let out = self.backend.frame(&request, timeout)?;
        let tags: Vec<MappedTag> = {
            let mut maps = self.maps();
            let map = maps.entry(robot).or_default();
            for s in &out.sightings {
                map.add(s.id, s.world_m);
            }
            map.tags.clone()
        };
        Ok(json!({
            "image_png_base64": base64::engine::general_purpose::STANDARD.encode(&out.png),
            "targets": out.targets,
            "tags_world": tags,
        }))
    }

    /// Serves one stream until it ends: a request a line, a reply a line.
    pub fn serve_stream(
        &self,
        reader: impl BufRead,
        mut writer: impl Write,
    ) -> std::io::Result<()> {
        let mut lines = LimitedLines::new(reader, self.limits.max_line_bytes);
        while let Some(line) = lines.next_line()? {
            let reply = match line {
                Line::Text(text) => {
                    if text.iter().all(u8::is_ascii_whitespace) {
                        continue;
                    }
                    self.handle_line(&text)
                }
                Line::TooLong => error_reply(
                    &Value::Null,
                    format!(
                        "line over {} bytes refused: send one request a line",
                        self.limits.max_line_bytes
                    ),
                ),
            };
            let wrote = writer
                .write_all(reply.as_bytes())
                .and_then(|_| writer.write_all(b"\n"))
                .and_then(|_| writer.flush());
            if let Err(e) = wrote {
                return Err(match e.kind() {
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut => {
                        std::io::Error::new(std::io::ErrorKind::TimedOut, UnreadReplies)
                    }
                    _ => e,
                });
            }
        }
        Ok(())
    }

    /// Accepts connections until the listener fails, each on a thread of its own.
    pub fn serve_tcp(self: Arc<Self>, listener: TcpListener) -> std::io::Result<()>
    where
        B: 'static,
    {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            if self.clients.fetch_add(1, Ordering::SeqCst) >= self.limits.max_clients {
                self.clients.fetch_sub(1, Ordering::SeqCst);
                let mut s = stream;
                let _ = writeln!(
                    s,
                    "{}",
                    error_reply(&Value::Null, "too many clients: try again later")
                );
                continue;
            }
            let bridge = Arc::clone(&self);
            std::thread::spawn(move || {
                let peer = stream.peer_addr().map(|a| a.to_string());
                let ended = bridge.serve_connection(stream);
                bridge.clients.fetch_sub(1, Ordering::SeqCst);
                if let Err(why) = unread(&ended, bridge.limits.write_timeout) {
                    eprintln!(
                        "swarmcam bridge: closed {}: {why}",
                        peer.unwrap_or_else(|_| "a client".into())
                    );
                }
            });
        }
        Ok(())
    }

    fn serve_connection(&self, stream: TcpStream) -> std::io::Result<()> {
        stream.set_read_timeout(Some(self.limits.read_timeout))?;
        stream.set_write_timeout(Some(self.limits.write_timeout))?;
        stream.set_nodelay(true)?;
        let reader = BufReader::new(stream.try_clone()?);
        self.serve_stream(reader, stream)
    }
}

/// A reply the client did not read within [`Limits::write_timeout`].
#[derive(Debug, thiserror::Error)]
#[error("the client left its replies unread")]
struct UnreadReplies;

/// Why a connection that ended with `ended` was closed, where the cause was the client's: it left
/// its replies unread for `timeout` (a write that timed out). Other ends (the client hung up, went
/// silent, or the connection broke) are the client's to know and say nothing.
fn unread(ended: &std::io::Result<()>, timeout: Duration) -> std::result::Result<(), String> {
    match ended {
        Err(e) if e.get_ref().is_some_and(|r| r.is::<UnreadReplies>()) => Err(format!(
            "it left its replies unread for {} s",
            timeout.as_secs_f64()
        )),
        _ => Ok(()),
    }
}

enum Line {
    Text(Vec<u8>),
    TooLong,
}

/// Lines of at most `max` bytes; a longer one is skipped to its end and reported.
struct LimitedLines<R> {
    reader: R,
    max: usize,
}

impl<R: BufRead> LimitedLines<R> {
    fn new(reader: R, max: usize) -> Self {
        LimitedLines { reader, max }
    }

    fn next_line(&mut self) -> std::io::Result<Option<Line>> {
        let mut buf = Vec::new();
        let mut too_long = false;
        loop {
            let chunk = match self.reader.fill_buf() {
                Ok(c) => c,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if chunk.is_empty() {
                // End of stream: a last line without its newline still counts.
                return Ok(match (too_long, buf.is_empty()) {
                    (true, _) => Some(Line::TooLong),
                    (false, true) => None,
                    (false, false) => Some(Line::Text(buf)),
                });
            }
            let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
                Some(i) => (i, true),
                None => (chunk.len(), false),
            };
            if !too_long {
                if buf.len() + take > self.max {
                    too_long = true;
                    buf = Vec::new();
                } else {
                    buf.extend_from_slice(&chunk[..take]);
                }
            }
            self.reader.consume(take + usize::from(done));
            if done {
                return Ok(Some(if too_long {
                    Line::TooLong
                } else {
                    Line::Text(buf)
                }));
            }
        }
    }
}

#[cfg(test)]
mod tests;
