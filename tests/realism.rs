//! Camera realism (issue 4): shutter-integrated motion blur and the sensor's noise.

use glam::DVec2;

use swarmcam_core::frames::world_from_camera;
use swarmcam_core::motion::{subframe_times, Motion};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{Frame, Shot};

use crate::common::{renderer, scene};

fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn shoot(s: &Scene, cam: &CameraModel, shot: &Shot) -> Frame {
    let r = renderer();
    let g = r.upload_scene(s).unwrap();
    let t = r.target(cam).unwrap();
    r.render_shot(&g, &t, shot).unwrap()
}

/// A shot with the webcam's exposure but no noise and no vignetting: the pure signal.
fn clean_shot(s: &Scene, cam: &CameraModel, pose: Pose2) -> Shot {
    let mut shot = Shot::still(s, cam, pose);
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
fn row(frame: &Frame, y: u32) -> Vec<f64> {
    (0..frame.width)
        .map(|x| srgb_to_linear(frame.rgb[((y * frame.width + x) * 3 + 1) as usize]))
        .collect()
}

/// The still image (linear green) smeared by a horizontal box of `length` px centred on each
/// pixel, linear interpolation between pixels.
fn box_blur_row(v: &[f64], x: usize, length: f64) -> f64 {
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
    let cam = CameraModel::swarmie();
    let s = scene("[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.6, 0.12]\n[[cube]]\nposition_m = [0.6, -0.2]\n");
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let still = clean_shot(&s, &cam, pose);
    let mut turning = still.clone();
    turning.motion = Motion::new(0.0, 90.0).unwrap();
    let a = shoot(&s, &cam, &still);
    let b = shoot(&s, &cam, &turning);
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
    let cam = CameraModel::swarmie();
    let s = cube_scene();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let mut turning = clean_shot(&s, &cam, pose);
    turning.motion = Motion::new(0.0, 90.0).unwrap();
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
    let cam = CameraModel::swarmie();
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
