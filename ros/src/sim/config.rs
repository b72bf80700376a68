//! What `swarmcam sim` simulates, and its check.

use std::path::PathBuf;

use swarmcam_core::{CameraModel, Scene};
use swarmcam_renderer::ShotSpec;
use swarmcam_sim_bridge::world::odometry::OdometryModel;

use crate::{Error, Result};

/// The most rovers a run takes.
pub const MAX_ROVERS: usize = 16;

/// Where `/NAME/targets` come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Targets {
    /// Detected on rendered frames (images published too).
    #[default]
    Camera,
    /// The trial's visibility model: no frames.
    Model,
}

/// How fast simulated time runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// This many simulated seconds a wall second.
    Factor(f64),
    /// As fast as the world, the cameras and the clients go.
    Max,
}

/// What `swarmcam sim` simulates.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// Rover names.
    pub rovers: Vec<String>,
    /// The arena as rendered (walls, home, light); its cubes are the world's at the start.
    pub scene: Scene,
    /// The camera every rover carries.
    pub camera: CameraModel,
    /// Camera frames a second per rover.
    pub camera_rate_hz: f64,
    /// Where targets come from.
    pub targets: Targets,
    /// Simulated minutes; then the run stops.
    pub minutes: f64,
    /// How fast.
    pub pace: Pace,
    /// Publish `/NAME/mode` = 2, latched.
    pub auto_mode: bool,
    /// The rovers' odometry.
    pub odometry: OdometryModel,
    /// Stamp with the wall clock and leave `/use_sim_time` false.
    pub wall_time: bool,
    /// Record every published message here.
    pub record: Option<PathBuf>,
    /// The shot of every frame (its motion and seed replaced by each frame's).
    pub spec: ShotSpec,
    /// Seed of the sonars' noise, the odometry's drift and the model's reads.
    pub seed: u64,
    /// The GPU adapter whose name contains this.
    pub adapter: Option<String>,
}

impl SimConfig {
    /// Refuses names ROS would not take, duplicates and values out of range, naming the flag.
    pub fn check(&self) -> Result<()> {
        let bad = |s: String| Err(Error::BadInput(s));
        if self.rovers.is_empty() || self.rovers.len() > MAX_ROVERS {
            return bad(format!(
                "--rovers: name 1 to {MAX_ROVERS} rovers, e.g. --rovers achilles,aeneas,ajax"
            ));
        }
        crate::node::check_rover_names(&self.rovers)?;
        if !(self.camera_rate_hz.is_finite()
            && self.camera_rate_hz > 0.0
            && self.camera_rate_hz <= 30.0)
        {
            return bad(format!(
                "--camera-rate-hz {}: use more than 0 and at most 30",
                self.camera_rate_hz
            ));
        }
        if !(self.minutes.is_finite() && self.minutes > 0.0 && self.minutes <= 24.0 * 60.0) {
            return bad(format!(
                "--minutes {}: use more than 0 and at most 1440 (simulated minutes)",
                self.minutes
            ));
        }
        if let Pace::Factor(x) = self.pace {
            if !(x.is_finite() && x > 0.0 && x <= 1000.0) {
                return bad(format!(
                    "--real-time-factor {x}: use more than 0 and at most 1000, or max"
                ));
            }
        }
        if self.scene.arena.is_none() {
            return bad("--scene: the simulator needs an arena with walls ([arena] size_m)".into());
        }
        crate::node::check_shot_options(&self.scene, &self.camera, &self.spec)
    }

    pub(crate) fn arena_m(&self) -> f64 {
        self.scene.arena.as_ref().map_or(15.0, |a| a.size_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{every, ODOMETRY_HZ};
    use swarmcam_sim_bridge::world::sonar::SONAR_HZ;

    fn config() -> SimConfig {
        SimConfig {
            rovers: vec!["achilles".into(), "aeneas".into()],
            scene: Scene::default_arena(),
            camera: CameraModel::swarmie(),
            camera_rate_hz: 6.0,
            targets: Targets::Camera,
            minutes: 1.0,
            pace: Pace::Factor(1.0),
            auto_mode: true,
            odometry: OdometryModel::Drift,
            wall_time: false,
            record: None,
            spec: ShotSpec::default(),
            seed: 0,
            adapter: None,
        }
    }

    #[test]
    fn configs_are_checked_with_the_flag_named() {
        assert!(config().check().is_ok());
        let bad = |f: fn(&mut SimConfig)| {
            let mut c = config();
            f(&mut c);
            c.check().unwrap_err().to_string()
        };
        assert!(bad(|c| c.rovers.clear()).contains("--rovers"));
        assert!(bad(|c| c.rovers[1] = "achilles".into()).contains("named twice"));
        assert!(bad(|c| c.camera_rate_hz = f64::NAN).contains("--camera-rate-hz NaN"));
        assert!(bad(|c| c.minutes = 0.0).contains("--minutes 0"));
        assert!(bad(|c| c.pace = Pace::Factor(-2.0)).contains("--real-time-factor -2"));
        assert!(bad(|c| c.scene.arena = None).contains("arena"));
        // 10 ms steps: the sonars' 5 Hz, odometry's 10 Hz and a second's score in whole steps.
        assert_eq!(
            (every(SONAR_HZ), every(ODOMETRY_HZ), every(1.0)),
            (20, 10, 100)
        );
    }
}
