//! `swarmcam validate-projection`: the report's camera equations against rendered ground
//! truth, and the mapping models end to end ([`swarmcam_app::validate`]).

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use clap::Args;

use swarmcam_app::files;
use swarmcam_app::validate::{Validation, CAMERA_TARGET_M, CAMERA_TARGET_RANGE_M};
use swarmcam_core::validate::{self, ErrorStats};
use swarmcam_core::CameraModel;
use swarmcam_renderer::{assets, Gpu, Renderer};

use crate::args::GpuArgs;

/// Arguments of `swarmcam validate-projection`.
#[derive(Args)]
pub struct ValidateArgs {
    /// Camera preset or ROS camera_info file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Write validate.json and the error heat maps (paper_error.png, fitted_error.png) here.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// Runs the validation.
pub fn run(args: &ValidateArgs) -> Result<()> {
    let cam = CameraModel::from_name_or_file(&args.camera)?;
    let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let v = Validation::run(&renderer, &cam)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| anyhow!("--out {}: cannot create the folder: {e}", dir.display()))?;
        let mut json_text = serde_json::to_vec_pretty(&v.report)?;
        json_text.push(b'\n');
        let mut out: Vec<(PathBuf, Vec<u8>)> = v
            .error_maps()?
            .into_iter()
            .map(|(name, png)| (dir.join(name), png))
            .collect();
        out.push((dir.join("validate.json"), json_text));
        files::write_all_or_nothing(&out)?;
    }
    if args.json {
        crate::say!("{}", serde_json::to_string_pretty(&v.report)?);
    } else {
        crate::say!("camera {} on {}", cam.name, renderer.adapter_name());
        let line = |name: &str, s: &ErrorStats| {
            crate::say!(
                "{name:<28} mean {:.4} m  p95 {:.4} m  max {:.4} m  ({:.1} % of range at p95)",
                s.mean_m,
                s.p95_m,
                s.max_m,
                100.0 * s.p95_fraction
            )
        };
        line("paper model (eq. 9-12)", &v.paper);
        let f = &v.fitted_model;
        line(
            &format!(
                "fitted ({:.2}, {:.4}, {:.4})",
                f.phi_min_deg, f.res_v_deg, f.res_h_deg
            ),
            &v.fitted,
        );
        line("camera model", &v.camera);
        for i in validate::report_inconsistencies() {
            crate::say!(
                "eq. {}: printed formula gives {:.3}, report says {}, intended {:.3}: {}",
                i.equation,
                i.printed_formula_gives,
                i.report_states,
                i.intended_gives,
                i.note
            );
        }
        crate::say!("end to end (world error of detected tags, by distance):");
        for b in v.report["end_to_end"]["bands"]
            .as_array()
            .into_iter()
            .flatten()
        {
            crate::say!(
                "  {}-{} m: {} tags; max error: paper {:.4} m, camera {:.4} m, tag-pose {:.4} m",
                b["band_m"][0],
                b["band_m"][1],
                b["tags"],
                b["paper"]["max_m"].as_f64().unwrap_or(f64::NAN),
                b["camera"]["max_m"].as_f64().unwrap_or(f64::NAN),
                b["tag_pose"]["max_m"].as_f64().unwrap_or(f64::NAN)
            );
        }
        crate::say!(
            "camera model within {} m up to {} m: {}",
            CAMERA_TARGET_M,
            CAMERA_TARGET_RANGE_M,
            v.camera_within_target
        );
    }
    Ok(())
}
