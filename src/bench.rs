//! `swarmcam bench`: frame rates of the full pipeline, printed as a table or JSON.

use std::time::Instant;

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use swarmcam_core::scene::rover_start_poses;
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, Renderer};

/// Arguments of `swarmcam bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Frames timed per case, after warm-up.
    #[arg(long, default_value_t = 300)]
    frames: u32,
    /// Use the Vulkan adapter whose name contains this (also SWARMCAM_ADAPTER).
    #[arg(long, value_name = "NAME")]
    adapter: Option<String>,
}

#[derive(Serialize)]
struct Case {
    name: &'static str,
    frames: u32,
    frames_per_s: f64,
    ms_per_frame: f64,
}

#[derive(Serialize)]
struct Report {
    adapter: String,
    cases: Vec<Case>,
    peak_rss_mb: Option<f64>,
}

/// Peak resident memory of this process (Linux `VmHWM`).
fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Runs the benchmark cases.
pub fn run(args: &BenchArgs) -> Result<()> {
    let gpu = Gpu::new(args.adapter.as_deref())?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let scene = Scene::default_arena();
    let gpu_scene = renderer.upload_scene(&scene)?;
    let target = renderer.target(&CameraModel::swarmie())?;
    // A drive round the start circle: every frame a different view of the default arena.
    let start = rover_start_poses(3)[0];
    let pose = |i: u32| Pose2 {
        heading_rad: start.heading_rad + i as f64 * 0.01,
        ..start
    };
    // Warm-up: llvmpipe compiles shaders on first use.
    for i in 0..10 {
        renderer.render(&gpu_scene, &target, &pose(i))?;
    }
    let t0 = Instant::now();
    for i in 0..args.frames {
        let frame = renderer.render(&gpu_scene, &target, &pose(i))?;
        std::hint::black_box(&frame);
    }
    let s = t0.elapsed().as_secs_f64();
    let report = Report {
        adapter: renderer.adapter_name().to_string(),
        cases: vec![Case {
            name: "still",
            frames: args.frames,
            frames_per_s: args.frames as f64 / s,
            ms_per_frame: 1e3 * s / args.frames as f64,
        }],
        peak_rss_mb: peak_rss_mb(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("adapter: {}", report.adapter);
        println!(
            "{:<10} {:>8} {:>12} {:>12}",
            "case", "frames", "frames/s", "ms/frame"
        );
        for c in &report.cases {
            println!(
                "{:<10} {:>8} {:>12.1} {:>12.3}",
                c.name, c.frames, c.frames_per_s, c.ms_per_frame
            );
        }
        if let Some(m) = report.peak_rss_mb {
            println!("peak memory: {m:.0} MB");
        }
    }
    Ok(())
}
