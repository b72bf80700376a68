//! Camera realism (issue 4): shutter-integrated motion blur and the sensor's noise.

use glam::DVec2;

use swarmcam_core::frames::world_from_camera;
use swarmcam_core::motion::{subframe_times, Motion};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{Frame, Renderer, Shot};

use crate::common::{renderer, scene};

pub(crate) fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

pub(crate) fn shoot(s: &Scene, cam: &CameraModel, shot: &Shot) -> Frame {
    shoot_on(renderer(), s, cam, shot)
}

pub(crate) fn shoot_on(r: &Renderer, s: &Scene, cam: &CameraModel, shot: &Shot) -> Frame {
    let g = r.upload_scene(s).unwrap();
    let t = r.target(cam).unwrap();
    r.render_shot(&g, &t, shot).unwrap()
}

/// A shot with the webcam's exposure (down to its row floor) but no noise and no vignetting:
/// the pure signal.
pub(crate) fn clean_shot(s: &Scene, cam: &CameraModel, pose: Pose2) -> Shot {
    let mut shot = Shot::still(s, cam, pose);
    crate::common::at_the_row_floor(s, &mut shot);
    shot.sensor.shot_noise = false;
    shot.sensor.read_noise_e = 0.0;
    shot.sensor.vignetting = false;
    shot
}

/// One cube 0.3 m ahead, indoors: its white front face against the grey floor makes vertical
/// edges.
fn cube_scene() -> Scene {
    scene("[[cube]]\nposition_m = [0.445, -0.03]\n")
}

/// The green channel of a row, linear.
pub(crate) fn row(frame: &Frame, y: u32) -> Vec<f64> {
    (0..frame.width)
        .map(|x| srgb_to_linear(frame.rgb[((y * frame.width + x) * 3 + 1) as usize]))
        .collect()
}

/// The still image (linear green) smeared by a horizontal box of `length` px centred on each
/// pixel, linear interpolation between pixels.
pub(crate) fn box_blur_row(v: &[f64], x: usize, length: f64) -> f64 {
    const TAPS: usize = 64;
    (0..TAPS)
        .map(|k| {
            let p = x as f64 + (k as f64 + 0.5) / TAPS as f64 * length - length / 2.0;
            let i = p.floor() as usize;
            let f = p - p.floor();
            v[i] * (1.0 - f) + v[i + 1] * f
        })
        .sum::<f64>()
        / TAPS as f64
}

/// A turn about the vertical moves the image centre sideways: the blurred frame there is the
/// still frame smeared by a box as long as the image moved during the exposure. The box length
/// that fits the blurred frame best matches the analytic image motion within half a pixel.
#[test]
fn issue_4_blurred_image_matches_the_analytic_blur_length() {
    blur_matches_the_analytic_length(renderer());
}

/// The test above on renderer `r`.
pub(crate) fn blur_matches_the_analytic_length(r: &Renderer) {
    let cam = CameraModel::swarmie();
    let s = scene("[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.6, 0.12]\n[[cube]]\nposition_m = [0.6, -0.2]\n");
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let still = clean_shot(&s, &cam, pose);
    let mut turning = still.clone();
    turning.motion = Motion::new(0.0, 90.0).unwrap();
    assert!(turning.coarse_subframes(&cam));
    let a = shoot_on(r, &s, &cam, &still);
    let b = shoot_on(r, &s, &cam, &turning);
    // Analytic: the image path of the centre's ray while the shutter is open.
    let centre = DVec2::new(160.0, 120.0);
    let ray = cam.ray(centre).unwrap();
    let p_world = world_from_camera(&pose, &cam.mount).transform_point3(ray * 0.5);
    let project = |t: f64| {
        let c = world_from_camera(&turning.motion.pose_at(&pose, t), &cam.mount).inverse();
        cam.project(c.transform_point3(p_world)).unwrap()
    };
    let t = turning.exposure.exposure_s;
    let length = project(-t / 2.0).distance(project(t / 2.0));
    assert!(length > 5.0, "blur only {length} px");
    let rows: Vec<(Vec<f64>, Vec<f64>)> = (100..140).map(|y| (row(&a, y), row(&b, y))).collect();
    let cost = |l: f64| {
        rows.iter()
            .map(|(sa, sb)| {
                (130..190)
                    .map(|x| (box_blur_row(sa, x, l) - sb[x]).powi(2))
                    .sum::<f64>()
            })
            .sum::<f64>()
    };
    let best = (0..=(8.0 * length) as usize)
        .map(|i| i as f64 * 0.25)
        .min_by(|x, y| cost(*x).total_cmp(&cost(*y)))
        .unwrap();
    assert!(
        (best - length).abs() < 0.5,
        "best box {best} px, analytic {length:.2} px"
    );
}

/// Motion blur averages sub-frames: it moves light, it does not make or lose any. The blurred
/// frame is the mean of the still frames at the sub-frame poses, and as bright as the still.
#[test]
fn issue_4_blur_conserves_brightness() {
    let cam = CameraModel::swarmie_rgb();
    let s = cube_scene();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let mut turning = clean_shot(&s, &cam, pose);
    turning.motion = Motion::new(0.0, 90.0).unwrap();
    // Every sub-frame supersampled like the stills (the coarse, jittered ones sample the pixel
    // differently: see the next test).
    turning.fine_subframes = true;
    let n = turning.subframes(&cam);
    let blurred = shoot(&s, &cam, &turning);
    let mut mean = vec![0.0f64; blurred.rgb.len()];
    for t in subframe_times(turning.exposure.exposure_s, n) {
        let mut still = turning.clone();
        still.motion = Motion::default();
        still.pose = turning.motion.pose_at(&pose, t);
        let f = shoot(&s, &cam, &still);
        for (m, c) in mean.iter_mut().zip(&f.rgb) {
            *m += srgb_to_linear(*c) / n as f64;
        }
    }
    let lin: Vec<f64> = blurred.rgb.iter().map(|c| srgb_to_linear(*c)).collect();
    let rms = (lin
        .iter()
        .zip(&mean)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        / lin.len() as f64)
        .sqrt();
    // Quantisation: each still is rounded to 8 bits before this average, the blurred frame once.
    assert!(
        rms < 0.004,
        "blurred frame differs from the mean of its sub-frames by {rms} RMS"
    );
    let total = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let still = shoot(&s, &cam, &clean_shot(&s, &cam, pose));
    let still_mean = total(
        &still
            .rgb
            .iter()
            .map(|c| srgb_to_linear(*c))
            .collect::<Vec<_>>(),
    );
    assert!((total(&lin) / still_mean - 1.0).abs() < 0.01);
}

/// The official simulator's noise: Gaussian, stddev 0.007 of full scale, on the image. The
/// difference of two seeds' frames has mean 0 and variance 2 (sigma^2 + (1/255)^2 / 12) (each
/// frame's noise plus its own 8-bit rounding), within 5 sigma.
#[test]
fn issue_4_gazebo_noise_statistics() {
    let cam = CameraModel::gazebo();
    let s = cube_scene();
    let mut shot = Shot::still(&s, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
    assert_eq!(shot.sensor.output_noise_stddev, 0.007);
    shot.seed = 1;
    let a = shoot(&s, &cam, &shot);
    shot.seed = 2;
    let b = shoot(&s, &cam, &shot);
    let r: Vec<f64> = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .filter(|(x, y)| (10..245).contains(*x) && (10..245).contains(*y)) // away from the clips
        .map(|(x, y)| (*x as f64 - *y as f64) / 255.0)
        .collect();
    let n = r.len() as f64;
    let mean = r.iter().sum::<f64>() / n;
    let var = r.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let expected = 2.0 * (0.007f64.powi(2) + (1.0 / 255.0f64).powi(2) / 12.0);
    assert!(
        mean.abs() < 5.0 * (expected / n).sqrt(),
        "mean {mean} over {n} samples"
    );
    // The sample variance of normal data has variance 2 sigma^4 / (n - 1).
    let var_sd = expected * (2.0 / (n - 1.0)).sqrt();
    assert!(
        (var - expected).abs() < 5.0 * var_sd,
        "variance {var}, expected {expected} +- {}",
        5.0 * var_sd
    );
}

/// The webcam's shot and read noise, in electrons: the difference of two seeds' frames has mean
/// 0 and variance 2 (mu + read^2 + q^2 / 12), with mu the noise-free signal and q the 8-bit
/// step there, within 5 sigma.
#[test]
fn issue_4_webcam_noise_statistics() {
    let cam = CameraModel::swarmie_rgb();
    let s = cube_scene();
    let mut noisy = Shot::still(&s, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
    noisy.sensor.vignetting = false;
    let mut clean = noisy.clone();
    clean.sensor.shot_noise = false;
    clean.sensor.read_noise_e = 0.0;
    noisy.seed = 7;
    let a = shoot(&s, &cam, &noisy);
    noisy.seed = 8;
    let b = shoot(&s, &cam, &noisy);
    let c = shoot(&s, &cam, &clean);
    let to_e = noisy.sensor.full_well_e / noisy.exposure.gain;
    let step = |c: u8| {
        (srgb_to_linear(c.saturating_add(1)) - srgb_to_linear(c.saturating_sub(1))) / 2.0 * to_e
    };
    let (mut sum, mut sum_sq, mut expected_var, mut n) = (0.0, 0.0, 0.0, 0.0);
    for ((x, y), m) in a.rgb.iter().zip(&b.rgb).zip(&c.rgb) {
        if *m < 20 || *m > 235 {
            continue;
        }
        let mu = srgb_to_linear(*m) * to_e;
        let r = (srgb_to_linear(*x) - srgb_to_linear(*y)) * to_e;
        sum += r;
        sum_sq += r * r;
        let q = step(*m);
        expected_var += 2.0 * (mu + noisy.sensor.read_noise_e.powi(2) + q * q / 12.0);
        n += 1.0;
    }
    let mean = sum / n;
    let var = sum_sq / n - mean * mean;
    let expected = expected_var / n;
    assert!(n > 10_000.0);
    assert!(
        mean.abs() < 5.0 * (expected / n).sqrt(),
        "mean {mean} e over {n}"
    );
    // Pixels' variances differ; for normal data the estimate's sigma is at most var sqrt(2/n)
    // times the spread of the per-pixel variances, taken here as a 2 % allowance on top.
    let var_sd = expected * (2.0 / n).sqrt();
    assert!(
        (var - expected).abs() < 5.0 * var_sd + 0.02 * expected,
        "variance {var}, expected {expected}"
    );
}

#[test]
fn issue_4_same_seed_same_bytes() {
    let cam = CameraModel::swarmie();
    let s = cube_scene();
    let mut shot = Shot::still(&s, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
    shot.motion = Motion::new(0.1, 30.0).unwrap();
    shot.seed = 42;
    let a = shoot(&s, &cam, &shot);
    let b = shoot(&s, &cam, &shot);
    assert!(a == b);
    shot.seed = 43;
    let c = shoot(&s, &cam, &shot);
    assert!(a.rgb != c.rgb);
}

/// MJPEG compression at a quality: it changes the image the detector sees, by about as much as
/// JPEG does (PSNR above 25 dB at quality 50), the same way every time, and tags still read at a
/// webcam's usual quality.
#[test]
fn issue_4_jpeg_compression() {
    use swarmcam_core::detect::{Detector, DetectorConfig};
    use swarmcam_core::gray::GrayImage;
    let cam = CameraModel::swarmie();
    let s = crate::common::data_scene("cube_cluster.toml");
    let raw = Shot::still(&s, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
    let mut q50 = raw.clone();
    q50.jpeg_quality = Some(50);
    let (a, b) = (shoot(&s, &cam, &raw), shoot(&s, &cam, &q50));
    assert!(a.rgb != b.rgb);
    assert!(b == shoot(&s, &cam, &q50), "JPEG is deterministic");
    let mse = a
        .rgb
        .iter()
        .zip(&b.rgb)
        .map(|(x, y)| (*x as f64 - *y as f64).powi(2))
        .sum::<f64>()
        / a.rgb.len() as f64;
    let psnr = 10.0 * (255.0f64 * 255.0 / mse).log10();
    assert!(psnr > 25.0 && psnr < 50.0, "PSNR {psnr} dB");
    let mut q90 = raw.clone();
    q90.jpeg_quality = Some(90);
    let f = shoot(&s, &cam, &q90);
    let g = GrayImage::from_rgb(f.width, f.height, &f.rgb).unwrap();
    assert!(
        Detector::new(&DetectorConfig::default())
            .unwrap()
            .detect(&g)
            .len()
            >= 3
    );
}

/// The polariser passes 45 % of unpolarised (diffuse) light and less of the specular glare: the
/// mean radiance behind it is just under 45 % of the mean without it.
#[test]
fn issue_4_polarizer_transmission() {
    let cam = CameraModel::swarmie();
    let mut s = crate::common::data_scene("cube_cluster.toml");
    s.set_lighting(swarmcam_core::scene::Lighting::MiddaySun);
    let mut plain = Shot::still(&s, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
    plain.hdr = true;
    let polarised = plain.clone().with_polarizer(&s);
    let mean = |f: &Frame| {
        let r = &f.hdr.as_ref().unwrap().radiance;
        r.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / r.len() as f64
    };
    let ratio = mean(&shoot(&s, &cam, &polarised)) / mean(&shoot(&s, &cam, &plain));
    assert!(ratio > 0.40 && ratio < 0.45, "polariser passes {ratio}");
    // Its auto-exposure meters the darker scene: never shorter than without it.
    assert!(polarised.exposure.exposure_s >= plain.exposure.exposure_s);
}

/// A rolling shutter reads the rows one after another: while the rover turns, each row sees the
/// scene a little later than the one above, so the image shears. The horizontal offset of a band
/// of rows against the global-shutter frame matches the image motion at that row's read-out
/// time within 0.75 px.
#[test]
fn issue_4_rolling_shutter_shears_a_turn() {
    let cam = CameraModel::swarmie();
    let s = scene("[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.6, 0.12]\n[[cube]]\nposition_m = [0.6, -0.2]\n");
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let mut global = clean_shot(&s, &cam, pose);
    global.motion = Motion::new(0.0, 90.0).unwrap();
    global.exposure = global
        .sensor
        .manual_exposure(s.horizontal_illuminance_lux(), 0.001)
        .unwrap();
    let mut rolling = global.clone();
    rolling.rolling_shutter_s = 0.03;
    let (a, b) = (shoot(&s, &cam, &global), shoot(&s, &cam, &rolling));
    let h = a.height as f64;
    for band in [(40u32, 60u32), (180, 200)] {
        let yc = (band.0 + band.1) as f64 / 2.0;
        let t = (yc / h - 0.5) * rolling.rolling_shutter_s;
        // Analytic: where the surface point seen at the band's centre at time 0 is at its
        // read-out time (the lens sits ahead of the turning axis: the shift depends on depth).
        let ray = cam.ray(DVec2::new(160.0, yc)).unwrap();
        let range = a.range.at(DVec2::new(160.0, yc)).unwrap() as f64;
        let p = world_from_camera(&pose, &cam.mount).transform_point3(ray * range);
        let at = |t: f64| {
            let c = world_from_camera(&global.motion.pose_at(&pose, t), &cam.mount).inverse();
            cam.project(c.transform_point3(p)).unwrap()
        };
        let expected = at(t).x - at(0.0).x;
        let rows: Vec<(Vec<f64>, Vec<f64>)> =
            (band.0..band.1).map(|y| (row(&a, y), row(&b, y))).collect();
        let cost = |shift: f64| {
            rows.iter()
                .map(|(sa, sb)| {
                    (100..220)
                        .map(|x| {
                            let p = x as f64 - shift;
                            let i = p.floor() as usize;
                            let f = p - p.floor();
                            (sb[x] - (sa[i] * (1.0 - f) + sa[i + 1] * f)).powi(2)
                        })
                        .sum::<f64>()
                })
                .sum::<f64>()
        };
        let best = (-120..=120)
            .map(|i| i as f64 * 0.125)
            .min_by(|x, y| cost(*x).total_cmp(&cost(*y)))
            .unwrap();
        assert!(
            (best - expected).abs() < 0.75,
            "rows {band:?}: shift {best} px, expected {expected:.2}"
        );
    }
}

/// Veiling glare, checked against a second implementation on the CPU: the lens keeps 1 - g of
/// each pixel's light and adds g of the halo, the block means (16 x 16) of the glare-free image
/// blurred by a Gaussian of 48 px (light past the edge lost), sampled bilinearly. The frame
/// with glare matches that prediction from the frame without it to within the 8-bit rounding,
/// and the halo lifts the darkest pixels (the black cells) by about g of the image's mean.
#[test]
fn issue_4_veiling_glare_matches_a_cpu_halo() {
    let cam = CameraModel::swarmie_rgb();
    let mut s = crate::common::data_scene("cube_cluster.toml");
    s.set_lighting(swarmcam_core::scene::Lighting::Indoor);
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let mut off = clean_shot(&s, &cam, pose);
    // Half the auto-exposure at unit gain: nothing clips, so the halo sees the true radiance.
    off.exposure.exposure_s /= 2.0;
    off.exposure.gain = 1.0;
    off.sensor.veiling_glare = 0.0;
    let mut on = off.clone();
    let g = swarmcam_core::sensor::WEBCAM_VEILING_GLARE;
    on.sensor.veiling_glare = g;
    let a = shoot(&s, &cam, &off);
    let b = shoot(&s, &cam, &on);
    let (w, h) = (a.width as usize, a.height as usize);
    let lin = |f: &Frame| -> Vec<f64> {
        (0..w * h)
            .map(|i| srgb_to_linear(f.rgb[i * 3 + 1]))
            .collect()
    };
    let (la, lb) = (lin(&a), lin(&b));
    let clipped: Vec<usize> = (0..w * h).filter(|&i| a.rgb[i * 3 + 1] == 255).collect();
    assert!(
        clipped.is_empty(),
        "the glare-free frame clips at {} pixels, first {:?}",
        clipped.len(),
        clipped.first().map(|i| (i % w, i / w))
    );
    // The halo on the CPU.
    const BLOCK: usize = swarmcam_renderer::shaders::GLARE_BLOCK as usize;
    let (gw, gh) = (w.div_ceil(BLOCK), h.div_ceil(BLOCK));
    let mut blocks = vec![0.0; gw * gh];
    for y in 0..h {
        for x in 0..w {
            blocks[(y / BLOCK) * gw + x / BLOCK] += la[y * w + x] / (BLOCK * BLOCK) as f64;
        }
    }
    let sigma = swarmcam_renderer::shaders::GLARE_SIGMA_PX / BLOCK as f64;
    let radius = (3.0 * sigma).round() as i32;
    let weights: Vec<f64> = (-radius..=radius)
        .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let norm: f64 = weights.iter().sum();
    let blur = |src: &[f64], dx: i32, dy: i32| -> Vec<f64> {
        let mut out = vec![0.0; gw * gh];
        for y in 0..gh as i32 {
            for x in 0..gw as i32 {
                let mut sum = 0.0;
                for (i, wk) in weights.iter().enumerate() {
                    let k = i as i32 - radius;
                    let (px, py) = (x + dx * k, y + dy * k);
                    if px >= 0 && py >= 0 && px < gw as i32 && py < gh as i32 {
                        sum += wk * src[(py as usize) * gw + px as usize];
                    }
                }
                out[(y as usize) * gw + x as usize] = sum / norm;
            }
        }
        out
    };
    let halo = blur(&blur(&blocks, 1, 0), 0, 1);
    let texel = |x: i64, y: i64| {
        halo[(y.clamp(0, gh as i64 - 1) as usize) * gw + x.clamp(0, gw as i64 - 1) as usize]
    };
    let sample = |x: usize, y: usize| {
        let u = (x as f64 + 0.5) / BLOCK as f64 - 0.5;
        let v = (y as f64 + 0.5) / BLOCK as f64 - 0.5;
        let (x0, y0) = (u.floor(), v.floor());
        let (fx, fy) = (u - x0, v - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1, y0) * fx;
        let bottom = texel(x0, y0 + 1) * (1.0 - fx) + texel(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    };
    let mut worst = 0.0f64;
    for y in 0..h {
        for x in 0..w {
            let predicted = (1.0 - g) * la[y * w + x] + g * sample(x, y);
            // One 8-bit step of the sRGB curve at this level, each frame rounded once.
            let c = b.rgb[(y * w + x) * 3 + 1];
            let step = srgb_to_linear(c.saturating_add(1)) - srgb_to_linear(c.saturating_sub(1));
            worst = worst.max((lb[y * w + x] - predicted).abs() / step);
        }
    }
    assert!(
        worst < 1.0,
        "glare differs from the CPU halo by {worst} 8-bit steps"
    );
    let mean = la.iter().sum::<f64>() / la.len() as f64;
    let darkest = (0..w * h).min_by(|&i, &j| la[i].total_cmp(&la[j])).unwrap();
    let lift = lb[darkest] - la[darkest] * (1.0 - g);
    assert!(
        lift > 0.5 * g * mean && lift < 1.5 * g * mean,
        "the darkest pixel rose by {lift}, g x mean = {}",
        g * mean
    );
}

/// The glossy layer mirrors the sky, and that reflection is polarised: under an overcast sky the
/// polariser passes less of the ground than the 45 % it passes of diffuse light, least of the
/// near ground, seen at 45-55 deg from its normal, close to Brewster's angle (56 deg), where
/// the reflection is all s-polarised; the far ground, seen at grazing, keeps some p reflection.
#[test]
fn issue_4_sheen_is_polarised_towards_grazing() {
    let cam = CameraModel::swarmie();
    let mut s = scene("");
    s.set_lighting(swarmcam_core::scene::Lighting::Overcast);
    let mut plain = Shot::still(&s, &cam, Pose2::new_deg(3.0, 0.0, 0.0));
    plain.hdr = true;
    let polarised = plain.clone().with_polarizer(&s);
    let (a, b) = (shoot(&s, &cam, &plain), shoot(&s, &cam, &polarised));
    let band = |f: &Frame, rows: std::ops::Range<u32>| {
        let r = &f.hdr.as_ref().unwrap().radiance;
        let w = f.width;
        rows.flat_map(|y| (100..220).map(move |x| (y * w + x) as usize))
            .map(|i| r[i][1] as f64)
            .sum::<f64>()
    };
    let far = band(&b, 40..60) / band(&a, 40..60);
    let near = band(&b, 200..220) / band(&a, 200..220);
    assert!(
        near < 0.44 && far < 0.445 && near < far,
        "near {near}, far {far}"
    );
}

/// The linear green channel of a frame.
pub(crate) fn linear_green(f: &Frame) -> Vec<f64> {
    f.rgb
        .iter()
        .skip(1)
        .step_by(3)
        .map(|c| srgb_to_linear(*c))
        .collect()
}

/// The shift (px, along x or y) of `a`, bilinearly resampled, that best fits `b`, in steps of
/// 0.05 px.
pub(crate) fn best_shift(a: &[f64], b: &[f64], w: usize, h: usize, along_y: bool) -> f64 {
    let cost = |sh: f64| {
        let mut c = 0.0;
        for y in 20..h - 20 {
            for x in 20..w - 20 {
                let (fx, fy) = if along_y {
                    (x as f64, y as f64 + sh)
                } else {
                    (x as f64 + sh, y as f64)
                };
                let (ix, iy) = (fx.floor() as usize, fy.floor() as usize);
                let (tx, ty) = (fx - fx.floor(), fy - fy.floor());
                let g = |x: usize, y: usize| a[y * w + x];
                let v = (g(ix, iy) * (1.0 - tx) + g(ix + 1, iy) * tx) * (1.0 - ty)
                    + (g(ix, iy + 1) * (1.0 - tx) + g(ix + 1, iy + 1) * tx) * ty;
                c += (v - b[y * w + x]).powi(2);
            }
        }
        c
    };
    (-10..=10)
        .map(|i| i as f64 * 0.05)
        .min_by(|x, y| cost(*x).total_cmp(&cost(*y)))
        .unwrap_or(f64::NAN)
}

pub(crate) fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// Corner errors (px) against the labels of every tag the detector reads in `f`: the tag's
/// centre, its shorter side, its largest corner error.
pub(crate) fn corner_errors(
    detector: &mut swarmcam_core::detect::Detector,
    f: &Frame,
    labels: &[swarmcam_core::labels::TagLabel],
) -> Vec<(DVec2, f64, f64)> {
    let gray = swarmcam_core::gray::GrayImage::from_rgb(f.width, f.height, &f.rgb).unwrap();
    detector
        .detect(&gray)
        .iter()
        .map(|d| {
            let at = DVec2::from(d.center_px);
            let l = labels
                .iter()
                .filter(|l| l.id == d.id)
                .min_by(|x, y| {
                    let dx = DVec2::from(x.center_px).distance(at);
                    let dy = DVec2::from(y.center_px).distance(at);
                    dx.total_cmp(&dy)
                })
                .unwrap();
            let c = l.corners_px.map(DVec2::from);
            let short = (c[1] - c[0]).length().min((c[0] - c[3]).length());
            let worst = (0..4)
                .map(|k| c[k].distance(DVec2::from(d.corners_px[k])))
                .fold(0.0, f64::max);
            (at, short, worst)
        })
        .collect()
}

/// A blurred exposure draws its sub-frames coarse, each with its own sub-pixel jitter, instead
/// of supersampled. Checked against the supersampled path on the same views held still over
/// 17 sub-frames (so that only the sampling differs): as bright; not shifted (a wrong jitter
/// sign or a half-pixel offset would show); neither blurrier nor sharper (textures filtered to
/// the coarse footprint would add a 0.75 px box); close by FLIP; and the detector reads at
/// least as many tags, as close to their labels (0.5 px where the tag is resolved, issue 3's
/// bound, and on average within 0.05 px of the supersampled frame's error). Then a blurred
/// turn, coarse against supersampled sub-frames. All drawn (`SubFrames::Drawn`: the default
/// re-projects them, tests/reprojection.rs).
#[test]
fn issue_4_coarse_jittered_subframes_match_supersampled_ones() {
    let shoot = |s: &Scene, cam: &CameraModel, shot: &Shot| {
        shoot_on(crate::common::drawing_renderer(), s, cam, shot)
    };
    use swarmcam_core::detect::{Detector, DetectorConfig};
    use swarmcam_core::labels::tag_labels;
    let cam = CameraModel::swarmie_rgb();
    let three = scene("[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.6, 0.12]\n[[cube]]\nposition_m = [0.6, -0.2]\n");
    // FLIP mean allowed: measured 0.011 on the three cubes and 0.033 on the sunlit pile, whose
    // every edge is a clipped white against a shadow (lavapipe, llvmpipe 15.0.6).
    let views = [
        (three.clone(), Pose2::new_deg(0.0, 0.0, 0.0), 0.02),
        (
            Scene::default_arena(),
            Pose2::new_deg(0.8, -3.05, 90.0),
            0.05,
        ),
    ];
    let mut detector = Detector::new(&DetectorConfig::default()).unwrap();
    for (s, pose, flip_max) in &views {
        let fine = clean_shot(s, &cam, *pose);
        let mut coarse = fine.clone();
        coarse.subframes = Some(17);
        assert!(coarse.coarse_subframes(&cam) && !fine.coarse_subframes(&cam));
        let (a, b) = (shoot(s, &cam, &fine), shoot(s, &cam, &coarse));
        // The surface outputs still come from the middle sub-frame at 2x: the same bits.
        assert!(
            a.range.range_m == b.range.range_m,
            "the range images differ"
        );
        let (la, lb) = (linear_green(&a), linear_green(&b));
        let (w, h) = (a.width as usize, a.height as usize);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!((mean(&lb) / mean(&la) - 1.0).abs() < 0.005);
        for along_y in [false, true] {
            let shift = best_shift(&la, &lb, w, h, along_y);
            assert!(shift.abs() <= 0.1, "coarse frame shifted {shift} px");
        }
        let rows: Vec<(Vec<f64>, Vec<f64>)> =
            (100..140).map(|y| (row(&a, y), row(&b, y))).collect();
        let extra_blur = |from_fine: bool| {
            let cost = |l: f64| {
                rows.iter()
                    .map(|(sa, sb)| {
                        let (x0, x1) = if from_fine { (sa, sb) } else { (sb, sa) };
                        (30..290)
                            .map(|x| (box_blur_row(x0, x, l) - x1[x]).powi(2))
                            .sum::<f64>()
                    })
                    .sum::<f64>()
            };
            (0..=8)
                .map(|i| i as f64 * 0.125)
                .min_by(|x, y| cost(*x).total_cmp(&cost(*y)))
                .unwrap()
        };
        // The supersampled pixel is 2 x 2 bilinear taps of the 2x pinhole image (sigma 0.32 px),
        // the coarse one a box of one pixel (sigma 0.29 px): a 0.5 px box makes up the
        // difference (0.125 to 0.25 measured).
        let (blurrier, sharper) = (extra_blur(true), extra_blur(false));
        assert!(
            blurrier <= 0.25 && sharper <= 0.5,
            "coarse frame blurrier by a {blurrier} px box, sharper by {sharper}"
        );
        let (_, flip_mean, _) = crate::golden::flip(&a.to_image(), &b.to_image());
        assert!(flip_mean < *flip_max, "FLIP mean {flip_mean}");
        let labels = tag_labels(s, &cam, pose, &b.range);
        let ea = corner_errors(&mut detector, &a, &labels);
        let eb = corner_errors(&mut detector, &b, &labels);
        assert!(
            eb.len() >= ea.len().max(3),
            "{} against {} tags",
            eb.len(),
            ea.len()
        );
        for (at, short, worst) in &eb {
            assert!(
                *short < 16.0 || *worst < 0.5,
                "tag at {at}: corner {worst:.3} px off"
            );
        }
        let (mut sum_a, mut sum_b, mut both) = (0.0, 0.0, 0.0);
        for (at, _, worst) in &ea {
            if let Some((_, _, wb)) = eb.iter().find(|(bt, _, _)| bt.distance(*at) < 2.0) {
                sum_a += worst;
                sum_b += wb;
                both += 1.0;
            }
        }
        assert!(both >= 3.0);
        assert!(
            sum_b / both < sum_a / both + 0.05,
            "mean corner error {:.3} px against {:.3} px supersampled",
            sum_b / both,
            sum_a / both
        );
    }
    let mut turning = clean_shot(&three, &cam, views[0].1);
    turning.motion = Motion::new(0.1, 90.0).unwrap();
    let mut reference = turning.clone();
    reference.fine_subframes = true;
    assert!(turning.coarse_subframes(&cam) && !reference.coarse_subframes(&cam));
    let (a, b) = (
        shoot(&three, &cam, &reference),
        shoot(&three, &cam, &turning),
    );
    let (_, flip_mean, _) = crate::golden::flip(&a.to_image(), &b.to_image());
    // Measured 0.0104: the supersampled frame adds its 11 sub-frames one blend at a time into
    // the half-float radiance target, and lavapipe's rounding there leaves it about 0.17 of an
    // 8-bit step darker; the coarse ones add in single precision in one pass.
    assert!(flip_mean < 0.015, "blurred turn: FLIP mean {flip_mean}");
    let e = rms(&linear_green(&a), &linear_green(&b));
    assert!(e < 0.012, "blurred turn: {e} RMS apart");
}
