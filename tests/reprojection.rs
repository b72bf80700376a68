//! Coarse sub-frames re-projected from the middle one (issue 19, item 3) against the same
//! sub-frames drawn, and both against every sub-frame supersampled.

use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::labels::tag_labels;
use swarmcam_core::motion::Motion;
use swarmcam_core::{CameraModel, Pose2, Scene};

use crate::common::{drawing_renderer, renderer, scene};
use crate::realism::{best_shift, clean_shot, corner_errors, linear_green, rms, shoot_on};

/// One blurred view: its scene, camera, pose, motion and sub-frames (None: as many as the
/// motion needs).
struct View {
    name: &'static str,
    scene: Scene,
    cam: CameraModel,
    pose: Pose2,
    motion: Motion,
    subframes: Option<usize>,
    /// Near occluders fill so much of its tiles that all its sub-frames are drawn.
    all_drawn: bool,
}

/// The mean of the tags' worst corner errors ([`corner_errors`]).
fn mean_worst(e: &[(glam::DVec2, f64, f64)]) -> f64 {
    e.iter().map(|t| t.2).sum::<f64>() / e.len().max(1) as f64
}

/// Six cubes in two rows just ahead of the lens.
fn six_close() -> String {
    let mut toml = String::new();
    for x in [0.27, 0.36] {
        for y in [-0.09, 0.0, 0.09] {
            toml += &format!("[[cube]]\nposition_m = [{x}, {y}]\n");
        }
    }
    toml
}

fn views() -> Vec<View> {
    let three = scene("[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.6, 0.12]\n[[cube]]\nposition_m = [0.6, -0.2]\n");
    let near = scene("[[cube]]\nposition_m = [0.36, 0.02]\n[[cube]]\nposition_m = [0.9, -0.1]\n");
    vec![
        View {
            name: "three cubes turning",
            scene: three.clone(),
            cam: CameraModel::swarmie_rgb(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::new(0.1, 90.0).unwrap(),
            subframes: None,
            all_drawn: false,
        },
        View {
            name: "the sunlit pile turning, colour, 17 sub-frames",
            scene: Scene::default_arena(),
            cam: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.8, -3.05, 90.0),
            motion: Motion::new(0.0, 60.0).unwrap(),
            subframes: Some(17),
            all_drawn: false,
        },
        View {
            name: "a near cube, driving and turning, 31 sub-frames",
            scene: near,
            cam: CameraModel::swarmie_rgb(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::new(0.3, -120.0).unwrap(),
            subframes: Some(31),
            all_drawn: false,
        },
        View {
            name: "a cube beside the lens, driving fast and turning",
            scene: scene("[[cube]]\nposition_m = [0.27, 0.07]\n"),
            cam: CameraModel::swarmie_rgb(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::new(0.5, 150.0).unwrap(),
            subframes: Some(31),
            all_drawn: false,
        },
        View {
            name: "six cubes close ahead, driving fast and turning",
            scene: scene(&six_close()),
            cam: CameraModel::swarmie_rgb(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::new(0.5, 150.0).unwrap(),
            subframes: Some(31),
            all_drawn: true,
        },
    ]
}

/// Each view's sub-frames drawn (the path before issue 19's item 3), re-projected (the
/// default), and every one supersampled (the
/// reference both are judged against; 17 or 31 sub-frames, as many as the coarse ones). The
/// re-projected frame: really re-projected (other bytes than drawn), the same surface outputs,
/// as bright (0.5 %), not shifted (0.1 px), as close to the supersampled frame as the drawn one
/// is (RMS within a tenth, FLIP within 0.005), the same tags read, their corners as close to
/// their labels (on average within 0.25 px of the drawn frame's: these are blurred tags), and
/// the same bytes twice.
#[test]
fn issue_19_reprojected_subframes_match_drawn_ones() {
    assert!(
        renderer().subframes() == swarmcam_renderer::SubFrames::Reprojected,
        "the shared renderer draws its sub-frames: unset SWARMCAM_SUBFRAMES"
    );
    let mut detector = Detector::new(&DetectorConfig::default()).unwrap();
    for v in views() {
        let mut drawn = clean_shot(&v.scene, &v.cam, v.pose);
        drawn.motion = v.motion;
        drawn.subframes = v.subframes;
        let mut fine = drawn.clone();
        fine.fine_subframes = true;
        assert!(drawn.coarse_subframes(&v.cam) && !fine.coarse_subframes(&v.cam));
        let truth = shoot_on(drawing_renderer(), &v.scene, &v.cam, &fine);
        let a = shoot_on(drawing_renderer(), &v.scene, &v.cam, &drawn);
        let b = shoot_on(renderer(), &v.scene, &v.cam, &drawn);
        let name = v.name;
        if v.all_drawn {
            assert!(a == b, "{name}: not all drawn");
            continue;
        }
        assert!(a.rgb != b.rgb, "{name}: not re-projected");
        assert!(
            a.range == b.range && a.ids == b.ids,
            "{name}: surface outputs differ"
        );
        let (lt, la, lb) = (linear_green(&truth), linear_green(&a), linear_green(&b));
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let brightness = mean(&lb) / mean(&la);
        assert!(
            (brightness - 1.0).abs() < 0.005,
            "{name}: {brightness} as bright"
        );
        let (w, h) = (a.width as usize, a.height as usize);
        for along_y in [false, true] {
            let shift = best_shift(&la, &lb, w, h, along_y);
            assert!(shift.abs() <= 0.1, "{name}: shifted {shift} px");
        }
        let (ra, rb) = (rms(&la, &lt), rms(&lb, &lt));
        assert!(
            rb <= 1.1 * ra,
            "{name}: {rb} RMS from supersampled, drawn {ra}"
        );
        let (_, flip_a, _) = crate::golden::flip(&truth.to_image(), &a.to_image());
        let (_, flip_b, _) = crate::golden::flip(&truth.to_image(), &b.to_image());
        assert!(
            flip_b <= flip_a + 0.005,
            "{name}: FLIP {flip_b} from supersampled, drawn {flip_a}"
        );
        eprintln!(
            "{name}: RMS from supersampled {rb:.4} (drawn {ra:.4}), FLIP {flip_b:.4} (drawn {flip_a:.4}), brightness {brightness:.4}"
        );
        let labels = tag_labels(&v.scene, &v.cam, &v.pose, &b.range);
        let ea = corner_errors(&mut detector, &a, &labels);
        let eb = corner_errors(&mut detector, &b, &labels);
        assert_eq!(ea.len(), eb.len(), "{name}: tags read");
        let (wa, wb) = (mean_worst(&ea), mean_worst(&eb));
        assert!(wb <= wa + 0.25, "{name}: corners {wb} px off, drawn {wa}");
        let again = shoot_on(renderer(), &v.scene, &v.cam, &drawn);
        assert!(again == b, "{name}: other bytes the second time");
    }
}

/// A turn with its sub-frames drawn is as long as the analytic image motion (issue 4's test,
/// which re-projects them).
#[test]
fn issue_19_drawn_blur_matches_the_analytic_length() {
    crate::realism::blur_matches_the_analytic_length(drawing_renderer());
}

/// A lightly blurred exposure's few sub-frames, re-projected from the middle one at the fine
/// pinhole (each output pixel's 2 x 2 sub-pixels found in it), against the same sub-frames
/// supersampled (drawn). A sub-frame in which near occluders would move against their
/// background is drawn instead (the fine path has no rectangles drawn directly): driving 0.1
/// m/s, the 10 outer ones of 21; where that is all of them (six cubes close ahead at 0.5 m/s
/// over 5), the drawn path's bytes. Re-projected: really re-projected, the same surface
/// outputs, as bright (0.5 %), not shifted (0.1 px), within 0.006 RMS and 0.02 FLIP (measured
/// 0.0013 to 0.0042 and 0.0016 to 0.012; the drawn frame adds 21 sub-frames one half-float blend at a time, the re-projected
/// in single precision in one pass), the same tags read with their corners as close (on
/// average within 0.05 px).
#[test]
fn issue_19_reprojected_fine_subframes_match_supersampled_ones() {
    let mut detector = Detector::new(&DetectorConfig::default()).unwrap();
    let three = scene("[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.6, 0.12]\n[[cube]]\nposition_m = [0.6, -0.2]\n");
    let views = [
        (
            "three cubes turning 20 deg/s",
            three.clone(),
            CameraModel::swarmie_rgb(),
            Pose2::new_deg(0.0, 0.0, 0.0),
            Motion::new(0.0, 20.0).unwrap(),
            None,
            false,
        ),
        (
            "the pile driving and turning, colour, 5 sub-frames",
            Scene::default_arena(),
            CameraModel::swarmie(),
            Pose2::new_deg(0.8, -3.05, 90.0),
            Motion::new(0.25, -30.0).unwrap(),
            Some(5),
            false,
        ),
        (
            "three cubes turning, 21 sub-frames (two batches)",
            three.clone(),
            CameraModel::swarmie_rgb(),
            Pose2::new_deg(0.0, 0.0, 0.0),
            Motion::new(0.0, 25.0).unwrap(),
            Some(21),
            false,
        ),
        (
            "three cubes driving and turning, 21 sub-frames: the outer ones, whose near cubes move against the floor, drawn",
            three,
            CameraModel::swarmie_rgb(),
            Pose2::new_deg(0.0, 0.0, 0.0),
            Motion::new(0.1, 25.0).unwrap(),
            Some(21),
            false,
        ),
        (
            "six cubes close ahead, driving fast, 5 sub-frames: all drawn",
            scene(&six_close()),
            CameraModel::swarmie_rgb(),
            Pose2::new_deg(0.0, 0.0, 0.0),
            Motion::new(0.5, 0.0).unwrap(),
            Some(5),
            true,
        ),
    ];
    for (name, s, cam, pose, motion, subframes, all_drawn) in views {
        let mut shot = clean_shot(&s, &cam, pose);
        shot.motion = motion;
        shot.subframes = subframes;
        shot.fine_subframes = true;
        assert!(
            !shot.coarse_subframes(&cam) && shot.subframes(&cam) > 1,
            "{name}"
        );
        let a = shoot_on(drawing_renderer(), &s, &cam, &shot);
        let b = shoot_on(renderer(), &s, &cam, &shot);
        if all_drawn {
            assert!(a == b, "{name}: not all drawn");
            continue;
        }
        let (la, lb) = (linear_green(&a), linear_green(&b));
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let brightness = mean(&lb) / mean(&la);
        let (w, h) = (a.width as usize, a.height as usize);
        let shift = [false, true].map(|y| best_shift(&la, &lb, w, h, y));
        let e = rms(&la, &lb);
        let (_, flip, _) = crate::golden::flip(&a.to_image(), &b.to_image());
        let labels = tag_labels(&s, &cam, &pose, &b.range);
        let ea = corner_errors(&mut detector, &a, &labels);
        let eb = corner_errors(&mut detector, &b, &labels);
        eprintln!("{name}: {} sub-frames, brightness {brightness:.4}, shift {shift:?}, RMS {e:.4}, FLIP {flip:.4}, tags {} {}", shot.subframes(&cam), ea.len(), eb.len());
        assert!(a.rgb != b.rgb, "{name}: not re-projected");
        assert!(
            a.range == b.range && a.ids == b.ids,
            "{name}: surface outputs differ"
        );
        assert!(
            (brightness - 1.0).abs() < 0.005,
            "{name}: {brightness} as bright"
        );
        assert!(
            shift.iter().all(|s| s.abs() <= 0.1),
            "{name}: shifted {shift:?} px"
        );
        assert!(e < 0.006 && flip < 0.02, "{name}: RMS {e}, FLIP {flip}");
        assert_eq!(ea.len(), eb.len(), "{name}: tags read");
        let (wa, wb) = (mean_worst(&ea), mean_worst(&eb));
        assert!(
            wb <= wa + 0.05,
            "{name}: corners {wb} px off, supersampled {wa}"
        );
    }
}

/// Linear green of a blurred view `shot` of `s`: (every sub-frame supersampled, drawn,
/// re-projected).
fn three_ways(s: &Scene, cam: &CameraModel, shot: &swarmcam_renderer::Shot) -> [Vec<f64>; 3] {
    let mut fine = shot.clone();
    fine.fine_subframes = true;
    [
        shoot_on(drawing_renderer(), s, cam, &fine),
        shoot_on(drawing_renderer(), s, cam, shot),
        shoot_on(renderer(), s, cam, shot),
    ]
    .map(|f| linear_green(&f))
}

/// What re-projection leaves out, measured (issue 19, item 3). The glossy layer's change of
/// view over the exposure: with the glossiest laminate the issue allows (roughness 0.05) on
/// tags 0.6 and 0.8 m away, driving 0.5 m/s over an indoor exposure (10 ms), the re-projected
/// frame is as close to every sub-frame supersampled as the drawn one (within a twentieth), and
/// its gap to the drawn one's error grows by under 0.0005 RMS from matte tags (roughness 1;
/// measured 0.00025). Samples a fast turn carries past the middle sub-frame's edge (its 2 px
/// margin) take its edge texel: at 300 deg/s, in the 12 output columns along each side, the
/// re-projected frame's RMS is within a twentieth of the drawn one's (measured 0.00261 against
/// 0.00258; the worst pixel 0.015 against 0.005).
#[test]
fn issue_19_what_reprojection_leaves_out_is_small() {
    let cam = CameraModel::swarmie_rgb();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let mut gap = Vec::new();
    for rough in [0.05, 1.0] {
        let s = scene(&format!("[[cube]]\nposition_m = [0.6, -0.03]\nyaw_deg = 20.0\n[[cube]]\nposition_m = [0.8, 0.15]\nyaw_deg = -30.0\n[tags]\nroughness = [{rough}, {rough}]\n"));
        let mut shot = clean_shot(&s, &cam, pose);
        shot.motion = Motion::new(0.5, 0.0).unwrap();
        shot.subframes = Some(31);
        let [t, a, b] = three_ways(&s, &cam, &shot);
        let (ra, rb) = (rms(&a, &t), rms(&b, &t));
        assert!(rb <= 1.05 * ra, "roughness {rough}: {rb} RMS, drawn {ra}");
        gap.push(rb - ra);
    }
    assert!(
        gap[0] - gap[1] < 0.0005,
        "the glossy layer's change of view: {gap:?}"
    );
    let s = scene("[[cube]]\nposition_m = [0.445, -0.03]\n[[cube]]\nposition_m = [0.5, 0.32]\n[[cube]]\nposition_m = [0.5, -0.35]\n");
    for turn in [300.0, -300.0] {
        let mut shot = clean_shot(&s, &cam, pose);
        shot.motion = Motion::new(0.0, turn).unwrap();
        shot.subframes = Some(31);
        let w = cam.resolution.width as usize;
        let band = |v: &[f64]| -> Vec<f64> {
            let side = |i: &usize| i % w < 12 || i % w >= w - 12;
            (0..v.len()).filter(side).map(|i| v[i]).collect()
        };
        let [t, a, b] = three_ways(&s, &cam, &shot).map(|v| band(&v));
        let (ra, rb) = (rms(&a, &t), rms(&b, &t));
        assert!(
            rb <= 1.05 * ra,
            "{turn} deg/s: {rb} RMS at the sides, drawn {ra}"
        );
    }
}
