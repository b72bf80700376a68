//! The rovers' magnetometer: a hard-iron offset and noise on the Earth field, and the report's
//! calibration that takes the offset out.

use glam::DVec2;
use rand::Rng;

/// Hard-iron offset of a raw magnetometer, as a fraction of the Earth field's horizontal part:
/// a rover's motors and battery typically shift it by a large fraction; 0.3 is taken here.
pub const HARD_IRON_FRACTION: f64 = 0.3;
/// Magnetometer noise, fraction of the field, per axis.
pub const MAGNETOMETER_NOISE: f64 = 0.01;

/// The magnetometer reading's heading (radians) for a true heading, with offset and noise.
pub(super) fn magnetometer_heading(
    true_heading: f64,
    hard_iron: DVec2,
    calibration: DVec2,
    rng: &mut impl Rng,
) -> f64 {
    let field = DVec2::from_angle(true_heading);
    let noise = DVec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
        * (MAGNETOMETER_NOISE * 12f64.sqrt());
    let m = field + hard_iron + noise - calibration;
    m.y.atan2(m.x)
}

/// The report's calibration: turn a full circle on the spot, reading the magnetometer; the
/// offset is the midpoint of each axis's minimum and maximum.
pub fn calibrate(hard_iron: DVec2, samples: usize, rng: &mut impl Rng) -> DVec2 {
    let mut lo = DVec2::INFINITY;
    let mut hi = DVec2::NEG_INFINITY;
    for k in 0..samples {
        let h = std::f64::consts::TAU * k as f64 / samples as f64;
        let noise = DVec2::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
            * (MAGNETOMETER_NOISE * 12f64.sqrt());
        let m = DVec2::from_angle(h) + hard_iron + noise;
        lo = lo.min(m);
        hi = hi.max(m);
    }
    (lo + hi) / 2.0
}
