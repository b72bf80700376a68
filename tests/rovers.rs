//! Other rovers in view (issue 21, item 4): `[[rover]]` in scene files, their pixels in the
//! labels and COCO, the tags they hide, bad input.

use glam::DVec3;
use swarmcam_core::frames::world_from_camera;
use swarmcam_core::labels::{rover_labels, tag_labels};
use swarmcam_core::scene::{TagObject, ROVER_FOOTPRINT_M};
use swarmcam_core::{CameraModel, Pose2};
use swarmcam_renderer::rover_instance_id;

use crate::common::{data_scene, renderer, swarmcam, temp_dir};

/// Every pixel the labels give a rover lies, by its range and the camera model, inside that
/// rover's model (its footprint, 0 to 0.21 m up); its box and pixel count are the ids'; and
/// the tag faces behind it show less than they do without it.
#[test]
fn issue_21_a_rover_in_view_is_labelled_and_hides_what_is_behind_it() {
    let cam = CameraModel::swarmie();
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let with = data_scene("rover_in_view.toml");
    let mut without = with.clone();
    without.rovers.clear();
    let r = renderer();
    let shoot = |scene: &swarmcam_core::Scene| {
        let g = r.upload_scene(scene).unwrap();
        let t = r.target(&cam).unwrap();
        let shot = swarmcam_renderer::Shot::still(scene, &cam, pose);
        r.render_shot(&g, &t, &shot).unwrap()
    };
    let frame = shoot(&with);
    let ids = frame
        .ids
        .as_deref()
        .expect("a scene with rovers reads back its ids");
    let rovers = rover_labels(&with, &cam, &pose, ids, rover_instance_id);
    assert_eq!(rovers.len(), 1);
    let l = &rovers[0];
    assert!(l.visible_px > 2_000, "{} px", l.visible_px);
    assert_eq!(l.mask.area(), l.visible_px);
    let rays = cam.pixel_rays();
    let world_from_cam = world_from_camera(&pose, &cam.mount);
    let rover = with.rovers[0];
    let [lo, hi] = ROVER_FOOTPRINT_M;
    let (w, h) = (frame.width as usize, frame.height as usize);
    let (mut x0, mut y0, mut x1, mut y1, mut n) = (w, h, 0, 0, 0u64);
    for k in (0..w * h).filter(|&k| ids[k] == rover_instance_id(0)) {
        let (x, y) = (k % w, k / w);
        (x0, y0, x1, y1, n) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y), n + 1);
        let ray = rays.rays[k].expect("a ray");
        let p: DVec3 = world_from_cam.transform_point3(ray * frame.range.range_m[k] as f64);
        let q = rover.to_local(p.truncate());
        let e = 0.01; // the range of a pixel centre, against a wheel's 16 flat sides
        assert!(
            q.x > lo[0] - e && q.x < hi[0] + e && q.y > lo[1] - e && q.y < hi[1] + e,
            "pixel ({x}, {y}) is at {q} in the rover's frame"
        );
        assert!(
            p.z > -e && p.z < 0.21 + e,
            "pixel ({x}, {y}) is {} m up",
            p.z
        );
    }
    assert_eq!(n, l.visible_px);
    let bbox = [x0, y0, x1 + 1 - x0, y1 + 1 - y0].map(|v| v as f64);
    assert_eq!(l.bbox_px, bbox);
    // The cube behind the rover (cube 1): no face of it shows more with the rover there, and
    // one (the -x face, turned to the camera) shows much less.
    let shown = |scene: &swarmcam_core::Scene, frame: &swarmcam_renderer::Frame| {
        tag_labels(scene, &cam, &pose, &frame.range)
            .into_iter()
            .filter(|t| t.object == TagObject::Cube { index: 1 })
            .map(|t| (t.face, t.visible_fraction))
            .collect::<Vec<_>>()
    };
    let (hidden, open) = (shown(&with, &frame), shown(&without, &shoot(&without)));
    let mut most = 0.0f64;
    for (face, alone) in &open {
        let behind = hidden
            .iter()
            .find(|(f, _)| f == face)
            .map_or(0.0, |(_, v)| *v);
        assert!(
            behind <= alone + 1e-9,
            "{face:?}: {behind} behind the rover, {alone} alone"
        );
        most = most.max(alone - behind);
    }
    assert!(
        most > 0.3,
        "the rover hides {most} of a face at most: {hidden:?} {open:?}"
    );
    // The other cubes are in the open: the rover changes nothing of theirs.
    let tags = |scene, frame| {
        tag_labels(scene, &cam, &pose, frame)
            .into_iter()
            .filter(|t| t.object != TagObject::Cube { index: 1 })
            .map(|t| (t.object, t.face, t.visible_fraction))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        tags(&with, &frame.range),
        tags(&without, &shoot(&without).range)
    );
}

/// `swarmcam render --labels` writes each rover in view, and the EXR's ids name it.
#[test]
fn issue_21_render_labels_a_rover() {
    let d = temp_dir("rovers", "render");
    let (png, json) = (d.join("a.png"), d.join("a.json"));
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/rover_in_view.toml");
    let o = swarmcam()
        .args(["render", "--pose", "0,0,0", "--scene", scene, "--out"])
        .arg(&png)
        .arg("--labels")
        .arg(&json)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let rovers = v["rovers"].as_array().expect("rovers");
    assert_eq!(rovers.len(), 1);
    assert_eq!(rovers[0]["index"], 0);
    assert_eq!(rovers[0]["heading_deg"].as_f64(), Some(150.0));
    let counts = rovers[0]["mask"]["counts"].as_array().unwrap();
    let area: u64 = counts
        .iter()
        .skip(1)
        .step_by(2)
        .map(|c| c.as_u64().unwrap())
        .sum();
    assert_eq!(Some(area), rovers[0]["visible_px"].as_u64());
    // A scene without rovers has no key at all (its label files are as they were).
    let o = swarmcam()
        .args(["render", "--pose", "0,0,0", "--out"])
        .arg(&png)
        .arg("--labels")
        .arg(&json)
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert!(v.get("rovers").is_none());
}

/// A rover off the floor plan, on a cube, on another rover, or with a key it does not have:
/// one line naming the key.
#[test]
fn issue_21_bad_rovers() {
    let d = temp_dir("rovers", "bad");
    let out = d.join("a.png");
    for (text, key) in [
        (
            "[[rover]]\nposition_m = [0.5, 0.0]\n[[cube]]\nposition_m = [0.6, 0.1]\n",
            "rover[0]",
        ),
        (
            "[arena]\nsize_m = 4.0\n[[rover]]\nposition_m = [1.9, 0.0]\n",
            "rover[0].position_m",
        ),
        (
            "[[rover]]\nposition_m = [0.5, 0.0]\n[[rover]]\nposition_m = [0.7, 0.1]\n",
            "rover[1]",
        ),
        ("[[rover]]\nposition_m = [0.5, 0.0]\nspeed = 1.0\n", "speed"),
        (
            "[[rover]]\nposition_m = [0.5, nan]\n",
            "rover[0].position_m",
        ),
        (
            "[[rover]]\nposition_m = [0.5, 0.0]\nheading_deg = inf\n",
            "rover[0].heading_deg",
        ),
    ] {
        let scene = d.join("s.toml");
        std::fs::write(&scene, text).unwrap();
        crate::cli::fails_cleanly(
            swarmcam()
                .args(["render", "--pose", "0,0,0", "--scene"])
                .arg(&scene)
                .arg("--out")
                .arg(&out),
            &out,
            key,
        );
    }
}
