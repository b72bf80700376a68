//! The detector benchmark's suite: fixed, versioned and seeded sweeps of the conditions that
//! defeat tag detection, rendered once into a folder and reused while its hash holds.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use swarmcam_core::scene::Lighting;
use swarmcam_core::CameraModel;

use crate::error::{Error, Result};
use crate::sweep::{Param, Sweep};

/// The suite's version: a change to [`AXES`], [`FRAMES_A_VALUE`] or [`SEED`] is a new one.
pub const SUITE_VERSION: u32 = 1;
/// Frames rendered a value.
pub const FRAMES_A_VALUE: u32 = 8;
/// The seed of every axis's poses, layouts and noise.
pub const SEED: u64 = 42;

/// One axis of the suite: a sweep of one condition with the others held.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Axis {
    /// Its name in the report.
    pub name: &'static str,
    /// The condition swept.
    pub param: Param,
    /// Its values.
    pub values: &'static [f64],
    /// The light.
    pub lighting: Lighting,
    /// The rover's turn rate where it is not swept, deg/s.
    pub turn_degps: f64,
    /// A polariser in front of the lens.
    pub polarizer: bool,
    /// The camera preset.
    pub camera: &'static str,
}

/// An axis indoors, still, through the real (colour) webcam.
const fn indoor(name: &'static str, param: Param, values: &'static [f64]) -> Axis {
    Axis {
        name,
        param,
        values,
        lighting: Lighting::Indoor,
        turn_degps: 0.0,
        polarizer: false,
        camera: "swarmie",
    }
}

/// The suite, version 1: turning, driving, distance, the sun's elevation (bare and
/// polarised) and bearing, a fixed exposure while turning, the rolling shutter while turning,
/// and turning through the webcam without its colour filter.
pub const AXES: [Axis; 9] = [
    indoor("turn", Param::Turn, &[0.0, 30.0, 60.0, 90.0, 120.0]),
    indoor("speed", Param::Speed, &[0.0, 0.1, 0.2, 0.3, 0.5]),
    indoor(
        "distance",
        Param::Distance,
        &[0.2, 0.4, 0.6, 0.8, 1.0, 1.25, 1.5],
    ),
    Axis {
        lighting: Lighting::MiddaySun,
        ..indoor(
            "sun-elevation",
            Param::SunElevation,
            &[20.0, 40.0, 60.0, 80.0],
        )
    },
    Axis {
        lighting: Lighting::MiddaySun,
        polarizer: true,
        ..indoor(
            "sun-elevation-polarised",
            Param::SunElevation,
            &[20.0, 40.0, 60.0, 80.0],
        )
    },
    Axis {
        lighting: Lighting::MiddaySun,
        ..indoor("sun-bearing", Param::SunBearing, &[0.0, 60.0, 120.0, 180.0])
    },
    Axis {
        turn_degps: 30.0,
        ..indoor(
            "exposure-turning-30",
            Param::Exposure,
            &[1.0, 2.0, 5.0, 10.0, 20.0],
        )
    },
    Axis {
        turn_degps: 45.0,
        ..indoor(
            "rolling-shutter-turning-45",
            Param::RollingShutter,
            &[0.0, 10.0, 20.0, 33.0],
        )
    },
    Axis {
        camera: "swarmie-rgb",
        ..indoor(
            "turn-without-colour-filter",
            Param::Turn,
            &[0.0, 30.0, 60.0, 90.0, 120.0],
        )
    },
];

/// The suite's hash: SHA-256 of its definition (version, axes, frames a value, seed) and
/// swarmcam's version, which two teams' report cards must share to compare.
pub fn suite_hash() -> String {
    let definition = serde_json::json!({
        "version": SUITE_VERSION,
        "swarmcam_version": env!("CARGO_PKG_VERSION"),
        "frames_a_value": FRAMES_A_VALUE,
        "seed": SEED,
        "axes": AXES,
    });
    format!("{:x}", Sha256::digest(definition.to_string().as_bytes()))
}

/// What a rendered suite is: `suite.json` in its folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteInfo {
    /// [`SUITE_VERSION`].
    pub version: u32,
    /// [`suite_hash`].
    pub hash: String,
    /// swarmcam's version.
    pub swarmcam_version: String,
    /// The adapter that rendered it (frames are the same bytes on the same machine).
    pub adapter: String,
    /// Frames in all.
    pub frames: u64,
    /// Labelled tags in all (the tags scored).
    pub labelled: u64,
    /// SHA-256 over every frame's PNG, in axis and name order: equal for two suites that
    /// rendered the same pixels.
    pub images_sha256: String,
    /// Seconds it took to render.
    pub render_s: f64,
}

/// The folder of an axis's frames and labels in a suite's folder.
pub fn axis_dir(suite: &Path, axis: &Axis) -> PathBuf {
    suite.join(axis.name)
}

impl Axis {
    /// The sweep that renders it into `out`.
    fn sweep(&self, out: PathBuf) -> Result<Sweep> {
        let camera = CameraModel::from_name_or_file(self.camera)?;
        Ok(Sweep {
            frames: FRAMES_A_VALUE,
            seed: SEED,
            turn_degps: self.turn_degps,
            lighting: self.lighting,
            polarizer: self.polarizer,
            frames_out: Some(out),
            ..Sweep::new(self.param, self.values.to_vec(), camera)
        })
    }
}

/// SHA-256 over the PNG files of every axis under `dir`.
fn images_sha256(dir: &Path) -> Result<String> {
    let mut h = Sha256::new();
    for axis in &AXES {
        let d = axis_dir(dir, axis);
        let mut pngs: Vec<PathBuf> = std::fs::read_dir(&d)
            .map_err(Error::io("read", &d))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "png"))
            .collect();
        pngs.sort();
        for p in pngs {
            h.update(std::fs::read(&p).map_err(Error::io("read", &p))?);
        }
    }
    Ok(format!("{:x}", h.finalize()))
}

/// The suite in `dir`: read from its `suite.json` when that is this suite's (same hash), else
/// rendered anew into a sibling folder and moved into place, so that a killed render never
/// leaves a half suite where a whole one is looked for. The flag says whether it was rendered.
pub fn ensure(dir: &Path, adapter: Option<&str>) -> Result<(SuiteInfo, bool)> {
    let info_path = dir.join("suite.json");
    if let Ok(text) = std::fs::read_to_string(&info_path) {
        if let Ok(info) = serde_json::from_str::<SuiteInfo>(&text) {
            if info.hash == suite_hash() {
                return Ok((info, false));
            }
        }
    }
    if dir.exists() && !info_path.exists() {
        let empty = std::fs::read_dir(dir)
            .map_err(Error::io("read", dir))?
            .next()
            .is_none();
        if !empty {
            return Err(Error::Folder {
                path: dir.to_path_buf(),
                message: "not a detector-bench suite (no suite.json): give a new or empty folder"
                    .into(),
            });
        }
    }
    let name = dir
        .file_name()
        .map_or_else(|| "suite".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.with_file_name(format!(".{name}.rendering"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(Error::io("create", &tmp))?;
    let started = Instant::now();
    let mut adapter_name = String::new();
    let mut frames = 0u64;
    let mut labelled = 0u64;
    for axis in &AXES {
        let result = axis.sweep(axis_dir(&tmp, axis))?.run(adapter)?;
        adapter_name = result.adapter;
        frames += result.points.iter().map(|p| p.frames as u64).sum::<u64>();
        labelled += result.points.iter().map(|p| p.labelled as u64).sum::<u64>();
    }
    let info = SuiteInfo {
        version: SUITE_VERSION,
        hash: suite_hash(),
        swarmcam_version: env!("CARGO_PKG_VERSION").into(),
        adapter: adapter_name,
        frames,
        labelled,
        images_sha256: images_sha256(&tmp)?,
        render_s: started.elapsed().as_secs_f64(),
    };
    let mut json = serde_json::to_vec_pretty(&info)?;
    json.push(b'\n');
    crate::files::write_all_or_nothing(&[(tmp.join("suite.json"), json)])?;
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(Error::io("remove", dir))?;
    }
    std::fs::rename(&tmp, dir).map_err(Error::io("create", dir))?;
    Ok((info, true))
}
