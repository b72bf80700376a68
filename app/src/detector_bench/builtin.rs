//! The detector benchmark's built-in entries: the detection core at its defaults, at
//! pupil-apriltags' decimation, and after deblurring each frame from its known motion.

use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::motion::Motion;
use swarmcam_core::score::ScoredDetection;
use swarmcam_core::CameraModel;

use crate::error::{Error, Result};
use crate::score::LabelledFrame;

/// A built-in entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Builtin {
    /// The detection core: the C AprilTag 3 library at its defaults (no decimation).
    Core,
    /// The same, decimating by 2 before finding quads (pupil-apriltags' default).
    CoreDecimate2,
    /// The same as `Core` on each frame deblurred from the rover's known motion and exposure
    /// (its labels' `shot`).
    CoreDeblur,
}

impl Builtin {
    /// Every entry.
    pub const ALL: [Builtin; 3] = [Builtin::Core, Builtin::CoreDecimate2, Builtin::CoreDeblur];

    /// Its name, as `--builtin` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Core => "core",
            Builtin::CoreDecimate2 => "core-decimate-2",
            Builtin::CoreDeblur => "core-deblur",
        }
    }

    /// The entry of a name.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|b| b.name()).collect();
                Error::invalid("--builtin", name, format!("use {}", names.join(", ")))
            })
    }
}

/// A built-in entry, ready to read frames.
pub struct BuiltinDetector {
    kind: Builtin,
    detector: Detector,
    deblurrer: Option<(String, Deblurrer)>,
}

impl BuiltinDetector {
    /// The entry `kind`.
    pub fn new(kind: Builtin) -> Result<Self> {
        let config = DetectorConfig {
            quad_decimate: if kind == Builtin::CoreDecimate2 {
                2.0
            } else {
                DetectorConfig::default().quad_decimate
            },
            ..DetectorConfig::default()
        };
        Ok(BuiltinDetector {
            kind,
            detector: Detector::new(&config)?,
            deblurrer: None,
        })
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// Its detections on `frame`'s image `rgb`.
    pub fn detect(
        &mut self,
        frame: &LabelledFrame,
        rgb: &image::RgbImage,
    ) -> Result<Vec<ScoredDetection>> {
        let gray = GrayImage::from_rgb(rgb.width(), rgb.height(), rgb.as_raw())?;
        let gray = if self.kind == Builtin::CoreDeblur {
            self.deblurred(frame, &gray)?
        } else {
            gray
        };
        Ok(self
            .detector
            .detect(&gray)
            .into_iter()
            .map(|d| ScoredDetection {
                id: d.id,
                corners_px: d.corners_px,
                family: None,
                pose_camera: None,
                score: Some(d.decision_margin as f64),
            })
            .collect())
    }

    /// `gray` deblurred from its frame's motion and exposure, through its camera.
    fn deblurred(&mut self, frame: &LabelledFrame, gray: &GrayImage) -> Result<GrayImage> {
        let shot = &frame.labels.shot;
        let motion = Motion::new(shot.speed_mps, shot.turn_degps)?;
        if motion.is_still() {
            return Ok(gray.clone());
        }
        let name = &frame.labels.camera.name;
        if self.deblurrer.as_ref().is_none_or(|(n, _)| n != name) {
            let camera = CameraModel::from_name_or_file(name)?;
            self.deblurrer = Some((name.clone(), Deblurrer::new(&camera)));
        }
        let Some((_, deblurrer)) = self.deblurrer.as_mut() else {
            return Ok(gray.clone());
        };
        let settings = DeblurSettings {
            motion,
            exposure_s: shot.exposure_s,
            nsr: None,
        };
        Ok(deblurrer.deblur(gray, &settings)?)
    }
}
