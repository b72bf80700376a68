//! `swarmcam score`: a detector's output against a dataset's or a sweep's labels
//! ([`swarmcam_app::score`]), with requirements that gate CI.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use swarmcam_app::score::{self, DetectorOutput, Score};
use swarmcam_core::score::{Positives, Requirement};

use crate::args::check_extension;

/// Arguments of `swarmcam score`.
#[derive(Args)]
pub struct ScoreArgs {
    /// The labels: a dataset's folder (its `labels/`), or a sweep's `--frames-out`.
    #[arg(long, value_name = "DIR")]
    labels: PathBuf,
    /// A detector's detections, JSON lines (docs/detectors.md), as `NAME=FILE` or `FILE`
    /// (named by its stem); repeat to compare several detectors.
    #[arg(long, value_name = "[NAME=]FILE", required = true)]
    detections: Vec<String>,
    /// Where the detectors put pixel centres: 0.5 (the C AprilTag library's, the labels') or
    /// 0 (OpenCV's: its corners are moved by +0.5 px before scoring).
    #[arg(long, value_name = "0|0.5", default_value_t = 0.5)]
    pixel_centre: f64,
    /// Print the report as JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Plot recall against each binned quantity, one curve a detector.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// A requirement every detector must meet, such as `recall>=0.8`,
    /// `recall[blur_px<2]>=0.95`, `corner_rmse_px<=0.5`, `false_per_frame<=0.1`; repeat for
    /// several. The command exits 1 naming each unmet one.
    #[arg(long, value_name = "EXPR")]
    require: Vec<String>,
    /// The shortest side, pixels, of a tag that is scored (the sweep's 10).
    #[arg(long, value_name = "PX", default_value_t = swarmcam_core::labels::MIN_LABELLED_SIDE_PX)]
    min_side_px: f64,
    /// The least visible fraction of a tag that is scored (the sweep's 1: wholly in view).
    #[arg(long, value_name = "F", default_value_t = 1.0)]
    min_visible_fraction: f64,
}

/// Runs `swarmcam score`.
pub fn run(args: &ScoreArgs) -> Result<()> {
    if let Some(p) = &args.plot {
        check_extension(p, "png", "--plot")?;
    }
    let requirements = args
        .require
        .iter()
        .map(|r| Requirement::parse(r))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let run = Score {
        labels: args.labels.clone(),
        detectors: args
            .detections
            .iter()
            .map(|d| DetectorOutput::parse(d))
            .collect(),
        pixel_centre: args.pixel_centre,
        positives: Positives {
            min_side_px: args.min_side_px,
            min_visible_fraction: args.min_visible_fraction,
        },
        requirements,
    };
    let report = run.run()?;
    if let Some(p) = &args.plot {
        score::write_plot(&report, p)?;
    }
    if args.json {
        crate::say!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        crate::say!("{}", score::table(&report).trim_end());
    }
    let unmet: Vec<String> = report
        .unmet()
        .map(|r| {
            let measured = r
                .value
                .map_or("nothing to measure".into(), |v| format!("{v:.4}"));
            format!("{} ({}: {measured})", r.requirement, r.detector)
        })
        .collect();
    if !unmet.is_empty() {
        bail!("unmet requirements: {}", unmet.join("; "));
    }
    Ok(())
}
