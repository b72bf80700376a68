//! Known-motion deblurring, as the report proposes ("a motion deblurring algorithm that takes
//! the robot's motion into account to generate a deblurring mask"): the rover knows its speed,
//! its turn rate and the exposure, and the camera model gives every image region the path its
//! scene moved along during the exposure. Each 64 px tile (half-overlapping) is deconvolved
//! with the blur kernel of the path at its centre by a Wiener filter whose noise-to-signal
//! ratio is the sensor's noise (measured on the frame) over a tag's contrast, plus what the
//! blur model misses ([`MISMATCH_NSR`]); the tiles are blended with raised-cosine windows, so
//! the kernel varies smoothly across the image.
//!
//! The blur model is the renderer's: the image is the mean over the shutter interval of the
//! views from the poses along the arc the rover drives ([`Motion::pose_at`], times centred on
//! the frame's), so the deblurred frame is the view from the middle of the exposure. The scene
//! point behind each tile's centre is taken on the plane of the cubes' tag centres
//! ([`TARGET_HEIGHT_M`]), or [`FAR_M`] along the ray where that plane is not below it.

use std::sync::Arc;

use glam::DVec2;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use crate::camera::CameraModel;
use crate::error::{Error, Result};
use crate::frames::{world_from_camera, Pose2};
use crate::gray::GrayImage;
use crate::motion::Motion;

/// The scene behind a pixel is taken this high: the centre of a cube's side tags.
pub const TARGET_HEIGHT_M: f64 = 0.025;
/// Where the tag plane is not below a pixel's ray (the walls, the sky), a point this far.
pub const FAR_M: f64 = 10.0;
/// Tile side, pixels; tiles overlap by half.
pub const TILE_PX: usize = 64;
/// A tile whose blur path is shorter than this (pixels) is left as it is.
pub const MIN_PATH_PX: f64 = 0.5;
/// A tile whose pixels span fewer codes than this holds no tag worth deblurring.
pub const FLAT_RANGE_CODES: f64 = 24.0;
/// What the blur model misses, as a noise-to-signal ratio for the Wiener filter: the scene
/// behind a tile is not all at the tags' height, the rolling shutter shifts rows, the colour
/// webcam's demosaic blurs a little, the frame is quantised. Fitted by `swarmcam sweep --param
/// turn --deblur --deblur-nsr R` (docs/report-future-work.md): it outweighs the sensor's noise
/// indoors.
pub const MISMATCH_NSR: f64 = 0.003;
/// The variance of a tag's pattern, codes squared (black and white cells about 100 codes apart
/// indoors): the signal the sensor's noise is compared with.
pub const TAG_CONTRAST_VAR: f64 = 2500.0;

/// A blur kernel: weights on a square grid of odd side, centred.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel {
    /// Half the side: the centre is at (radius, radius).
    pub radius: usize,
    /// Row-major weights, summing to 1.
    pub weights: Vec<f64>,
}

impl Kernel {
    /// Side, pixels.
    pub fn side(&self) -> usize {
        2 * self.radius + 1
    }

    /// The kernel of a path of image offsets, each sample weighted alike (a shutter open the
    /// whole time), splatted bilinearly.
    pub fn of_path(path: &[DVec2]) -> Self {
        let reach = path
            .iter()
            .map(|d| d.abs().max_element())
            .fold(0.0, f64::max);
        let radius = reach.ceil() as usize + 1;
        let side = 2 * radius + 1;
        let mut weights = vec![0.0; side * side];
        for d in path {
            let p = *d + DVec2::splat(radius as f64);
            let (x0, y0) = (p.x.floor(), p.y.floor());
            let (fx, fy) = (p.x - x0, p.y - y0);
            let (x0, y0) = (x0 as usize, y0 as usize);
            for (dx, dy, w) in [
                (0, 0, (1.0 - fx) * (1.0 - fy)),
                (1, 0, fx * (1.0 - fy)),
                (0, 1, (1.0 - fx) * fy),
                (1, 1, fx * fy),
            ] {
                let (x, y) = (x0 + dx, y0 + dy);
                if x < side && y < side {
                    weights[y * side + x] += w;
                }
            }
        }
        let sum: f64 = weights.iter().sum();
        if sum > 0.0 {
            weights.iter_mut().for_each(|w| *w /= sum);
        }
        Kernel { radius, weights }
    }
}

/// The image offsets, from where it is mid-exposure, of the scene point seen at pixel `px`
/// (AprilTag convention) during an exposure of `exposure_s` centred on the frame, moving with
/// `motion`; samples at most a quarter pixel apart. Empty where the point leaves the lens's
/// model.
pub fn blur_path(camera: &CameraModel, motion: Motion, exposure_s: f64, px: DVec2) -> Vec<DVec2> {
    let here = Pose2::new_deg(0.0, 0.0, 0.0);
    let Ok(ray) = camera.ray(px) else {
        return Vec::new();
    };
    let wfc = world_from_camera(&here, &camera.mount);
    let dir = wfc.transform_vector3(ray);
    let origin = wfc.translation;
    let s = if dir.z < -1e-9 {
        ((TARGET_HEIGHT_M - origin.z) / dir.z).min(FAR_M)
    } else {
        FAR_M
    };
    let point = origin + dir * s;
    let at = |t: f64| -> Option<DVec2> {
        let pose = motion.pose_at(&here, t);
        let cam = world_from_camera(&pose, &camera.mount).inverse();
        camera.project(cam.transform_point3(point)).ok()
    };
    let (Some(a), Some(b), Some(c)) = (at(-exposure_s / 2.0), at(0.0), at(exposure_s / 2.0)) else {
        return Vec::new();
    };
    let length = a.distance(c);
    let n = ((4.0 * length).ceil() as usize + 1).clamp(2, 512);
    (0..n)
        .filter_map(|k| {
            let t = ((k as f64 + 0.5) / n as f64 - 0.5) * exposure_s;
            at(t).map(|p| p - b)
        })
        .collect()
}

/// The standard deviation of a frame's noise, codes: Immerkær's estimate (the frame convolved
/// with the difference of two Laplacians, which cancels smooth image structure), the mean
/// absolute response over its interior times sqrt(pi/2) / 6.
pub fn noise_sigma(image: &GrayImage) -> f64 {
    let (w, h) = (image.width() as usize, image.height() as usize);
    if w < 3 || h < 3 {
        return 0.0;
    }
    let d = image.data();
    let px = |x: usize, y: usize| d[y * w + x] as f64;
    let mut sum = 0.0;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let v = px(x - 1, y - 1) - 2.0 * px(x, y - 1) + px(x + 1, y - 1) - 2.0 * px(x - 1, y)
                + 4.0 * px(x, y)
                - 2.0 * px(x + 1, y)
                + px(x - 1, y + 1)
                - 2.0 * px(x, y + 1)
                + px(x + 1, y + 1);
            sum += v.abs();
        }
    }
    sum * (std::f64::consts::FRAC_PI_2).sqrt() / (6.0 * ((w - 2) * (h - 2)) as f64)
}

/// The Wiener filter's noise-to-signal ratio for a frame whose noise has standard deviation
/// `sigma` codes: its variance over a tag's ([`TAG_CONTRAST_VAR`]), plus [`MISMATCH_NSR`].
pub fn default_nsr(sigma: f64) -> f64 {
    MISMATCH_NSR + sigma * sigma / TAG_CONTRAST_VAR
}

/// How a frame is deblurred.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeblurSettings {
    /// The rover's motion during the exposure.
    pub motion: Motion,
    /// The exposure, seconds.
    pub exposure_s: f64,
    /// The Wiener filter's noise-to-signal ratio; `None`: [`default_nsr`] of the frame.
    pub nsr: Option<f64>,
}

impl DeblurSettings {
    /// Checks the exposure and the ratio, naming their flags.
    pub fn check(&self) -> Result<()> {
        if !(self.exposure_s.is_finite() && self.exposure_s > 0.0 && self.exposure_s <= 1.0) {
            return Err(Error::invalid(
                "deblur",
                "--exposure-ms",
                self.exposure_s * 1e3,
                "use an exposure above 0 and at most 1000 ms",
            ));
        }
        if let Some(n) = self.nsr {
            if !(n.is_finite() && n > 0.0) {
                return Err(Error::invalid(
                    "deblur",
                    "--deblur-nsr",
                    n,
                    "use a ratio above 0, such as 0.01",
                ));
            }
        }
        Ok(())
    }
}

/// The deblurrer of one camera's frames: its FFT plans kept between frames.
pub struct Deblurrer {
    camera: CameraModel,
    planner: FftPlanner<f32>,
}

/// One size's forward and inverse FFTs.
struct Plans {
    n: usize,
    forward: Arc<dyn Fft<f32>>,
    inverse: Arc<dyn Fft<f32>>,
}

impl Deblurrer {
    /// A deblurrer of `camera`'s frames.
    pub fn new(camera: &CameraModel) -> Self {
        Deblurrer {
            camera: camera.clone(),
            planner: FftPlanner::new(),
        }
    }

    fn plans(&mut self, n: usize) -> Plans {
        Plans {
            n,
            forward: self.planner.plan_fft_forward(n),
            inverse: self.planner.plan_fft_inverse(n),
        }
    }

    /// `image` deblurred for `settings`' motion and exposure: the view from the middle of the
    /// exposure, as near as the noise allows. A frame of another size than the camera's is
    /// refused.
    pub fn deblur(&mut self, image: &GrayImage, settings: &DeblurSettings) -> Result<GrayImage> {
        settings.check()?;
        let (w, h) = (image.width() as usize, image.height() as usize);
        let r = &self.camera.resolution;
        if (w, h) != (r.width as usize, r.height as usize) {
            return Err(Error::invalid(
                "deblur",
                "image size",
                format!("{w}x{h}"),
                format!(
                    "deblur frames of the camera's size, {}x{}",
                    r.width, r.height
                ),
            ));
        }
        let nsr = settings
            .nsr
            .unwrap_or_else(|| default_nsr(noise_sigma(image)));
        let src: Vec<f64> = image.data().iter().map(|&v| v as f64).collect();
        let mut acc = vec![0.0; w * h];
        let mut weight = vec![0.0; w * h];
        for y0 in tile_starts(h) {
            for x0 in tile_starts(w) {
                let (tw, th) = (TILE_PX.min(w), TILE_PX.min(h));
                let centre = DVec2::new((x0 + tw / 2) as f64, (y0 + th / 2) as f64);
                let path = blur_path(&self.camera, settings.motion, settings.exposure_s, centre);
                let length = path
                    .first()
                    .zip(path.last())
                    .map_or(0.0, |(a, b)| a.distance(*b));
                let tile = if length < MIN_PATH_PX || flat(&src, w, (x0, y0, tw, th)) {
                    crop(&src, w, x0, y0, tw, th)
                } else {
                    let kernel = Kernel::of_path(&path);
                    self.wiener_tile(&src, (w, h), (x0, y0, tw, th), &kernel, nsr)
                };
                for ty in 0..th {
                    for tx in 0..tw {
                        let wgt = window(tx, tw) * window(ty, th);
                        let i = (y0 + ty) * w + x0 + tx;
                        acc[i] += wgt * tile[ty * tw + tx];
                        weight[i] += wgt;
                    }
                }
            }
        }
        let data = acc
            .iter()
            .zip(&weight)
            .map(|(a, w)| (a / w.max(1e-12)).round().clamp(0.0, 255.0) as u8)
            .collect();
        GrayImage::new(w as u32, h as u32, data)
    }

    /// One tile deblurred: the tile and a margin wide enough for the kernel, edge-extended,
    /// Wiener-filtered in the frequency domain, the tile cropped out again.
    fn wiener_tile(
        &mut self,
        src: &[f64],
        (w, h): (usize, usize),
        (x0, y0, tw, th): (usize, usize, usize, usize),
        kernel: &Kernel,
        nsr: f64,
    ) -> Vec<f64> {
        let n = (tw.max(th) + 2 * (kernel.radius + 12)).next_multiple_of(16);
        let plans = self.plans(n);
        let (mx, my) = ((n - tw) / 2, (n - th) / 2);
        // The tile (edge-extended) as the real part, the kernel (centred on the origin,
        // wrapped) as the imaginary part: one FFT gives both spectra.
        let mut z = vec![Complex::new(0.0, 0.0); n * n];
        for y in 0..n {
            let sy = (y0 as isize + y as isize - my as isize).clamp(0, h as isize - 1) as usize;
            for x in 0..n {
                let sx = (x0 as isize + x as isize - mx as isize).clamp(0, w as isize - 1) as usize;
                z[y * n + x].re = src[sy * w + sx] as f32;
            }
        }
        let side = kernel.side();
        for ky in 0..side {
            for kx in 0..side {
                let (x, y) = ((kx + n - kernel.radius) % n, (ky + n - kernel.radius) % n);
                z[y * n + x].im += kernel.weights[ky * side + kx] as f32;
            }
        }
        fft2(&plans, &mut z, false);
        let mut img = vec![Complex::new(0.0f32, 0.0); n * n];
        let nsr = nsr as f32;
        for v in 0..n {
            for u in 0..n {
                let a = z[v * n + u];
                let b = z[((n - v) % n) * n + (n - u) % n].conj();
                let image = (a + b) * 0.5;
                let k = (a - b) * Complex::new(0.0, -0.5);
                img[v * n + u] = k.conj() * image / (k.norm_sqr() + nsr);
            }
        }
        fft2(&plans, &mut img, true);
        let scale = 1.0 / (n * n) as f64;
        let mut out = Vec::with_capacity(tw * th);
        for y in my..my + th {
            for x in mx..mx + tw {
                out.push(img[y * n + x].re as f64 * scale);
            }
        }
        out
    }
}

/// Whether a tile spans less than [`FLAT_RANGE_CODES`] between its darkest and brightest
/// pixel: no tag there to deblur (a tag's black and white cells stay further apart however
/// blurred it is), so it is left as it is.
fn flat(src: &[f64], w: usize, (x0, y0, tw, th): (usize, usize, usize, usize)) -> bool {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for y in y0..y0 + th {
        for &v in &src[y * w + x0..y * w + x0 + tw] {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    hi - lo < FLAT_RANGE_CODES
}

/// Tile origins along a side of `len` pixels: every half tile, the last flush with the edge.
fn tile_starts(len: usize) -> Vec<usize> {
    if len <= TILE_PX {
        return vec![0];
    }
    let mut v: Vec<usize> = (0..=len - TILE_PX).step_by(TILE_PX / 2).collect();
    if *v.last().unwrap_or(&0) != len - TILE_PX {
        v.push(len - TILE_PX);
    }
    v
}

/// A tile's blending weight at `i` of `n`: a raised cosine, never quite zero.
fn window(i: usize, n: usize) -> f64 {
    let s = (std::f64::consts::PI * (i as f64 + 0.5) / n as f64).sin();
    s * s + 1e-6
}

fn crop(src: &[f64], w: usize, x0: usize, y0: usize, tw: usize, th: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(tw * th);
    for y in y0..y0 + th {
        out.extend_from_slice(&src[y * w + x0..y * w + x0 + tw]);
    }
    out
}

/// A square 2-D FFT in place (unnormalised either way): rows, a transpose, rows again, and a
/// transpose back.
fn fft2(plans: &Plans, data: &mut [Complex<f32>], inverse: bool) {
    let n = plans.n;
    let fft = if inverse {
        &plans.inverse
    } else {
        &plans.forward
    };
    fft.process(data);
    transpose(data, n);
    fft.process(data);
    transpose(data, n);
}

/// Transposes a square `n` x `n` matrix in place, in blocks.
fn transpose(data: &mut [Complex<f32>], n: usize) {
    const B: usize = 16;
    for bi in (0..n).step_by(B) {
        for bj in (bi..n).step_by(B) {
            for i in bi..(bi + B).min(n) {
                let start = if bi == bj { i + 1 } else { bj };
                for j in start..(bj + B).min(n) {
                    data.swap(i * n + j, j * n + i);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn camera() -> CameraModel {
        CameraModel::swarmie()
    }

    /// Turning on the spot, a tile's scene moves across the image by the focal length times
    /// the angle turned, and a little more (the lens, 0.12 m ahead of the turn's centre, also
    /// swings sideways: by 0.12 m over the point's range of about 0.8 m), against the turn (a
    /// left turn moves the scene right).
    #[test]
    fn a_turns_path_is_the_focal_length_times_the_angle() {
        let cam = camera();
        let motion = Motion::new(0.0, 60.0).unwrap();
        let path = blur_path(&cam, motion, 0.01, DVec2::new(160.0, 120.0));
        let (a, b) = (path[0], *path.last().unwrap());
        let expect = cam.intrinsics.fx_px * 60f64.to_radians() * 0.01;
        let len = a.distance(b);
        assert!(
            len / expect > 1.05 && len / expect < 1.3,
            "{len} vs {expect}"
        );
        assert!(b.x > a.x, "a left turn moves the scene right: {a} {b}");
        assert!(
            (a + b).length() < 0.05 * len,
            "centred on mid-exposure: {a} {b}"
        );
        // Driving straight, the ground near the rover (the image's bottom) moves down and out
        // faster than the far ground.
        let drive = Motion::new(0.3, 0.0).unwrap();
        let near = blur_path(&cam, drive, 0.02, DVec2::new(160.0, 230.0));
        let far = blur_path(&cam, drive, 0.02, DVec2::new(160.0, 60.0));
        let span = |p: &[DVec2]| p[0].distance(*p.last().unwrap());
        assert!(
            span(&near) > 2.0 * span(&far),
            "{} {}",
            span(&near),
            span(&far)
        );
        assert!(near.last().unwrap().y > near[0].y);
    }

    #[test]
    fn kernels_sum_to_one_along_their_path() {
        let path: Vec<DVec2> = (0..21)
            .map(|k| DVec2::new(k as f64 * 0.5 - 5.0, 0.0))
            .collect();
        let k = Kernel::of_path(&path);
        assert_eq!(k.side(), 2 * 6 + 1);
        assert!((k.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let row = k.radius * k.side();
        let on_row: f64 = k.weights[row..row + k.side()].iter().sum();
        assert!(
            (on_row - 1.0).abs() < 1e-12,
            "a horizontal path stays on its row"
        );
    }

    /// Immerkær's estimate recovers the standard deviation of noise added to a smooth image.
    #[test]
    fn the_noise_estimate_finds_added_noise() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (w, h) = (160u32, 120u32);
        let data: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                let smooth = 100.0 + 40.0 * (x / 30.0).sin() * (y / 25.0).cos();
                let n = crate::frames::standard_normal(&mut rng) * 3.0;
                (smooth + n).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let s = noise_sigma(&GrayImage::new(w, h, data).unwrap());
        assert!((s - 3.0).abs() < 0.4, "{s}");
        let _ = rng.random::<f64>();
    }

    /// A sharp pattern blurred by a known turn's kernel (the same model, on the CPU) and
    /// deblurred comes back nearer the sharp one than the blurred one was.
    #[test]
    fn deblurring_undoes_a_known_blur() {
        let cam = camera();
        let (w, h) = (320usize, 240usize);
        let sharp: Vec<f64> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if ((x / 6) + (y / 9)) % 2 == 0 {
                    60.0
                } else {
                    190.0
                }
            })
            .collect();
        let motion = Motion::new(0.0, 90.0).unwrap();
        let k = Kernel::of_path(&blur_path(&cam, motion, 0.01, DVec2::new(160.0, 120.0)));
        let side = k.side() as isize;
        let mut blurred = vec![0u8; w * h];
        for y in 0..h as isize {
            for x in 0..w as isize {
                let mut v = 0.0;
                for ky in 0..side {
                    for kx in 0..side {
                        let (sx, sy) = (
                            (x - (kx - k.radius as isize)).clamp(0, w as isize - 1),
                            (y - (ky - k.radius as isize)).clamp(0, h as isize - 1),
                        );
                        v += k.weights[(ky * side + kx) as usize]
                            * sharp[sy as usize * w + sx as usize];
                    }
                }
                blurred[y as usize * w + x as usize] = v.round() as u8;
            }
        }
        let image = GrayImage::new(w as u32, h as u32, blurred.clone()).unwrap();
        let settings = DeblurSettings {
            motion,
            exposure_s: 0.01,
            nsr: Some(1e-3),
        };
        let out = Deblurrer::new(&cam).deblur(&image, &settings).unwrap();
        // In the middle, where the kernel is the one blurred with.
        let err = |img: &[u8]| -> f64 {
            let mut s = 0.0;
            for y in 90..150 {
                for x in 120..200 {
                    s += (img[y * w + x] as f64 - sharp[y * w + x]).abs();
                }
            }
            s / (60.0 * 80.0)
        };
        let (before, after) = (err(&blurred), err(out.data()));
        assert!(
            after < 0.5 * before,
            "mean error {before} blurred, {after} deblurred"
        );
        // Still: nothing to undo, the frame comes back as it was.
        let still = DeblurSettings {
            motion: Motion::default(),
            ..settings
        };
        let same = Deblurrer::new(&cam).deblur(&image, &still).unwrap();
        assert_eq!(same.data(), image.data());
    }

    #[test]
    fn tiles_cover_the_frame() {
        assert_eq!(
            tile_starts(320),
            vec![0, 32, 64, 96, 128, 160, 192, 224, 256]
        );
        assert_eq!(*tile_starts(240).last().unwrap(), 176);
        assert_eq!(tile_starts(50), vec![0]);
    }
}
