//! `swarmcam sweep`: the sweep experiment ([`swarmcam_app::sweep`]) from the command line,
//! its table and its plot.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use swarmcam_app::detector::{DetectorCommand, ExternalDetector};
use swarmcam_app::sweep::{Param, Sweep, SweepResult};
use swarmcam_app::{files, plot};
use swarmcam_core::scene::Lighting;
use swarmcam_core::CameraModel;

use crate::args::{check_extension, parse_numbers, DetectorCmdArgs, GpuArgs};

/// Arguments of `swarmcam sweep`.
#[derive(Args)]
pub struct SweepArgs {
    /// The condition swept: `speed` (m/s), `turn` (deg/s), `exposure` (ms), `sun-elevation`
    /// (deg; the lighting's sun, or one of 100,000 lux from azimuth 135 deg) or `sun-bearing`
    /// (deg: the sun's azimuth from the rover's heading, counter-clockwise; 0 is straight ahead)
    /// or `distance` (m: every cube that far ahead of the lens, instead of 0.3 to 1.2 m) or
    /// `rolling-shutter` (ms: the read-out from the top row to the bottom; 0 is global).
    #[arg(long, value_enum)]
    param: Param,
    /// Comma-separated values of the parameter.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    values: String,
    /// Frames a value.
    #[arg(long, default_value_t = 20)]
    frames: u32,
    /// Seed of the poses, layouts and noise (each value sees the same frames).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Forward speed where it is not the swept parameter, m/s.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    speed: f64,
    /// Turn rate where it is not the swept parameter, deg/s.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    turn: f64,
    /// Exposure where it is not the swept parameter, ms (default: auto-exposure).
    #[arg(long)]
    exposure_ms: Option<f64>,
    /// The sensor's shortest exposure, ms, where its auto-exposure stops (default: its own).
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    min_exposure_ms: Option<f64>,
    /// Sun elevation where it is not the swept parameter, degrees (default: the lighting's).
    #[arg(long, allow_hyphen_values = true)]
    sun_elevation: Option<f64>,
    /// Lighting of every frame: `indoor` (default), `overcast` or `midday-sun`.
    #[arg(long, value_name = "PRESET", value_enum, default_value_t = Lighting::Indoor)]
    lighting: Lighting,
    /// Camera preset or ROS camera_info file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// A linear polariser in front of the lens.
    #[arg(long)]
    polarizer: bool,
    /// The detector's Gaussian blur before quad detection, pixels (0, the default; the base
    /// code's AprilTags port used a segmentation sigma of 0.8).
    #[arg(long, default_value_t = 0.0)]
    quad_sigma: f32,
    /// Also tally, over all values, the side tags read by how far the exposure smears them in
    /// units of their cells (the black square is 8 cells), against the trial's visibility
    /// model: each cube's side tag most squarely turned to the lens.
    #[arg(long)]
    by_smear: bool,
    /// Also run the cheap tag-candidate detector (dark square blobs inside a light margin) on
    /// every frame: the labelled and read tags it finds, and its candidates a frame.
    #[arg(long)]
    blobs: bool,
    /// Also deblur every frame from its known motion (the swept or given speed and turn, the
    /// shot's exposure) and read it again: the share read with and without deblurring.
    #[arg(long)]
    deblur: bool,
    /// With `--deblur`: the Wiener filter's noise-to-signal ratio (default: the frame's noise
    /// over a tag's contrast, plus 0.003 for what the blur model misses).
    #[arg(long, requires = "deblur", allow_negative_numbers = true)]
    deblur_nsr: Option<f64>,
    /// With `--deblur`: deblur for this multiple of the true motion (1.1: the rover's odometry
    /// reads 10 % high), to see what an error in the known motion costs.
    #[arg(
        long,
        requires = "deblur",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    deblur_motion_scale: f64,
    /// With `--by-smear`: also write every side tag it counted (its smear and cell size from
    /// its label and as the visibility model reckons them, and whether it read) as JSON, for
    /// `swarmcam fit-smear`.
    #[arg(long, value_name = "FILE.json", requires = "by_smear")]
    smear_tags: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Plot the fraction of labelled tags read against the value.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Also write every rendered frame as DIR/VALUE_FRAME.png with its labels beside it as
    /// DIR/VALUE_FRAME.json (the folder is created; `swarmcam score --labels DIR` reads them).
    #[arg(long, value_name = "DIR")]
    frames_out: Option<PathBuf>,
    /// Also run another tag detector on every frame and show its share read beside the
    /// detection core's.
    #[command(flatten)]
    detector: DetectorCmdArgs,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// Runs a sweep.
pub fn run(args: &SweepArgs) -> Result<()> {
    let values = parse_numbers("--values", &args.values)?;
    if let Some(p) = &args.plot {
        check_extension(p, "png", "--plot")?;
    }
    if let Some(p) = &args.smear_tags {
        check_extension(p, "json", "--smear-tags")?;
    }
    let sweep = Sweep {
        param: args.param,
        values,
        frames: args.frames,
        seed: args.seed,
        speed_mps: args.speed,
        turn_degps: args.turn,
        exposure_ms: args.exposure_ms,
        min_exposure_ms: args.min_exposure_ms,
        sun_elevation_deg: args.sun_elevation,
        lighting: args.lighting,
        camera: CameraModel::from_name_or_file(&args.camera)?,
        polarizer: args.polarizer,
        quad_sigma: args.quad_sigma,
        by_smear: args.by_smear,
        blobs: args.blobs,
        deblur: args.deblur,
        deblur_nsr: args.deblur_nsr,
        deblur_motion_scale: args.deblur_motion_scale,
        frames_out: args.frames_out.clone(),
    };
    let cam = &sweep.camera;
    let mut command = args
        .detector
        .command()?
        .map(|(c, name, pc)| DetectorCommand::start(&c, &name, pc))
        .transpose()?;
    let external = command.as_mut().map(|c| c as &mut dyn ExternalDetector);
    let result = sweep.run_with(args.gpu.adapter.as_deref(), external)?;
    let head = serde_json::json!({
        "param": args.param.name(),
        "camera": cam.name,
        "adapter": result.adapter,
        "seed": args.seed,
        "base": {"speed_mps": args.speed, "turn_degps": args.turn, "exposure_ms": args.exposure_ms,
            "min_exposure_ms": args.min_exposure_ms, "lighting": args.lighting.name(), "sun_elevation_deg": args.sun_elevation, "polarizer": args.polarizer},
    });
    let mut out = Vec::new();
    if let Some(p) = &args.plot {
        out.push((p.clone(), plot::sweep(args.param, &result.points)?));
    }
    if let (Some(p), Some(tags)) = (&args.smear_tags, &result.smear_tags) {
        let mut v = head.clone();
        v["tags"] = serde_json::to_value(tags)?;
        out.push((p.clone(), serde_json::to_vec_pretty(&v)?));
    }
    files::write_all_or_nothing(&out)?;
    if args.json {
        let mut v = head;
        v["points"] = serde_json::to_value(&result.points)?;
        if let Some(rows) = &result.by_smear {
            v["by_smear"] = serde_json::to_value(rows)?;
        }
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_tables(args, &result);
    }
    Ok(())
}

/// A smear bin's range as the tables print it: `LO-HI`, or `> LO` for the open last bin.
pub(crate) fn smear_range(cells: [Option<f64>; 2]) -> String {
    match cells {
        [Some(lo), Some(hi)] => format!("{lo}-{hi}"),
        [Some(lo), None] => format!("> {lo}"),
        _ => "-".into(),
    }
}

/// The sweep's tables as text: a row a value, then the blob, deblur and smear tables asked for.
fn print_tables(args: &SweepArgs, result: &SweepResult) {
    crate::say!(
        "{:>10} {:>9} {:>9} {:>9} {:>9} {:>12} {:>12}",
        args.param.name(),
        "labelled",
        "read",
        "fraction",
        "blur_px",
        "error_m",
        "exposure_ms"
    );
    for p in &result.points {
        crate::say!(
            "{:>10} {:>9} {:>9} {:>9.3} {:>9.2} {:>12} {:>12.3}",
            p.value,
            p.labelled,
            p.detected,
            p.fraction_read,
            p.mean_blur_px,
            p.mean_world_error_m
                .map(|e| format!("{e:.4}"))
                .unwrap_or_else(|| "-".into()),
            p.mean_exposure_ms
        );
    }
    if args.blobs {
        crate::say!(
            "\n{:>10} {:>15} {:>12} {:>16} {:>16}",
            args.param.name(),
            "labelled_found",
            "read_found",
            "candidates/frame",
            "false/frame"
        );
        for (p, b) in result
            .points
            .iter()
            .filter_map(|p| Some((p, p.blobs.as_ref()?)))
        {
            crate::say!(
                "{:>10} {:>15.3} {:>12.3} {:>16.2} {:>16.2}",
                p.value,
                b.fraction_labelled_found,
                b.fraction_read_found,
                b.candidates_per_frame,
                b.false_per_frame
            );
        }
    }
    if args.deblur {
        crate::say!(
            "\n{:>10} {:>9} {:>9} {:>9} {:>9} {:>9}",
            args.param.name(),
            "labelled",
            "read",
            "deblurred",
            "gained",
            "lost"
        );
        for (p, d) in result
            .points
            .iter()
            .filter_map(|p| Some((p, p.deblurred.as_ref()?)))
        {
            crate::say!(
                "{:>10} {:>9} {:>9.3} {:>9.3} {:>9} {:>9}",
                p.value,
                p.labelled,
                p.fraction_read,
                d.fraction_read,
                d.gained,
                d.lost
            );
        }
    }
    if let Some(name) = result
        .points
        .iter()
        .find_map(|p| Some(&p.external.as_ref()?.name))
    {
        crate::say!(
            "\n{:>10} {:>16} {:>9} {:>9} {:>9} {:>12} {:>12}",
            args.param.name(),
            "detector",
            "labelled",
            "read",
            "fraction",
            "false/frame",
            "corner_rmse"
        );
        for p in &result.points {
            crate::say!(
                "{:>10} {:>16} {:>9} {:>9} {:>9.3} {:>12} {:>12}",
                p.value,
                "detection core",
                p.labelled,
                p.detected,
                p.fraction_read,
                "-",
                "-"
            );
            if let Some(e) = &p.external {
                crate::say!(
                    "{:>10} {:>16} {:>9} {:>9} {:>9.3} {:>12.2} {:>12}",
                    p.value,
                    name,
                    p.labelled,
                    e.detected,
                    e.fraction_read,
                    e.false_per_frame,
                    e.corner_rmse_px
                        .map(|c| format!("{c:.3} px"))
                        .unwrap_or_else(|| "-".into())
                );
            }
        }
    }
    if let Some(rows) = &result.by_smear {
        crate::say!(
            "\n{:>11} {:>9} {:>9} {:>9} {:>9}",
            "smear_cells",
            "labelled",
            "read",
            "fraction",
            "model"
        );
        for b in rows {
            crate::say!(
                "{:>11} {:>9} {:>9} {:>9.3} {:>9.3}",
                smear_range(b.cells),
                b.labelled,
                b.read,
                b.fraction_read,
                b.model
            );
        }
    }
}
