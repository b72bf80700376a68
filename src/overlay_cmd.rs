//! `swarmcam overlay`: a frame's labels drawn on its image.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use swarmcam_app::files;
use swarmcam_app::overlay::{self, OverlayStyle};

use crate::args::check_extension;

/// Arguments of `swarmcam overlay`, and the drawing options `render --overlay` shares.
#[derive(Args)]
pub struct OverlayArgs {
    /// The frame's image (PNG or JPEG).
    image: PathBuf,
    /// Its labels: the JSON of `render --labels`, or a dataset's `labels/frame_NNNNNN.json`.
    labels: PathBuf,
    /// Output PNG.
    #[arg(long, value_name = "FILE.png")]
    out: PathBuf,
    #[command(flatten)]
    style: StyleArgs,
}

/// How an overlay is drawn.
#[derive(Args)]
pub struct StyleArgs {
    /// Output pixels per image pixel (nearest-neighbour, 1 to 8): a label at image point p is
    /// drawn at p times this.
    #[arg(long, value_name = "N", default_value_t = 2,
          value_parser = clap::value_parser!(u32).range(1..=swarmcam_app::overlay::MAX_SCALE as i64))]
    pub overlay_scale: u32,
    /// Leave out the legend band below the image.
    #[arg(long)]
    pub no_legend: bool,
}

impl StyleArgs {
    /// The style these options ask for.
    pub fn style(&self) -> OverlayStyle {
        OverlayStyle {
            scale: self.overlay_scale,
            legend: !self.no_legend,
        }
    }
}

/// Runs `swarmcam overlay`.
pub fn run(args: &OverlayArgs) -> Result<()> {
    check_extension(&args.out, "png", "--out")?;
    let img = overlay::overlay_files(&args.image, &args.labels, args.style.style())?;
    files::write_all_or_nothing(&[(args.out.clone(), files::encode_png(&img)?)])?;
    Ok(())
}

/// Arguments of `swarmcam contact-sheet`.
#[derive(Args)]
pub struct ContactSheetArgs {
    /// Output PNG; beside it the same name with `.json` (every panel's conditions and read
    /// count) and a folder of its stem with each panel's frame and labels.
    #[arg(long, value_name = "FILE.png", default_value = "contact-sheet.png")]
    out: PathBuf,
    #[command(flatten)]
    gpu: crate::args::GpuArgs,
}

/// Runs `swarmcam contact-sheet`: a line a panel, then the sheet's path.
pub fn contact_sheet(args: &ContactSheetArgs) -> Result<()> {
    check_extension(&args.out, "png", "--out")?;
    let index = swarmcam_app::contact_sheet::contact_sheet(&args.out, args.gpu.adapter.as_deref())?;
    for p in &index.panels {
        crate::say!(
            "{:<22} {:>8.2} ms  blur {:>5.1} px  {:>2} of {:>2} tags read  ({})",
            p.name,
            p.exposure_ms,
            p.blur_px,
            p.read,
            p.tags,
            p.title
        );
    }
    crate::say!("contact sheet: {}", args.out.display());
    Ok(())
}
