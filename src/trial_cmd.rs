//! `swarmcam trial`: a swarm of rovers searching an arena (`swarmcam-sim-bridge::trial`), with
//! detection from the visibility model taken from the rendered camera, or the renderer and
//! detector in the loop ([`swarmcam_app::trial`]); `--report` runs the report's comparison.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};

use swarmcam_app::files;
use swarmcam_app::trial::{self, TrialCamera, REPORT_SEEDS};
use swarmcam_core::layout::Distribution;
use swarmcam_sim_bridge::trial::{
    Behaviour, Magnetometer, Search, TrialConfig, DEFAULT_SLOW_COOLDOWN_S,
};

use crate::args::{check_extension, GpuArgs};

/// Arguments of `swarmcam trial`.
#[derive(Args)]
pub struct TrialArgs {
    /// Rovers.
    #[arg(long, default_value_t = 3)]
    robots: usize,
    /// Simulated minutes.
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    minutes: f64,
    /// `random` (the base code's random walk) or `weighted` (the report's node-weighted search).
    #[arg(long, value_enum, default_value_t = Search::Weighted)]
    search: Search,
    /// `uniform`, `clustered` or `power-law`.
    #[arg(long, value_enum, default_value_t = Distribution::Clustered)]
    distribution: Distribution,
    /// Seed of the layout, the searches and the detection draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Arena side, metres.
    #[arg(long, default_value_t = 15.0, allow_negative_numbers = true)]
    arena_m: f64,
    /// Heading source: `ideal`, `raw` (hard-iron offset and noise) or `calibrated`.
    #[arg(long, value_enum, default_value_t = Magnetometer::Ideal)]
    magnetometer: Magnetometer,
    /// `base-code` (the Swarmathon base code's pick-up, drop-off and sonar obstacle avoidance,
    /// with its timeouts and retries, and collisions) or `ideal` (every reached cube picked up,
    /// home found at once, nothing avoided).
    #[arg(long, value_enum, default_value_t = Behaviour::BaseCode)]
    behaviour: Behaviour,
    /// Detect with the renderer and the detection core on every camera frame (slow) instead
    /// of the visibility model.
    #[arg(long)]
    camera_in_the_loop: bool,
    /// With `--camera-in-the-loop`: also run the visibility model on every camera frame and
    /// report, by tag and turn rate, how often the camera read the cubes the model offers.
    #[arg(long, requires = "camera_in_the_loop")]
    compare_model: bool,
    /// With `--compare-model`: also write every candidate the model offered, one by one (the
    /// tag, the rover's speed and turn, where the cube is in the view, the model's smear and
    /// chance, what the camera read), as JSON, for refitting the model's margins.
    #[arg(long, value_name = "FILE.json", requires = "compare_model")]
    model_candidates: Option<PathBuf>,
    /// With `--camera-in-the-loop`: base-code rovers look for tag candidates (dark square
    /// blobs) in every frame, and after one with a candidate and no tag read, slow to 0.1 m/s
    /// and stop turning while searching for 0.4 s (the report's proposed fix).
    #[arg(long, requires = "camera_in_the_loop")]
    slow_on_blob: bool,
    /// With `--slow-on-blob`: after a slow-down, ignore candidates this long, seconds (a
    /// candidate still unread at the slow speed is not blur); 0 slows down again at once.
    #[arg(long, requires = "slow_on_blob", default_value_t = DEFAULT_SLOW_COOLDOWN_S, allow_negative_numbers = true)]
    slow_cooldown_s: f64,
    /// With `--camera-in-the-loop`: also detect on every frame deblurred from the rover's
    /// known motion (`swarmcam_core::deblur`), keeping what either reads.
    #[arg(long, requires = "camera_in_the_loop")]
    deblur: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// The report's comparison: 3 rovers, 30 minutes, 10 seeds, both searches, clustered and
    /// power-law layouts, means and standard deviations beside the report's.
    #[arg(long)]
    report: bool,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// A choice's name on the command line.
fn name(v: impl ValueEnum) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

/// Runs `swarmcam trial`.
pub fn run(args: &TrialArgs) -> Result<()> {
    if args.report {
        return report(args);
    }
    let config = TrialConfig {
        robots: args.robots,
        minutes: args.minutes,
        search: args.search,
        distribution: args.distribution,
        seed: args.seed,
        arena_m: args.arena_m,
        magnetometer: args.magnetometer,
        behaviour: args.behaviour,
        slow_on_blob: args.slow_on_blob,
        slow_cooldown_s: args.slow_cooldown_s,
    };
    if let Some(p) = &args.model_candidates {
        check_extension(p, "json", "--model-candidates")?;
    }
    let camera = match (args.camera_in_the_loop, args.compare_model) {
        (false, _) => TrialCamera::Model,
        (true, false) => TrialCamera::Rendered,
        (true, true) => TrialCamera::CompareModel,
    };
    let out = trial::run(&config, camera, args.gpu.adapter.as_deref(), args.deblur)?;
    if let (Some(p), Some(rows)) = (&args.model_candidates, &out.model_candidates) {
        let v = serde_json::json!({
            "trial": {"robots": config.robots, "minutes": config.minutes,
                "search": name(args.search), "distribution": args.distribution.name(),
                "seed": config.seed, "arena_m": config.arena_m,
                "behaviour": name(args.behaviour), "magnetometer": name(args.magnetometer)},
            "candidates": rows,
        });
        files::write_all_or_nothing(&[(p.clone(), serde_json::to_vec_pretty(&v)?)])?;
    }
    if args.json {
        crate::say!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        let result = &out.result;
        crate::say!(
            "{} {} rovers, {} min, {} search, {} layout, seed {}: {} of {} cubes retrieved, {} detected; position error {:.2} m, map error {:.2} m, heading error {:.1} deg RMS",
            config.robots,
            name(args.behaviour),
            config.minutes,
            name(args.search),
            args.distribution.name(),
            config.seed,
            result.tags_retrieved,
            result.cubes,
            result.tags_detected,
            result.mean_position_error_m,
            result.mean_map_error_m,
            result.heading_error_rms_deg
        );
        if config.behaviour == Behaviour::BaseCode {
            crate::say!(
                "pick-ups: {} attempts, {} cubes picked up, {} taken for held that were not; {} dropped off the plate; {} collisions between rovers; {:.0} rover-s against cubes that would not move",
                result.pickup_attempts,
                result.pickups,
                result.false_holds,
                result.dropped_outside_home,
                result.collisions,
                result.blocked_by_cubes_s
            );
            crate::say!(
                "score: {} cubes on the home plate at the end ({} dropped there, {} pushed on by the rovers' bodies)",
                result.score,
                result.tags_retrieved,
                result.score.saturating_sub(result.tags_retrieved)
            );
            let a = &result.activity_s;
            let all = (a.waiting + a.searching + a.picking_up + a.avoiding + a.homing + a.dropping)
                .max(1e-9);
            crate::say!(
                "time: waiting {:.0} %, searching {:.0} %, picking up {:.0} %, avoiding {:.0} %, carrying home {:.0} %, dropping off {:.0} %",
                100.0 * a.waiting / all,
                100.0 * a.searching / all,
                100.0 * a.picking_up / all,
                100.0 * a.avoiding / all,
                100.0 * a.homing / all,
                100.0 * a.dropping / all
            );
        }
        if let Some(s) = &result.slow_down {
            crate::say!(
                "slow-down: {} frames with a tag candidate and no tag read; {:.0} rover-seconds driven slowed",
                s.triggers,
                s.slowed_s
            );
        }
        if let Some(c) = &out.model_check {
            crate::say!(
                "model check: {} camera frames, {} reads, {} of them of cubes the model did not offer",
                c.frames,
                c.camera_reads,
                c.reads_outside_model
            );
            crate::say!(
                "{:<5} {:>13} {:>11} {:>12} {:>9} {:>12}",
                "tag",
                "turn deg/s",
                "candidates",
                "camera read",
                "that tag",
                "model chance"
            );
            for b in &c.bins {
                crate::say!(
                    "{:<5} {:>6}-{:<6} {:>11} {:>12.2} {:>9.2} {:>12.2}",
                    b.tag,
                    b.turn_degps[0],
                    b.turn_degps[1],
                    b.candidates,
                    b.camera_fraction,
                    b.camera_fraction_offered_tag,
                    b.model_chance
                );
            }
        }
    }
    Ok(())
}

/// The report's comparison table.
fn report(args: &TrialArgs) -> Result<()> {
    let rows = trial::report(args.seed, args.magnetometer)?;
    if args.json {
        crate::say!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    crate::say!("3 rovers, 30 simulated minutes, {REPORT_SEEDS} seeds each (visibility model):");
    crate::say!(
        "{:<9} {:<9} {:<10} {:>16} {:>16} {:>18} {:>9} {:>8} {:>10}",
        "rovers",
        "search",
        "layout",
        "retrieved",
        "detected",
        "report retrieved",
        "attempts",
        "pickups",
        "collisions"
    );
    for r in rows {
        crate::say!(
            "{:<9} {:<9} {:<10} {:>9.1} +- {:<4.1} {:>9.1} +- {:<4.1} {:>18} {:>9.1} {:>8.1} {:>10.1}",
            name(r.behaviour),
            name(r.search),
            r.distribution.name(),
            r.tags_retrieved_mean,
            r.tags_retrieved_sd,
            r.tags_detected_mean,
            r.tags_detected_sd,
            format!(
                "{:.1}{}",
                r.report_tags_retrieved,
                r.report_tags_detected
                    .map(|x| format!(" ({x:.1})"))
                    .unwrap_or_default()
            ),
            r.pickup_attempts_mean,
            r.pickups_mean,
            r.collisions_mean
        );
    }
    Ok(())
}
