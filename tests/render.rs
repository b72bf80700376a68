//! The rendered image against swarmcam-core's camera model, and against the C AprilTag
//! detector.

use glam::{DVec2, DVec3};

use swarmcam_core::frames::world_from_camera;
use swarmcam_core::labels::tag_labels;
use swarmcam_core::{CameraModel, Pose2};

use crate::common::{render, scene};

/// Axis-aligned planes a ray can hit: (normal axis, coordinate, side the camera is on).
struct Plane {
    axis: usize,
    at: f64,
}

/// Range along `dir` from `o` to the nearest of the arena's surfaces: the ground, and the
/// inner faces of walls at +-half (up to `wall_h`).
fn analytic_range(o: DVec3, dir: DVec3, half: f64, wall_h: f64) -> Option<(f64, usize)> {
    let planes = [
        Plane { axis: 2, at: 0.0 },
        Plane { axis: 0, at: half },
        Plane { axis: 0, at: -half },
        Plane { axis: 1, at: half },
        Plane { axis: 1, at: -half },
    ];
    let mut best: Option<(f64, usize)> = None;
    for (i, p) in planes.iter().enumerate() {
        let d = dir[p.axis];
        if d.abs() < 1e-12 {
            continue;
        }
        let t = (p.at - o[p.axis]) / d;
        if t <= 0.0 {
            continue;
        }
        let hit = o + dir * t;
        let inside = (0..3).all(|k| {
            k == p.axis
                || (k < 2 && hit[k].abs() <= half)
                || (k == 2 && hit.z >= 0.0 && (p.axis == 2 || hit.z <= wall_h))
        });
        if inside && best.map(|b| t < b.0).unwrap_or(true) {
            best = Some((t, i));
        }
    }
    best
}

/// A world point that the core model projects to pixel p must appear at p in the render:
/// for the ground and two walls seen obliquely, the rendered range at every pixel is the
/// analytic range along the core model's ray, and the mismatch, converted into pixels along
/// the range gradient, stays under 0.25 px.
fn check_distortion(cam: &CameraModel, pose: Pose2) {
    let half = 1.0;
    let s = scene("[arena]\nsize_m = 2.0\n");
    let frame = render(&s, cam, &pose);
    let w = world_from_camera(&pose, &cam.mount);
    let o = w.translation;
    let r_core = |px: DVec2| {
        cam.ray(px)
            .ok()
            .and_then(|r| analytic_range(o, w.transform_vector3(r), half, 0.33))
    };
    let (width, height) = (frame.width, frame.height);
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    let mut surfaces = [0usize; 5];
    for y in 2..height - 2 {
        for x in 2..width - 2 {
            let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let Some((r, surf)) = r_core(p) else { continue };
            // Skip pixels within two pixels of an edge between surfaces.
            let same = [(-2.0, 0.0), (2.0, 0.0), (0.0, -2.0), (0.0, 2.0)]
                .iter()
                .all(|(dx, dy)| r_core(p + DVec2::new(*dx, *dy)).map(|h| h.1) == Some(surf));
            if !same {
                continue;
            }
            let rendered = frame.range.range_m[(y * width + x) as usize] as f64;
            assert!(
                rendered.is_finite(),
                "pixel {p}: rendered nothing, expected {r:.4} m"
            );
            let gx = (r_core(p + DVec2::X).unwrap().0 - r_core(p - DVec2::X).unwrap().0) / 2.0;
            let gy = (r_core(p + DVec2::Y).unwrap().0 - r_core(p - DVec2::Y).unwrap().0) / 2.0;
            let grad = (gx * gx + gy * gy).sqrt();
            if grad < 1e-5 {
                continue; // range flat here: the check would say nothing
            }
            let shift_px = (rendered - r) / grad;
            worst = worst.max(shift_px.abs());
            checked += 1;
            surfaces[surf] += 1;
            assert!(
                shift_px.abs() < 0.25,
                "{}: pixel {p} renders range {rendered:.5} m, the model says {r:.5} m: {shift_px:.3} px off",
                cam.name
            );
        }
    }
    assert!(checked > 20_000, "only {checked} pixels checked");
    // The ground and at least one wall (a range gradient across the image) were both tested.
    assert!(
        surfaces[0] > 5_000 && surfaces[1..].iter().sum::<usize>() > 5_000,
        "{surfaces:?}"
    );
    eprintln!("{}: {checked} pixels, worst {worst:.3} px", cam.name);
}

#[test]
fn issue_2_swarmie_render_obeys_the_distortion_model() {
    check_distortion(&CameraModel::swarmie(), Pose2::new_deg(0.15, 0.1, 45.0));
}

#[test]
fn issue_2_gazebo_render_obeys_its_pinhole_model() {
    // The gazebo camera looks steeper and sees less far: stand nearer the corner.
    check_distortion(&CameraModel::gazebo(), Pose2::new_deg(0.4, 0.35, 45.0));
}

#[test]
fn issue_2_same_inputs_give_the_same_bytes() {
    let s = swarmcam_core::Scene::default_arena();
    let cam = CameraModel::swarmie();
    let pose = Pose2::new_deg(1.308, 0.0, 180.0);
    let a = render(&s, &cam, &pose);
    let b = render(&s, &cam, &pose);
    assert!(a == b, "two renders of the same view differ");
}

#[test]
fn issue_19_deferred_shading_gives_the_same_bytes_twice() {
    let r = crate::common::deferred_renderer();
    let s = swarmcam_core::Scene::default_arena();
    let g = r.upload_scene(&s).expect("upload scene");
    let cam = CameraModel::swarmie();
    let pose = Pose2::new_deg(0.8, -3.05, 90.0);
    let (t1, t2) = (
        r.target(&cam).expect("target"),
        r.target(&cam).expect("target"),
    );
    let a = r.render(&g, &t1, &pose).expect("render");
    let b = r.render(&g, &t2, &pose).expect("render");
    let c = r.render(&g, &t1, &pose).expect("render");
    assert!(a == b && b == c, "deferred renders of the same view differ");
}

/// A lightly blurred exposure (a few supersampled sub-frames, not coarse), with and without a
/// rolling shutter: deferred shading adds each sub-frame's share as the lens pass does, so the
/// range and ids are the forward path's bytes and the image is close to its (FLIP, and the
/// mean level within 1 %).
#[test]
fn issue_19_deferred_shading_of_a_lightly_blurred_exposure() {
    use swarmcam_renderer::Shot;
    let s = crate::common::data_scene("cube_cluster.toml");
    let cam = CameraModel::swarmie();
    let mut shot = Shot::still(&s, &cam, Pose2::new_deg(0.0, 0.0, 0.0));
    shot.motion = swarmcam_core::motion::Motion::new(0.05, 30.0).expect("motion");
    shot.sensor = shot.sensor.noise_free();
    shot.ids = true;
    let mut rolling = shot.clone();
    rolling.rolling_shutter_s = 0.02;
    for shot in [shot, rolling] {
        let n = shot.subframes(&cam);
        assert!(n > 1 && !shot.coarse_subframes(&cam), "{n} sub-frames");
        let [f, d] = [
            crate::common::renderer(),
            crate::common::deferred_renderer(),
        ]
        .map(|r| {
            let g = r.upload_scene(&s).expect("upload scene");
            let t = r.target(&cam).expect("target");
            r.render_shot(&g, &t, &shot).expect("render")
        });
        assert!(
            f.range == d.range && f.ids == d.ids,
            "surface outputs differ"
        );
        let (_, flip_mean, _) = crate::golden::flip(&f.to_image(), &d.to_image());
        let level = |rgb: &[u8]| rgb.iter().map(|&v| v as f64).sum::<f64>() / rgb.len() as f64;
        let (lf, ld) = (level(&f.rgb), level(&d.rgb));
        eprintln!("{n} sub-frames: FLIP mean {flip_mean:.4}, mean level {lf:.2} and {ld:.2}");
        assert!(
            flip_mean < 0.06 && (ld / lf - 1.0).abs() < 0.01,
            "{n} sub-frames, read-out {} s: FLIP mean {flip_mean}, mean level {lf} and {ld}",
            shot.rolling_shutter_s
        );
    }
}

#[test]
fn issue_2_a_cube_behind_another_is_partly_hidden() {
    // The rear cube sits behind the front one, offset sideways by 3 cm.
    let s = scene("[[cube]]\nposition_m = [0.45, -0.03]\n[[cube]]\nposition_m = [0.53, 0.0]\n");
    let cam = CameraModel::swarmie();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let frame = render(&s, &cam, &pose);
    let labels = tag_labels(&s, &cam, &pose, &frame.range);
    let front = |i: usize| {
        labels.iter().find(|l| {
            l.face == swarmcam_core::scene::Face::MinusX
                && l.object == swarmcam_core::scene::TagObject::Cube { index: i }
        })
    };
    assert_eq!(front(0).map(|l| l.visible_fraction), Some(1.0));
    let rear = front(1).expect("the rear cube's front face peeks out");
    assert!(
        rear.visible_fraction > 0.05 && rear.visible_fraction < 0.7,
        "{rear:?}"
    );
}

/// The shadow map is reused while the view stays in one shadow cell: a frame must come out the
/// same whether its target last drew another cell or nothing at all.
#[test]
fn issue_2_shadow_reuse_does_not_change_the_image() {
    let r = crate::common::renderer();
    let s = r
        .upload_scene(&swarmcam_core::Scene::default_arena())
        .unwrap();
    let cam = CameraModel::swarmie();
    let a = Pose2::new_deg(6.9, 6.9, 45.0);
    let b = Pose2::new_deg(0.8, -3.05, 90.0);
    let fresh = r.target(&cam).unwrap();
    let b_fresh = r.render(&s, &fresh, &b).unwrap();
    let reused = r.target(&cam).unwrap();
    r.render(&s, &reused, &a).unwrap();
    let b_after_a = r.render(&s, &reused, &b).unwrap();
    let b_again = r.render(&s, &reused, &b).unwrap();
    assert!(b_fresh == b_after_a && b_after_a == b_again);
}

#[test]
fn issue_19_views_in_one_submission_have_the_bytes_of_each_alone() {
    use swarmcam_renderer::{RenderError, Shot, ShotSpec};
    let r = crate::common::renderer();
    let scene = swarmcam_core::Scene::default_arena();
    let gpu_scene = r.upload_scene(&scene).expect("upload scene");
    let cam = CameraModel::swarmie();
    // A still at a pile, a blurred turn, a drive with noise and ids, a JPEG one: each its own
    // target in the batch; then each again alone, on a fresh target.
    let specs = [
        (Pose2::new_deg(0.8, -3.05, 90.0), ShotSpec::default()),
        (
            Pose2::new_deg(0.8, -3.05, 80.0),
            ShotSpec {
                turn_degps: 60.0,
                seed: 3,
                ..ShotSpec::default()
            },
        ),
        (
            Pose2::new_deg(1.308, 0.0, 180.0),
            ShotSpec {
                speed_mps: 0.3,
                seed: 9,
                ..ShotSpec::default()
            },
        ),
        (
            Pose2::new_deg(0.9, -3.1, 95.0),
            ShotSpec {
                jpeg_quality: Some(70),
                ..ShotSpec::default()
            },
        ),
    ];
    let mut shots: Vec<Shot> = specs
        .iter()
        .map(|(pose, spec)| Shot::from_spec(&scene, &cam, *pose, spec).expect("shot"))
        .collect();
    shots[2].ids = true;
    let targets: Vec<_> = shots
        .iter()
        .map(|_| r.target(&cam).expect("target"))
        .collect();
    let views: Vec<_> = targets.iter().zip(&shots).collect();
    let batch = r.render_shots(&gpu_scene, &views).expect("batch");
    assert_eq!(batch.len(), shots.len());
    for (k, (frame, shot)) in batch.iter().zip(&shots).enumerate() {
        let alone = r
            .render_shot(&gpu_scene, &r.target(&cam).expect("target"), shot)
            .expect("alone");
        assert!(
            frame.rgb == alone.rgb,
            "view {k}: the image differs from its render alone"
        );
        assert_eq!(frame.range, alone.range, "view {k}: range");
        assert_eq!(frame.ids, alone.ids, "view {k}: ids");
    }
    assert!(batch[2].ids.is_some());
    // One target twice is refused, naming both views.
    let twice = [(&targets[0], &shots[0]), (&targets[0], &shots[1])];
    match r.render_shots(&gpu_scene, &twice) {
        Err(e @ RenderError::SharedTarget { view: 1, other: 0 }) => {
            assert!(e.to_string().contains("own target"), "{e}")
        }
        other => panic!("{:?}", other.map(|f| f.len())),
    }
}

#[test]
fn issue_19_many_views_through_one_target_have_the_bytes_of_each_alone() {
    use swarmcam_core::scene::Lighting;
    use swarmcam_renderer::{Shot, ShotSpec, VIEWS_A_SUBMISSION};
    let r = crate::common::renderer();
    // Two scenes: the arena under the midday sun (whose shadow map moves with the rover, so
    // that views in other cells draw it over each other's) and indoors.
    let mut sunny = swarmcam_core::Scene::default_arena();
    sunny.set_lighting(Lighting::MiddaySun);
    let indoor = swarmcam_core::Scene::default_arena();
    let scenes = [
        (r.upload_scene(&sunny).expect("upload"), &sunny),
        (r.upload_scene(&indoor).expect("upload"), &indoor),
    ];
    let specs = [
        ShotSpec::default(),
        ShotSpec {
            turn_degps: 60.0,
            seed: 3,
            ..ShotSpec::default()
        },
        // Drawn coarse.
        ShotSpec {
            turn_degps: 200.0,
            seed: 4,
            ..ShotSpec::default()
        },
        ShotSpec {
            speed_mps: 0.3,
            hdr: true,
            seed: 9,
            ..ShotSpec::default()
        },
        ShotSpec {
            jpeg_quality: Some(70),
            rolling_shutter_ms: 20.0,
            ..ShotSpec::default()
        },
        ShotSpec {
            polarizer: true,
            noise: false,
            ..ShotSpec::default()
        },
    ];
    let poses = [
        Pose2::new_deg(0.8, -3.05, 90.0),
        Pose2::new_deg(-4.0, 3.0, 200.0),
        Pose2::new_deg(1.308, 0.0, 180.0),
    ];
    for (cam, count) in [
        (CameraModel::swarmie(), VIEWS_A_SUBMISSION + 3),
        (CameraModel::swarmie_rgb(), 5),
    ] {
        let shots: Vec<(usize, Shot)> = (0..count)
            .map(|k| {
                let (_, scene) = &scenes[k % 2];
                let pose = poses[k % poses.len()];
                let shot = Shot::from_spec(scene, &cam, pose, &specs[k % specs.len()]);
                (k % 2, shot.expect("shot"))
            })
            .collect();
        let views: Vec<_> = shots
            .iter()
            .map(|(s, shot)| (&scenes[*s].0, shot))
            .collect();
        let target = r.target(&cam).expect("target");
        let many = r.render_many(&target, &views).expect("many");
        assert_eq!(many.len(), count);
        let fresh = r.target(&cam).expect("target");
        for (k, (frame, (scene, shot))) in many.iter().zip(&views).enumerate() {
            let alone = r.render_shot(scene, &fresh, shot).expect("alone");
            assert!(
                *frame == alone,
                "{} view {k}: differs from its render alone",
                cam.name
            );
        }
        assert!(many[3].hdr.is_some() && many[3].ids.is_some());
        // The same views again through the same target: the same bytes.
        assert!(r.render_many(&target, &views).expect("again") == many);
    }
}
