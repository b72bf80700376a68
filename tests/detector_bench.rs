//! `swarmcam detector-bench` (issue 42, item 3): the suite rendered once and reused, the
//! detection core as an entry equal to the reference, the same core behind a command, and bad
//! input.

use std::path::PathBuf;
use std::sync::OnceLock;

use serde_json::Value;

use crate::cli::fails_cleanly;
use crate::common::{run_ok, swarmcam};

/// A report folder whose suite the tests share, with the report of the `core` entry: the
/// first run renders the suite.
fn core_report() -> &'static (PathBuf, Value) {
    static REPORT: OnceLock<(PathBuf, Value)> = OnceLock::new();
    REPORT.get_or_init(|| {
        let out = crate::common::temp_dir("detector-bench", "core");
        run_ok(
            swarmcam()
                .args(["detector-bench", "--builtin", "core", "--out"])
                .arg(&out),
        );
        let card = std::fs::read_to_string(out.join("report.json")).unwrap();
        (out, serde_json::from_str(&card).unwrap())
    })
}

#[test]
fn issue_42_the_core_as_an_entry_scores_as_the_reference_on_every_axis() {
    let (out, card) = core_report();
    let suite = &card["suite"];
    assert_eq!(suite["version"], 1);
    assert_eq!(suite["hash"].as_str().unwrap().len(), 64);
    assert!(suite["labelled"].as_u64().unwrap() >= 2000, "{suite}");
    assert!(card["render_s"].as_f64().unwrap() > 0.0);
    let axes = card["axes"].as_array().unwrap();
    let names: Vec<&str> = axes
        .iter()
        .map(|a| a["axis"]["name"].as_str().unwrap())
        .collect();
    for want in [
        "turn",
        "speed",
        "distance",
        "sun-elevation",
        "sun-elevation-polarised",
        "sun-bearing",
    ] {
        assert!(names.contains(&want), "{names:?}");
    }
    for a in axes {
        for v in a["values"].as_array().unwrap() {
            assert_eq!(v["found"], v["reference_found"], "{v}");
        }
    }
    assert_eq!(card["summary"], card["reference_summary"]);
    // Turning defeats it: the report's point.
    let turn = &axes[0]["values"];
    let recall = |k: usize| turn[k]["recall"].as_f64().unwrap();
    assert!(recall(0) > 0.5 && recall(3) < recall(0) / 3.0, "{turn}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("# Detector report card: core") && md.contains("## rolling-shutter-turning-45")
    );
    let png = image::open(out.join("report.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1320, 900));
}

#[test]
fn issue_42_the_suite_is_reused_and_a_command_entry_reads_as_the_core() {
    let (out, core) = core_report();
    let cmd_out = crate::common::temp_dir("detector-bench", "command");
    let command = format!(
        "'{}' detect --jsonl {{image}}",
        env!("CARGO_BIN_EXE_swarmcam")
    );
    let line = run_ok(
        swarmcam()
            .args([
                "detector-bench",
                "--detector-cmd",
                &command,
                "--detector-name",
                "core-by-command",
            ])
            .arg("--out")
            .arg(&cmd_out)
            .arg("--suite")
            .arg(out.join("suite")),
    );
    assert!(line.contains("rendered in 0.0 s"), "{line}");
    let card: Value =
        serde_json::from_str(&std::fs::read_to_string(cmd_out.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(card["detector"], "core-by-command");
    assert_eq!(card["suite"], core["suite"]);
    assert_eq!(card["render_s"], 0.0);
    // The same counts; the same corner error to rounding (the corners went through JSON).
    let (a, b) = (&card["summary"], &core["summary"]);
    for key in [
        "labelled",
        "found",
        "detections",
        "false_detections",
        "wrong_ids",
        "duplicates",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    let gap = |key: &str| (a[key].as_f64().unwrap() - b[key].as_f64().unwrap()).abs();
    assert!(
        gap("corner_rmse_px") < 1e-12 && gap("corner_p95_px") < 1e-12,
        "{a} {b}"
    );
    assert!(!cmd_out.join("suite").exists());
}

#[test]
fn issue_42_bad_bench_input_gets_one_line() {
    let d = crate::common::temp_dir("detector-bench", "bad");
    let out = d.join("out");
    let report = out.join("report.json");
    fails_cleanly(
        swarmcam().args(["detector-bench", "--out"]).arg(&out),
        &report,
        "give --builtin NAME or --detector-cmd CMD",
    );
    fails_cleanly(
        swarmcam()
            .args(["detector-bench", "--builtin", "sharpest", "--out"])
            .arg(&out),
        &report,
        "--builtin sharpest: use core, core-decimate-2, core-deblur",
    );
    let busy = d.join("busy");
    std::fs::create_dir_all(&busy).unwrap();
    std::fs::write(busy.join("notes.txt"), "mine").unwrap();
    fails_cleanly(
        swarmcam()
            .args(["detector-bench", "--builtin", "core", "--out"])
            .arg(&out)
            .arg("--suite")
            .arg(&busy),
        &report,
        "not a detector-bench suite",
    );
    assert!(busy.join("notes.txt").exists());
}
