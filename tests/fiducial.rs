//! Fiducial-grade ground truth (issue 20): every tag's pose in the camera frame through OpenCV,
//! per-corner visibility against the EXR depth, and the boxes.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DMat3, DVec2, DVec3};

use crate::common::{files, reference_python, run_ok, swarmcam, temp_dir};

/// Runs the reference check `tests/python/SCRIPT` on dataset `ds`: its last line.
fn reference_check(script: &str, ds: &Path) -> String {
    let check = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python")
        .join(script);
    let stdout = run_ok(Command::new(reference_python()).arg(check).arg(ds));
    stdout.lines().last().unwrap_or_default().to_string()
}

/// A dataset with EXR files whose frames look at piles of cubes (clustered layouts, every pose
/// aimed): tags at many poses, some hiding others' corners.
fn piles_dataset(name: &str, count: u32) -> PathBuf {
    let dir = temp_dir("fiducial", name);
    let config = dir.join("config.toml");
    std::fs::write(
        &config,
        "[resources]\ndistributions = [\"clustered\"]\n[rover]\naim_fraction = 1.0\n\
         aim_distance_m = [0.2, 0.8]\nmoving_fraction = 0.0\n",
    )
    .unwrap();
    let out = dir.join("ds");
    run_ok(
        swarmcam()
            .args(["dataset", "--out"])
            .arg(&out)
            .args([
                "--count",
                &count.to_string(),
                "--seed",
                "20",
                "--exr",
                "--quiet",
            ])
            .arg("--config")
            .arg(&config),
    );
    out
}

/// The EXR's depth along the optical axis (channel Z), row-major, read by the `exr` crate.
fn exr_depth(path: &Path) -> (usize, Vec<f32>) {
    let img = exr::prelude::read_all_flat_layers_from_file(path).unwrap();
    let layer = &img.layer_data[0];
    let z = layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == "Z")
        .expect("no Z channel");
    match &z.sample_data {
        exr::prelude::FlatSamples::F32(v) => (layer.size.0, v.clone()),
        other => panic!("Z is {other:?}"),
    }
}

/// OpenCV (`cv2.projectPoints`, `cv2.solvePnP` with `SOLVEPNP_IPPE_SQUARE`, `cv2.Rodrigues`)
/// against every labelled pose: corners within 0.05 px, poses within 1 mm and 0.5 deg.
#[test]
fn issue_20_tag_poses_through_opencv() {
    let ds = piles_dataset("opencv", 12);
    let last = reference_check("pose_check.py", &ds);
    let solved: usize = last
        .split_whitespace()
        .nth(5)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{last}"));
    assert!(solved >= 10, "{last}");
    let _ = std::fs::remove_dir_all(ds.parent().unwrap());
}

/// Every corner flagged occluded lies behind a nearer surface in the EXR's depth; every corner
/// flagged visible is inside the image with nothing nearer; there are occluded ones to check.
/// Also: `bbox_px` is the corners' box clipped to the image, and `size_m`, `family`.
#[test]
fn issue_20_corner_visibility_against_the_exr_depth() {
    let ds = piles_dataset("corners", 12);
    let (mut visible, mut occluded, mut outside) = (0, 0, 0);
    for i in 0..12 {
        let path = ds.join(format!("labels/frame_{i:06}.json"));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        let (w, h) = (
            v["camera"]["width"].as_f64().unwrap(),
            v["camera"]["height"].as_f64().unwrap(),
        );
        let (stride, depth) = exr_depth(&ds.join(format!("exr/frame_{i:06}.exr")));
        for tag in v["tags"].as_array().unwrap() {
            assert_eq!(tag["family"], "tag36h11");
            assert_eq!(tag["size_m"], 0.038);
            let num = |v: &serde_json::Value| v.as_f64().unwrap();
            let pose = &tag["pose_camera"];
            let r = DMat3::from_cols_array_2d(&[0, 1, 2].map(|i| {
                [0, 1, 2].map(|j| num(&pose["R"][j][i])) // columns from rows
            }));
            let t = DVec3::from_array([0, 1, 2].map(|i| num(&pose["t_m"][i])));
            let s = num(&tag["size_m"]) / 2.0;
            let object = [[-s, s], [s, s], [s, -s], [-s, -s]];
            let corners: Vec<DVec2> = (0..4)
                .map(|k| DVec2::new(num(&tag["corners_px"][k][0]), num(&tag["corners_px"][k][1])))
                .collect();
            for k in 0..4 {
                let c = corners[k];
                let flag = tag["corners_visible"][k].as_bool().unwrap();
                let inside = c.x >= 0.0 && c.y >= 0.0 && c.x < w && c.y < h;
                if !inside {
                    assert!(
                        !flag,
                        "{}: corner {k} outside the image is visible",
                        path.display()
                    );
                    outside += 1;
                    continue;
                }
                // The corner's depth along the optical axis, from the labelled pose.
                let z = (r * DVec3::new(object[k][0], object[k][1], 0.0) + t).z;
                let z_img = depth[c.y as usize * stride + c.x as usize] as f64;
                let tol = 0.003 + 0.005 * z;
                if flag {
                    assert!(
                        z_img > z - 2.0 * tol,
                        "{}: corner {k} visible behind {z_img} < {z}",
                        path.display()
                    );
                    visible += 1;
                } else {
                    assert!(
                        z_img < z,
                        "{}: corner {k} occluded with nothing nearer: {z_img} >= {z}",
                        path.display()
                    );
                    occluded += 1;
                }
            }
            // The box: the corners' box when they are all inside the image, else within that
            // box clamped to the image (the square clipped to the image may be smaller).
            let lo = corners.iter().fold(DVec2::INFINITY, |a, p| a.min(*p));
            let hi = corners.iter().fold(DVec2::NEG_INFINITY, |a, p| a.max(*p));
            let all_inside = lo.min_element() >= 0.0 && hi.x <= w && hi.y <= h;
            let (lo, hi) = (lo.max(DVec2::ZERO), hi.min(DVec2::new(w, h)));
            let b: Vec<f64> = (0..4).map(|k| num(&tag["bbox_px"][k])).collect();
            let want = [lo.x, lo.y, hi.x - lo.x, hi.y - lo.y];
            if all_inside {
                for k in 0..4 {
                    assert!(
                        (b[k] - want[k]).abs() < 1e-9,
                        "{}: bbox {b:?} vs {want:?}",
                        path.display()
                    );
                }
            } else {
                let eps = 1e-9;
                assert!(
                    b[0] >= lo.x - eps
                        && b[1] >= lo.y - eps
                        && b[0] + b[2] <= hi.x + eps
                        && b[1] + b[3] <= hi.y + eps,
                    "{}: bbox {b:?} outside {want:?}",
                    path.display()
                );
            }
        }
    }
    assert!(
        occluded > 0 && visible > 100,
        "visible {visible}, occluded {occluded}, outside {outside}"
    );
    let _ = std::fs::remove_dir_all(ds.parent().unwrap());
}

fn dataset(out: &Path, extra: &[&str]) {
    run_ok(
        swarmcam()
            .args(["dataset", "--out"])
            .arg(out)
            .args(["--count", "6", "--seed", "21", "--quiet"])
            .args(["--formats", "coco,yolo,bop"])
            .args(extra),
    );
}

/// The YOLO files: a line a COCO annotation with COCO's box (normalised), the corners as
/// keypoints with their visibility from the labels, `data.yaml` as YAML with the classes, the
/// keypoint shape and `flip_idx`, and `yolo/images` leading to the images.
fn check_yolo(ds: &Path) {
    let yaml: serde_yaml::Value =
        serde_yaml::from_slice(&std::fs::read(ds.join("yolo/data.yaml")).unwrap()).unwrap();
    assert_eq!(yaml["names"][0], "resource");
    assert_eq!(yaml["names"][1], "home");
    assert_eq!(yaml["names"][2], "boundary");
    assert_eq!(
        yaml["kpt_shape"],
        serde_yaml::from_str::<serde_yaml::Value>("[4, 3]").unwrap()
    );
    assert_eq!(
        yaml["flip_idx"],
        serde_yaml::from_str::<serde_yaml::Value>("[1, 0, 3, 2]").unwrap()
    );
    assert!(ds.join("yolo/images/frame_000000.png").is_file());
    let coco: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ds.join("coco.json")).unwrap()).unwrap();
    let mut lines_total = 0;
    for i in 0..6u64 {
        let text =
            std::fs::read_to_string(ds.join(format!("yolo/labels/frame_{i:06}.txt"))).unwrap();
        let anns: Vec<&serde_json::Value> = coco["annotations"]
            .as_array()
            .unwrap()
            .iter()
            // YOLO's lines are COCO's annotations: the tags, then the rovers (category 4).
            .filter(|a| a["image_id"] == i)
            .collect();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), anns.len(), "frame {i}");
        let labels: serde_json::Value = serde_json::from_slice(
            &std::fs::read(ds.join(format!("labels/frame_{i:06}.json"))).unwrap(),
        )
        .unwrap();
        // COCO annotates the labelled tags that show, in order: so does YOLO.
        let shown: Vec<&serde_json::Value> = labels["tags"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|t| t["bbox_px"][2].as_f64().unwrap() > 0.0)
            .collect();
        let rovers = labels["rovers"].as_array().map_or(0, |r| r.len());
        assert_eq!(shown.len() + rovers, lines.len(), "frame {i}");
        // The rovers' lines: class 3, COCO's box, no keypoints.
        for (line, a) in lines.iter().zip(&anns).skip(shown.len()) {
            let v: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
            assert_eq!(
                (v.len(), v[0], a["category_id"].as_u64()),
                (17, 3.0, Some(4))
            );
            let b: Vec<f64> = (0..4).map(|k| a["bbox"][k].as_f64().unwrap()).collect();
            assert!((v[3] - b[2] / 320.0).abs() < 1e-12 && (v[4] - b[3] / 240.0).abs() < 1e-12);
            assert!(v[5..].iter().all(|&x| x == 0.0), "{line}");
        }
        for ((line, a), t) in lines.iter().zip(&anns).zip(&shown) {
            let v: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 17, "{line}");
            assert_eq!(v[0] as u64 + 1, a["category_id"].as_u64().unwrap());
            let b: Vec<f64> = (0..4).map(|k| a["bbox"][k].as_f64().unwrap()).collect();
            let (w, h) = (320.0, 240.0);
            let want = [
                (b[0] + b[2] / 2.0) / w,
                (b[1] + b[3] / 2.0) / h,
                b[2] / w,
                b[3] / h,
            ];
            for k in 0..4 {
                assert!((v[1 + k] - want[k]).abs() < 1e-12, "{line} vs {b:?}");
            }
            for k in 0..4 {
                let (x, y, vis) = (v[5 + 3 * k], v[6 + 3 * k], v[7 + 3 * k]);
                assert!(
                    (0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&y),
                    "{line}"
                );
                let seen = t["corners_visible"][k].as_bool().unwrap();
                let coco_v = a["keypoints"][3 * k + 2].as_f64().unwrap();
                let want_v = match (coco_v == 2.0, seen) {
                    (false, _) => 0.0,
                    (true, true) => 2.0,
                    (true, false) => 1.0,
                };
                assert_eq!(vis, want_v, "{line}");
            }
        }
        lines_total += lines.len();
    }
    assert!(lines_total > 5, "{lines_total} YOLO lines");
}

/// `--formats coco,yolo,bop`: the YOLO files against COCO and the labels, the BOP files through
/// OpenCV (tests/python/bop_check.py), every file of every format listed in the manifest with
/// its SHA-256, the same bytes with one job or two and sharded then merged, and a resume that
/// makes a damaged export again.
#[test]
fn issue_20_yolo_and_bop_exports() {
    let root = temp_dir("fiducial", "formats");
    let ds = root.join("one");
    dataset(&ds, &["--jobs", "1"]);
    check_yolo(&ds);
    let last = reference_check("bop_check.py", &ds);
    assert!(last.starts_with("bop ok: 6 frames"), "{last}");
    // bop/rgb leads to the images.
    assert_eq!(
        std::fs::read(ds.join("bop/rgb/000005.png")).unwrap(),
        std::fs::read(ds.join("images/frame_000005.png")).unwrap()
    );

    // The manifest lists every file with its hash.
    let all = files(&ds);
    let manifest: serde_json::Value = serde_json::from_slice(&all["manifest.json"]).unwrap();
    let mut listed = std::collections::BTreeSet::new();
    let mut check_listed = |path: &str, sha: &str| {
        use sha2::Digest;
        let hash: String = sha2::Sha256::digest(&all[path])
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(hash, sha, "{path}");
        listed.insert(path.to_string());
    };
    for f in manifest["files"].as_array().unwrap() {
        check_listed(f["path"].as_str().unwrap(), f["sha256"].as_str().unwrap());
    }
    for fr in manifest["frames"].as_array().unwrap() {
        check_listed(
            fr["image"].as_str().unwrap(),
            fr["image_sha256"].as_str().unwrap(),
        );
        check_listed(
            fr["labels"].as_str().unwrap(),
            fr["labels_sha256"].as_str().unwrap(),
        );
        for e in fr["exports"].as_array().unwrap() {
            check_listed(e["path"].as_str().unwrap(), e["sha256"].as_str().unwrap());
        }
    }
    for rel in all.keys() {
        let linked = rel.starts_with("yolo/images/") || rel.starts_with("bop/rgb/");
        assert!(
            linked || rel == "manifest.json" || listed.contains(rel),
            "{rel} is not in the manifest"
        );
    }

    // Two jobs; shards merged.
    let two = root.join("two");
    dataset(&two, &["--jobs", "2"]);
    assert_eq!(all, files(&two), "--jobs 2 wrote other bytes");
    for s in ["0/2", "1/2"] {
        dataset(&root.join(format!("shard{}", &s[..1])), &["--shard", s]);
    }
    let merged = root.join("merged");
    run_ok(
        swarmcam()
            .args(["dataset", "merge"])
            .arg(root.join("shard0"))
            .arg(root.join("shard1"))
            .arg("--out")
            .arg(&merged)
            .arg("--quiet"),
    );
    assert_eq!(all, files(&merged), "the merged shards differ");

    // A damaged YOLO file and a missing mask are made again by --resume.
    std::fs::write(two.join("yolo/labels/frame_000003.txt"), "0 0.5 0.5 1 1\n").unwrap();
    let mask = all
        .keys()
        .find(|k| k.starts_with("bop/mask_visib/"))
        .expect("no masks");
    std::fs::remove_file(two.join(mask)).unwrap();
    std::fs::remove_file(two.join("bop/scene_gt.json")).unwrap();
    dataset(&two, &["--resume"]);
    assert_eq!(all, files(&two), "the resumed dataset differs");
    let _ = std::fs::remove_dir_all(&root);
}

/// Bad formats and shards: one line naming the value, a non-zero exit, no folder.
#[test]
fn issue_20_bad_formats_and_shards() {
    let dir = temp_dir("fiducial", "bad");
    let out = dir.join("ds");
    let config = dir.join("twice.toml");
    std::fs::write(&config, "[output]\nformats = [\"yolo\", \"yolo\"]\n").unwrap();
    let config = config.display().to_string();
    // Arguments, environment, what the one line names.
    type Case<'a> = (Vec<&'a str>, Vec<(&'a str, &'a str)>, &'a str);
    let cases: Vec<Case> = vec![
        (vec!["--formats", "coco,xyz"], vec![], "xyz"),
        (vec!["--config", &config], vec![], "output.formats"),
        (vec!["--shard", "auto"], vec![], "SLURM_ARRAY_TASK_ID"),
        (vec!["--shards", "4"], vec![], "--shards"),
        (
            vec!["--shard", "auto"],
            vec![("JOB_COMPLETION_INDEX", "3")],
            "--shards N",
        ),
        (
            vec!["--shard", "auto"],
            vec![
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
            "task 4 of 4",
        ),
    ];
    for (args, env, mention) in cases {
        let mut cmd = swarmcam();
        cmd.args(["dataset", "--out"])
            .arg(&out)
            .args(["--count", "4"])
            .args(&args);
        for v in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_COUNT",
            "JOB_COMPLETION_INDEX",
        ] {
            cmd.env_remove(v);
        }
        cmd.envs(env.iter().copied());
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let lines: Vec<_> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(!o.status.success(), "{args:?} {env:?} succeeded");
        assert!(
            lines.len() == 1 && lines[0].contains(mention) && !err.contains("panicked"),
            "{args:?} {env:?}: {err}"
        );
        assert!(!out.exists(), "{args:?} created {}", out.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
