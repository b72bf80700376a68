//! The detector benchmark's built-in entries: the detection core at its defaults, at
//! pupil-apriltags' decimation, after deblurring each frame from its known motion, and behind
//! the blob pre-stage; and kornia-apriltag.

use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::motion::Motion;
use swarmcam_core::score::ScoredDetection;
use swarmcam_core::CameraModel;

use super::blob_stage::BlobStage;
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
    /// The same as `Core` read only in the blob pre-stage's candidates, small ones enlarged
    /// ([`BlobStage`]).
    CoreBlob,
    /// kornia-apriltag, a pure-Rust AprilTag decoder (no decimation), its corners the images
    /// of the tag's corners under its homography.
    Kornia,
}

impl Builtin {
    /// Every entry.
    pub const ALL: [Builtin; 5] = [
        Builtin::Core,
        Builtin::CoreDecimate2,
        Builtin::CoreDeblur,
        Builtin::CoreBlob,
        Builtin::Kornia,
    ];

    /// Its name, as `--builtin` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Core => "core",
            Builtin::CoreDecimate2 => "core-decimate-2",
            Builtin::CoreDeblur => "core-deblur",
            Builtin::CoreBlob => "core-blob",
            Builtin::Kornia => "kornia-apriltag",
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
    kornia: Option<((usize, usize), kornia_apriltag::AprilTagDecoder)>,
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
            kornia: None,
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
        if self.kind == Builtin::Kornia {
            return self.kornia(&gray);
        }
        let found = match self.kind {
            Builtin::CoreDeblur => {
                let gray = self.deblurred(frame, &gray)?;
                self.detector.detect(&gray)
            }
            Builtin::CoreBlob => BlobStage::default().detect(&mut self.detector, &gray)?,
            _ => self.detector.detect(&gray),
        };
        Ok(found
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

    /// kornia-apriltag's detections on `gray`.
    fn kornia(&mut self, gray: &GrayImage) -> Result<Vec<ScoredDetection>> {
        use kornia_apriltag::family::TagFamilyKind;
        use kornia_apriltag::{AprilTagDecoder, DecodeTagsConfig};
        use kornia_image::{allocator::CpuAllocator, Image, ImageSize};
        let size = ImageSize {
            width: gray.width() as usize,
            height: gray.height() as usize,
        };
        let failed =
            |e: &dyn std::fmt::Display| Error::ExternalDetector(format!("kornia-apriltag: {e}"));
        if self
            .kornia
            .as_ref()
            .is_none_or(|(s, _)| *s != (size.width, size.height))
        {
            let mut config = DecodeTagsConfig::new(vec![TagFamilyKind::Tag36H11]);
            config.downscale_factor = 1;
            let decoder = AprilTagDecoder::new(config, size).map_err(|e| failed(&e))?;
            self.kornia = Some(((size.width, size.height), decoder));
        }
        let Some((_, decoder)) = self.kornia.as_mut() else {
            return Ok(Vec::new());
        };
        let img = Image::<u8, 1, _>::new(size, gray.data().to_vec(), CpuAllocator)
            .map_err(|e| failed(&e))?;
        let found = decoder.decode(&img).map_err(|e| failed(&e));
        // The decoder keeps its union-find and clusters from one image to the next unless
        // cleared: without this, every frame after the first is read through the first's
        // components (the suite's recall was 0.042 so).
        decoder.clear();
        let found = found?;
        Ok(found
            .iter()
            .map(|t| {
                let h = t.quad.homography.map(|v| v as f64);
                let project = |[u, v]: [f64; 2]| {
                    let z = h[6] * u + h[7] * v + h[8];
                    [
                        (h[0] * u + h[1] * v + h[2]) / z,
                        (h[3] * u + h[4] * v + h[5]) / z,
                    ]
                };
                ScoredDetection {
                    id: t.id as u32,
                    corners_px: swarmcam_core::scene::APRILTAG_CORNERS.map(project),
                    family: None,
                    pose_camera: None,
                    score: Some(t.decision_margin as f64),
                }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector_bench::blob_stage::tests::frame;

    #[test]
    fn kornia_reads_each_frame_afresh() {
        let mut entry = BuiltinDetector::new(Builtin::Kornia).unwrap();
        let (a, b) = (frame(&[(3, 10, 10, 4)]), frame(&[(17, 100, 60, 4)]));
        let ids = |found: &[ScoredDetection]| found.iter().map(|d| d.id).collect::<Vec<_>>();
        let first = entry.kornia(&a).unwrap();
        assert_eq!(ids(&first), [3]);
        assert_eq!(ids(&entry.kornia(&b).unwrap()), [17]);
        let again = entry.kornia(&a).unwrap();
        assert_eq!(ids(&again), [3]);
        assert_eq!(first[0].corners_px, again[0].corners_px);
    }
}
