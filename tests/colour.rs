//! The colour webcam (issue 21, item 2): the GPU's Bayer mosaic and ISP against the CPU
//! reference in `swarmcam_core::sensor::cfa`, the grey-world white balance under coloured
//! light and its error on a coloured floor, the official simulator's camera unchanged.

use swarmcam_core::colour::light_rgb;
use swarmcam_core::sensor::cfa::bayer_channel;
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{Frame, Shot};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::{at_the_row_floor, renderer, scene};

/// A frame of `s` through the webcam without noise, vignetting or glare (so that the lens
/// image the sensor reads is exactly the radiance read back), with that radiance.
fn clean_colour_frame(s: &Scene, pose: Pose2) -> (Frame, Shot) {
    let r = renderer();
    let cam = CameraModel::swarmie();
    let gpu = r.upload_scene(s).unwrap();
    let t = r.target(&cam).unwrap();
    let mut shot = Shot::still(s, &cam, pose);
    at_the_row_floor(s, &mut shot);
    shot.sensor = shot.sensor.noise_free();
    shot.sensor.vignetting = false;
    shot.sensor.veiling_glare = 0.0;
    shot.hdr = true;
    (r.render_shot(&gpu, &t, &shot).unwrap(), shot)
}

/// The renderer's mosaic, white balance, demosaicing, colour matrix and curve give the CPU
/// reference's codes from the same radiance: within one code (float rounding at a code's
/// edge), on a grey floor under warm light and a coloured one in the sun.
#[test]
fn issue_21_the_gpu_isp_matches_its_cpu_reference() {
    let cases = [
        "[ambient]\nilluminance_lux = 300\ncolour_temperature_k = 3000\n",
        "[ground]\nmaterial = \"regolith\"\n[sun]\nelevation_deg = 50\nazimuth_deg = 200\n",
        "[ground]\nmaterial = \"turf\"\n",
    ];
    for text in cases {
        let s = scene(&format!("[home]\ncenter_m = [0.0, 0.0]\n{text}"));
        let (frame, shot) = clean_colour_frame(&s, Pose2::new_deg(0.0, -0.9, 90.0));
        let filter = shot.sensor.colour.clone().expect("the webcam sees colour");
        let (w, h) = (frame.width as usize, frame.height as usize);
        let (mw, mh) = (2 * w, 2 * h);
        let raw = cpu_mosaic(&frame, &shot, None);
        let want = filter.develop(&raw, mw, mh);
        let mut worst = 0;
        let mut off = 0;
        for (i, cpu) in want.iter().enumerate() {
            for (c, v) in cpu.iter().enumerate() {
                let d = (i32::from(frame.rgb[3 * i + c]) - i32::from(*v)).abs();
                worst = worst.max(d);
                off += usize::from(d > 0);
            }
        }
        eprintln!(
            "{text:?}: {off} of {} codes differ, at most by {worst}",
            3 * w * h
        );
        assert!(worst <= 1, "{text:?}: a code differs by {worst}");
        assert!(off * 100 < 3 * w * h, "{text:?}: {off} codes differ");
    }
}

/// The CPU's mosaic of a frame's photosites (`frame.hdr`'s: each photosite's light through its
/// filter) through `shot`'s colour sensor: two photosites a side an output pixel, its
/// electrons clipped at full well and, with `noise`, the photosite's shot and read noise drawn
/// from it; as the ADC's fraction of full scale.
fn cpu_mosaic(frame: &Frame, shot: &Shot, mut noise: Option<&mut ChaCha8Rng>) -> Vec<f32> {
    let w = frame.width as usize;
    let hdr = frame.hdr.as_ref().expect("the lens image");
    let photosites = hdr
        .photosites
        .as_ref()
        .expect("a colour sensor's photosites");
    let k = shot.sensor.electrons_per_nit(&shot.exposure);
    let (full_well, read) = (shot.sensor.full_well_e, shot.sensor.read_noise_e);
    let full_scale = full_well / shot.exposure.gain;
    let (mw, mh) = (2 * w, 2 * frame.height as usize);
    (0..mw * mh)
        .map(|i| {
            let (x, y) = (i % mw, i / mw);
            let light = photosites[(y / 2) * w + x / 2][2 * (y % 2) + x % 2];
            let mut e = f64::from(light).max(0.0) * k;
            if let Some(rng) = noise.as_deref_mut() {
                // Box-Muller: two standard normals.
                let (u1, u2) = (1.0 - rng.random::<f64>(), rng.random::<f64>());
                let r = (-2.0 * u1.ln()).sqrt();
                let a = std::f64::consts::TAU * u2;
                e = (e + e.sqrt() * r * a.cos()).max(0.0).min(full_well) + read * r * a.sin();
            } else {
                e = e.min(full_well);
            }
            (e / full_scale).clamp(0.0, 1.0) as f32
        })
        .collect()
}

/// Each photosite sees the lens image through its own filter at its own centre: where the
/// image is smooth its light is its filter's response to the pixel's radiance (`ColourFilter
/// ::photosite`, on the CPU) and over the frame the two agree on average; across the edges of
/// tags and cubes the photosites of one pixel see different light (the lens image at their
/// centres, not the pixel's mean).
#[test]
fn issue_21_each_photosite_sees_the_lens_image_at_its_centre() {
    let s = scene("[home]\ncenter_m = [0.0, 0.0]\n[ground]\nmaterial = \"concrete\"\n");
    let (frame, shot) = clean_colour_frame(&s, Pose2::new_deg(0.0, -0.9, 90.0));
    let filter = shot.sensor.colour.clone().expect("the webcam sees colour");
    let hdr = frame.hdr.as_ref().unwrap();
    let photosites = hdr.photosites.as_ref().unwrap();
    let w = frame.width as usize;
    let (mut smooth, mut close, mut split) = (0usize, 0usize, 0usize);
    let mut sums = [[0.0f64; 2]; 4];
    for (i, (quad, rgb)) in photosites.iter().zip(&hdr.radiance).enumerate() {
        let (x, y) = (i % w, i / w);
        let rgb = rgb.map(f64::from);
        let want: Vec<f64> = (0..4)
            .map(|k| filter.photosite(rgb, k % 2, k / 2))
            .collect();
        for k in 0..4 {
            sums[k][0] += f64::from(quad[k]);
            sums[k][1] += want[k];
        }
        // Smooth: the pixel's neighbours' radiance within 1 % of its own.
        let near = |dx: isize, dy: isize| {
            let (nx, ny) = (x as isize + dx, y as isize + dy);
            if nx < 0 || ny < 0 || nx >= w as isize || ny >= frame.height as isize {
                return true;
            }
            let n = hdr.radiance[ny as usize * w + nx as usize];
            (0..3).all(|c| (f64::from(n[c]) - rgb[c]).abs() <= 0.01 * rgb[c].max(1e-3))
        };
        if [(-1, 0), (1, 0), (0, -1), (0, 1)]
            .iter()
            .all(|&(dx, dy)| near(dx, dy))
        {
            smooth += 1;
            let ok = (0..4).all(|k| (f64::from(quad[k]) - want[k]).abs() <= 0.01 * want[k] + 1e-4);
            close += usize::from(ok);
        }
        // The two green photosites (same filter, other corners) disagree by a third.
        let (gr, gb) = (f64::from(quad[1]), f64::from(quad[2]));
        split += usize::from((gr - gb).abs() > 0.33 * gr.max(gb));
    }
    eprintln!("{smooth} smooth pixels, {close} within 1 %; {split} pixels split; sums {sums:?}");
    assert!(smooth > 20_000, "{smooth}");
    assert!(close as f64 > 0.99 * smooth as f64, "{close} of {smooth}");
    for (k, [gpu, cpu]) in sums.iter().enumerate() {
        assert!(
            (gpu / cpu - 1.0).abs() < 0.01,
            "photosite {k}: {gpu} vs {cpu}"
        );
    }
    assert!(split > 100, "{split}");
}

/// The photosites through each of the renderer's paths: an exposure drawn coarse (its
/// jittered sub-frames, each a sample of the pixel for all four photosites; in one resolve
/// pass, or two for 31 sub-frames), several supersampled sub-frames added one pass at a time,
/// both re-projected from the middle sub-frame (the default) and drawn, and one shaded once per
/// output pixel (deferred: each photosite the surface its sub-pixel
/// sees) give each channel the supersampled forward path's light over the frame, within 0.5 %.
/// (The blue photosite, the fourth channel, once kept only the last pass's share.)
#[test]
fn issue_21_every_path_writes_the_photosites() {
    let s = scene(
        "[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.6, 0.12]\n\
         [[cube]]\nposition_m = [0.6, -0.2]\n",
    );
    let cam = CameraModel::swarmie();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let sums = |r: &swarmcam_renderer::Renderer, subframes: Option<usize>| {
        let gpu = r.upload_scene(&s).unwrap();
        let t = r.target(&cam).unwrap();
        let mut shot = Shot::still(&s, &cam, pose);
        shot.sensor = shot.sensor.noise_free();
        shot.subframes = subframes;
        shot.hdr = true;
        assert_eq!(shot.coarse_subframes(&cam), subframes > Some(5));
        let f = r.render_shot(&gpu, &t, &shot).unwrap();
        let mut sum = [0.0f64; 4];
        for q in f.hdr.unwrap().photosites.unwrap() {
            for (sk, qk) in sum.iter_mut().zip(q) {
                *sk += f64::from(qk);
            }
        }
        sum
    };
    let fine = sums(renderer(), None);
    let drawing = crate::common::drawing_renderer();
    let paths = [
        ("coarse, re-projected", sums(renderer(), Some(17))),
        (
            "coarse, re-projected, two batches",
            sums(renderer(), Some(31)),
        ),
        ("5 sub-frames re-projected", sums(renderer(), Some(5))),
        ("coarse, drawn", sums(drawing, Some(17))),
        ("coarse, drawn, two batches", sums(drawing, Some(31))),
        ("5 supersampled sub-frames", sums(drawing, Some(5))),
        ("deferred", sums(crate::common::deferred_renderer(), None)),
    ];
    eprintln!("photosites: forward {fine:?}, {paths:?}");
    for k in 0..4 {
        for (path, other) in &paths {
            let d = other[k] / fine[k] - 1.0;
            assert!(d.abs() < 0.005, "{path} photosite {k}: {d:+.4}");
        }
    }
}

/// The colour webcam's noise (each photosite's shot and read noise, spread by the demosaic and
/// the 2 x 2 mean, scaled by the white balance and amplified by the colour matrix) has the
/// variance of the same pipeline simulated on the CPU with its own random numbers: in each
/// channel, the variance of two seeds' difference agrees within 5 %.
#[test]
fn issue_21_colour_noise_matches_a_cpu_simulation() {
    let r = renderer();
    let s = crate::common::data_scene("cube_cluster.toml");
    let cam = CameraModel::swarmie();
    let gpu = r.upload_scene(&s).unwrap();
    let t = r.target(&cam).unwrap();
    let mut shot = Shot::still(&s, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
    shot.sensor.vignetting = false;
    shot.sensor.veiling_glare = 0.0;
    shot.hdr = true;
    let frames = [7, 8].map(|seed| {
        shot.seed = seed;
        r.render_shot(&gpu, &t, &shot).unwrap()
    });
    let filter = shot.sensor.colour.clone().unwrap();
    let (w, h) = (frames[0].width as usize, frames[0].height as usize);
    let cpu = [1u64, 2].map(|seed| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let raw = cpu_mosaic(&frames[0], &shot, Some(&mut rng));
        filter.develop(&raw, 2 * w, 2 * h)
    });
    let gpu_codes = |f: &Frame, i: usize, c: usize| f.rgb[3 * i + c];
    let variance = |d: &[f64]| {
        let n = d.len() as f64;
        let m = d.iter().sum::<f64>() / n;
        d.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n
    };
    for c in 0..3 {
        // Pixels away from the curve's ends in both simulations.
        let keep: Vec<usize> = (0..w * h)
            .filter(|&i| {
                [&cpu[0], &cpu[1]]
                    .iter()
                    .all(|f| (12..244).contains(&f[i][c]))
            })
            .collect();
        let d_gpu: Vec<f64> = keep
            .iter()
            .map(|&i| {
                f64::from(gpu_codes(&frames[0], i, c)) - f64::from(gpu_codes(&frames[1], i, c))
            })
            .collect();
        let d_cpu: Vec<f64> = keep
            .iter()
            .map(|&i| f64::from(cpu[0][i][c]) - f64::from(cpu[1][i][c]))
            .collect();
        let (vg, vc) = (variance(&d_gpu), variance(&d_cpu));
        eprintln!(
            "channel {c}: {} pixels, variance GPU {vg:.3}, CPU {vc:.3}",
            keep.len()
        );
        assert!(keep.len() > 20_000, "{}", keep.len());
        assert!(
            (vg / vc - 1.0).abs() < 0.05,
            "channel {c}: GPU {vg}, CPU {vc}"
        );
    }
}

/// Mean code of each channel over the pixels `keep` selects.
fn mean_rgb(f: &Frame, keep: impl Fn(usize) -> bool) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut n = 0.0f64;
    for i in (0..(f.width * f.height) as usize).filter(|i| keep(*i)) {
        for (c, s) in sum.iter_mut().enumerate() {
            *s += f64::from(f.rgb[3 * i + c]);
        }
        n += 1.0;
    }
    sum.map(|s| s / n.max(1.0))
}

/// Grey-world white balance: under warm (3,000 K) and blue-sky (12,000 K) light a grey arena comes
/// out grey, though the light reaching the sensor is far from it; on a red floor it is wrong
/// the way grey-world is, pulling the whole frame to grey, so that the home plate's white
/// paper and black ink turn blue.
#[test]
fn issue_21_grey_world_white_balance_and_its_error_on_a_red_floor() {
    let pose = Pose2::new_deg(0.0, -0.9, 90.0);
    let tags = |f: &Frame| {
        let ids = f.ids.clone().unwrap();
        move |i: usize| ids[i] >> 24 == 4 // the home plate's tags (model 3)
    };
    for cct in [3000.0, 12_000.0] {
        let s = scene(&format!(
            "[home]\ncenter_m = [0.0, 0.0]\n[ambient]\nilluminance_lux = 300\ncolour_temperature_k = {cct}\n"
        ));
        let (f, _) = clean_colour_frame(&s, pose);
        let light = light_rgb(cct);
        let frame = mean_rgb(&f, |_| true);
        let paper = mean_rgb(&f, tags(&f));
        eprintln!("{cct} K light {light:?}: frame {frame:?}, home tags {paper:?}");
        assert!((light[0] / light[2] - 1.0).abs() > 0.3, "{light:?}");
        for m in [frame, paper] {
            assert!(
                (m[0] - m[1]).abs() < 3.0 && (m[2] - m[1]).abs() < 3.0,
                "{cct} K: not grey: {m:?}"
            );
        }
    }
    let s = scene(
        "[home]\ncenter_m = [0.0, 0.0]\n[ground]\nmaterial = \"regolith\"\n[ambient]\nilluminance_lux = 300\ncolour_temperature_k = 6500\n",
    );
    let (f, _) = clean_colour_frame(&s, pose);
    let paper = mean_rgb(&f, tags(&f));
    let floor = mean_rgb(&f, |i| f.ids.as_ref().unwrap()[i] >> 24 == 1);
    eprintln!("regolith: floor {floor:?}, home tags {paper:?}");
    assert!(
        floor[0] > floor[2] + 10.0,
        "the floor lost its red: {floor:?}"
    );
    assert!(
        paper[2] > paper[0] + 8.0,
        "the white balance did not err on the red floor: {paper:?}"
    );
}

/// The mosaic is RGGB, each photosite one channel: a frame of pure red light on a white
/// floor reaches only the red photosites' own filter and the others' crosstalk, and the
/// ISP's white balance, clamped, cannot make it grey.
#[test]
fn issue_21_the_mosaic_is_rggb_and_the_balance_is_bounded() {
    assert_eq!(
        [
            bayer_channel(0, 0),
            bayer_channel(1, 0),
            bayer_channel(0, 1),
            bayer_channel(1, 1)
        ],
        [0, 1, 1, 2]
    );
    // Light of 1,667 K (the reddest the scene file allows) on grey concrete indoors: the
    // white balance runs into its range and the frame stays warm.
    let s = scene("[ambient]\nilluminance_lux = 300\ncolour_temperature_k = 1667\n");
    let (f, _) = clean_colour_frame(&s, Pose2::new_deg(0.0, 0.0, 0.0));
    let m = mean_rgb(&f, |_| true);
    eprintln!("1667 K: {m:?}");
    assert!(m[0] > m[2] + 5.0, "{m:?}");
}

/// A light's colour temperature out of range, in a scene file or a dataset config, is one line
/// naming the key and the range, and nothing is written.
#[test]
fn issue_21_bad_colour_temperatures() {
    let d = crate::common::temp_dir("colour", "bad");
    let (file, out) = (d.join("s.toml"), d.join("bad.png"));
    for (text, key) in [
        (
            "[ambient]\nilluminance_lux = 300\ncolour_temperature_k = 900\n",
            "ambient.colour_temperature_k",
        ),
        (
            "[sun]\nelevation_deg = 40\nazimuth_deg = 0\ncolour_temperature_k = 40000\n",
            "sun.colour_temperature_k",
        ),
    ] {
        std::fs::write(&file, text).unwrap();
        crate::cli::fails_cleanly(
            crate::common::swarmcam()
                .args(["render", "--pose", "0,0,0", "--scene"])
                .arg(&file)
                .arg("--out")
                .arg(&out),
            &out,
            key,
        );
    }
    let config = d.join("c.toml");
    std::fs::write(
        &config,
        "[light]\nindoor_colour_temperature_k = [4500.0, 3000.0]\n",
    )
    .unwrap();
    let data = d.join("data");
    crate::cli::fails_cleanly(
        crate::common::swarmcam()
            .args(["dataset", "--count", "1", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&data),
        &data,
        "light.indoor_colour_temperature_k",
    );
}
