//! The camera's visible ground: the trapezoid the UH report measured with a tape (Fig. 4),
//! extracted the same way from a render's ground points or from the camera model's rays.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::camera::{
    CameraModel, REPORT_FAR_M, REPORT_HALF_WIDTH_LEGIBLE_M, REPORT_HALF_WIDTH_NEAR_M,
    REPORT_LEGIBLE_M, REPORT_NEAR_M,
};
use crate::map::CameraMapper;

/// Step along image edges when searching them, pixels.
const EDGE_STEP_PX: f64 = 0.125;

/// The visible ground, robot frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trapezoid {
    /// Nearest visible ground on the centre line (x^r = 0): the image's bottom edge.
    pub near_m: f64,
    /// Farthest visible ground on the centre line: the image's top edge.
    pub far_m: f64,
    /// Half the distance between the ground points of the image's bottom corners.
    pub half_width_near_m: f64,
    /// Half the width of the view where it is 1.27 m ahead (along the image's side edges).
    pub half_width_at_1_27_m: Option<f64>,
}

/// The report's tape-measure values.
pub const REPORT: Trapezoid = Trapezoid {
    near_m: REPORT_NEAR_M,
    far_m: REPORT_FAR_M,
    half_width_near_m: REPORT_HALF_WIDTH_NEAR_M,
    half_width_at_1_27_m: Some(REPORT_HALF_WIDTH_LEGIBLE_M),
};

/// Why the trapezoid could not be measured.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FovError {
    /// Part of the needed image edge does not see the ground.
    #[error("the {0} of the image does not see the ground")]
    NoGround(&'static str),
}

fn crossing(
    samples: impl Iterator<Item = DVec2>,
    robot_at: &dyn Fn(DVec2) -> Option<DVec2>,
    key: impl Fn(DVec2) -> f64,
    value: impl Fn(DVec2) -> f64,
) -> Option<f64> {
    let mut prev: Option<DVec2> = None;
    for px in samples {
        let Some(p) = robot_at(px) else {
            prev = None;
            continue;
        };
        if let Some(q) = prev {
            let (a, b) = (key(q), key(p));
            if a == 0.0 {
                return Some(value(q));
            }
            if (a < 0.0) != (b < 0.0) || b == 0.0 {
                let t = a / (a - b);
                return Some(value(q) + t * (value(p) - value(q)));
            }
        }
        prev = Some(p);
    }
    None
}

/// Measures the trapezoid of a `width` x `height` image from `robot_at`, the robot-frame ground
/// point seen at a pixel position (AprilTag convention), `None` where no ground is seen.
pub fn measure(
    width: u32,
    height: u32,
    robot_at: &dyn Fn(DVec2) -> Option<DVec2>,
) -> Result<Trapezoid, FovError> {
    let (w, h) = (width as f64, height as f64);
    let n = (w / EDGE_STEP_PX) as usize;
    let row = |y: f64| (0..=n).map(move |i| DVec2::new(i as f64 * EDGE_STEP_PX, y));
    let near_m =
        crossing(row(h), robot_at, |p| p.x, |p| p.y).ok_or(FovError::NoGround("bottom edge"))?;
    let far_m =
        crossing(row(0.0), robot_at, |p| p.x, |p| p.y).ok_or(FovError::NoGround("top edge"))?;
    let bl = robot_at(DVec2::new(0.0, h)).ok_or(FovError::NoGround("bottom-left corner"))?;
    let br = robot_at(DVec2::new(w, h)).ok_or(FovError::NoGround("bottom-right corner"))?;
    let m = (h / EDGE_STEP_PX) as usize;
    let column = |x: f64| (0..=m).map(move |i| DVec2::new(x, h - i as f64 * EDGE_STEP_PX));
    let at = |x: f64| crossing(column(x), robot_at, |p| p.y - REPORT_LEGIBLE_M, |p| p.x);
    let half_width_at_1_27_m = match (at(0.0), at(w)) {
        (Some(l), Some(r)) => Some((r - l) / 2.0),
        _ => None,
    };
    Ok(Trapezoid {
        near_m,
        far_m,
        half_width_near_m: (br.x - bl.x) / 2.0,
        half_width_at_1_27_m,
    })
}

/// The trapezoid of the camera model itself: its rays through the image edges meeting the
/// ground.
pub fn analytic(cam: &CameraModel) -> Result<Trapezoid, FovError> {
    let mapper = CameraMapper {
        camera: cam.clone(),
    };
    measure(cam.resolution.width, cam.resolution.height, &|px| {
        mapper.intersect(px, 0.0).ok().map(|p| p.truncate())
    })
}

/// Bilinear interpolation (and, half a pixel past the outermost centres, extrapolation) of
/// ground points given at pixel centres, row-major; `None` where a needed point is missing.
pub fn grid_sampler(
    width: u32,
    height: u32,
    points: &[Option<DVec2>],
) -> impl Fn(DVec2) -> Option<DVec2> + '_ {
    move |px: DVec2| {
        let q = px - DVec2::splat(0.5);
        let x0 = (q.x.floor() as i64).clamp(0, width as i64 - 2);
        let y0 = (q.y.floor() as i64).clamp(0, height as i64 - 2);
        let (fx, fy) = (q.x - x0 as f64, q.y - y0 as f64);
        let get = |x: i64, y: i64| points[(y as u32 * width + x as u32) as usize];
        let (a, b) = (get(x0, y0)?, get(x0 + 1, y0)?);
        let (c, d) = (get(x0, y0 + 1)?, get(x0 + 1, y0 + 1)?);
        let top = a + (b - a) * fx;
        let bottom = c + (d - c) * fx;
        Some(top + (bottom - top) * fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn analytic_swarmie_trapezoid_is_near_the_report() {
        let t = analytic(&CameraModel::swarmie()).unwrap();
        assert!((t.near_m - 0.205).abs() < 0.01, "{t:?}");
        assert!((t.far_m - 1.40).abs() < 0.08, "{t:?}");
        assert!((t.half_width_near_m - 0.115).abs() < 0.015, "{t:?}");
        assert!(
            (t.half_width_at_1_27_m.unwrap() - 0.56).abs() < 0.03,
            "{t:?}"
        );
    }

    #[test]
    fn grid_sampler_is_exact_on_an_affine_field() {
        let (w, h) = (8u32, 6u32);
        let f = |p: DVec2| DVec2::new(2.0 * p.x + 0.5 * p.y, -p.y + 3.0);
        let pts: Vec<Option<DVec2>> = (0..h)
            .flat_map(|y| (0..w).map(move |x| Some(f(DVec2::new(x as f64 + 0.5, y as f64 + 0.5)))))
            .collect();
        let s = grid_sampler(w, h, &pts);
        for p in [DVec2::ZERO, DVec2::new(8.0, 6.0), DVec2::new(3.3, 2.7)] {
            assert!((s(p).unwrap() - f(p)).length() < 1e-12);
        }
    }
}
