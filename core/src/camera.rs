//! Camera models: pinhole intrinsics, Brown-Conrady (`plumb_bob`) distortion, resolution and the
//! mount on the rover's body; the `swarmie` and `gazebo` presets; ROS `camera_info` YAML files.
//!
//! Pixel coordinates: the calibration's K follows OpenCV (pixel centres at integers). Every pixel
//! coordinate this module returns follows the C AprilTag library instead: the image's top-left
//! corner is (0, 0) and the centre of pixel (i, j) is (i + 0.5, j + 0.5). The two differ by
//! [`PIXEL_CENTRE_OFFSET`].

use std::f64::consts::PI;
use std::path::Path;

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sensor::SensorModel;

/// Added to an OpenCV pixel coordinate (centres at integers) to get the AprilTag convention
/// (centres at +0.5) that every pixel coordinate in swarmcam uses.
pub const PIXEL_CENTRE_OFFSET: f64 = 0.5;

/// Real Swarmie calibration, K: BCLab-UNM/SwarmBaseCode-ROS `camera_info/head_camera.yaml`.
pub const SWARMIE_K: [f64; 4] = [376.711141, 376.065748, 159.282944, 119.710353];
/// Real Swarmie calibration, D (k1, k2, p1, p2, k3): the same file.
pub const SWARMIE_D: [f64; 5] = [0.128368, -0.726078, 0.006426, -0.002841, 0.0];
/// Real Swarmie calibration, P (fx', fy', cx', cy'): the same file.
pub const SWARMIE_P: [f64; 4] = [375.376709, 376.681763, 158.129592, 119.967005];
/// Swarmie image size: the same file.
pub const SWARMIE_RESOLUTION: [u32; 2] = [320, 240];
/// Lens height above the ground: the UH report, section II-A (`z_c = 0.195 m`).
pub const SWARMIE_HEIGHT_M: f64 = 0.195;
/// Camera position ahead of the base link: the base code's static transform (0.12 m forward).
pub const SWARMIE_FORWARD_M: f64 = 0.12;
/// Camera position left of the base link: the base code's static transform (-0.03 m lateral).
pub const SWARMIE_LEFT_M: f64 = -0.03;
/// Nearest visible ground on the centre line: the UH report's tape measure (Fig. 4).
pub const REPORT_NEAR_M: f64 = 0.205;
/// Farthest visible ground on the centre line: the UH report's tape measure (Fig. 4).
pub const REPORT_FAR_M: f64 = 1.40;
/// Half-width of the view at the near edge: the UH report (Fig. 4).
pub const REPORT_HALF_WIDTH_NEAR_M: f64 = 0.115;
/// Distance of the second half-width measurement, the farthest legible distance: the UH report.
pub const REPORT_LEGIBLE_M: f64 = 1.27;
/// Half-width of the view at 1.27 m: the UH report (Fig. 4).
pub const REPORT_HALF_WIDTH_LEGIBLE_M: f64 = 0.56;

/// Official simulator's horizontal field of view: `simulation/models/swarmie/model.sdf.erb`.
pub const GAZEBO_HFOV_RAD: f64 = 1.0123;
/// Official simulator's camera pitch below horizontal: the same file (0.628 rad).
pub const GAZEBO_PITCH_RAD: f64 = 0.628;
/// Official simulator's camera position ahead of the base link: the same file.
pub const GAZEBO_FORWARD_M: f64 = 0.145;
/// Official simulator's camera position left of the base link: the same file.
pub const GAZEBO_LEFT_M: f64 = -0.0162;
/// Official simulator's camera height above its base link: the same file.
pub const GAZEBO_ABOVE_BASE_LINK_M: f64 = 0.088;
/// Height of the simulated rover's base link above the ground. Not in the SDF; chosen so that
/// the camera, like the real one, sits 0.195 m up, which gives the 0.12 to 0.82 m of ground
/// that `shared/REFERENCE.md` reports for this camera.
pub const GAZEBO_BASE_LINK_HEIGHT_M: f64 = 0.107;

/// Image size in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Resolution {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

/// Pinhole intrinsics in pixels, OpenCV convention (pixel centres at integers), as in K.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along x.
    pub fx_px: f64,
    /// Focal length along y.
    pub fy_px: f64,
    /// Principal point, x.
    pub cx_px: f64,
    /// Principal point, y.
    pub cy_px: f64,
}

/// Brown-Conrady distortion, ROS `plumb_bob` order (k1, k2, p1, p2, k3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Distortion {
    /// Radial r^2 term.
    pub k1: f64,
    /// Radial r^4 term.
    pub k2: f64,
    /// Tangential term p1.
    pub p1: f64,
    /// Tangential term p2.
    pub p2: f64,
    /// Radial r^6 term.
    pub k3: f64,
}

impl Distortion {
    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        *self == Distortion::default()
    }

    /// Distorts a normalised undistorted point (x/z, y/z).
    pub fn apply(&self, p: DVec2) -> DVec2 {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        DVec2::new(
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// Jacobian of [`Distortion::apply`] at `p`, as columns (d/dx, d/dy).
    pub fn jacobian(&self, p: DVec2) -> [DVec2; 2] {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d radial / d r2
        let dradial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let dxdx = radial + x * dradial * 2.0 * x + 2.0 * self.p1 * y + self.p2 * 6.0 * x;
        let dxdy = x * dradial * 2.0 * y + 2.0 * self.p1 * x + self.p2 * 2.0 * y;
        let dydx = y * dradial * 2.0 * x + self.p1 * 2.0 * x + 2.0 * self.p2 * y;
        let dydy = radial + y * dradial * 2.0 * y + self.p1 * 6.0 * y + 2.0 * self.p2 * x;
        [DVec2::new(dxdx, dydx), DVec2::new(dxdy, dydy)]
    }

    /// The largest undistorted radius up to which the radial part grows monotonically. Past it
    /// the polynomial folds back and would map far-off-axis points into the image, so
    /// projection refuses them ([`ProjectionError::BeyondDistortion`]).
    pub fn max_radius(&self) -> f64 {
        // Every projection asks, and a frame's labels project thousands of points with one
        // camera: the last answer is kept per thread, keyed by the coefficients' bits.
        thread_local! {
            static LAST: std::cell::Cell<Option<([u64; 3], f64)>> = const { std::cell::Cell::new(None) };
        }
        let key = [self.k1.to_bits(), self.k2.to_bits(), self.k3.to_bits()];
        if let Some((k, r)) = LAST.with(|c| c.get()) {
            if k == key {
                return r;
            }
        }
        let r = self.max_radius_uncached();
        LAST.with(|c| c.set(Some((key, r))));
        r
    }

    fn max_radius_uncached(&self) -> f64 {
        // d/dr [r (1 + k1 r^2 + k2 r^4 + k3 r^6)] = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3, s = r^2:
        // a cubic in s, positive at 0. Between 0, its critical points and the limit it is
        // monotonic, so its first root lies in the first such interval whose end is not
        // positive, where bisection finds it.
        let (a, b, c) = (7.0 * self.k3, 5.0 * self.k2, 3.0 * self.k1);
        let slope = |s: f64| 1.0 + s * (c + s * (b + s * a));
        const LIMIT: f64 = 10.0;
        let limit_s = LIMIT * LIMIT;
        let mut ends = vec![0.0, limit_s];
        // Critical points: 3 a s^2 + 2 b s + c = 0.
        if a != 0.0 {
            let disc = 4.0 * b * b - 12.0 * a * c;
            if disc >= 0.0 {
                ends.push((-2.0 * b + disc.sqrt()) / (6.0 * a));
                ends.push((-2.0 * b - disc.sqrt()) / (6.0 * a));
            }
        } else if b != 0.0 {
            ends.push(-c / (2.0 * b));
        }
        ends.retain(|s| (0.0..=limit_s).contains(s));
        ends.sort_by(f64::total_cmp);
        for w in ends.windows(2) {
            if slope(w[1]) <= 0.0 {
                let (mut lo, mut hi) = (w[0], w[1]);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if slope(mid) > 0.0 {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                return lo.sqrt();
            }
        }
        LIMIT
    }
}

/// Where the camera sits on the rover and where it points. The base link is on the ground
/// under the rover's centre, x forward, y left, z up (ROS `base_link`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mount {
    /// Lens position ahead of the base link.
    pub forward_m: f64,
    /// Lens position left of the base link.
    pub left_m: f64,
    /// Lens height above the ground.
    pub height_m: f64,
    /// Tilt of the optical axis below horizontal.
    pub pitch_rad: f64,
}

/// Why a point could not be projected into the image.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ProjectionError {
    /// The point is at or behind the camera's image plane.
    #[error("the point is behind the camera")]
    BehindCamera,
    /// The point is so far off axis that the distortion polynomial folds back.
    #[error("the point is outside the lens's distortion domain")]
    BeyondDistortion,
    /// The point projects outside the image.
    #[error("the point projects outside the image")]
    OutsideImage,
    /// Undistortion did not converge (a pixel far outside the image).
    #[error("the pixel could not be undistorted")]
    NoConvergence,
    /// A pixel's ray does not reach the requested plane (above the horizon).
    #[error("the pixel's ray does not meet the ground")]
    AboveHorizon,
}

/// The built-in cameras, by name (`swarmie`, `swarmie-rgb`, `gazebo`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraPreset {
    /// The real Swarmie camera ([`CameraModel::swarmie`]; `swarmie-colour`, its name while
    /// the colour sensor was not yet the default, is the same camera).
    #[serde(alias = "swarmie-colour")]
    Swarmie,
    /// The same camera without its colour filter array ([`CameraModel::swarmie_rgb`]).
    #[serde(rename = "swarmie-rgb")]
    SwarmieRgb,
    /// The official simulator's ([`CameraModel::gazebo`]).
    Gazebo,
}

impl CameraPreset {
    /// The camera.
    pub fn model(self) -> CameraModel {
        match self {
            CameraPreset::Swarmie => CameraModel::swarmie(),
            CameraPreset::SwarmieRgb => CameraModel::swarmie_rgb(),
            CameraPreset::Gazebo => CameraModel::gazebo(),
        }
    }
}

/// One camera: calibration, image size and mount.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Preset name, or the `camera_name` of a file.
    pub name: String,
    /// Image size.
    pub resolution: Resolution,
    /// K.
    pub intrinsics: Intrinsics,
    /// D.
    pub distortion: Distortion,
    /// P's intrinsics (the rectified camera), kept for writing `camera_info` back out.
    pub projection: Intrinsics,
    /// Position and tilt on the rover.
    pub mount: Mount,
    /// The sensor behind the lens.
    pub sensor: SensorModel,
}

impl CameraModel {
    /// A named preset: `swarmie` (the real camera, default; also by its earlier name
    /// `swarmie-colour`), `swarmie-rgb` (the same without its colour filter array) or `gazebo`
    /// (the official simulator).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "swarmie" | "swarmie-colour" => Ok(CameraPreset::Swarmie.model()),
            "swarmie-rgb" => Ok(CameraPreset::SwarmieRgb.model()),
            "gazebo" => Ok(CameraPreset::Gazebo.model()),
            other => Err(Error::UnknownCamera(other.to_string())),
        }
    }

    /// The names [`CameraModel::preset`] accepts.
    pub const PRESETS: [&'static str; 3] = ["swarmie", "swarmie-rgb", "gazebo"];

    /// The real Swarmie camera without its colour filter array: each channel at every pixel
    /// under white light ([`Sensor::webcam_rgb`](crate::sensor::Sensor::webcam_rgb)).
    pub fn swarmie_rgb() -> Self {
        CameraModel {
            name: "swarmie-rgb".into(),
            sensor: SensorModel::WebcamRgb,
            ..Self::swarmie()
        }
    }

    /// The real Swarmie camera: calibration from the base code, height and offsets from the
    /// report and the base code's transform, pitch fitted to the report's near and far edges;
    /// its colour sensor, a Bayer mosaic and its ISP under coloured light
    /// ([`crate::sensor::cfa`]).
    pub fn swarmie() -> Self {
        let [fx, fy, cx, cy] = SWARMIE_K;
        let [k1, k2, p1, p2, k3] = SWARMIE_D;
        let [pfx, pfy, pcx, pcy] = SWARMIE_P;
        let mut cam = CameraModel {
            name: "swarmie".into(),
            resolution: Resolution {
                width: SWARMIE_RESOLUTION[0],
                height: SWARMIE_RESOLUTION[1],
            },
            intrinsics: Intrinsics {
                fx_px: fx,
                fy_px: fy,
                cx_px: cx,
                cy_px: cy,
            },
            distortion: Distortion { k1, k2, p1, p2, k3 },
            projection: Intrinsics {
                fx_px: pfx,
                fy_px: pfy,
                cx_px: pcx,
                cy_px: pcy,
            },
            mount: Mount {
                forward_m: SWARMIE_FORWARD_M,
                left_m: SWARMIE_LEFT_M,
                height_m: SWARMIE_HEIGHT_M,
                pitch_rad: 0.0,
            },
            sensor: SensorModel::Webcam,
        };
        cam.mount.pitch_rad = cam.fit_pitch_to_report();
        cam
    }

    /// The official Swarmathon simulator's camera (Gazebo): 58 deg horizontal field, square
    /// pixels, no distortion, 36 deg down.
    pub fn gazebo() -> Self {
        let (w, h) = (320u32, 240u32);
        let f = 0.5 * w as f64 / (0.5 * GAZEBO_HFOV_RAD).tan();
        // Gazebo renders symmetrically about the image centre: (w-1)/2 with centres at integers.
        let k = Intrinsics {
            fx_px: f,
            fy_px: f,
            cx_px: 0.5 * (w as f64 - 1.0),
            cy_px: 0.5 * (h as f64 - 1.0),
        };
        CameraModel {
            name: "gazebo".into(),
            resolution: Resolution {
                width: w,
                height: h,
            },
            intrinsics: k,
            distortion: Distortion::default(),
            projection: k,
            mount: Mount {
                forward_m: GAZEBO_FORWARD_M,
                left_m: GAZEBO_LEFT_M,
                height_m: GAZEBO_BASE_LINK_HEIGHT_M + GAZEBO_ABOVE_BASE_LINK_M,
                pitch_rad: GAZEBO_PITCH_RAD,
            },
            sensor: SensorModel::Gazebo,
        }
    }

    /// A preset name or a ROS `camera_info` YAML path: a value that names an existing file, or
    /// ends in `.yaml`/`.yml`, is a file.
    pub fn from_name_or_file(value: &str) -> Result<Self> {
        let path = Path::new(value);
        if path.exists() || value.ends_with(".yaml") || value.ends_with(".yml") {
            Self::from_camera_info_file(path)
        } else {
            Self::preset(value)
        }
    }

    /// Image size as floats.
    pub fn size(&self) -> DVec2 {
        DVec2::new(self.resolution.width as f64, self.resolution.height as f64)
    }

    /// Projects a point in the camera frame (OpenCV axes: x right, y down, z forward) to a
    /// pixel (AprilTag convention), through the distortion. It need not land inside the image.
    pub fn project(&self, p_cam: DVec3) -> Result<DVec2, ProjectionError> {
        if p_cam.z <= 1e-9 {
            return Err(ProjectionError::BehindCamera);
        }
        let n = DVec2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z);
        if n.length() > self.distortion.max_radius() {
            return Err(ProjectionError::BeyondDistortion);
        }
        Ok(self.pixel_from_normalized(self.distortion.apply(n)))
    }

    /// [`CameraModel::project`], refusing points outside the image.
    pub fn project_in_image(&self, p_cam: DVec3) -> Result<DVec2, ProjectionError> {
        let px = self.project(p_cam)?;
        let s = self.size();
        if px.x < 0.0 || px.y < 0.0 || px.x > s.x || px.y > s.y {
            return Err(ProjectionError::OutsideImage);
        }
        Ok(px)
    }

    /// Distorted normalised coordinates to a pixel (AprilTag convention).
    pub fn pixel_from_normalized(&self, d: DVec2) -> DVec2 {
        let k = &self.intrinsics;
        DVec2::new(
            k.fx_px * d.x + k.cx_px + PIXEL_CENTRE_OFFSET,
            k.fy_px * d.y + k.cy_px + PIXEL_CENTRE_OFFSET,
        )
    }

    /// The undistorted normalised coordinates (x/z, y/z) of the ray through a pixel (AprilTag
    /// convention), by Newton's method on the distortion model.
    pub fn undistort(&self, px: DVec2) -> Result<DVec2, ProjectionError> {
        let k = &self.intrinsics;
        let d = DVec2::new(
            (px.x - PIXEL_CENTRE_OFFSET - k.cx_px) / k.fx_px,
            (px.y - PIXEL_CENTRE_OFFSET - k.cy_px) / k.fy_px,
        );
        if self.distortion.is_zero() {
            return Ok(d);
        }
        let r_max = self.distortion.max_radius();
        let mut u = d;
        for _ in 0..50 {
            let f = self.distortion.apply(u) - d;
            if f.length() < 1e-13 {
                return Ok(u);
            }
            let [c0, c1] = self.distortion.jacobian(u);
            let det = c0.x * c1.y - c1.x * c0.y;
            if det.abs() < 1e-12 {
                return Err(ProjectionError::NoConvergence);
            }
            let step = DVec2::new(
                (c1.y * f.x - c1.x * f.y) / det,
                (-c0.y * f.x + c0.x * f.y) / det,
            );
            u -= step;
            if !u.is_finite() || u.length() > r_max * 1.5 {
                return Err(ProjectionError::NoConvergence);
            }
        }
        if (self.distortion.apply(u) - d).length() < 1e-9 && u.length() <= r_max {
            Ok(u)
        } else {
            Err(ProjectionError::NoConvergence)
        }
    }

    /// The unit ray, in the camera frame, through a pixel (AprilTag convention).
    pub fn ray(&self, px: DVec2) -> Result<DVec3, ProjectionError> {
        let u = self.undistort(px)?;
        Ok(DVec3::new(u.x, u.y, 1.0).normalize())
    }

    /// [`CameraModel::ray`] through the centre of every pixel of the image, row-major (`None`
    /// where the lens model has none): made once for a camera, used for every frame.
    pub fn pixel_rays(&self) -> PixelRays {
        let (w, h) = (self.resolution.width, self.resolution.height);
        let rays = (0..w * h)
            .map(|i| {
                let px = DVec2::new((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                self.ray(px).ok()
            })
            .collect();
        PixelRays {
            width: w,
            height: h,
            rays,
        }
    }

    /// Forward ground distance (from the point under the lens) seen through a pixel, for a
    /// camera at `height_m` pitched down `pitch_rad`, on the principal column.
    fn ground_distance(&self, px: DVec2, pitch_rad: f64) -> Result<f64, ProjectionError> {
        let r = self.ray(px)?;
        // Camera to body rotation for this pitch (x fwd, z up): z_cam = (c, 0, -s),
        // y_cam = (-s, 0, -c).
        let (s, c) = pitch_rad.sin_cos();
        let fwd = r.z * c - r.y * s;
        let up = -r.z * s - r.y * c;
        if up >= -1e-12 {
            return Err(ProjectionError::AboveHorizon);
        }
        Ok(self.mount.height_m * fwd / -up)
    }

    /// The pitch (below horizontal) at which the image's bottom and top edges, on the
    /// principal column, see the ground at the report's measured 0.205 m and 1.40 m.
    ///
    /// Each tape measurement fixes the depression angle of one edge ray, atan(h / d); the fit
    /// minimises the sum of the two squared angle errors, by golden-section search.
    pub fn fit_pitch_to_report(&self) -> f64 {
        let h = self.mount.height_m;
        let col = self.intrinsics.cx_px + PIXEL_CENTRE_OFFSET;
        let bottom = DVec2::new(col, self.resolution.height as f64);
        let top = DVec2::new(col, 0.0);
        let target_near = (h / REPORT_NEAR_M).atan();
        let target_far = (h / REPORT_FAR_M).atan();
        let cost = |pitch: f64| -> f64 {
            let angle = |px: DVec2| {
                self.ground_distance(px, pitch)
                    .map(|d| (h / d).atan())
                    .unwrap_or(0.0)
            };
            (angle(bottom) - target_near).powi(2) + (angle(top) - target_far).powi(2)
        };
        crate::optimize::golden_section_min(cost, 0.0, 80f64.to_radians(), 100)
    }

    /// Horizontal and vertical full field of view through the principal point, radians.
    pub fn field_of_view_rad(&self) -> Result<DVec2, ProjectionError> {
        let s = self.size();
        let k = &self.intrinsics;
        let (cx, cy) = (k.cx_px + PIXEL_CENTRE_OFFSET, k.cy_px + PIXEL_CENTRE_OFFSET);
        let left = self.undistort(DVec2::new(0.0, cy))?;
        let right = self.undistort(DVec2::new(s.x, cy))?;
        let top = self.undistort(DVec2::new(cx, 0.0))?;
        let bottom = self.undistort(DVec2::new(cx, s.y))?;
        Ok(DVec2::new(
            right.x.atan() - left.x.atan(),
            bottom.y.atan() - top.y.atan(),
        ))
    }

    /// Checks every field; `context` names the file or preset in messages.
    pub fn validate(&self, context: &str) -> Result<()> {
        let r = self.resolution;
        for (key, v) in [("image_width", r.width), ("image_height", r.height)] {
            if v == 0 || v > 8192 {
                return Err(Error::invalid(context, key, v, "use 1 to 8192 pixels"));
            }
        }
        let k = &self.intrinsics;
        for (key, v) in [("fx", k.fx_px), ("fy", k.fy_px)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(
                    context,
                    format!("camera_matrix {key}"),
                    v,
                    "focal lengths must be positive pixels",
                ));
            }
        }
        for (key, v, side) in [("cx", k.cx_px, r.width), ("cy", k.cy_px, r.height)] {
            if !(v.is_finite() && (0.0..=side as f64).contains(&v)) {
                return Err(Error::invalid(
                    context,
                    format!("camera_matrix {key}"),
                    v,
                    format!("the principal point must lie in the image: use 0 to {side} pixels"),
                ));
            }
        }
        let d = &self.distortion;
        for (key, v) in [
            ("k1", d.k1),
            ("k2", d.k2),
            ("p1", d.p1),
            ("p2", d.p2),
            ("k3", d.k3),
        ] {
            if !v.is_finite() {
                return Err(Error::invalid(
                    context,
                    format!("distortion_coefficients {key}"),
                    v,
                    "coefficients must be finite",
                ));
            }
        }
        let m = &self.mount;
        if !(m.height_m.is_finite() && m.height_m > 0.0) {
            return Err(Error::invalid(
                context,
                "height_m",
                m.height_m,
                "the lens must be above the ground",
            ));
        }
        if !(m.pitch_rad.is_finite() && m.pitch_rad.abs() < PI / 2.0) {
            return Err(Error::invalid(
                context,
                "pitch_deg",
                m.pitch_rad.to_degrees(),
                "use a pitch between -90 and 90 degrees",
            ));
        }
        if !(m.forward_m.is_finite() && m.left_m.is_finite()) {
            return Err(Error::invalid(
                context,
                "forward_m/left_m",
                format!("{}/{}", m.forward_m, m.left_m),
                "offsets must be finite",
            ));
        }
        // Every corner of the image must undistort, or the renderer cannot cover it.
        let s = self.size();
        for corner in [DVec2::ZERO, DVec2::new(s.x, 0.0), DVec2::new(0.0, s.y), s] {
            if self.undistort(corner).is_err() {
                return Err(Error::invalid(
                    context,
                    "distortion_coefficients",
                    format!("{:?}", [d.k1, d.k2, d.p1, d.p2, d.k3]),
                    format!(
                        "the image corner ({}, {}) cannot be undistorted: the coefficients fold \
                         back inside the image",
                        corner.x, corner.y
                    ),
                ));
            }
        }
        Ok(())
    }
}

mod camera_info;

/// The unit ray of every pixel's centre in the camera frame: [`CameraModel::pixel_rays`].
#[derive(Clone, Debug, PartialEq)]
pub struct PixelRays {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major rays, `None` past the lens model.
    pub rays: Vec<Option<DVec3>>,
}

#[cfg(test)]
mod tests;
