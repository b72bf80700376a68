//! The visibility model: which cubes a rover's camera reads in a frame, taken from the
//! rendered camera instead of rendering it. A cube counts when it is on the camera's visible
//! ground where its tag is wholly in view, its side tag is not cut by a nearer cube (else its
//! top tag, near the lens), and a draw falls under the chance the detection core reads such a
//! tag as the rover's turn smears it. `swarmcam trial --camera-in-the-loop --compare-model`
//! checks it against the renderer and detector.

use glam::{DVec2, DVec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use swarmcam_core::camera::{CameraModel, Distortion};
use swarmcam_core::fov::Trapezoid;
use swarmcam_core::Pose2;

use super::Camera;

mod smear;
pub use smear::{smear_bin, SmearCurve, SmearTag, SMEAR_BINS_CELLS};

/// The chance a side tag in view, clear of the sides and unoccluded, reads with the image still;
/// measured by `sweep --by-smear` and `trial --compare-model`: docs/trials.md#still-chance.
pub const READ_CHANCE_STILL: f64 = 0.97;
/// How far inside the visible ground's side edges (from the line ahead of the lens) the read
/// chance rises from none to [`READ_CHANCE_STILL`]; fitted by `trial --compare-model`:
/// docs/trials.md#side-margins.
pub const LATERAL_MARGIN_M: [f64; 2] = [0.045, 0.075];
/// Up to this combined blur (a turn's smear and the image's own), in tag cells, a tag reads with
/// the still chance; fitted to the default (colour) webcam by `sweep --by-smear --smear-tags`
/// and `fit-smear`: docs/trials.md#smear.
pub const BLUR_CELLS_READ: f64 = 1.35;
/// From this combined blur, in tag cells, no tag reads (linear from [`BLUR_CELLS_READ`]);
/// fitted with it (1.7 on the monochrome webcam): docs/trials.md#smear.
pub const BLUR_CELLS_UNREAD: f64 = 1.65;
/// The image's own blur (pixel footprint, anti-aliasing, the demosaic), px, added in quadrature
/// to a turn's smear; fitted with it (1.5 on the monochrome webcam): docs/trials.md#smear.
pub const IMAGE_BLUR_PX: f64 = 1.55;
/// A cube's top tag, seen at a slant, reads only this near ahead of the lens; measured by
/// `trial --compare-model`: docs/trials.md#top-tags.
pub const TOP_TAG_RANGE_AHEAD_OF_LENS_M: f64 = 0.5;
/// The chance a cube offered by its top tag reads, relative to a side tag's there; measured by
/// `trial --compare-model`: docs/trials.md#top-tags.
pub const TOP_TAG_READ_FRACTION: f64 = 0.67;
/// How far ahead of the lens a cube's tag is wholly in view and at least 10 px; measured by
/// `sweep --param distance`: docs/trials.md#far-margin.
pub const TAG_RANGE_AHEAD_OF_LENS_M: [f64; 2] = [0.175, 1.1];
/// Up to this far ahead of the lens a tag reads with the full chance, falling linearly to the
/// far end of [`TAG_RANGE_AHEAD_OF_LENS_M`]; measured by `trial --compare-model`:
/// docs/trials.md#far-margin.
pub const TAG_FULL_RANGE_AHEAD_OF_LENS_M: f64 = 1.05;
/// The visibility model: cubes on the visible ground trapezoid, not hidden behind a nearer
/// cube, are read with the measured chance for how far the rover's turn smears their tag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisibilityModel {
    /// The camera's visible ground, robot frame.
    pub trapezoid: Trapezoid,
    /// The lens: ahead of the base link, left of it (negative: right), and above the ground.
    pub lens_forward_m: f64,
    /// See [`VisibilityModel::lens_forward_m`].
    pub lens_left_m: f64,
    /// Lens height.
    pub lens_height_m: f64,
    /// How far ahead of the lens tags are wholly in view.
    pub tag_range_m: [f64; 2],
    /// The camera's exposure time, seconds (how far a turn smears a tag).
    pub exposure_s: f64,
    /// The camera's focal length, pixels (how large a tag's cells are in the image).
    pub focal_px: f64,
    /// The optical axis's tilt below horizontal, radians.
    pub lens_pitch_rad: f64,
    /// The lens's distortion (how it shrinks or stretches a tag's cells off the axis).
    pub distortion: Distortion,
}

impl VisibilityModel {
    /// The model of the Swarmie's camera (its lens 0.12 m ahead, 0.03 m right and 0.195 m up,
    /// its focal length, pitch and distortion) with this trapezoid.
    pub fn new(trapezoid: Trapezoid) -> Self {
        Self::of_camera(trapezoid, &CameraModel::swarmie())
    }

    /// The model of camera `cam` (its mount, focal length and distortion) with this trapezoid,
    /// with the webcam's auto-exposure indoors (where the trial's camera renders).
    pub fn of_camera(trapezoid: Trapezoid, cam: &CameraModel) -> Self {
        let exposure = swarmcam_core::sensor::Sensor::webcam()
            .auto_exposure(swarmcam_core::scene::INDOOR_ILLUMINANCE_LUX);
        VisibilityModel {
            trapezoid,
            lens_forward_m: cam.mount.forward_m,
            lens_left_m: cam.mount.left_m,
            lens_height_m: cam.mount.height_m,
            tag_range_m: TAG_RANGE_AHEAD_OF_LENS_M,
            exposure_s: exposure.exposure_s,
            focal_px: cam.intrinsics.fx_px,
            lens_pitch_rad: cam.mount.pitch_rad,
            distortion: cam.distortion,
        }
    }

    /// Whether a cube at a robot-frame point may show its tag: on the visible ground, within
    /// the range where tags are wholly in view, and at least the first [`LATERAL_MARGIN_M`]
    /// inside the view's sides.
    pub fn in_view(&self, p: DVec2) -> bool {
        let t = &self.trapezoid;
        let ahead = p.x - self.lens_forward_m;
        if p.x < t.near_m
            || p.x > t.far_m
            || ahead < self.tag_range_m[0]
            || ahead > self.tag_range_m[1]
        {
            return false;
        }
        self.edge_margin_m(p) >= LATERAL_MARGIN_M[0]
    }

    /// How far a robot-frame point lies inside the visible ground's nearer side edge, metres
    /// (negative outside): the trapezoid's half width there, about the line straight ahead of
    /// the lens.
    pub fn edge_margin_m(&self, p: DVec2) -> f64 {
        let t = &self.trapezoid;
        let far_half = t.half_width_at_1_27_m.unwrap_or(t.half_width_near_m);
        let slope = (far_half - t.half_width_near_m) / (1.27 - t.near_m);
        t.half_width_near_m + slope * (p.x - t.near_m) - (p.y - self.lens_left_m).abs()
    }

    /// Whether another cube hides any part of the tag the lens sees on the cube at world
    /// position `target`, for the rover at `pose`: the tag's black square on the cube's face
    /// turned most towards the lens (cubes stand square to the arena's axes, as the trial
    /// renders them), and a line of sight from the lens to one of its corners that passes
    /// through another cube. AprilTag needs the whole quad, so a tag cut by a nearer cube is
    /// not read (in a pile, the inner cubes' tags).
    pub fn hidden(
        &self,
        pose: &Pose2,
        target: DVec2,
        mut others: impl Iterator<Item = DVec2>,
    ) -> bool {
        use swarmcam_core::scene::{CUBE_SIZE_M, TAG_SIZE_M};
        let half = CUBE_SIZE_M / 2.0;
        let tag_half = TAG_SIZE_M / 2.0;
        let lens = self.lens(pose);
        let normal = side_facing(lens.truncate(), target);
        let across = normal.perp();
        let face = target + normal * half;
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(a, b)| (face + across * (a * tag_half)).extend(half + b * tag_half));
        others.any(|o| {
            let lo = (o - DVec2::splat(half)).extend(0.0);
            let hi = (o + DVec2::splat(half)).extend(CUBE_SIZE_M);
            corners.iter().any(|p| segment_meets_box(lens, *p, lo, hi))
        })
    }

    /// The lens's position in the world for the rover at `pose`.
    fn lens(&self, pose: &Pose2) -> DVec3 {
        let (s, c) = pose.heading_rad.sin_cos();
        let ahead = DVec2::new(c, s);
        (pose.position() + ahead * self.lens_forward_m + ahead.perp() * self.lens_left_m)
            .extend(self.lens_height_m)
    }

    /// A tag's smear arm, metres: its distance from the turn centre (the base link) over the
    /// square root of the cosine between its face's normal and its line of sight (an oblique
    /// tag's cells look smaller by that). A turn smears it arm x angle turned, in the image.
    pub fn smear_arm_m(&self, pose: &Pose2, centre: DVec3, normal: DVec3) -> f64 {
        centre.truncate().distance(pose.position()) / self.facing(pose, centre, normal).sqrt()
    }

    /// The side of a tag's cell in the image, pixels: the focal length x the cell x the square
    /// root of the cosine between the face's normal and its line of sight, over its range from
    /// the lens; stretched by cos^-1.5 of the line of sight's angle off the optical axis (a
    /// pinhole images a solid angle off its axis larger by cos^-3), and by the square root of
    /// the area the lens's distortion maps a pinhole pixel there to (its Jacobian's
    /// determinant: a barrel lens shrinks the cells near the image's sides).
    pub fn cell_px(&self, pose: &Pose2, centre: DVec3, normal: DVec3) -> f64 {
        let cell = swarmcam_core::scene::TAG_SIZE_M / 8.0;
        let sight = centre - self.lens(pose);
        let range = sight.length().max(1e-3);
        let (sh, ch) = pose.heading_rad.sin_cos();
        let (sp, cp) = self.lens_pitch_rad.sin_cos();
        let axis = DVec3::new(ch * cp, sh * cp, -sp);
        let right = DVec3::new(sh, -ch, 0.0);
        let down = axis.cross(right);
        let depth = axis.dot(sight).max(0.05 * range);
        let image = DVec2::new(right.dot(sight), down.dot(sight)) / depth;
        let [jx, jy] = self.distortion.jacobian(image);
        let lens = (jx.x * jy.y - jx.y * jy.x).abs().sqrt();
        let pinhole = (depth / range).powf(-1.5);
        self.focal_px * cell * self.facing(pose, centre, normal).sqrt() / range * pinhole * lens
    }

    /// The cosine between a face's normal and its line of sight to the lens (at least 0.05).
    fn facing(&self, pose: &Pose2, centre: DVec3, normal: DVec3) -> f64 {
        let to_lens = (self.lens(pose) - centre).normalize_or_zero();
        normal.dot(to_lens).max(0.05)
    }

    /// How far a turn at `turn_radps` smears a tag of smear arm `arm_m` during the exposure, in
    /// the tag's cells.
    pub fn blur_cells(&self, turn_radps: f64, arm_m: f64) -> f64 {
        let cell = swarmcam_core::scene::TAG_SIZE_M / 8.0;
        turn_radps.abs() * self.exposure_s * arm_m.max(0.0) / cell
    }

    /// The chance the camera reads a side tag of smear arm `arm_m` and cells of `cell_px` at
    /// this turn rate.
    pub fn read_fraction(&self, turn_radps: f64, arm_m: f64, cell_px: f64) -> f64 {
        read_fraction_smeared(combined_blur_cells(
            self.blur_cells(turn_radps, arm_m),
            cell_px,
        ))
    }
}

/// A tag's blur in its cells: a smear of `smear_cells` and the image's own
/// [`IMAGE_BLUR_PX`], in quadrature, for cells of `cell_px` pixels.
pub fn combined_blur_cells(smear_cells: f64, cell_px: f64) -> f64 {
    SmearCurve::MODEL.combined_cells(smear_cells, cell_px)
}

/// The normal of a cube's side face turned most towards `lens_xy` (cubes square to the axes).
fn side_facing(lens_xy: DVec2, cube: DVec2) -> DVec2 {
    let to_lens = lens_xy - cube;
    if to_lens.x.abs() >= to_lens.y.abs() {
        DVec2::new(to_lens.x.signum(), 0.0)
    } else {
        DVec2::new(0.0, to_lens.y.signum())
    }
}

/// The chance the camera reads a side tag blurred `blur_cells` of its cells
/// ([`combined_blur_cells`]: the exposure's smear and the image's own blur; `swarmcam sweep
/// --by-smear` measures it on rendered frames).
pub fn read_fraction_smeared(blur_cells: f64) -> f64 {
    SmearCurve::MODEL.chance_at(blur_cells)
}

/// Whether the segment from `a` to `b` passes through the axis-aligned box `lo`..`hi` (slabs).
fn segment_meets_box(a: DVec3, b: DVec3, lo: DVec3, hi: DVec3) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..3 {
        if d[k].abs() < 1e-12 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
            }
            continue;
        }
        let (u, v) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Which of a cube's tags the visibility model expects the camera to read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// The tag on the side turned towards the lens, wholly in view.
    Side,
    /// The tag on the top, foreshortened: read only near the lens, where the side tag is cut by
    /// a nearer cube.
    Top,
}

impl VisibilityModel {
    /// The cubes (indices into `cubes`, world positions) whose tag the camera of a rover at
    /// `pose` could read, with the tag: the side tag where it is on the visible ground,
    /// wholly in view and not cut by a nearer cube, else the top tag where it is near enough.
    pub fn candidates(&self, pose: &Pose2, cubes: &[DVec2]) -> Vec<Candidate> {
        let near: Vec<usize> = (0..cubes.len())
            .filter(|&i| cubes[i].distance(pose.position()) < self.trapezoid.far_m + 1.0)
            .collect();
        let mut out = Vec::new();
        for &i in &near {
            let l = pose.to_local(cubes[i]);
            if !self.in_view(l) {
                continue;
            }
            let others = near.iter().filter(|&&j| j != i).map(|&j| cubes[j]);
            let ahead_m = l.x - self.lens_forward_m;
            let face = if !self.hidden(pose, cubes[i], others) {
                Face::Side
            } else if ahead_m <= TOP_TAG_RANGE_AHEAD_OF_LENS_M {
                Face::Top
            } else {
                continue;
            };
            use swarmcam_core::scene::CUBE_SIZE_M;
            let half = CUBE_SIZE_M / 2.0;
            let (centre, normal) = match face {
                Face::Side => {
                    let n = side_facing(self.lens(pose).truncate(), cubes[i]);
                    ((cubes[i] + n * half).extend(half), n.extend(0.0))
                }
                Face::Top => (cubes[i].extend(CUBE_SIZE_M), DVec3::Z),
            };
            out.push(Candidate {
                index: i,
                face,
                ahead_m,
                edge_margin_m: self.edge_margin_m(l),
                smear_arm_m: self.smear_arm_m(pose, centre, normal),
                cell_px: self.cell_px(pose, centre, normal),
            });
        }
        out
    }

    /// A tag lying flat on the ground at world point `p` (the home plate's), offered as a
    /// cube's top tag is, seen at a slant: wholly on the visible ground (its near edge beyond
    /// the trapezoid's near edge), clear of the sides, and no farther ahead of the lens than
    /// [`TOP_TAG_RANGE_AHEAD_OF_LENS_M`]. Its `index` is `usize::MAX`: it is no cube.
    pub fn flat_tag(&self, pose: &Pose2, p: DVec2) -> Option<Candidate> {
        use swarmcam_core::scene::TAG_SIZE_M;
        let l = pose.to_local(p);
        let ahead_m = l.x - self.lens_forward_m;
        if ahead_m < self.trapezoid.near_m + TAG_SIZE_M / 2.0
            || ahead_m > TOP_TAG_RANGE_AHEAD_OF_LENS_M
            || self.edge_margin_m(l) < LATERAL_MARGIN_M[0]
        {
            return None;
        }
        let centre = p.extend(0.0);
        Some(Candidate {
            index: usize::MAX,
            face: Face::Top,
            ahead_m,
            edge_margin_m: self.edge_margin_m(l),
            smear_arm_m: self.smear_arm_m(pose, centre, DVec3::Z),
            cell_px: self.cell_px(pose, centre, DVec3::Z),
        })
    }

    /// The chance the camera reads a candidate's tag at this turn rate.
    pub fn read_chance(&self, c: &Candidate, turn_radps: f64) -> f64 {
        let [lo, hi] = LATERAL_MARGIN_M;
        let edge = ((c.edge_margin_m - lo) / (hi - lo)).clamp(0.0, 1.0);
        let (full, end) = (TAG_FULL_RANGE_AHEAD_OF_LENS_M, self.tag_range_m[1]);
        let far = ((end - c.ahead_m) / (end - full)).clamp(0.0, 1.0);
        let p = edge * far * self.read_fraction(turn_radps, c.smear_arm_m, c.cell_px);
        match c.face {
            Face::Side => p,
            Face::Top => p * TOP_TAG_READ_FRACTION,
        }
    }
}

/// A cube whose tag the visibility model offers the camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Index into the cubes.
    pub index: usize,
    /// Which tag.
    pub face: Face,
    /// How far ahead of the lens, metres.
    pub ahead_m: f64,
    /// How far inside the view's sides ([`VisibilityModel::edge_margin_m`]).
    pub edge_margin_m: f64,
    /// Its tag's smear arm ([`VisibilityModel::smear_arm_m`]).
    pub smear_arm_m: f64,
    /// Its tag's cell in the image, pixels ([`VisibilityModel::cell_px`]).
    pub cell_px: f64,
}

impl Camera for VisibilityModel {
    fn see(
        &mut self,
        _robot: usize,
        pose: &Pose2,
        _speed_mps: f64,
        turn_radps: f64,
        around: super::Around<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<(usize, DVec2)>, crate::BoxError> {
        // The model ignores the other rovers (a camera in the loop sees them).
        let cubes = around.cubes;
        Ok(self
            .candidates(pose, cubes)
            .into_iter()
            .filter(|c| rng.random::<f64>() < self.read_chance(c, turn_radps))
            .map(|c| (c.index, pose.to_local(cubes[c.index])))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmcam_core::fov::REPORT;

    fn model() -> VisibilityModel {
        VisibilityModel::new(REPORT)
    }

    #[test]
    fn the_visibility_model_is_the_trapezoid() {
        let m = model();
        assert!(m.in_view(DVec2::new(0.5, 0.0)));
        assert!(!m.in_view(DVec2::new(0.1, 0.0)));
        assert!(!m.in_view(DVec2::new(1.5, 0.0)));
        // The trapezoid widens with distance, centred straight ahead of the lens (0.03 m right
        // of the centre line); tags show only to 1.1 m ahead of the lens, and a cube at its side
        // edge shows none (its tag leaves the image first).
        let y0 = m.lens_left_m;
        assert_eq!(y0, -0.03);
        let edge = |x: f64| m.edge_margin_m(DVec2::new(x, y0));
        assert!((edge(REPORT.near_m) - REPORT.half_width_near_m).abs() < 1e-12);
        assert!((m.edge_margin_m(DVec2::new(0.5, 0.0)) - (edge(0.5) - 0.03)).abs() < 1e-12);
        assert!(edge(1.2) > edge(0.5));
        assert!(m.in_view(DVec2::new(1.2, y0 + edge(1.2) - 0.05)));
        assert!(!m.in_view(DVec2::new(1.2, y0 + edge(1.2) - 0.04)));
        assert!(m.in_view(DVec2::new(1.2, y0 - edge(1.2) + 0.05)));
        assert!(!m.in_view(DVec2::new(1.2, y0 - edge(1.2) + 0.04)));
        assert!(!m.in_view(DVec2::new(1.2, -edge(1.2) - 0.01)));
        assert!(!m.in_view(DVec2::new(1.27, 0.0)));
        // The chance rises from nothing 0.045 m inside the edge to the still chance at 0.075 m.
        let at = |margin: f64| {
            let c = Candidate {
                index: 0,
                face: Face::Side,
                ahead_m: 0.5,
                edge_margin_m: margin,
                smear_arm_m: 0.6,
                cell_px: 4.0,
            };
            m.read_chance(&c, 0.0)
        };
        assert_eq!(at(0.045), 0.0);
        assert!((at(0.06) - READ_CHANCE_STILL / 2.0).abs() < 1e-12);
        assert_eq!(at(0.075), READ_CHANCE_STILL);
        // And from 1.05 m ahead of the lens to nothing at 1.1 m.
        let far = |ahead_m: f64| {
            let c = Candidate {
                index: 0,
                face: Face::Side,
                ahead_m,
                edge_margin_m: 0.2,
                smear_arm_m: 1.2,
                cell_px: 2.0,
            };
            m.read_chance(&c, 0.0)
        };
        assert_eq!(far(1.0), READ_CHANCE_STILL);
        assert!((far(1.075) - READ_CHANCE_STILL / 2.0).abs() < 1e-9);
        assert_eq!(far(1.1), 0.0);
        // Still, or turning slowly: the still chance; the smear in cells grows with the turn
        // rate, the exposure and the smear arm, and the chance falls linearly to nothing by
        // BLUR_CELLS_UNREAD (cells so large here that the image's own blur is nothing to them).
        let big = 1e6;
        let (read, unread) = (BLUR_CELLS_READ, BLUR_CELLS_UNREAD);
        let mid = (read + unread) / 2.0;
        assert_eq!(m.read_fraction(0.0, 1.0, 4.0), READ_CHANCE_STILL);
        let cell = swarmcam_core::scene::TAG_SIZE_M / 8.0;
        let w = |cells: f64, arm: f64| cells * cell / (m.exposure_s * arm);
        assert!((m.blur_cells(w(1.0, 0.5), 0.5) - 1.0).abs() < 1e-12);
        assert_eq!(
            m.read_fraction(w(read - 0.05, 0.5), 0.5, big),
            READ_CHANCE_STILL
        );
        let half = m.read_fraction(w(mid, 0.9), 0.9, big);
        assert!((half - READ_CHANCE_STILL / 2.0).abs() < 1e-9, "{half}");
        assert_eq!(m.read_fraction(-w(unread, 0.3), 0.3, big), 0.0);
        // The image's own blur adds in quadrature: 1.2 cells of smear read in full on cells of
        // 5 px (1.24 cells together), less on cells of 2 px (1.43); a still tag whose cells are
        // so small that its own blur is `mid` cells reads half the still chance.
        let own = IMAGE_BLUR_PX / 2.0;
        assert!((combined_blur_cells(1.2, 2.0) - 1.2f64.hypot(own)).abs() < 1e-12);
        assert_eq!(m.read_fraction(w(1.2, 0.5), 0.5, 5.0), READ_CHANCE_STILL);
        let small = m.read_fraction(w(1.2, 0.5), 0.5, 2.0);
        let expected = READ_CHANCE_STILL * (unread - 1.2f64.hypot(own)) / (unread - read);
        assert!(expected > 0.1 && expected < 0.9 * READ_CHANCE_STILL);
        assert!((small - expected).abs() < 1e-9, "{small} {expected}");
        let one_px = m.read_fraction(0.0, 1.0, IMAGE_BLUR_PX / mid);
        assert!((one_px - READ_CHANCE_STILL / 2.0).abs() < 1e-9, "{one_px}");
        // The arm (the lens here on the centre line): a tag square to the lens 0.5 m ahead of
        // it is 0.62 m from the base link; one seen at 60 deg from its normal has cells sqrt(2)
        // times smaller (its area halved), so its arm is sqrt(2) times as long.
        let m = VisibilityModel {
            lens_left_m: 0.0,
            ..m
        };
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let centre = DVec3::new(0.62, 0.0, m.lens_height_m);
        assert!((m.smear_arm_m(&pose, centre, -DVec3::X) - 0.62).abs() < 1e-12);
        let (s, c) = 60f64.to_radians().sin_cos();
        let oblique = m.smear_arm_m(&pose, centre, DVec3::new(-c, s, 0.0));
        assert!((oblique - 0.62 * 2f64.sqrt()).abs() < 1e-9, "{oblique}");
        // Its cells: the focal length x 4.75 mm over the 0.5 m range, on the optical axis (here
        // level), sqrt(2) times smaller seen at 60 deg; the camera pitched down 30 deg, the
        // same tag is 30 deg off its axis and images cos^-1.5(30 deg) times larger.
        let m = VisibilityModel {
            lens_pitch_rad: 0.0,
            distortion: Distortion::default(),
            ..m
        };
        let square = m.cell_px(&pose, centre, -DVec3::X);
        assert!((square - m.focal_px * cell / 0.5).abs() < 1e-9, "{square}");
        let pitched = VisibilityModel {
            lens_pitch_rad: 30f64.to_radians(),
            ..m
        }
        .cell_px(&pose, centre, -DVec3::X);
        let stretch = 30f64.to_radians().cos().powf(-1.5);
        assert!((pitched - square * stretch).abs() < 1e-9, "{pitched}");
        // A barrel lens (k1 < 0) leaves the axis alone and shrinks cells off it: by
        // sqrt((1 + k1 r^2)(1 + 3 k1 r^2)) at r = tan(30 deg).
        let barrel = Distortion {
            k1: -0.3,
            ..Distortion::default()
        };
        let lensed = |pitch_deg: f64| {
            VisibilityModel {
                lens_pitch_rad: pitch_deg.to_radians(),
                distortion: barrel,
                ..m
            }
            .cell_px(&pose, centre, -DVec3::X)
        };
        assert!((lensed(0.0) - square).abs() < 1e-9);
        let r2 = 30f64.to_radians().tan().powi(2);
        let shrink = ((1.0 - 0.3 * r2) * (1.0 - 0.9 * r2)).sqrt();
        assert!(
            (lensed(30.0) - pitched * shrink).abs() < 1e-9,
            "{}",
            lensed(30.0)
        );
        let slant = m.cell_px(&pose, centre, DVec3::new(-c, s, 0.0));
        assert!((slant - square / 2f64.sqrt()).abs() < 1e-9, "{slant}");
    }

    #[test]
    fn a_cube_hides_the_one_behind_it() {
        let m = model();
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let target = DVec2::new(0.8, 0.0);
        let hides = |o: [f64; 2]| m.hidden(&pose, target, [DVec2::from(o)].into_iter());
        // Its neighbour in a pile (0.1 m grid), on the line: hidden; and one a little off the
        // line that cuts a corner of the tag.
        assert!(hides([0.7, 0.0]));
        assert!(hides([0.7, 0.04]));
        assert!(!hides([0.7, 0.05]));
        // Off the line, beside it, behind it, or far in front (the line is high there): not
        // hidden.
        assert!(!hides([0.7, 0.1]));
        assert!(!hides([0.8, 0.1]));
        assert!(!hides([0.9, 0.0]));
        assert!(!hides([0.3, 0.0]));
        // Seen along a diagonal of the pile, the diagonal neighbour in front hides it.
        let diag = Pose2::new_deg(0.0, 0.0, 45.0);
        let t = DVec2::new(0.6, 0.6);
        assert!(m.hidden(&diag, t, [DVec2::new(0.5, 0.5)].into_iter()));
        assert!(!m.hidden(&diag, t, [DVec2::new(0.7, 0.6)].into_iter()));
    }

    #[test]
    fn segments_and_boxes() {
        let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
        let seg =
            |a: [f64; 3], b: [f64; 3]| segment_meets_box(DVec3::from(a), DVec3::from(b), lo, hi);
        // Through the middle, along an axis (two coordinates constant), and diagonally.
        assert!(seg([-1.0, 0.5, 0.5], [2.0, 0.5, 0.5]));
        assert!(seg([-1.0, -1.0, -1.0], [2.0, 2.0, 2.0]));
        // Ending short of the box, starting past it, or passing beside or over it.
        assert!(!seg([-1.0, 0.5, 0.5], [-0.1, 0.5, 0.5]));
        assert!(!seg([1.1, 0.5, 0.5], [2.0, 0.5, 0.5]));
        assert!(!seg([-1.0, 1.5, 0.5], [2.0, 1.5, 0.5]));
        assert!(!seg([-1.0, 0.5, 0.0], [0.5, 0.5, 3.0]));
        // A line that would cross the box's corner region only outside the segment's span.
        assert!(!seg([-2.0, 0.0, 2.0], [-1.0, 0.0, 1.5]));
        // Just grazing a corner inside the span.
        assert!(seg([-1.0, -1.0, 0.5], [1.0, 1.0, 0.5]));
    }
}
