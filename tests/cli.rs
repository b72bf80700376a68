//! Bad input on the command line: each case gets one line on stderr naming the value or
//! file, a non-zero exit, no panic, and no output file.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::swarmcam;

fn temp_dir(name: &str) -> PathBuf {
    crate::common::temp_dir("cli", name)
}

/// Runs a bad command; checks the one-line error and that `out` was not written.
pub(crate) fn fails_cleanly(cmd: &mut Command, out: &Path, must_mention: &str) {
    let o = cmd.output().expect("run swarmcam");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "succeeded: {err}");
    assert!(!err.contains("panicked"), "panicked: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line, got: {err}");
    assert!(
        lines[0].contains(must_mention),
        "`{}` does not mention `{must_mention}`",
        lines[0]
    );
    // The operating system's reason once, not repeated by the error chain.
    assert!(lines[0].matches("os error").count() <= 1, "{}", lines[0]);
    assert!(!out.exists(), "{} was written", out.display());
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap_or(Path::new(".")))
        .map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(
        leftovers
            .iter()
            .all(|n| !n.to_string_lossy().contains(".tmp")),
        "temporaries left: {leftovers:?}"
    );
}

fn render_cmd(out: &Path, extra: &[&str]) -> Command {
    let mut c = swarmcam();
    c.arg("render").arg("--out").arg(out).args(extra);
    c
}

#[test]
fn issue_2_bad_pose() {
    let d = temp_dir("pose");
    let out = d.join("a.png");
    fails_cleanly(&mut render_cmd(&out, &["--pose", "nan,0,0"]), &out, "nan");
    fails_cleanly(&mut render_cmd(&out, &["--pose", "1,2"]), &out, "1,2");
    fails_cleanly(&mut render_cmd(&out, &["--pose", "1,x,3"]), &out, "`x`");
}

#[test]
fn issue_2_bad_scene_files() {
    let d = temp_dir("scene");
    let out = d.join("a.png");
    let misspelt = d.join("misspelt.toml");
    std::fs::write(&misspelt, "[arena]\nsize = 15.0\n").unwrap();
    fails_cleanly(
        &mut render_cmd(
            &out,
            &["--pose", "0,0,0", "--scene", misspelt.to_str().unwrap()],
        ),
        &out,
        "size",
    );
    let broken = d.join("broken.toml");
    std::fs::write(&broken, "[arena\nsize_m = 15.0\n").unwrap();
    fails_cleanly(
        &mut render_cmd(
            &out,
            &["--pose", "0,0,0", "--scene", broken.to_str().unwrap()],
        ),
        &out,
        "broken.toml",
    );
    let bad_value = d.join("bad.toml");
    std::fs::write(
        &bad_value,
        "[sun]\nelevation_deg = 95.0\nazimuth_deg = 0.0\n",
    )
    .unwrap();
    fails_cleanly(
        &mut render_cmd(
            &out,
            &["--pose", "0,0,0", "--scene", bad_value.to_str().unwrap()],
        ),
        &out,
        "sun.elevation_deg",
    );
    let missing = d.join("missing.toml");
    fails_cleanly(
        &mut render_cmd(
            &out,
            &["--pose", "0,0,0", "--scene", missing.to_str().unwrap()],
        ),
        &out,
        "missing.toml",
    );
}

#[test]
fn issue_2_missing_asset() {
    let d = temp_dir("asset");
    let out = d.join("a.png");
    fails_cleanly(
        render_cmd(&out, &["--pose", "0,0,0"]).env("SWARMCAM_ASSETS", d.join("nowhere")),
        &out,
        "ground.gltf",
    );
}

#[test]
fn issue_19_bad_subframes_variable() {
    let d = temp_dir("subframes");
    let out = d.join("a.png");
    fails_cleanly(
        render_cmd(&out, &["--pose", "0,0,0", "--turn", "90"]).env("SWARMCAM_SUBFRAMES", "some"),
        &out,
        "SWARMCAM_SUBFRAMES=\"some\": use `reprojected` (the default) or `drawn`",
    );
}

#[test]
fn issue_2_unknown_camera() {
    let d = temp_dir("camera");
    let out = d.join("a.png");
    fails_cleanly(
        &mut render_cmd(&out, &["--pose", "0,0,0", "--camera", "swarmy"]),
        &out,
        "swarmy",
    );
    let yaml = d.join("cam.yaml");
    std::fs::write(&yaml, "image_width: 320\n").unwrap();
    fails_cleanly(
        &mut render_cmd(
            &out,
            &["--pose", "0,0,0", "--camera", yaml.to_str().unwrap()],
        ),
        &out,
        "cam.yaml",
    );
}

#[test]
fn issue_2_unwritable_out() {
    let d = temp_dir("out");
    let out = d.join("no/such/dir/a.png");
    fails_cleanly(&mut render_cmd(&out, &["--pose", "0,0,0"]), &out, "a.png");
    let out = d.join("a.jpg");
    fails_cleanly(&mut render_cmd(&out, &["--pose", "0,0,0"]), &out, "a.jpg");
}

#[test]
fn issue_2_render_writes_image_and_labels() {
    let d = temp_dir("ok");
    let out = d.join("a.png");
    let labels = d.join("a.json");
    let o = render_cmd(
        &out,
        &[
            "--pose",
            "1.308,0,180",
            "--labels",
            labels.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (320, 240));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&labels).unwrap()).unwrap();
    let tags = v["tags"].as_array().unwrap();
    assert!(!tags.is_empty());
    assert!(tags.iter().all(|t| t["id"] == 256));
    assert!(v["adapter"].as_str().unwrap().len() > 3);
    assert_eq!(v["camera"]["intrinsics"]["fx_px"], 376.711141);
}

#[test]
fn issue_2_camera_and_scene_print() {
    let o = swarmcam()
        .args(["camera", "--print", "swarmie"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let d = temp_dir("print");
    let yaml = d.join("swarmie.yaml");
    std::fs::write(&yaml, &o.stdout).unwrap();
    let back = swarmcam_core::CameraModel::from_camera_info_file(&yaml).unwrap();
    assert_eq!(
        back.intrinsics,
        swarmcam_core::CameraModel::swarmie().intrinsics
    );
    let o = swarmcam()
        .args(["scene", "--print-default"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    let f = swarmcam_core::SceneFile::from_toml(&text, Path::new("default.toml")).unwrap();
    assert_eq!(
        f.validate("default").unwrap(),
        swarmcam_core::Scene::default_arena()
    );
}

#[test]
fn issue_2_no_adapter_says_what_to_install() {
    let d = temp_dir("noadapter");
    let out = d.join("a.png");
    // Point the Vulkan loader at a driver list that does not exist: no adapter at all.
    fails_cleanly(
        render_cmd(&out, &["--pose", "0,0,0"])
            .env("VK_DRIVER_FILES", d.join("none.json"))
            .env("VK_ICD_FILENAMES", d.join("none.json")),
        &out,
        "mesa-vulkan-drivers",
    );
    fails_cleanly(
        &mut render_cmd(&out, &["--pose", "0,0,0", "--adapter", "no-such-gpu"]),
        &out,
        "no-such-gpu",
    );
}

#[test]
fn issue_3_detect_and_map_on_the_command_line() {
    let d = temp_dir("detect");
    let png = d.join("a.png");
    let o = render_cmd(
        &png,
        &[
            "--pose",
            "0,0,0",
            "--scene",
            concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/cube_cluster.toml"),
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success());
    let o = swarmcam()
        .args(["detect", png.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let dets = v["detections"].as_array().unwrap();
    assert!(dets.len() >= 3);
    for key in [
        "id",
        "hamming",
        "decision_margin",
        "center_px",
        "corners_px",
        "homography",
    ] {
        assert!(dets[0].get(key).is_some(), "no {key}");
    }
    let o = swarmcam()
        .args([
            "map", "--pixel", "240,160", "--model", "paper", "--pose", "1,2,90", "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Eq. 11 at r = 240: y = 0.195 tan 46 deg; heading 90 deg puts it along +y of the world.
    let y = v["robot"]["y_m"].as_f64().unwrap();
    assert!((y - 0.195 * 46f64.to_radians().tan()).abs() < 1e-9);
    assert!((v["world"]["y_m"].as_f64().unwrap() - (2.0 + 0.12 + y)).abs() < 1e-9);
    assert!((v["world"]["x_m"].as_f64().unwrap() - 1.03).abs() < 1e-9);
}

#[test]
fn issue_3_bad_input() {
    let d = temp_dir("badmap");
    let not_image = d.join("notes.png");
    std::fs::write(&not_image, "not a png").unwrap();
    let none = d.join("none");
    fails_cleanly(
        swarmcam().args(["detect", not_image.to_str().unwrap()]),
        &none,
        "notes.png",
    );
    fails_cleanly(
        swarmcam().args(["detect", d.join("missing.png").to_str().unwrap()]),
        &none,
        "missing.png",
    );
    fails_cleanly(
        swarmcam().args(["map", "--pixel", "300,10"]),
        &none,
        "outside",
    );
    fails_cleanly(
        swarmcam().args(["map", "--pixel", "10,10", "--model", "pinhole"]),
        &none,
        "pinhole",
    );
    fails_cleanly(
        swarmcam().args(["map", "--pixel", "10,10", "--camera", "nikon"]),
        &none,
        "nikon",
    );
    fails_cleanly(swarmcam().args(["map", "--pixel", "ten,10"]), &none, "ten");
    // A camera pitched up sees sky in its top row: no ground point there.
    let yaml = d.join("up.yaml");
    let text = swarmcam_core::CameraModel::swarmie()
        .to_camera_info_yaml()
        .replace("pitch_deg: 25.878621815661326", "pitch_deg: -20.0");
    std::fs::write(&yaml, text).unwrap();
    fails_cleanly(
        swarmcam().args([
            "map",
            "--pixel",
            "1,160",
            "--model",
            "camera",
            "--camera",
            yaml.to_str().unwrap(),
        ]),
        &none,
        "horizon",
    );
    fails_cleanly(swarmcam().args(["rendr"]), &none, "rendr");
    // A valid but tiny image holds no tag (the C library crashes on such images: guarded).
    let tiny = d.join("tiny.png");
    image::RgbImage::new(4, 3).save(&tiny).unwrap();
    let o = swarmcam()
        .args(["detect", tiny.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let far = d.join("far.png");
    fails_cleanly(&mut render_cmd(&far, &["--pose", "1e9,0,0"]), &far, "1e9");
    // Issue 22: `detect --deblur` refuses a bad exposure, turn or ratio by its flag, an image
    // of another size than the camera's by its size, and writes no deblurred image.
    let sharp = d.join("sharp.png");
    let deblur = |extra: &[&str]| {
        let mut c = swarmcam();
        c.args(["detect", tiny.to_str().unwrap(), "--deblur", "--deblur-out"])
            .arg(&sharp)
            .args(extra);
        c
    };
    fails_cleanly(
        &mut deblur(&["--exposure-ms", "0"]),
        &sharp,
        "--exposure-ms",
    );
    fails_cleanly(
        &mut deblur(&["--exposure-ms", "10", "--turn", "1e4"]),
        &sharp,
        "--turn",
    );
    fails_cleanly(
        &mut deblur(&["--exposure-ms", "10", "--deblur-nsr", "-1"]),
        &sharp,
        "--deblur-nsr",
    );
    fails_cleanly(&mut deblur(&["--exposure-ms", "10"]), &sharp, "4x3");
    fails_cleanly(&mut deblur(&[]), &sharp, "--exposure-ms");
}

#[test]
fn issue_3_validate_projection_and_fov() {
    let d = temp_dir("validate");
    let out = d.join("vp");
    let o = swarmcam()
        .args([
            "validate-projection",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let paper = &v["paper_vs_render"];
    for key in [
        "mean_m",
        "p95_m",
        "max_m",
        "mean_fraction",
        "p95_fraction",
        "max_fraction",
    ] {
        assert!(paper[key].as_f64().unwrap() > 0.0, "{key}");
    }
    // The fitted constants in the report's form do better than the printed ones.
    assert!(v["fitted"]["error"]["mean_m"].as_f64().unwrap() < paper["mean_m"].as_f64().unwrap());
    assert_eq!(v["inconsistencies"].as_array().unwrap().len(), 7);
    assert_eq!(v["end_to_end"]["camera_within_target_up_to_1_m"], true);
    for b in v["end_to_end"]["bands"].as_array().unwrap() {
        assert!(b["camera"]["n"].as_u64().unwrap() > 0, "{b}");
    }
    for f in ["paper_error.png", "fitted_error.png"] {
        // The 320 x 240 map at 2x, its axes, title and colour bar.
        let img = image::open(out.join(f)).unwrap();
        assert_eq!((img.width(), img.height()), (960, 590));
    }
    let back: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("validate.json")).unwrap()).unwrap();
    assert_eq!(back["fitted"], v["fitted"]);

    let plot = d.join("fov.png");
    let o = swarmcam()
        .args(["fov", "--json", "--plot", plot.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["report"]["near_m"], 0.205);
    assert!(v["render_minus_analytic"]["near_m"].as_f64().unwrap().abs() < 0.01);
    assert!(image::open(&plot).is_ok());
}

#[test]
fn issue_4_sweep_shows_turning_blur_defeats_detection() {
    let d = temp_dir("sweep");
    let plot = d.join("turn.png");
    let o = swarmcam()
        .args([
            "sweep",
            "--param",
            "turn",
            "--values",
            "0,120",
            "--frames",
            "4",
            "--json",
            "--plot",
            plot.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = v["points"].as_array().unwrap();
    let still = p[0]["fraction_read"].as_f64().unwrap();
    let turning = p[1]["fraction_read"].as_f64().unwrap();
    assert!(
        still > 0.5 && turning < 0.1,
        "still {still}, turning at 120 deg/s {turning}"
    );
    assert!(p[1]["mean_blur_px"].as_f64().unwrap() > 5.0);
    assert!(image::open(&plot).is_ok());
    let none = d.join("none");
    fails_cleanly(
        swarmcam().args(["sweep", "--param", "wind", "--values", "1"]),
        &none,
        "wind",
    );
    fails_cleanly(
        swarmcam().args(["sweep", "--param", "turn", "--values", "1,x"]),
        &none,
        "`x`",
    );
    fails_cleanly(
        swarmcam().args(["sweep", "--param", "turn", "--values", "nan"]),
        &none,
        "nan",
    );
    fails_cleanly(
        swarmcam().args(["sweep", "--param", "exposure", "--values", "0"]),
        &none,
        "exposure",
    );
    fails_cleanly(
        swarmcam().args(["sweep", "--param", "exposure", "--values", "-3"]),
        &none,
        "exposure",
    );
}

/// `swarmcam sweep ... --json`: the fraction of labelled tags read at each value.
fn sweep_fractions(args: &[&str]) -> Vec<f64> {
    sweep_fractions_of(8, args)
}

/// [`sweep_fractions`] over `frames` frames a value.
fn sweep_fractions_of(frames: u32, args: &[&str]) -> Vec<f64> {
    let o = swarmcam()
        .args(["sweep", "--json", "--frames", &frames.to_string()])
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["fraction_read"].as_f64().unwrap())
        .collect()
}

#[test]
fn issue_4_sun_glare_defeats_detection_and_the_polarizer_helps() {
    // The report's Fig. 7 is the default camera's (issue 21): with the sun 71 deg high, the
    // webcam's auto-exposure stops at its fitted floor, 0.7 ms, 25 times what the sun needs;
    // the black cells clip with the white and fewer than half of the indoor fraction read,
    // and the polariser, passing 45 % of the diffuse light and less of the glare, brings back
    // at least half. At the sensor's own floor, one row (65 us), the tags read.
    let noon = [
        "--param",
        "sun-elevation",
        "--values",
        "71",
        "--lighting",
        "midday-sun",
    ];
    let indoor = sweep_fractions_of(20, &["--param", "turn", "--values", "0"])[0];
    let bare = sweep_fractions_of(20, &noon)[0];
    let polarised = sweep_fractions_of(20, &[&noon[..], &["--polarizer"]].concat())[0];
    assert!(indoor > 0.7, "indoors read {indoor}");
    assert!(
        bare < 0.5 * indoor && polarised >= 0.5 * indoor,
        "noon: {bare} read bare, {polarised} through the polariser, {indoor} indoors"
    );
    let at_the_row = sweep_fractions(&[&noon[..], &["--min-exposure-ms", "0.0654"]].concat())[0];
    assert!(at_the_row > 0.5, "noon at 65 us read {at_the_row}");
    // A low sun ahead, exposed down to the sensor's row (not over-exposed): the laminate
    // mirrors the sunlit ground and the lens's glare lifts the black cells; the polariser
    // blocks the s-polarised sheen. With the sun behind they read.
    let low = [
        "--param",
        "sun-bearing",
        "--values",
        "0,180",
        "--sun-elevation",
        "25",
        "--lighting",
        "midday-sun",
        "--min-exposure-ms",
        "0.0654",
    ];
    let bare = sweep_fractions(&low);
    let polarised = sweep_fractions(&[&low[..], &["--polarizer"]].concat());
    assert!(
        bare[0] < 0.2 && polarised[0] > bare[0] + 0.05,
        "low sun ahead: {} read bare, {} through the polariser",
        bare[0],
        polarised[0]
    );
    assert!(bare[1] > 0.5, "low sun behind read {}", bare[1]);
}

#[test]
fn issue_4_render_shutter_flags() {
    let d = temp_dir("shutter");
    let out = d.join("a.png");
    let labels = d.join("a.json");
    let o = render_cmd(
        &out,
        &[
            "--pose",
            "0,0,0",
            "--scene",
            concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/cube_cluster.toml"),
            "--turn",
            "60",
            "--seed",
            "3",
            "--labels",
            labels.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&labels).unwrap()).unwrap();
    // 60 deg/s indoors: about 4 px of motion, 7 sub-frames, all seen by every row: coarse.
    assert!(v["shot"]["subframes"].as_u64().unwrap() >= 5);
    assert_eq!(v["shot"]["coarse_subframes"], true);
    assert_eq!(v["shot"]["seed"], 3);
    assert!(v["tags"]
        .as_array()
        .unwrap()
        .iter()
        .all(|t| t["blur_px"].as_f64().unwrap() > 2.0));
    let out2 = d.join("b.png");
    fails_cleanly(
        &mut render_cmd(&out2, &["--pose", "0,0,0", "--speed", "nan"]),
        &out2,
        "--speed",
    );
    fails_cleanly(
        &mut render_cmd(&out2, &["--pose", "0,0,0", "--exposure-ms", "0"]),
        &out2,
        "--exposure-ms",
    );
    fails_cleanly(
        &mut render_cmd(&out2, &["--pose", "0,0,0", "--exposure-ms", "-5"]),
        &out2,
        "--exposure-ms",
    );
    fails_cleanly(
        &mut render_cmd(&out2, &["--pose", "0,0,0", "--exposure-ms", "500"]),
        &out2,
        "--exposure-ms",
    );
    fails_cleanly(
        &mut render_cmd(&out2, &["--pose", "0,0,0", "--turn", "1e9"]),
        &out2,
        "--turn",
    );
    for bad in ["-1", "nan"] {
        fails_cleanly(
            &mut render_cmd(&out2, &["--pose", "0,0,0", "--rolling-shutter-ms", bad]),
            &out2,
            "--rolling-shutter-ms",
        );
    }
}

/// `--exr` writes linear radiance, depth and instance ids that a real OpenEXR reader reads:
/// the `exr` crate here, and OpenEXR's own `exrheader` where it is installed (CI installs it).
#[test]
fn issue_4_exr_output() {
    use swarmcam_renderer::gpu_scene::decode_instance_id;
    let d = temp_dir("exr");
    let out = d.join("a.png");
    let exr_path = d.join("a.exr");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/cube_0_3m.toml");
    let o = render_cmd(
        &out,
        &[
            "--pose",
            "0,0,0",
            "--scene",
            scene,
            "--exr",
            exr_path.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = exr::prelude::read_all_flat_layers_from_file(&exr_path).unwrap();
    let layer = &img.layer_data[0];
    let (w, h) = (layer.size.0, layer.size.1);
    assert_eq!((w, h), (320, 240));
    let chan = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .unwrap_or_else(|| panic!("no channel {name}"))
    };
    let f32s = |name: &str| match &chan(name).sample_data {
        exr::prelude::FlatSamples::F32(v) => v.clone(),
        other => panic!("{name} is {other:?}"),
    };
    let ids = match &chan("id").sample_data {
        exr::prelude::FlatSamples::U32(v) => v.clone(),
        other => panic!("id is {other:?}"),
    };
    let (r, z) = (f32s("R"), f32s("Z"));
    assert!(r.iter().all(|v| v.is_finite() && *v >= 0.0));
    // The bottom-centre pixel sees the ground: Z there is the camera model's depth of the ground
    // point along the optical axis.
    let cam = swarmcam_core::CameraModel::swarmie();
    let px = glam::DVec2::new(160.5, 235.5);
    let ray = cam.ray(px).unwrap();
    let b = swarmcam_core::frames::base_from_camera(&cam.mount);
    let d_base = b.transform_vector3(ray);
    let t = b.translation.z / -d_base.z;
    let expected_z = t * ray.z;
    let got = z[235 * w + 160] as f64;
    assert!((got - expected_z).abs() < 0.002, "Z {got} vs {expected_z}");
    assert_eq!(
        decode_instance_id(ids[235 * w + 160]).map(|d| d.0),
        Some("ground")
    );
    // The cube fills the image centre.
    assert_eq!(decode_instance_id(ids[150 * w + 165]), Some(("cube", 0)));
    if std::process::Command::new("exrheader")
        .arg("--help")
        .output()
        .is_ok()
        || std::env::var("CI").is_ok()
    {
        let o = std::process::Command::new("exrheader")
            .arg(&exr_path)
            .output()
            .expect("exrheader (apt-get install openexr)");
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        for c in [
            "R, 32-bit floating-point",
            "Z, 32-bit floating-point",
            "id, 32-bit unsigned integer",
        ] {
            assert!(text.contains(c), "exrheader: {text}");
        }
    }
    let bad = d.join("b.png");
    fails_cleanly(
        &mut render_cmd(
            &bad,
            &[
                "--pose",
                "0,0,0",
                "--exr",
                d.join("x.tiff").to_str().unwrap(),
            ],
        ),
        &bad,
        "--exr",
    );
}

#[test]
fn issue_4_lighting_presets() {
    let d = temp_dir("lighting");
    let out = d.join("a.png");
    let labels = d.join("a.json");
    let exposure_with = |preset: &str, extra: &[&str]| {
        let args = [
            &[
                "--pose",
                "0,0,0",
                "--lighting",
                preset,
                "--labels",
                labels.to_str().unwrap(),
            ][..],
            extra,
        ]
        .concat();
        let o = render_cmd(&out, &args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&labels).unwrap()).unwrap();
        v["shot"]["exposure_s"].as_f64().unwrap()
    };
    let exposure = |preset: &str| exposure_with(preset, &[]);
    // The auto-exposure follows the light, down to its floor (fitted to Fig. 7) in the sun and
    // under an overcast sky; at the sensor's one-row floor, the overcast sky's own exposure.
    let (indoor, overcast, sun) = (
        exposure("indoor"),
        exposure("overcast"),
        exposure("midday-sun"),
    );
    let floor = swarmcam_core::sensor::WEBCAM_MIN_EXPOSURE_S;
    assert!(indoor > 0.005, "{indoor}");
    assert_eq!((overcast, sun), (floor, floor));
    let row = ["--min-exposure-ms", "0.0654"];
    let overcast_at_the_row = exposure_with("overcast", &row);
    assert!(
        overcast_at_the_row < indoor / 20.0 && overcast_at_the_row > 0.0654e-3,
        "{overcast_at_the_row}"
    );
    let sun_at_the_row = exposure_with("midday-sun", &row);
    assert!(
        (sun_at_the_row - 0.0654e-3).abs() < 1e-12,
        "{sun_at_the_row}"
    );
    // A webcam that exposes no shorter than 1.5 ms: the sun meets that floor, indoors not.
    let slow = ["--min-exposure-ms", "1.5"];
    assert_eq!(exposure_with("midday-sun", &slow), 0.0015);
    assert_eq!(exposure_with("indoor", &slow), indoor);
    let bad = d.join("b.png");
    for v in ["0.01", "nan", "40"] {
        fails_cleanly(
            &mut render_cmd(&bad, &["--pose", "0,0,0", "--min-exposure-ms", v]),
            &bad,
            "--min-exposure-ms",
        );
    }
    fails_cleanly(
        &mut render_cmd(&bad, &["--pose", "0,0,0", "--lighting", "dusk"]),
        &bad,
        "dusk",
    );
    fails_cleanly(
        &mut render_cmd(&bad, &["--pose", "0,0,0", "--sun-elevation", "100"]),
        &bad,
        "100",
    );
    fails_cleanly(
        &mut render_cmd(&bad, &["--pose", "0,0,0", "--sun-lux", "-1"]),
        &bad,
        "-1",
    );
}
