//! The detection and mapping core on rendered frames: detections against labels, parity with
//! a second detector, and the mapping models' world error (issue 3).

use glam::DVec2;

use swarmcam_core::detect::{Detection, Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::{tag_labels, TagLabel};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::Frame;

use crate::common::{data_scene, render_clean as render};

/// Corner agreement between swarmcam's detector (C AprilTag 3) and kornia-apriltag on the same
/// rendered frames. kornia fits its own quads (its edge refinement differs from the C
/// library's), so the two agree to about a pixel, not to the 0.5 px both keep to the labels.
const PARITY_CORNER_TOLERANCE_PX: f64 = 1.0;

fn gray(frame: &Frame) -> GrayImage {
    GrayImage::from_rgb(frame.width, frame.height, &frame.rgb).unwrap()
}

fn detect(frame: &Frame) -> Vec<Detection> {
    Detector::new(&DetectorConfig::default())
        .unwrap()
        .detect(&gray(frame))
}

fn nearest_label<'a>(labels: &'a [TagLabel], d: &Detection) -> &'a TagLabel {
    labels
        .iter()
        .filter(|l| l.id == d.id)
        .min_by(|a, b| {
            let da = DVec2::from(a.center_px).distance(DVec2::from(d.center_px));
            let db = DVec2::from(b.center_px).distance(DVec2::from(d.center_px));
            da.total_cmp(&db)
        })
        .unwrap_or_else(|| panic!("detection {d:?} has no label"))
}

/// The two test views: five cubes indoors, and a pile of the default arena in the sun.
fn views() -> Vec<(Scene, Pose2)> {
    vec![
        (
            data_scene("cube_cluster.toml"),
            Pose2::new_deg(0.0, 0.0, 0.0),
        ),
        (Scene::default_arena(), Pose2::new_deg(0.8, -3.05, 90.0)),
    ]
}

#[test]
fn issue_3_detections_match_labels() {
    detections_match_labels(&render, [0.5, 0.8], &CameraModel::swarmie());
}

/// The same through the webcam without its colour filter array (`swarmie-rgb`: the default
/// before issue 21's colour webcam). Measured worst, resolved and small: `swarmie-rgb` 0.29
/// and 0.76 px; `swarmie` (colour) 0.37 and 0.30 px, the bilinear demosaic's blur moving
/// resolved corners a little, the small tags it reads fewer.
#[test]
fn issue_21_rgb_detections_match_labels() {
    detections_match_labels(&render, [0.5, 0.8], &CameraModel::swarmie_rgb());
}

/// The same on frames shaded once per output pixel (issue 19's deferred shading, not the
/// default), within the same 0.5 and 0.8 px (measured worst on these views, resolved and
/// small, through the colour webcam: forward 0.37 and 0.30 px, deferred 0.34 and 0.30 px; 0.34
/// and 0.75 px with the tags filtered trilinearly, before their cells were box-filtered
/// exactly: BENCHMARKS.md, "Shading once per output pixel").
#[test]
fn issue_19_deferred_detections_match_labels() {
    let r = crate::common::deferred_renderer();
    detections_match_labels(
        &|s, c, p| crate::common::render_clean_on(r, s, c, p),
        [0.5, 0.8],
        &CameraModel::swarmie(),
    );
}

/// Every detection on the test views is its label's tag, its corners within `tolerance_px[0]`
/// of the labels' (`tolerance_px[1]` for small tags), and indoors no large face-on tag is
/// missed.
fn detections_match_labels(
    render: &dyn Fn(&Scene, &CameraModel, &Pose2) -> Frame,
    tolerance_px: [f64; 2],
    cam: &CameraModel,
) {
    let cam = cam.clone();
    // The worst corner error, resolved tags and small ones.
    let mut worst = [0.0f64; 2];
    for (scene, pose) in &views() {
        let frame = render(scene, &cam, pose);
        let labels = tag_labels(scene, &cam, pose, &frame.range);
        let found = detect(&frame);
        // Not vacuous: indoors the view reads 7 tags; in the sun 2 through the colour webcam (3
        // through `swarmie-rgb`: the demosaic's colour fringes on the clipped white margins
        // cost it the turned cube's face).
        let least = if scene.sun.is_some() { 2 } else { 5 };
        assert!(found.len() >= least, "only {} detections", found.len());
        for d in &found {
            let l = nearest_label(&labels, d);
            assert_eq!(d.id, l.id);
            let c = l.corners_px.map(DVec2::from);
            let short = (c[1] - c[0]).length().min((c[0] - c[3]).length());
            // The issue's 0.5 px holds where the tag is resolved (its shorter side at least
            // 16 px); foreshortened tops and far tags, 8 to 16 px, keep within 0.8 px. The
            // detector's corners sit inside the true square there because the sRGB curve
            // makes a blurred edge's mid-grey lie on its dark side (and the laminate's sheen
            // and the lens's veiling glare, lifting the black, move that grey a little).
            let tolerance = tolerance_px[usize::from(short < 16.0)];
            for k in 0..4 {
                let e = DVec2::from(l.corners_px[k]).distance(DVec2::from(d.corners_px[k]));
                let class = usize::from(short < 16.0);
                worst[class] = worst[class].max(e);
                assert!(
                    e < tolerance,
                    "{:?} {} ({short:.0} px) corner {k}: {e:.3} px",
                    l.object,
                    l.face
                );
            }
        }
        // Indoors, every large, fully visible, face-on tag is found. (In the sun a shaded face
        // beside a clipped sunlit one can fall to the detector's local min/max threshold, a
        // failure of the real camera too: its white margin lies below the mean of the clipped
        // white and the black cells that the sheen and the veiling glare lift.)
        if scene.sun.is_some() {
            continue;
        }
        for l in &labels {
            let c = l.corners_px.map(DVec2::from);
            let (w, h) = ((c[1] - c[0]).length(), (c[0] - c[3]).length());
            if l.visible_fraction == 1.0 && w > 20.0 && h > 20.0 {
                assert!(
                    found
                        .iter()
                        .any(|d| DVec2::from(d.center_px).distance(DVec2::from(l.center_px)) < 2.0),
                    "missed {:?} {} ({w:.0} x {h:.0} px)",
                    l.object,
                    l.face
                );
            }
        }
    }
    eprintln!(
        "{}: worst corner {:.3} px resolved, {:.3} px small",
        cam.name, worst[0], worst[1]
    );
}

/// kornia-apriltag, a pure-Rust implementation nobody here wrote, finds the same tags with the
/// same corners (its corners reprojected through its homography, as its documentation asks).
#[test]
fn issue_3_parity_with_kornia_apriltag() {
    use kornia_apriltag::family::TagFamilyKind;
    use kornia_apriltag::{AprilTagDecoder, DecodeTagsConfig};
    use kornia_image::{allocator::CpuAllocator, Image, ImageSize};
    let cam = CameraModel::swarmie();
    let mut compared = 0;
    for (scene, pose) in views() {
        let frame = render(&scene, &cam, &pose);
        let g = gray(&frame);
        let size = ImageSize {
            width: g.width() as usize,
            height: g.height() as usize,
        };
        let mut config = DecodeTagsConfig::new(vec![TagFamilyKind::Tag36H11]);
        config.downscale_factor = 1;
        let mut decoder = AprilTagDecoder::new(config, size).unwrap();
        let img = Image::<u8, 1, _>::new(size, g.data().to_vec(), CpuAllocator).unwrap();
        let theirs = decoder.decode(&img).unwrap();
        let ours = detect(&frame);
        assert!(!theirs.is_empty());
        for t in &theirs {
            let h = t.quad.homography.map(|v| v as f64);
            let project = |u: f64, v: f64| {
                let z = h[6] * u + h[7] * v + h[8];
                DVec2::new(
                    (h[0] * u + h[1] * v + h[2]) / z,
                    (h[3] * u + h[4] * v + h[5]) / z,
                )
            };
            let centre = project(0.0, 0.0);
            let Some(o) = ours
                .iter()
                .find(|o| DVec2::from(o.center_px).distance(centre) < 2.0)
            else {
                continue; // a tag only kornia reads
            };
            assert_eq!(o.id, t.id as u32);
            for (k, [u, v]) in swarmcam_core::scene::APRILTAG_CORNERS.iter().enumerate() {
                let e = project(*u, *v).distance(DVec2::from(o.corners_px[k]));
                assert!(
                    e < PARITY_CORNER_TOLERANCE_PX,
                    "tag at {centre}: corner {k} differs by {e:.3} px"
                );
            }
            compared += 1;
        }
    }
    assert!(compared >= 4, "only {compared} tags found by both");
}

/// The visible-ground trapezoid measured from a render of bare ground: within 1 cm of the
/// camera model's own, and within the report's tape-measure precision (1 cm near, where a pixel
/// spans 1 mm; 5 cm far, where the top rows graze the ground and a pixel spans 4 cm).
#[test]
fn issue_3_rendered_trapezoid_matches_model_and_report() {
    use swarmcam_core::fov;
    use swarmcam_core::frames::world_from_robot;
    use swarmcam_renderer::SurfaceOutput;
    let r = crate::common::renderer();
    for cam in [CameraModel::swarmie(), CameraModel::gazebo()] {
        let scene = r
            .upload_scene(
                &swarmcam_core::SceneFile::default()
                    .validate("bare")
                    .unwrap(),
            )
            .unwrap();
        let target = r.target_with(&cam, SurfaceOutput::World).unwrap();
        let pose = Pose2::new_deg(0.0, 0.0, 0.0);
        let frame = r.render(&scene, &target, &pose).unwrap();
        let robot_from_world = world_from_robot(&pose, &cam.mount).inverse();
        let pts: Vec<Option<DVec2>> = frame
            .world_m
            .unwrap()
            .iter()
            .map(|p| {
                let v = glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                v.is_finite()
                    .then(|| robot_from_world.transform_point3(v).truncate())
            })
            .collect();
        let (w, h) = (cam.resolution.width, cam.resolution.height);
        let measured = fov::measure(w, h, &fov::grid_sampler(w, h, &pts)).unwrap();
        let model = fov::analytic(&cam).unwrap();
        let pairs = [
            (measured.near_m, model.near_m),
            (measured.far_m, model.far_m),
            (measured.half_width_near_m, model.half_width_near_m),
        ];
        for (a, b) in pairs {
            assert!(
                (a - b).abs() < 0.01,
                "{}: render {measured:?} vs model {model:?}",
                cam.name
            );
        }
        if cam.name == "swarmie" {
            let rep = fov::REPORT;
            assert!((measured.near_m - rep.near_m).abs() < 0.01, "{measured:?}");
            assert!(
                (measured.half_width_near_m - rep.half_width_near_m).abs() < 0.01,
                "{measured:?}"
            );
            assert!((measured.far_m - rep.far_m).abs() < 0.05, "{measured:?}");
            let hw = measured.half_width_at_1_27_m.unwrap();
            assert!((hw - 0.56).abs() < 0.05, "{measured:?}");
            assert!((hw - model.half_width_at_1_27_m.unwrap()).abs() < 0.01);
        }
    }
}

/// The points of `swarmcam sweep --param turn --frames 10 --json ARGS`.
fn turn_sweep_points(args: &[&str]) -> Vec<serde_json::Value> {
    let mut cmd = crate::common::swarmcam();
    cmd.args(["sweep", "--param", "turn", "--frames", "10", "--json"]);
    let out = crate::common::run_ok(cmd.args(args));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    v["points"].as_array().unwrap().clone()
}

/// Issue 22, item 3: the cheap tag-candidate detector (`swarmcam_core::blob`) on the sweep's
/// rendered frames, judged by their labels. Still, it puts a candidate on every tag AprilTag
/// reads; turning at 60 deg/s, where the smear defeats AprilTag, it still finds most of the
/// labelled tags (the point of it: a rover that sees one slows down so that the next frames
/// read it), with few candidates on no tag. Where it is not the answer: noon washes the black
/// cells out to a few codes below the white, and it finds nothing (a short exposure there, no
/// blur to slow down for). Measured (20 frames a value, seed 0): still 0.99 of the tags read,
/// 0.82 of those labelled, 1.6 false candidates a frame; at 60 deg/s 0.62 of those labelled
/// against AprilTag's 0.22; at noon none.
#[test]
fn issue_22_blob_candidates_find_the_tags_a_smear_hides() {
    let sweep = |extra: &[&str]| turn_sweep_points(&[&["--blobs"][..], extra].concat());
    let f = |p: &serde_json::Value, key: &str| p["blobs"][key].as_f64().unwrap();
    let indoor = sweep(&["--values", "0,60"]);
    let (still, turning) = (&indoor[0], &indoor[1]);
    assert!(f(still, "fraction_read_found") >= 0.95, "{still}");
    assert!(f(still, "fraction_labelled_found") >= 0.7, "{still}");
    assert!(f(still, "false_per_frame") <= 3.0, "{still}");
    let read = turning["fraction_read"].as_f64().unwrap();
    assert!(
        read < 0.35 && f(turning, "fraction_labelled_found") >= 0.5,
        "{turning}"
    );
    assert!(f(turning, "false_per_frame") <= 6.0, "{turning}");
    let noon = sweep(&["--values", "0", "--lighting", "midday-sun"]);
    assert!(
        noon[0]["fraction_read"].as_f64().unwrap() > 0.1,
        "{}",
        noon[0]
    );
    assert!(f(&noon[0], "fraction_labelled_found") < 0.1, "{}", noon[0]);
    // `detect --blobs` on a rendered image: a candidate box on every tag read.
    let dir = crate::common::temp_dir("detect_map", "blobs");
    let png = dir.join("pile.png");
    crate::common::run_ok(crate::common::swarmcam().args([
        "render",
        "--pose",
        "0.8,-3.05,90",
        "--lighting",
        "indoor",
        "--out",
        png.to_str().unwrap(),
    ]));
    let out = crate::common::run_ok(crate::common::swarmcam().args([
        "detect",
        png.to_str().unwrap(),
        "--blobs",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (tags, blobs) = (
        v["detections"].as_array().unwrap(),
        v["blobs"].as_array().unwrap(),
    );
    assert!(tags.len() >= 4 && blobs.len() >= tags.len(), "{v}");
    for t in tags {
        let c = [0, 1].map(|i| t["center_px"][i].as_f64().unwrap());
        let on = blobs.iter().any(|b| {
            let r = [0, 1, 2, 3].map(|i| b["bbox_px"][i].as_f64().unwrap());
            (r[0]..=r[2]).contains(&c[0]) && (r[1]..=r[3]).contains(&c[1])
        });
        assert!(on, "no candidate on the tag at {c:?}: {v}");
    }
}

/// Issue 22, item 2: known-motion deblurring. Where it is real: turning at 30 and 90 deg/s in
/// the indoor light, deblurring each frame from its known motion reads far more of the labelled
/// tags than the frames as they were (measured, 10 frames a value: 0.59 -> 0.74 at 30 deg/s,
/// 0.07 -> 0.52 at 90), and loses none of those read before. Where it is not: still, there is
/// nothing to undo (the frame comes back byte for byte, so the reads are the same); at noon the
/// exposure is too short to blur, and the sun's wash-out is no blur; and a motion known 20 %
/// short leaves a 90 deg/s turn almost as unread as before.
#[test]
fn issue_22_deblurring_reads_what_a_known_turn_smeared() {
    let sweep = |extra: &[&str]| turn_sweep_points(&[&["--deblur"][..], extra].concat());
    let f = |p: &serde_json::Value, key: &str| p["deblurred"][key].as_f64().unwrap();
    let read = |p: &serde_json::Value| p["fraction_read"].as_f64().unwrap();
    let indoor = sweep(&["--values", "0,30,90"]);
    let (still, slow, fast) = (&indoor[0], &indoor[1], &indoor[2]);
    assert_eq!(f(still, "fraction_read"), read(still), "{still}");
    assert_eq!(
        (f(still, "gained"), f(still, "lost")),
        (0.0, 0.0),
        "{still}"
    );
    assert!(f(slow, "fraction_read") >= read(slow) + 0.08, "{slow}");
    assert!(f(fast, "fraction_read") >= read(fast) + 0.3, "{fast}");
    for p in [slow, fast] {
        assert!(f(p, "lost") <= 2.0, "{p}");
    }
    let noon = sweep(&["--values", "60", "--lighting", "midday-sun"]);
    assert!(
        (f(&noon[0], "fraction_read") - read(&noon[0])).abs() < 0.02,
        "{}",
        noon[0]
    );
    let short = sweep(&["--values", "90", "--deblur-motion-scale", "0.8"]);
    assert!(
        f(&short[0], "fraction_read") < read(&short[0]) + 0.1,
        "{}",
        short[0]
    );
    // `detect --deblur` on a frame rendered turning at 90 deg/s reads more tags than on the
    // frame as it is, and writes the deblurred image.
    let dir = crate::common::temp_dir("detect_map", "deblur");
    let (png, labels, sharp) = (
        dir.join("turn.png"),
        dir.join("turn.json"),
        dir.join("sharp.png"),
    );
    crate::common::run_ok(crate::common::swarmcam().args([
        "render",
        "--pose",
        "0.8,-3.05,90",
        "--lighting",
        "indoor",
        "--turn",
        "90",
        "--out",
        png.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
    ]));
    let shot: serde_json::Value = serde_json::from_slice(&std::fs::read(&labels).unwrap()).unwrap();
    let exposure_ms = shot["shot"]["exposure_s"].as_f64().unwrap() * 1e3;
    let count = |extra: &[&str]| -> usize {
        let out = crate::common::run_ok(
            crate::common::swarmcam()
                .args(["detect", png.to_str().unwrap(), "--json"])
                .args(extra),
        );
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["detections"].as_array().unwrap().len()
    };
    let ms = format!("{exposure_ms}");
    let before = count(&[]);
    let after = count(&[
        "--deblur",
        "--turn",
        "90",
        "--exposure-ms",
        &ms,
        "--deblur-out",
        sharp.to_str().unwrap(),
    ]);
    assert!(
        after >= before + 2,
        "{before} tags as it is, {after} deblurred"
    );
    let img = image::open(&sharp).unwrap();
    assert_eq!((img.width(), img.height()), (320, 240));
}

/// Issue 41: rovers on the plate looking out over an edge, and one outside looking in, indoors.
/// The default ring of 28 tags never shows the base code the more than 8 id-256 tags its
/// drop-off takes for being inside the collection zone; the official simulator's collection
/// disk (192 tags) shows it more than 8 from the same poses, each detection on a labelled tag.
#[test]
fn issue_41_the_collection_disk_shows_the_drop_off_more_than_8_home_tags() {
    let cam = CameraModel::swarmie();
    let plate = |tags: &str| {
        crate::common::scene(&format!(
            "[arena]\nsize_m = 6.0\n[home]\ncenter_m = [0.0, 0.0]\ntags = \"{tags}\"\n[ambient]\nilluminance_lux = 300\n"
        ))
    };
    let (ring, disk) = (plate("ring"), plate("collection-disk"));
    assert_eq!(disk.tag_faces().len(), 192);
    let home = |scene: &Scene, pose: &Pose2| {
        let found = detect(&render(scene, &cam, pose));
        let labels = tag_labels(scene, &cam, pose, &render(scene, &cam, pose).range);
        for d in &found {
            nearest_label(&labels, d);
        }
        found.iter().filter(|d| d.id == 256).count()
    };
    let mut most = (0, 0);
    for pose in [
        Pose2::new_deg(0.0, 0.1, -90.0),
        Pose2::new_deg(0.15, 0.05, -80.0),
        Pose2::new_deg(0.0, -0.75, 90.0),
    ] {
        let (r, d) = (home(&ring, &pose), home(&disk, &pose));
        assert!(r <= 8, "ring: {r} tags at {pose:?}");
        most = (most.0.max(r), most.1.max(d));
    }
    assert!(most.1 > 8, "the disk showed at most {} tags", most.1);
    assert!(most.1 > 2 * most.0.max(1), "{most:?}");
}
