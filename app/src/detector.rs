//! Another tag detector run on rendered frames as a sweep goes: a command a frame
//! (`{image}` in it) or one long-running process that takes a request a line and replies a
//! line (docs/detectors.md), or any [`ExternalDetector`] (Python's callable).

use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};

use swarmcam_core::score::ScoredDetection;

use crate::error::{Error, Result};
use crate::score::{parse_detection, parse_detection_line};

/// A rendered frame handed to a detector.
pub struct FrameImage<'a> {
    /// The frame as a PNG file.
    pub png: &'a Path,
    /// Its pixels, RGB, row-major.
    pub rgb: &'a [u8],
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Its index in the sweep.
    pub index: u64,
}

/// A tag detector other than the detection core.
pub trait ExternalDetector {
    /// Its name in tables and plots.
    fn name(&self) -> &str;
    /// Its detections on `frame`, in the labels' pixel convention.
    fn detect(&mut self, frame: &FrameImage<'_>) -> Result<Vec<ScoredDetection>>;
}

/// The error of a detector command.
fn failed(command: &str, message: impl std::fmt::Display) -> Error {
    Error::ExternalDetector(format!("--detector-cmd `{command}`: {message}"))
}

/// The last non-blank line of what a command wrote to its standard error.
fn last_line(text: &str) -> String {
    text.lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .map_or_else(
            || "(nothing on its standard error)".into(),
            |l| l.trim().to_string(),
        )
}

/// A shell word for `path`.
fn quoted(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}

/// A detector behind a shell command.
pub struct DetectorCommand {
    command: String,
    name: String,
    pixel_centre: f64,
    server: Option<Server>,
}

/// The long-running process of a command without `{image}`.
struct Server {
    child: Child,
    stdin: Option<ChildStdin>,
    stdout: BufReader<ChildStdout>,
    stderr: Arc<Mutex<String>>,
}

impl DetectorCommand {
    /// The command `command` (run by `sh -c`), named `name`, whose corners put pixel centres at
    /// `pixel_centre` (0.5: AprilTag's; 0: OpenCV's). With `{image}` in it, it runs once a
    /// frame with the PNG's path there and prints a detection a line; without, it starts now
    /// and gets a request a line (`{"image": PATH, "frame": N, "width": W, "height": H}`) on
    /// its standard input, replying with one line: a JSON array of detections.
    pub fn start(command: &str, name: &str, pixel_centre: f64) -> Result<Self> {
        if command.trim().is_empty() {
            return Err(failed(command, "empty: give a command"));
        }
        let server = if command.contains("{image}") {
            None
        } else {
            let mut child = Command::new("sh")
                .args(["-c", command])
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .map_err(|e| failed(command, format!("cannot start sh: {e}")))?;
            let stderr = Arc::new(Mutex::new(String::new()));
            if let Some(mut pipe) = child.stderr.take() {
                let keep = Arc::clone(&stderr);
                std::thread::spawn(move || {
                    let mut buf = [0u8; 4096];
                    while let Ok(n) = pipe.read(&mut buf) {
                        if n == 0 {
                            break;
                        }
                        if let Ok(mut s) = keep.lock() {
                            s.push_str(&String::from_utf8_lossy(&buf[..n]));
                            let cut = s.len().saturating_sub(8192);
                            let cut = (cut..s.len()).find(|&i| s.is_char_boundary(i)).unwrap_or(0);
                            s.drain(..cut);
                        }
                    }
                });
            }
            let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
                return Err(failed(command, "its pipes did not open"));
            };
            Some(Server {
                child,
                stdin: Some(stdin),
                stdout: BufReader::new(stdout),
                stderr,
            })
        };
        Ok(DetectorCommand {
            command: command.to_string(),
            name: name.to_string(),
            pixel_centre,
            server,
        })
    }

    /// Parses the detections of one reply: `lines` of one detection each.
    fn parse_lines(&self, text: &str) -> Result<Vec<ScoredDetection>> {
        text.lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(n, l)| {
                parse_detection_line(l, self.pixel_centre)
                    .map(|(_, _, d)| d)
                    .map_err(|m| failed(&self.command, format!("output line {}: {m}", n + 1)))
            })
            .collect()
    }

    /// Runs the command once on `png`.
    fn run_once(&self, png: &Path) -> Result<Vec<ScoredDetection>> {
        let text = self.command.replace("{image}", &quoted(png));
        let o = Command::new("sh")
            .args(["-c", &text])
            .stdin(Stdio::null())
            .output()
            .map_err(|e| failed(&self.command, format!("cannot start sh: {e}")))?;
        if !o.status.success() {
            return Err(failed(
                &self.command,
                format!(
                    "exited ({}) on {}: {}",
                    o.status,
                    png.display(),
                    last_line(&String::from_utf8_lossy(&o.stderr))
                ),
            ));
        }
        self.parse_lines(&String::from_utf8_lossy(&o.stdout))
    }

    /// Asks the running process about `frame`.
    fn ask(&mut self, frame: &FrameImage<'_>) -> Result<Vec<ScoredDetection>> {
        let command = self.command.clone();
        let pixel_centre = self.pixel_centre;
        let Some(server) = self.server.as_mut() else {
            return self.run_once(frame.png);
        };
        let gone = |server: &mut Server, what: &str| {
            // Its last words reach the buffer, and its status the system, as it exits.
            std::thread::sleep(std::time::Duration::from_millis(100));
            let status = server
                .child
                .try_wait()
                .ok()
                .flatten()
                .map_or_else(String::new, |s| format!(" ({s})"));
            let said = server
                .stderr
                .lock()
                .map(|s| last_line(&s))
                .unwrap_or_default();
            failed(&command, format!("{what}{status}: {said}"))
        };
        let request = serde_json::json!({
            "image": frame.png.display().to_string(),
            "frame": frame.index,
            "width": frame.width,
            "height": frame.height,
        });
        let sent = server
            .stdin
            .as_mut()
            .map(|w| writeln!(w, "{request}").and_then(|_| w.flush()));
        if !matches!(sent, Some(Ok(()))) {
            return Err(gone(server, "it stopped reading requests"));
        }
        let mut reply = String::new();
        match server.stdout.read_line(&mut reply) {
            Ok(0) | Err(_) => return Err(gone(server, "it exited without replying")),
            Ok(_) => {}
        }
        let items: Vec<serde_json::Value> = match serde_json::from_str(&reply) {
            Ok(serde_json::Value::Array(items)) => items,
            Ok(serde_json::Value::Object(mut o)) if o.contains_key("detections") => {
                match o.remove("detections") {
                    Some(serde_json::Value::Array(items)) => items,
                    _ => return Err(failed(&command, "its reply's `detections` is not an array")),
                }
            }
            _ => {
                let shown: String = reply.trim().chars().take(80).collect();
                return Err(failed(
                    &command,
                    format!(
                        "its reply to frame {} is not a JSON array of detections: {shown:?}",
                        frame.index
                    ),
                ));
            }
        };
        items
            .into_iter()
            .enumerate()
            .map(|(k, v)| {
                parse_detection(v, pixel_centre)
                    .map(|(_, _, d)| d)
                    .map_err(|m| {
                        failed(
                            &command,
                            format!("reply to frame {}, detection {}: {m}", frame.index, k + 1),
                        )
                    })
            })
            .collect()
    }
}

impl ExternalDetector for DetectorCommand {
    fn name(&self) -> &str {
        &self.name
    }

    fn detect(&mut self, frame: &FrameImage<'_>) -> Result<Vec<ScoredDetection>> {
        self.ask(frame)
    }
}

impl Drop for DetectorCommand {
    /// Closes the process's input (its cue to exit), waits for it a moment, then stops it.
    fn drop(&mut self) {
        let Some(server) = self.server.as_mut() else {
            return;
        };
        drop(server.stdin.take());
        for _ in 0..40 {
            if matches!(server.child.try_wait(), Ok(Some(_))) {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(25));
        }
        let _ = server.child.kill();
        let _ = server.child.wait();
    }
}
