//! `swarmcam detector-bench`: a detector's report card on the fixed suite
//! ([`swarmcam_app::detector_bench`]).

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use swarmcam_app::detector_bench::{self, Builtin, DetectorBench, Entry};
use swarmcam_app::files;

use crate::args::{DetectorCmdArgs, GpuArgs};

/// Arguments of `swarmcam detector-bench`.
#[derive(Args)]
pub struct DetectorBenchArgs {
    /// A built-in entry: `core` (the detection core at its defaults), `core-decimate-2`
    /// (pupil-apriltags' default decimation), `core-deblur` (each frame deblurred from its
    /// known motion first), `core-blob` (read only in the blob pre-stage's candidates) or
    /// `kornia-apriltag` (the pure-Rust decoder).
    #[arg(long, value_name = "NAME", conflicts_with = "detector_cmd")]
    builtin: Option<String>,
    /// Or a detector command, as `sweep --detector-cmd` runs one.
    #[command(flatten)]
    detector: DetectorCmdArgs,
    /// The report card's folder: report.json, report.md, report.png (created).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// The suite's folder: rendered there once, reused while it holds this suite
    /// (default: OUT/suite).
    #[arg(long, value_name = "DIR")]
    suite: Option<PathBuf>,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// Runs `swarmcam detector-bench`.
pub fn run(args: &DetectorBenchArgs) -> Result<()> {
    let entry = match (&args.builtin, args.detector.command()?) {
        (Some(b), _) => Entry::Builtin(Builtin::from_name(b)?),
        (None, Some((command, name, pixel_centre))) => Entry::Command {
            command,
            name,
            pixel_centre,
        },
        (None, None) => bail!("detector-bench: give --builtin NAME or --detector-cmd CMD"),
    };
    std::fs::create_dir_all(&args.out).map_err(swarmcam_app::Error::io("create", &args.out))?;
    let bench = DetectorBench {
        entry,
        suite: args.suite.clone().unwrap_or_else(|| args.out.join("suite")),
        adapter: args.gpu.adapter.clone(),
    };
    let card = bench.run()?;
    let mut json = serde_json::to_vec_pretty(&card)?;
    json.push(b'\n');
    let md = detector_bench::markdown(&card);
    files::write_all_or_nothing(&[
        (args.out.join("report.json"), json),
        (args.out.join("report.md"), md.clone().into_bytes()),
        (args.out.join("report.png"), detector_bench::plot(&card)?),
    ])?;
    let s = &card.summary;
    crate::say!(
        "detector-bench: {} on suite v{} ({} frames, {} labelled tags): recall {:.3} (core {:.3}), {:.3} false a frame, corner RMSE {}; rendered in {:.1} s, detected in {:.2} s; report in {}",
        card.detector,
        card.suite.version,
        card.suite.frames,
        card.suite.labelled,
        s.recall.unwrap_or(0.0),
        card.reference_summary.recall.unwrap_or(0.0),
        s.false_per_frame,
        s.corner_rmse_px.map_or("-".into(), |c| format!("{c:.3} px")),
        card.render_s,
        card.detect_s,
        args.out.display()
    );
    Ok(())
}
