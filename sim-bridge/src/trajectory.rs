//! Recorded trajectories to replay: CSV (`t,x,y,heading[,speed,turn]`, an optional header
//! line, `#` comments) or JSON lines (`{"t": 0.0, "x": 0.0, "y": 0.0, "heading": 90.0,
//! "speed": 0.2, "turn": 0.0}`, speed and turn optional). Times in seconds, strictly
//! increasing; positions in metres; heading in degrees counter-clockwise from +x; speed m/s and
//! turn deg/s. Where the file gives no speeds, a sample's own are estimated from its
//! neighbours, and between samples the segment's motion is used (what the linear interpolation
//! of the poses drives).

use std::path::Path;

use serde::Deserialize;
use swarmcam_core::frames::wrap_angle;
use swarmcam_core::Pose2;

use crate::{Error, Result};

/// One sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, seconds.
    pub t_s: f64,
    /// Pose of the base link.
    pub pose: Pose2,
    /// Forward speed, m/s.
    pub speed_mps: f64,
    /// Turn rate, rad/s counter-clockwise.
    pub turn_radps: f64,
}

/// A trajectory: samples in time order.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// The samples (speeds and turn rates not in the file are estimated from the neighbours).
    pub samples: Vec<Sample>,
    /// Whether each sample's file line gave its speed and its turn rate.
    given: Vec<(bool, bool)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonSample {
    t: f64,
    x: f64,
    y: f64,
    heading: f64,
    #[serde(default)]
    speed: Option<f64>,
    #[serde(default)]
    turn: Option<f64>,
}

impl Trajectory {
    /// Reads a file: JSON lines if its first data line starts with `{`, else CSV.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|reason| Error::Io {
            path: path.display().to_string(),
            reason,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses text; `name` names it in messages.
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        // A JSON key or value can hold an escaped newline, which the parser's message quotes
        // decoded: escape control characters so that the error stays one line (fuzz target
        // `trajectory`).
        let err = |line: usize, message: String| Error::Trajectory {
            path: name.to_string(),
            line,
            message: swarmcam_core::error::shown(&message),
        };
        // (line, t, x, y, heading, speed, turn)
        type Row = (usize, f64, f64, f64, f64, Option<f64>, Option<f64>);
        let mut raw: Vec<Row> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            let l = line.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            if l.starts_with('{') {
                let s: JsonSample = serde_json::from_str(l)
                    .map_err(|e| err(n, format!("{e}; expected {{\"t\", \"x\", \"y\", \"heading\"[, \"speed\", \"turn\"]}}")))?;
                raw.push((n, s.t, s.x, s.y, s.heading, s.speed, s.turn));
                continue;
            }
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if raw.is_empty() && fields.first().is_some_and(|f| f.parse::<f64>().is_err()) {
                continue; // the header
            }
            if !(4..=6).contains(&fields.len()) {
                return Err(err(
                    n,
                    format!(
                        "{} fields; expected t,x,y,heading[,speed,turn]",
                        fields.len()
                    ),
                ));
            }
            let mut v = [0.0; 6];
            for (k, f) in fields.iter().enumerate() {
                v[k] = f
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| err(n, format!("`{f}` is not a finite number")))?;
            }
            let opt = |k: usize| (k < fields.len()).then_some(v[k]);
            raw.push((n, v[0], v[1], v[2], v[3], opt(4), opt(5)));
        }
        if raw.is_empty() {
            return Err(err(1, "no samples; give lines of t,x,y,heading".into()));
        }
        for (n, t, x, y, h, s, w) in &raw {
            let all = [*t, *x, *y, *h, s.unwrap_or(0.0), w.unwrap_or(0.0)];
            if !all.iter().all(|v| v.is_finite()) {
                return Err(err(*n, "every value must be a finite number".into()));
            }
        }
        for p in raw.windows(2) {
            if p[1].1 <= p[0].1 {
                return Err(err(
                    p[1].0,
                    format!(
                        "t = {} does not come after {}: times must increase",
                        p[1].1, p[0].1
                    ),
                ));
            }
        }
        let poses: Vec<Pose2> = raw.iter().map(|r| Pose2::new_deg(r.2, r.3, r.4)).collect();
        let samples = (0..raw.len())
            .map(|i| {
                // Missing speeds from the neighbours: central differences, one-sided at ends.
                let (a, b) = (i.saturating_sub(1), (i + 1).min(raw.len() - 1));
                let dt = raw[b].1 - raw[a].1;
                let (fd_v, fd_w) = if dt > 0.0 {
                    let d = poses[b].position() - poses[a].position();
                    let heading = poses[i].heading_rad;
                    let forward = d.dot(glam::DVec2::from_angle(heading));
                    (
                        forward / dt,
                        wrap_angle(poses[b].heading_rad - poses[a].heading_rad) / dt,
                    )
                } else {
                    (0.0, 0.0)
                };
                Sample {
                    t_s: raw[i].1,
                    pose: poses[i],
                    speed_mps: raw[i].5.unwrap_or(fd_v),
                    turn_radps: raw[i].6.map(f64::to_radians).unwrap_or(fd_w),
                }
            })
            .collect();
        let given = raw.iter().map(|r| (r.5.is_some(), r.6.is_some())).collect();
        Ok(Trajectory { samples, given })
    }

    /// The state at `t_s`: linear between samples (heading the shorter way round), held at the
    /// ends.
    pub fn at(&self, t_s: f64) -> Sample {
        let s = &self.samples;
        if t_s <= s[0].t_s {
            return s[0];
        }
        if t_s >= s[s.len() - 1].t_s {
            return s[s.len() - 1];
        }
        let i = s.partition_point(|x| x.t_s <= t_s) - 1;
        let (a, b) = (&s[i], &s[i + 1]);
        let f = (t_s - a.t_s) / (b.t_s - a.t_s);
        let lerp = |x: f64, y: f64| x + (y - x) * f;
        Sample {
            t_s,
            pose: Pose2 {
                x_m: lerp(a.pose.x_m, b.pose.x_m),
                y_m: lerp(a.pose.y_m, b.pose.y_m),
                heading_rad: a.pose.heading_rad
                    + wrap_angle(b.pose.heading_rad - a.pose.heading_rad) * f,
            },
            // Recorded speeds are interpolated; without them, the segment's own motion (what
            // the linear interpolation of the poses drives).
            speed_mps: if self.given[i].0 && self.given[i + 1].0 {
                lerp(a.speed_mps, b.speed_mps)
            } else {
                (b.pose.position() - a.pose.position()).dot(glam::DVec2::from_angle(
                    a.pose.heading_rad + wrap_angle(b.pose.heading_rad - a.pose.heading_rad) * f,
                )) / (b.t_s - a.t_s)
            },
            turn_radps: if self.given[i].1 && self.given[i + 1].1 {
                lerp(a.turn_radps, b.turn_radps)
            } else {
                wrap_angle(b.pose.heading_rad - a.pose.heading_rad) / (b.t_s - a.t_s)
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_json_lines_agree() {
        let csv = "t,x,y,heading\n0,0,0,0\n1,0.2,0,0\n2,0.2,0,90\n";
        let json = "{\"t\":0,\"x\":0,\"y\":0,\"heading\":0}\n{\"t\":1,\"x\":0.2,\"y\":0,\"heading\":0}\n{\"t\":2,\"x\":0.2,\"y\":0,\"heading\":90}\n";
        let a = Trajectory::parse(csv, "a.csv").unwrap();
        let b = Trajectory::parse(json, "b.jsonl").unwrap();
        assert_eq!(a, b);
        // Speeds from the samples: 0.2 m/s at the start, turning 90 deg/s at the end.
        assert!((a.samples[0].speed_mps - 0.2).abs() < 1e-12);
        assert!((a.samples[2].turn_radps - 90f64.to_radians()).abs() < 1e-12);
        let mid = a.at(1.5);
        assert!((mid.pose.heading_rad - 45f64.to_radians()).abs() < 1e-12);
        assert_eq!(a.at(-1.0).pose, a.samples[0].pose);
    }

    #[test]
    fn headings_interpolate_the_short_way() {
        let t = Trajectory::parse("0,0,0,170\n1,0,0,-170\n", "w.csv").unwrap();
        let h = t.at(0.5).pose.heading_rad.to_degrees();
        assert!((h - 180.0).abs() < 1e-9, "{h}");
        // Explicit speeds win over differences.
        let t = Trajectory::parse("0,0,0,0,0.1,5\n1,1,0,0,0.1,5\n", "s.csv").unwrap();
        assert!((t.samples[0].speed_mps - 0.1).abs() < 1e-12);
        assert!((t.samples[0].turn_radps - 5f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn bad_lines_name_the_line() {
        for (text, needle) in [
            ("0,0,0,0\n0,1,0,0\n", "line 2"),
            ("0,0,0\n", "3 fields"),
            ("0,0,x,0\n", "`x`"),
            ("{\"t\":0,\"x\":0}\n", "line 1"),
            ("# nothing\n", "no samples"),
            // An escaped newline in a JSON key comes out escaped (fuzz/corpus/trajectory/).
            (
                "{\"t\": 0, \"head\\ning\": 0}\n",
                "unknown field `head\\ning`",
            ),
        ] {
            let e = Trajectory::parse(text, "bad.csv").unwrap_err().to_string();
            assert!(e.contains("bad.csv") && e.contains(needle), "{text}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }
}
