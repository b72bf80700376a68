//! Any detector scored against swarmcam's labels (issue 42): `swarmcam score` on the labels
//! themselves, on the detection core's own output against the sweep's counts, on perturbed
//! detections, its requirements, and bad input.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::{json, Value};

use crate::cli::fails_cleanly;
use crate::common::{run_ok, swarmcam};

/// A sweep's frames (`turn` 0 and 60 deg/s, 6 frames each) with their labels, made once, and
/// the sweep's own JSON.
fn sweep_frames() -> &'static (PathBuf, Value) {
    static FRAMES: OnceLock<(PathBuf, Value)> = OnceLock::new();
    FRAMES.get_or_init(|| {
        let dir = crate::common::temp_dir("detectors", "sweep").join("frames");
        let out = run_ok(
            swarmcam()
                .args(["sweep", "--param", "turn", "--values", "0,60"])
                .args(["--frames", "6", "--json", "--frames-out"])
                .arg(&dir),
        );
        (dir, serde_json::from_str(&out).unwrap())
    })
}

/// Where a test writes its detection files: beside the frames.
fn work_dir() -> PathBuf {
    sweep_frames().0.parent().unwrap().to_path_buf()
}

/// The files of `dir` ending in `.EXT`, in name order.
fn files_ending(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    paths.sort();
    paths
}

/// Every label file of a sweep's frames, parsed, in name order.
fn label_files(dir: &Path) -> Vec<Value> {
    files_ending(dir, "json")
        .iter()
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
        .collect()
}

/// Detection lines made from each label file's tags by `each` (`None` drops the tag).
fn detections_from_labels(dir: &Path, each: impl Fn(&Value, &Value) -> Option<Value>) -> String {
    let mut lines = String::new();
    for f in label_files(dir) {
        for t in f["tags"].as_array().unwrap() {
            if let Some(d) = each(&f, t) {
                lines.push_str(&d.to_string());
                lines.push('\n');
            }
        }
    }
    lines
}

/// A detection of `t`, the label's own, in `f`'s image.
fn exact(f: &Value, t: &Value) -> Value {
    json!({
        "image": f["frame"]["image"],
        "id": t["id"],
        "corners_px": t["corners_px"],
        "pose_camera": {"R": t["pose_camera"]["R"], "t_m": t["pose_camera"]["t_m"]},
    })
}

/// `swarmcam score --json` of these detection lines (named `d`) with `extra` flags.
fn score(lines: &str, name: &str, extra: &[&str]) -> Value {
    let (dir, _) = sweep_frames();
    let file = work_dir().join(format!("{name}.jsonl"));
    std::fs::write(&file, lines).unwrap();
    let out = run_ok(
        swarmcam()
            .args(["score", "--json", "--labels"])
            .arg(dir)
            .arg("--detections")
            .arg(format!("d={}", file.display()))
            .args(extra),
    );
    serde_json::from_str(&out).unwrap()
}

fn summary(report: &Value) -> &Value {
    &report["detectors"][0]["summary"]
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn issue_42_the_labels_themselves_score_perfectly_in_either_pixel_convention() {
    let (dir, _) = sweep_frames();
    let s = score(
        &detections_from_labels(dir, |f, t| Some(exact(f, t))),
        "labels",
        &[],
    );
    let m = summary(&s);
    assert!(m["labelled"].as_u64().unwrap() > 50, "{m}");
    assert_eq!(m["found"], m["labelled"]);
    assert_eq!(f(&m["recall"]), 1.0);
    assert_eq!(
        (f(&m["corner_rmse_px"]), f(&m["false_per_frame"])),
        (0.0, 0.0)
    );
    assert_eq!(
        (m["wrong_ids"].as_u64(), m["duplicates"].as_u64()),
        (Some(0), Some(0))
    );
    assert_eq!(f(&m["translation_error_m"]["mean"]), 0.0);
    assert!(f(&m["rotation_error_deg"]["p95"]) < 1e-6, "{m}");
    // OpenCV's convention: corners 0.5 px up and left, the pose as a Rodrigues vector.
    let opencv = detections_from_labels(dir, |f, t| {
        let c: Vec<Value> = t["corners_px"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| json!([f64_at(p, 0) - 0.5, f64_at(p, 1) - 0.5]))
            .collect();
        Some(json!({
            "image": format!("/somewhere/else/{}", f["frame"]["image"].as_str().unwrap()),
            "id": t["id"], "corners_px": c, "family": "tag36h11", "score": 0.9,
            "pose_camera": {"rvec": t["pose_camera"]["rvec"], "t_m": t["pose_camera"]["t_m"]},
        }))
    });
    let s = score(&opencv, "opencv", &["--pixel-centre", "0"]);
    let m = summary(&s);
    assert_eq!(f(&m["recall"]), 1.0);
    assert!(f(&m["corner_rmse_px"]) < 1e-9, "{m}");
    assert!(f(&m["rotation_error_deg"]["p95"]) < 1e-4, "{m}");
    // Without the flag the same corners are half a pixel off in each axis.
    let m = summary(&score(&opencv, "opencv", &[])).clone();
    assert!(
        (f(&m["corner_rmse_px"]) - 0.5f64.hypot(0.5)).abs() < 1e-9,
        "{m}"
    );
}

fn f64_at(p: &Value, k: usize) -> f64 {
    f(&p[k])
}

#[test]
fn issue_42_the_detection_cores_output_scores_as_the_sweep_counted_it() {
    let (dir, sweep) = sweep_frames();
    let pngs = files_ending(dir, "png");
    assert_eq!(pngs.len(), 12);
    let lines = run_ok(swarmcam().args(["detect", "--jsonl"]).args(&pngs));
    let s = score(&lines, "core", &[]);
    let by_value = Value::Array(value_bins(&s));
    assert_eq!(s["swept"], "turn");
    for (point, bin) in sweep["points"]
        .as_array()
        .unwrap()
        .iter()
        .zip(by_value.as_array().unwrap())
    {
        assert_eq!(point["value"], bin["lo"], "{bin}");
        assert_eq!(point["labelled"], bin["labelled"], "{point} {bin}");
        assert_eq!(point["detected"], bin["found"], "{point} {bin}");
    }
    // Turning reads fewer tags: the figure that makes this a benchmark.
    let found: Vec<u64> = by_value
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["found"].as_u64().unwrap())
        .collect();
    assert!(found[1] < found[0], "{found:?}");
    // Its corners are the library's: well under a pixel from the labels' on the tags found.
    assert!(f(&summary(&s)["corner_rmse_px"]) < 1.0, "{}", summary(&s));
}

#[test]
fn issue_42_perturbed_detections_move_each_figure_by_what_they_must() {
    let (dir, _) = sweep_frames();
    let labelled = |t: &Value| {
        let c: Vec<(f64, f64)> = t["corners_px"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (f64_at(p, 0), f64_at(p, 1)))
            .collect();
        let side = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
        f(&t["visible_fraction"]) == 1.0 && side(c[0], c[1]).min(side(c[0], c[3])) >= 10.0
    };
    let shifted = detections_from_labels(dir, |fr, t| {
        let mut d = exact(fr, t);
        let c: Vec<Value> = t["corners_px"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| json!([f64_at(p, 0) + 1.0, f64_at(p, 1)]))
            .collect();
        d["corners_px"] = json!(c);
        Some(d)
    });
    let m = summary(&score(&shifted, "shifted", &[])).clone();
    assert_eq!(f(&m["recall"]), 1.0);
    assert!((f(&m["corner_rmse_px"]) - 1.0).abs() < 1e-9, "{m}");
    // Every id one on: every detection lies on its tag with the wrong id, none is found.
    let swapped = detections_from_labels(dir, |fr, t| {
        let mut d = exact(fr, t);
        d["id"] = json!((t["id"].as_u64().unwrap() + 1) % 587);
        Some(d)
    });
    let m = summary(&score(&swapped, "swapped", &[])).clone();
    assert_eq!((f(&m["recall"]), m["found"].as_u64()), (0.0, Some(0)));
    assert_eq!(m["wrong_ids"], m["detections"]);
    // Every other labelled tag dropped, and one invented a frame where no tag is.
    let n = std::cell::Cell::new(0);
    let mut lines = detections_from_labels(dir, |fr, t| {
        if labelled(t) {
            n.set(n.get() + 1);
            if n.get() % 2 == 0 {
                return None;
            }
        }
        Some(exact(fr, t))
    });
    let files = label_files(dir);
    for fr in &files {
        let far = fr["tags"]
            .as_array()
            .unwrap()
            .iter()
            .all(|t| f(&t["center_px"][0]) > 20.0 || f(&t["center_px"][1]) > 20.0);
        assert!(far, "a tag in the corner where the invented one goes");
        let d = json!({"image": fr["frame"]["image"], "id": 3, "corners_px": [[2, 8], [8, 8], [8, 2], [2, 2]]});
        lines.push_str(&format!("{d}\n"));
    }
    let m = summary(&score(&lines, "dropped", &[])).clone();
    let kept = m["labelled"].as_u64().unwrap().div_ceil(2);
    assert_eq!(m["labelled"].as_u64().unwrap(), n.get());
    assert_eq!(m["found"].as_u64().unwrap(), kept);
    assert_eq!(f(&m["false_per_frame"]), 1.0);
    assert_eq!(m["false_detections"].as_u64().unwrap(), files.len() as u64);
}

#[test]
fn issue_42_requirements_gate_with_a_line_for_each_one_unmet() {
    let (dir, _) = sweep_frames();
    let file = work_dir().join("gate.jsonl");
    std::fs::write(&file, detections_from_labels(dir, |f, t| Some(exact(f, t)))).unwrap();
    let mut ok = swarmcam();
    ok.args(["score", "--labels"])
        .arg(dir)
        .arg("--detections")
        .arg(&file);
    ok.args([
        "--require",
        "recall>=0.99",
        "--require",
        "recall[blur_px<2]>=0.95",
    ]);
    ok.args([
        "--require",
        "corner_rmse_px<=0.5",
        "--require",
        "false_per_frame<=0",
    ]);
    let table = run_ok(&mut ok);
    assert!(table.contains("met   recall[blur_px<2]>=0.95"), "{table}");
    let o = swarmcam()
        .args(["score", "--labels"])
        .arg(dir)
        .arg("--detections")
        .arg(&file)
        .args([
            "--require",
            "recall>1",
            "--require",
            "recall[distance_m>9]>=0",
            "--require",
            "recall>=0.5",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("recall>1 (gate: 1.0000)"), "{err}");
    assert!(
        err.contains("recall[distance_m>9]>=0 (gate: nothing to measure)"),
        "{err}"
    );
    assert!(!err.contains("recall>=0.5"), "{err}");
}

/// `swarmcam score --labels LABELS --detections FILE --plot PLOT`.
fn score_cmd(labels: &Path, file: &Path, plot: &Path) -> std::process::Command {
    let mut c = swarmcam();
    c.args(["score", "--labels"])
        .arg(labels)
        .arg("--detections")
        .arg(file);
    c.arg("--plot").arg(plot);
    c
}

#[test]
fn issue_42_bad_detection_files_and_requirements_get_one_line_each() {
    let (dir, _) = sweep_frames();
    let d = crate::common::temp_dir("detectors", "bad");
    let plot = d.join("plot.png");
    let image = label_files(dir)[0]["frame"]["image"]
        .as_str()
        .unwrap()
        .to_string();
    let good =
        format!(r#"{{"image": "{image}", "id": 0, "corners_px": [[1,2],[3,4],[5,6],[7,8]]}}"#);
    for (name, text, says) in [
        ("not-json", format!("{good}\nnot json\n"), "line 2:"),
        (
            "no-id",
            format!(r#"{{"image": "{image}", "corners_px": [[1,2],[3,4],[5,6],[7,8]]}}"#),
            "missing field `id`",
        ),
        (
            "three-corners",
            format!(r#"{{"image": "{image}", "id": 1, "corners_px": [[1,2],[3,4],[5,6]]}}"#),
            "`corners_px`",
        ),
        (
            "text-corner",
            format!(
                r#"{{"image": "{image}", "id": 1, "corners_px": [[1,2],[3,"x"],[5,6],[7,8]]}}"#
            ),
            "`corners_px[1][1]`",
        ),
        (
            "unknown-image",
            r#"{"image": "nowhere.png", "id": 1, "corners_px": [[1,2],[3,4],[5,6],[7,8]]}"#
                .to_string(),
            "\"nowhere.png\" is not a labelled frame",
        ),
        (
            "no-frame",
            r#"{"id": 1, "corners_px": [[1,2],[3,4],[5,6],[7,8]]}"#.to_string(),
            "no `image` or `frame`",
        ),
        (
            "bad-frame",
            r#"{"frame": 999, "id": 1, "corners_px": [[1,2],[3,4],[5,6],[7,8]]}"#.to_string(),
            "`frame` 999",
        ),
        (
            "no-rotation",
            format!(
                r#"{{"image": "{image}", "id": 1, "corners_px": [[1,2],[3,4],[5,6],[7,8]], "pose_camera": {{"t_m": [0,0,1]}}}}"#
            ),
            "give `R`",
        ),
        (
            "not-a-rotation",
            format!(
                r#"{{"image": "{image}", "id": 1, "corners_px": [[1,2],[3,4],[5,6],[7,8]], "pose_camera": {{"R": [[2,0,0],[0,1,0],[0,0,1]], "t_m": [0,0,1]}}}}"#
            ),
            "not a rotation",
        ),
        (
            "negative-id",
            format!(r#"{{"image": "{image}", "id": -1, "corners_px": [[1,2],[3,4],[5,6],[7,8]]}}"#),
            "`id`",
        ),
    ] {
        let file = d.join(format!("{name}.jsonl"));
        std::fs::write(&file, text).unwrap();
        let mut c = score_cmd(dir, &file, &plot);
        fails_cleanly(&mut c, &plot, says);
        let o = c.output().unwrap();
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(&file.display().to_string()),
            "{name}"
        );
    }
    let file = d.join("good.jsonl");
    std::fs::write(&file, &good).unwrap();
    for (flags, says) in [
        (vec!["--require", "recal>=1"], "unknown metric `recal`"),
        (
            vec!["--require", "recall[blur<2]>=1"],
            "unknown quantity `blur`",
        ),
        (vec!["--require", "recall"], "no comparison"),
        (vec!["--pixel-centre", "0.3"], "--pixel-centre 0.3"),
        (
            vec!["--min-visible-fraction", "2"],
            "--min-visible-fraction 2",
        ),
    ] {
        fails_cleanly(score_cmd(dir, &file, &plot).args(&flags), &plot, says);
    }
    // A folder without labels, and a JSON file that is not one.
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let mut c = score_cmd(&empty, &file, &plot);
    fails_cleanly(&mut c, &plot, "no label files");
    std::fs::write(empty.join("other.json"), "{\"a\": 1}").unwrap();
    fails_cleanly(&mut c, &plot, "other.json: not a label file");
}

/// The bins by swept value of `swarmcam score --json` on these labels and detections.
fn score_by_value(labels: &Path, detections: &Path) -> Vec<Value> {
    let out = run_ok(
        swarmcam()
            .args(["score", "--json", "--labels"])
            .arg(labels)
            .arg("--detections")
            .arg(detections),
    );
    value_bins(&serde_json::from_str(&out).unwrap())
}

/// The first detector's bins by swept value in a score report.
fn value_bins(report: &Value) -> Vec<Value> {
    let quantities = report["detectors"][0]["bins"].as_array().unwrap();
    let q = quantities
        .iter()
        .find(|q| q["quantity"] == "value")
        .unwrap();
    q["bins"].as_array().unwrap().clone()
}

/// The other detector's point at each value of `swarmcam sweep --json ARGS`.
fn sweep_external(args: &[&str], out: Option<&Path>) -> Vec<Value> {
    let mut c = swarmcam();
    c.args([
        "sweep", "--param", "turn", "--values", "0,60", "--frames", "4", "--json",
    ])
    .args(args);
    if let Some(dir) = out {
        c.arg("--frames-out").arg(dir);
    }
    let v: Value = serde_json::from_str(&run_ok(&mut c)).unwrap();
    v["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["external"].clone())
        .collect()
}

/// Issue 42, item 2: pupil-apriltags (the C AprilTag library behind Python) run as the sweep
/// goes, once as a long-running process and once a frame, reads what its offline output fed
/// to `score` says it reads, value by value.
#[test]
fn issue_42_a_python_detector_as_the_sweep_goes_scores_as_its_offline_output() {
    let python = crate::common::reference_python();
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("python/examples/pupil_apriltags_detector.py");
    let base = crate::common::temp_dir("detectors", "pupil");
    let frames = base.join("frames");
    let cmd = format!("'{}' '{}'", python.display(), script.display());
    let served = sweep_external(
        &[
            "--detector-cmd",
            &format!("{cmd} --serve"),
            "--detector-name",
            "pupil",
        ],
        Some(&frames),
    );
    let once = sweep_external(&["--detector-cmd", &format!("{cmd} {{image}}")], None);
    let pngs = files_ending(&frames, "png");
    let o = std::process::Command::new(&python)
        .arg(&script)
        .args(&pngs)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let offline = base.join("pupil.jsonl");
    std::fs::write(&offline, &o.stdout).unwrap();
    let bins = score_by_value(&frames, &offline);
    assert_eq!(bins.len(), 2);
    for ((s, o), b) in served.iter().zip(&once).zip(&bins) {
        assert_eq!(s["name"], "pupil");
        assert_eq!(o["name"], "command");
        assert_eq!(s["detected"], b["found"], "{s} {b}");
        assert_eq!(o["detected"], b["found"], "{o} {b}");
        let (cs, cb) = (f(&s["corner_rmse_px"]), f(&b["corner_rmse_px"]));
        assert!((cs - cb).abs() < 1e-9, "{cs} {cb}");
        assert_eq!(s["false_per_frame"], o["false_per_frame"]);
    }
    // It reads tags, and fewer turning.
    let found: Vec<u64> = bins.iter().map(|b| b["found"].as_u64().unwrap()).collect();
    assert!(found[0] > 0 && found[1] < found[0], "{found:?}");
}

/// A detector command that fails, replies badly or dies: one line naming the command.
#[test]
fn issue_42_a_failing_detector_command_gets_one_line() {
    let d = crate::common::temp_dir("detectors", "bad-cmd");
    let plot = d.join("sweep.png");
    for (cmd, says) in [
        ("false {image}", "exited"),
        ("echo not-json {image}", "output line 1"),
        ("echo '{\"id\": 1}' {image}", "missing field `corners_px`"),
        ("read line; echo '{}'", "not a JSON array of detections"),
        ("echo oops >&2; exit 3", "oops"),
        ("", "empty"),
    ] {
        let mut c = swarmcam();
        c.args([
            "sweep",
            "--param",
            "turn",
            "--values",
            "0",
            "--frames",
            "1",
            "--detector-cmd",
            cmd,
        ]);
        c.arg("--plot").arg(&plot);
        fails_cleanly(&mut c, &plot, says);
    }
}

/// `--plot`: a panel for each quantity with more than one bin (here blur, distance, size,
/// visible fraction and the swept value: five, in three rows of two), a curve a detector in
/// its colour, and the same JSON with and without it.
#[test]
fn issue_42_the_plot_has_a_panel_a_quantity_and_a_curve_a_detector() {
    let (dir, _) = sweep_frames();
    let exact_file = work_dir().join("plot-exact.jsonl");
    std::fs::write(
        &exact_file,
        detections_from_labels(dir, |f, t| Some(exact(f, t))),
    )
    .unwrap();
    let half = work_dir().join("plot-half.jsonl");
    let n = std::cell::Cell::new(0);
    std::fs::write(
        &half,
        detections_from_labels(dir, |f, t| {
            n.set(n.get() + 1);
            (n.get() % 2 == 0).then(|| exact(f, t))
        }),
    )
    .unwrap();
    let plot = work_dir().join("recall.png");
    let mut c = swarmcam();
    c.args(["score", "--json", "--labels"]).arg(dir);
    c.arg("--detections")
        .arg(format!("all={}", exact_file.display()));
    c.arg("--detections")
        .arg(format!("half={}", half.display()));
    let without: Value = serde_json::from_str(&run_ok(&mut c)).unwrap();
    let with: Value = serde_json::from_str(&run_ok(c.arg("--plot").arg(&plot))).unwrap();
    assert_eq!(with, without);
    let img = image::open(&plot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1040, 1020));
    let has = |rgb: [u8; 3]| img.pixels().filter(|p| p.0 == rgb).count();
    assert!(has([30, 90, 220]) > 500, "no curve of the first detector");
    assert!(has([220, 30, 30]) > 500, "no curve of the second detector");
    let names: Vec<&str> = without["detectors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["all", "half"]);
}
