//! `swarmcam trial`, `sweep --by-smear` and `fit-smear` (issues 6 and 22): trials deterministic
//! for their seed, base-code rovers with the camera in the loop, the visibility model against
//! rendered frames and the camera in the loop, and the smear curve refitted to the camera.

use std::process::Command;

use serde_json::Value;

/// `swarmcam trial ARGS` fails with one line on standard error, which it returns.
fn trial_refuses(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .arg("trial")
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !o.status.success() && err.lines().count() == 1,
        "{args:?}: {err}"
    );
    err
}

/// `swarmcam trial`: deterministic for its seed, JSON with the counts, the report's table, and
/// bad values refused.
#[test]
fn issue_6_trial_command() {
    let trial = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_swarmcam"))
            .args([
                "trial",
                "--robots",
                "3",
                "--minutes",
                "3",
                "--seed",
                "5",
                "--json",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let a = trial(&["--search", "weighted", "--distribution", "power-law"]);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let b = trial(&["--search", "weighted", "--distribution", "power-law"]);
    assert_eq!(a.stdout, b.stdout);
    let v: Value = serde_json::from_slice(&a.stdout).unwrap();
    assert!(v["tags_retrieved"].as_u64().is_some() && v["tags_detected"].as_u64().is_some());
    assert!(v["tags_detected"].as_u64() >= v["tags_retrieved"].as_u64());
    let raw: Value = serde_json::from_slice(&trial(&["--magnetometer", "raw"]).stdout).unwrap();
    let cal: Value =
        serde_json::from_slice(&trial(&["--magnetometer", "calibrated"]).stdout).unwrap();
    assert!(
        raw["mean_position_error_m"].as_f64() > cal["mean_position_error_m"].as_f64(),
        "{raw} {cal}"
    );
    let report = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["trial", "--report", "--json"])
        .output()
        .unwrap();
    assert!(report.status.success());
    let rows: Value = serde_json::from_slice(&report.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    // Both behaviours, each with the report's four rows.
    assert_eq!(rows.len(), 8);
    for (k, behaviour) in ["base-code", "ideal"].into_iter().enumerate() {
        for r in &rows[4 * k..4 * k + 4] {
            assert_eq!(r["behaviour"], behaviour, "{r}");
            let f = |key: &str| r[key].as_f64().unwrap();
            assert!(f("pickups_mean") >= f("tags_retrieved_mean"), "{r}");
            assert!(f("pickup_attempts_mean") >= f("pickups_mean"), "{r}");
        }
    }
    for bad in [
        &["--search", "spiral"][..],
        &["--robots", "0"],
        &["--minutes", "nan"],
        &["--minutes", "-1"],
        &["--minutes", "1e300"],
        &["--arena-m", "-4"],
        &["--magnetometer", "gps"],
        &["--behaviour", "perfect"],
    ] {
        // Alone: `trial` above already passes --robots and --minutes.
        let err = trial_refuses(&[&["--json"][..], bad].concat());
        // The line names the flag and its value.
        let named = err.contains(bad[0]) && err.to_lowercase().contains(&bad[1].to_lowercase());
        assert!(named, "{bad:?}: {err}");
    }
}

/// Issue 22: base-code rovers (the default) with the renderer and the detector in the loop:
/// after the base code's 30 s start delay they see cubes in rendered frames, lock on, grasp
/// and carry them home; with the visibility model the same command's counts are the model's.
#[test]
fn issue_22_base_code_rovers_with_the_camera_in_the_loop() {
    let run = |extra: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
            .args(["trial", "--robots", "2", "--minutes", "1.5", "--seed", "1"])
            .args(["--json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<Value>(&o.stdout).unwrap()
    };
    let camera = run(&["--camera-in-the-loop"]);
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap();
    assert!(f(&camera, "pickups") >= 1.0, "{camera}");
    assert!(
        f(&camera, "pickup_attempts") >= f(&camera, "pickups"),
        "{camera}"
    );
    assert!(f(&camera, "tags_detected") >= 10.0, "{camera}");
    let a = &camera["activity_s"];
    assert!(
        (f(a, "waiting") - 60.0).abs() < 0.05,
        "two rovers, 30 s each: {a}"
    );
    let all: f64 = [
        "waiting",
        "searching",
        "picking_up",
        "avoiding",
        "homing",
        "dropping",
    ]
    .iter()
    .map(|k| f(a, k))
    .sum();
    assert!((all - 180.0).abs() < 0.05, "{a}");
    let model = run(&[]);
    assert!(f(&model, "pickups") >= 1.0, "{model}");
    assert!(model.get("slow_down").is_none(), "{model}");
    // The report's proposed fixes in the loop: slowing down on tag candidates (here with the
    // deblurred frames read too): frames with a candidate and no tag read slow the search,
    // each slow-down 0.4 s at most, none begun within its cooldown of the last.
    let fixed = run(&["--camera-in-the-loop", "--slow-on-blob", "--deblur"]);
    let s = &fixed["slow_down"];
    assert!(f(s, "triggers") >= 1.0 && f(s, "slowed_s") > 0.0, "{fixed}");
    assert!(f(s, "slowed_s") <= 0.4 * f(s, "triggers") + 1e-6, "{fixed}");
    assert!(f(s, "candidate_frames") >= f(s, "triggers"), "{fixed}");
    // Slowing down needs the candidate detector on rendered frames, and a base-code rover.
    for (bad, named) in [
        (&["--slow-on-blob"][..], "--camera-in-the-loop"),
        (
            &[
                "--camera-in-the-loop",
                "--slow-on-blob",
                "--behaviour",
                "ideal",
            ],
            "--slow-on-blob",
        ),
        (
            &[
                "--camera-in-the-loop",
                "--slow-on-blob",
                "--slow-cooldown-s",
                "-1",
            ],
            "--slow-cooldown-s",
        ),
        (&["--slow-cooldown-s", "1"], "--slow-on-blob"),
    ] {
        let err = trial_refuses(&[&["--minutes", "1"][..], bad].concat());
        assert!(err.contains(named), "{bad:?}: {err}");
    }
}

/// `sweep --by-smear`: the visibility model's smear (turn x exposure x smear arm) and its tags'
/// cell sizes are what the labels measure on the rendered frames, and its read chance follows
/// what the detector reads.
#[test]
fn issue_6_sweep_by_smear_follows_the_visibility_model() {
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["sweep", "--param", "turn", "--values", "0,45,60,90"])
        .args(["--frames", "8", "--by-smear", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let bins = v["by_smear"].as_array().unwrap();
    let mut tags = 0;
    for b in bins {
        let n = b["labelled"].as_u64().unwrap();
        tags += n;
        let f = |k: &str| b[k].as_f64().unwrap();
        let (cells, model_cells) = (f("mean_cells"), f("mean_model_cells"));
        assert!(
            (cells - model_cells).abs() <= 0.02 + 0.05 * cells,
            "labels {cells} cells, model {model_cells}: {b}"
        );
        let (px, model_px) = (f("mean_cell_px"), f("mean_model_cell_px"));
        assert!(
            (px - model_px).abs() <= 0.02 * px,
            "labels' cells {px} px, model's {model_px} px: {b}"
        );
        if n >= 20 {
            assert!(
                (f("fraction_read") - f("model")).abs() <= 0.2,
                "camera {} vs model {}: {b}",
                f("fraction_read"),
                f("model")
            );
        }
    }
    assert!(tags > 100, "{v}");
    let last = bins.last().unwrap();
    assert!(last["cells"][1].is_null() && last["fraction_read"].as_f64().unwrap() < 0.05);

    // Far tags (cells of under 2 px) smeared 1 to 1.6 cells read less than near ones at the
    // same smear, as the model's image blur has it: about 0.65 here, where the smear alone
    // would give 0.83.
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["sweep", "--param", "distance", "--values", "0.95,1.05"])
        .args(["--turn", "25", "--speed", "0.25", "--frames", "12"])
        .args(["--by-smear", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let (mut n, mut read, mut chance) = (0.0, 0.0, 0.0);
    for b in v["by_smear"].as_array().unwrap() {
        let lo = b["cells"][0].as_f64().unwrap();
        if (1.0..1.6).contains(&lo) {
            let k = b["labelled"].as_f64().unwrap();
            assert!(b["mean_cell_px"].as_f64().unwrap() < 2.0, "{b}");
            n += k;
            read += b["read"].as_f64().unwrap();
            chance += b["model"].as_f64().unwrap() * k;
        }
    }
    assert!(n >= 50.0, "{v}");
    let (camera, model) = (read / n, chance / n);
    assert!(
        (camera - model).abs() <= 0.1,
        "far tags: camera {camera}, model {model}: {v}"
    );
}

/// `sweep --by-smear --smear-tags` writes every side tag it counted, and `fit-smear` fits the
/// model's smear curve to them by maximum likelihood: the file holds the tags the bins count,
/// the fit is at least as likely as the model's curve, its bins are the sweep's; bad files and
/// flags are refused in one line.
#[test]
fn issue_22_fit_smear_refits_the_curve_to_the_camera() {
    let dir = crate::common::temp_dir("fit", "smear");
    let tags_path = dir.join("tags.json");
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["sweep", "--param", "turn", "--values", "0,60,90"])
        .args(["--frames", "6", "--by-smear", "--json", "--smear-tags"])
        .arg(&tags_path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sweep: Value = serde_json::from_slice(&o.stdout).unwrap();
    let file: Value = serde_json::from_slice(&std::fs::read(&tags_path).unwrap()).unwrap();
    let tags = file["tags"].as_array().unwrap();
    let bins = sweep["by_smear"].as_array().unwrap();
    let count = |k: &str| -> u64 { bins.iter().map(|b| b[k].as_u64().unwrap()).sum() };
    assert_eq!(tags.len() as u64, count("labelled"));
    let reads = tags.iter().filter(|t| t["read"].as_bool().unwrap()).count();
    assert_eq!(reads as u64, count("read"));
    assert_eq!(file["camera"], "swarmie");

    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["fit-smear", "--json"])
        .arg(&tags_path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fit: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(fit["tags"].as_u64().unwrap(), tags.len() as u64);
    let ll = |k: &str| fit[k]["log_likelihood"].as_f64().unwrap();
    assert!(ll("fitted") >= ll("model"), "{fit}");
    assert_eq!(fit["model"]["read_cells"].as_f64().unwrap(), 1.35);
    for (b, s) in fit["bins"].as_array().unwrap().iter().zip(bins) {
        assert_eq!(b["cells"], s["cells"]);
        assert_eq!(b["tags"], s["labelled"]);
        assert_eq!(b["camera"], s["fraction_read"]);
        let model = (b["model"].as_f64().unwrap() - s["model"].as_f64().unwrap()).abs();
        assert!(model < 1e-9, "{b} {s}");
    }

    // Bad files: one line naming the file (and the row), non-zero.
    let not_tags = dir.join("points.json");
    std::fs::write(&not_tags, br#"{"points": []}"#).unwrap();
    let bad_row = dir.join("bad.json");
    std::fs::write(
        &bad_row,
        br#"{"tags": [{"smear_cells": 0.5, "cell_px": 0, "read": true}]}"#,
    )
    .unwrap();
    let missing = dir.join("missing.json");
    for (path, named) in [
        (&not_tags, "not a smear-tags file"),
        (&bad_row, "tags[0].cell_px"),
        (&missing, "cannot read"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
            .arg("fit-smear")
            .arg(path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.lines().count() == 1, "{err}");
        assert!(
            err.contains(named) && err.contains(&*path.to_string_lossy()),
            "{err}"
        );
    }
    // Bad flags: refused before any frame, no file written.
    let txt = dir.join("tags.txt");
    for (args, named) in [
        (
            vec!["--by-smear", "--smear-tags", txt.to_str().unwrap()],
            ".json",
        ),
        (vec!["--smear-tags", txt.to_str().unwrap()], "--by-smear"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
            .args(["sweep", "--param", "turn", "--values", "0", "--frames", "1"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.lines().count() == 1, "{err}");
        assert!(err.contains(named), "{err}");
        assert!(!txt.exists());
    }
}

/// The visibility model against the camera in the loop (`--compare-model`): of the cubes the
/// model offers with their side tag while driving straight, the renderer and the detection
/// core read about the share the model gives (about 0.93 here, tolerance over 4 standard deviations
/// of the sample), and few reads are of cubes the model does not offer. `--model-candidates`
/// writes the same candidates one by one: tallied again from the file, they give the bins.
#[test]
fn issue_6_the_visibility_model_agrees_with_the_camera() {
    let dir = std::env::temp_dir().join(format!("swarmcam-check-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let rows_file = dir.join("candidates.json");
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args([
            "trial",
            "--robots",
            "2",
            "--minutes",
            "0.5",
            "--distribution",
            "power-law",
            // The rovers' paths follow what the camera reads, so any change to the rendering
            // moves them; this seed's drive offers over 100 side tags while driving straight
            // (seed 1 offered 19 once blurred sub-frames were drawn coarse).
            "--seed",
            "3",
            "--camera-in-the-loop",
            "--compare-model",
            // The idealised rovers: the check's tallies are of their drive (base-code rovers
            // stand still for the first 30 s).
            "--behaviour",
            "ideal",
            "--json",
        ])
        .arg("--model-candidates")
        .arg(&rows_file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let check = &v["model_check"];
    let bins = check["bins"].as_array().unwrap();
    let still = bins
        .iter()
        .find(|b| b["tag"] == "side" && b["turn_degps"][0] == 0.0)
        .unwrap_or_else(|| panic!("no side tags offered while driving straight: {check}"));
    let n = still["candidates"].as_f64().unwrap();
    let (camera, model) = (
        still["camera_fraction"].as_f64().unwrap(),
        still["model_chance"].as_f64().unwrap(),
    );
    assert!(n >= 30.0, "{check}");
    let sd = (model * (1.0 - model) / n).sqrt();
    assert!(
        (camera - model).abs() <= 4.0 * sd + 0.02,
        "camera {camera} vs model {model} over {n}: {check}"
    );
    let reads = check["camera_reads"].as_f64().unwrap();
    assert!(
        check["reads_outside_model"].as_f64().unwrap() <= 0.15 * reads,
        "{check}"
    );
    // Turning on the spot at the rovers' 60 deg/s, neither reads much.
    if let Some(fast) = bins
        .iter()
        .find(|b| b["tag"] == "side" && b["turn_degps"][0] == 50.0)
    {
        assert!(fast["camera_fraction"].as_f64().unwrap() < 0.2, "{check}");
        assert!(fast["model_chance"].as_f64().unwrap() < 0.2, "{check}");
    }
    // Reads are credited by the frame's labels: the offered tag is one of the cube's tags, and
    // driving straight the side tags the camera reads are almost all the ones offered.
    for b in bins {
        let (any, offered) = (
            b["camera_fraction"].as_f64().unwrap(),
            b["camera_fraction_offered_tag"].as_f64().unwrap(),
        );
        assert!(offered <= any, "{b}");
    }
    assert!(
        still["camera_fraction_offered_tag"].as_f64().unwrap() >= camera - 0.05,
        "{check}"
    );
    let file: Value = serde_json::from_slice(&std::fs::read(&rows_file).unwrap()).unwrap();
    assert_eq!(file["trial"]["seed"], 3, "{}", file["trial"]);
    let rows = file["candidates"].as_array().unwrap();
    let total: f64 = bins.iter().map(|b| b["candidates"].as_f64().unwrap()).sum();
    assert_eq!(rows.len() as f64, total);
    for b in bins {
        let (lo, hi) = (
            b["turn_degps"][0].as_f64().unwrap(),
            b["turn_degps"][1].as_f64().unwrap(),
        );
        let here: Vec<&Value> = rows
            .iter()
            .filter(|r| r["tag"] == b["tag"])
            .filter(|r| (lo..hi).contains(&r["turn_degps"].as_f64().unwrap()))
            .collect();
        let n = here.len() as f64;
        assert_eq!(n, b["candidates"].as_f64().unwrap(), "{b}");
        let share = |key: &str| here.iter().filter(|r| r[key] == true).count() as f64 / n;
        let chance = here
            .iter()
            .map(|r| r["model_chance"].as_f64().unwrap())
            .sum::<f64>()
            / n;
        assert!((share("camera_read") - b["camera_fraction"].as_f64().unwrap()).abs() < 1e-9);
        assert!(
            (share("camera_read_offered") - b["camera_fraction_offered_tag"].as_f64().unwrap())
                .abs()
                < 1e-9
        );
        assert!(
            (chance - b["model_chance"].as_f64().unwrap()).abs() < 1e-9,
            "{b}"
        );
    }
    // Offered cubes lie in the view: ahead of the lens, inside its sides, on both sides.
    for r in rows {
        assert!(r["ahead_m"].as_f64().unwrap() > 0.1, "{r}");
        assert!(r["edge_margin_m"].as_f64().unwrap() >= 0.0, "{r}");
    }
    assert!(rows.iter().any(|r| r["left"] == true) && rows.iter().any(|r| r["left"] == false));
    // A file that is not JSON is refused before the trial, in one line naming the flag.
    let bad = dir.join("candidates.txt");
    let o = Command::new(env!("CARGO_BIN_EXE_swarmcam"))
        .args(["trial", "--camera-in-the-loop", "--compare-model"])
        .arg("--model-candidates")
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--model-candidates"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!bad.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 19: with the camera in the loop, a camera tick's rovers' frames are rendered ahead in
/// one submission (`Camera::look_ahead`), each used where the rover's look asks for the same
/// frame: the trial is the same, count for count, as with each frame rendered alone.
#[test]
fn issue_19_a_camera_ticks_frames_in_one_submission_change_nothing() {
    use swarmcam_app::trial::{visibility_model, CameraOptions, RenderedCamera};
    use swarmcam_sim_bridge::trial::{self, TrialConfig};
    let config = TrialConfig {
        minutes: 1.0,
        seed: 1,
        slow_on_blob: true,
        ..TrialConfig::default()
    };
    let model = visibility_model().expect("model");
    let run = |alone: bool| {
        let options = CameraOptions {
            blobs: true,
            deblur: false,
            alone,
        };
        let mut camera =
            RenderedCamera::with_options(None, config.arena_m, options).expect("camera");
        let result = trial::run(&config, &mut camera, &model).expect("trial");
        (
            serde_json::to_value(&result).expect("json"),
            camera.frames_ahead(),
        )
    };
    let (alone, none_ahead) = run(true);
    let (together, (ahead, used)) = run(false);
    assert_eq!(none_ahead, (0, 0));
    assert!(together == alone, "{together}\n{alone}");
    assert!(
        used >= 20 && used <= ahead,
        "{used} of {ahead} frames rendered ahead used"
    );
    assert!(alone["tags_detected"].as_u64() >= Some(2), "{alone}");
}
