//! `swarmcam dataset`: synthetic detection datasets ([`swarmcam_app::dataset`]) from the
//! command line, with a progress bar; `dataset merge` combines shards.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};

use swarmcam_app::dataset::{self, DatasetLabels, Run, MAX_COUNT};
use swarmcam_core::dataset::{DatasetConfig, DatasetFile, Format};

use swarmcam_ros::convert;
use swarmcam_ros::record::Recording;

use crate::args::{check_extension, GpuArgs};

/// Seconds between progress lines when standard error is not a terminal.
const PLAIN_PROGRESS_S: f64 = 5.0;

/// Arguments of `swarmcam dataset`.
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct DatasetArgs {
    #[command(subcommand)]
    command: Option<DatasetCommand>,
    /// The dataset folder (created; must be empty unless --resume).
    #[arg(long, required = true, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Frames in the whole dataset (all shards together).
    #[arg(long, required = true)]
    count: Option<u64>,
    /// Seed of every scenario and all noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Dataset config (TOML; see `swarmcam dataset print-config`). Default: the built-in one.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Jobs rendering and writing frames at once: one device and renderer for all, each job
    /// with its own render targets.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Make only shard I of N (a contiguous share of the indices), e.g. `--shard 0/4`; or
    /// `--shard auto`: the scheduler's task, from a Slurm job array's `SLURM_ARRAY_TASK_ID`
    /// and `SLURM_ARRAY_TASK_COUNT`, or a Kubernetes Indexed Job's `JOB_COMPLETION_INDEX` with
    /// `--shards N`.
    #[arg(long, value_name = "I/N|auto")]
    shard: Option<String>,
    /// The number of shards for `--shard auto` where the scheduler does not say (Kubernetes:
    /// the Job's completions).
    #[arg(long, value_name = "N")]
    shards: Option<u64>,
    /// Finish a dataset in --out: keep its complete, verified frames, make the rest.
    #[arg(long)]
    resume: bool,
    /// Also write `exr/frame_NNNNNN.exr` (as `[output] exr = true`).
    #[arg(long)]
    exr: bool,
    /// The label formats, comma-separated: `coco` (coco.json), `yolo` (yolo/: detection and
    /// pose labels, data.yaml), `bop` (bop/: 6-DoF ground truth, masks, depth, models); as
    /// `[output] formats`. Default: the config's, `coco` in the built-in one.
    #[arg(long, value_delimiter = ',', value_name = "FORMATS")]
    formats: Option<Vec<Format>>,
    /// Also record the frames as MCAP (default `<out>/frames.mcap`): `/swarmie/camera/image`
    /// and `/swarmie/camera/info` (ROS 1 messages) and each frame's label file as JSON on
    /// `/swarmie/camera/labels`, frame N stamped at N/10 s.
    #[arg(long, value_name = "FILE.mcap", num_args = 0..=1)]
    #[allow(clippy::option_option)]
    mcap: Option<Option<PathBuf>>,
    /// Do not write `preview.png` (a mosaic of 16 frames spread over the run, labels drawn).
    #[arg(long)]
    no_preview: bool,
    /// No progress and no summary.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// The rover name of a dataset's MCAP topics.
const MCAP_ROVER: &str = "swarmie";

/// Seconds between two dataset frames' stamps in the MCAP file.
const MCAP_FRAME_S: f64 = 0.1;

#[derive(Subcommand)]
enum DatasetCommand {
    /// Combine shard folders into one dataset with a single COCO file and manifest.
    Merge(MergeArgs),
    /// Print the built-in dataset config, every key with its default.
    PrintConfig,
}

/// Arguments of `swarmcam dataset merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// Shard folders, each made by `swarmcam dataset --shard I/N`.
    #[arg(required = true, value_name = "DIR")]
    shards: Vec<PathBuf>,
    /// The merged folder (created; must be empty, but with `--resume`).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Finish a merge into `--out` that was cut off: the files already there whole are kept,
    /// the rest copied; the result is the uninterrupted merge's, byte for byte.
    #[arg(long)]
    resume: bool,
    /// Do not write `preview.png`.
    #[arg(long)]
    no_preview: bool,
    /// No summary.
    #[arg(long)]
    quiet: bool,
}

/// `--shard auto`: the shard (I, N) of this task from the scheduler's environment (`env`
/// looks a variable up): a Slurm job array's task (its index counted from the array's first,
/// in its steps, of `SLURM_ARRAY_TASK_COUNT`), or a Kubernetes Indexed Job's
/// `JOB_COMPLETION_INDEX` of `shards`.
fn shard_from_env(shards: Option<u64>, env: impl Fn(&str) -> Option<String>) -> Result<(u64, u64)> {
    let number = |name: &str| -> Result<Option<u64>> {
        env(name)
            .map(|v| {
                v.trim()
                    .parse::<u64>()
                    .map_err(|_| anyhow!("--shard auto: {name}=`{v}` is not a whole number"))
            })
            .transpose()
    };
    let (index, count, source) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
        let count = number("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
            anyhow!("--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: run it as a job array (sbatch --array=0-N)")
        })?;
        let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        if id < min || (id - min) % step != 0 {
            bail!("--shard auto: SLURM_ARRAY_TASK_ID={id} is not in the array from {min} in steps of {step}");
        }
        if let Some(n) = shards.filter(|&n| n != count) {
            bail!(
                "--shard auto --shards {n}: the Slurm array has {count} tasks; leave --shards out"
            );
        }
        ((id - min) / step, count, "the Slurm array")
    } else if let Some(index) = number("JOB_COMPLETION_INDEX")? {
        let count = shards.ok_or_else(|| {
            anyhow!("--shard auto: under Kubernetes (JOB_COMPLETION_INDEX={index}) give --shards N, the Job's completions")
        })?;
        (index, count, "JOB_COMPLETION_INDEX")
    } else {
        bail!("--shard auto: neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set; give --shard I/N");
    };
    if count == 0 || index >= count {
        bail!("--shard auto: task {index} of {count} from {source} is not a shard; use 0 <= I < N");
    }
    Ok((index, count))
}

fn parse_shard(s: &str) -> Result<(u64, u64)> {
    let bad = || anyhow!("--shard `{s}`: use I/N with 0 <= I < N, for example --shard 0/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (u64, u64) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Runs `swarmcam dataset`.
pub fn run(args: &DatasetArgs) -> Result<()> {
    match &args.command {
        Some(DatasetCommand::Merge(m)) => return merge_cmd(m),
        Some(DatasetCommand::PrintConfig) => {
            crate::say!("{}", DatasetConfig::default().file().to_toml().trim_end());
            return Ok(());
        }
        None => {}
    }
    let (Some(out), Some(count)) = (args.out.clone(), args.count) else {
        bail!("give --out DIR and --count N");
    };
    if count == 0 || count > MAX_COUNT {
        bail!("--count {count}: use 1 to {MAX_COUNT}");
    }
    if args.jobs == 0 || args.jobs > 64 {
        bail!("--jobs {}: use 1 to 64", args.jobs);
    }
    let mut file = match &args.config {
        Some(p) => DatasetFile::from_file(p)?,
        None => DatasetFile::default(),
    };
    if args.exr {
        file.output.exr = true;
    }
    if let Some(f) = &args.formats {
        file.output.formats = f.clone();
    }
    let ctx = args
        .config
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "built-in dataset config".into());
    let config = file.validate(&ctx)?;
    let mcap = args
        .mcap
        .as_ref()
        .map(|p| p.clone().unwrap_or_else(|| out.join("frames.mcap")));
    if let Some(m) = &mcap {
        check_extension(m, "mcap", "--mcap")?;
    }
    let shard = match args.shard.as_deref() {
        Some("auto") => Some(shard_from_env(args.shards, |v| std::env::var(v).ok())?),
        Some(s) => {
            if args.shards.is_some() {
                bail!("--shards N goes with --shard auto; --shard {s} says the shard itself");
            }
            Some(parse_shard(s)?)
        }
        None if args.shards.is_some() => bail!("--shards N goes with --shard auto"),
        None => None,
    };
    let mut progress = Progress::new(count, args.quiet);
    let summary = dataset::make(
        &Run {
            out: out.clone(),
            count,
            seed: args.seed,
            config,
            jobs: args.jobs,
            shard,
            resume: args.resume,
            adapter: args.gpu.adapter.clone(),
            preview: !args.no_preview,
        },
        &mut |done, total| progress.tick(done, total),
    );
    progress.finish();
    let summary = summary?;
    if let Some(m) = &mcap {
        write_mcap(&out, dataset::shard_range(count, shard), m)?;
    }
    if !args.quiet {
        crate::say!(
            "dataset: {} frames ({} made, {} kept), {} tags, {:.1} s, {:.1} frames/s -> {}",
            summary.frames,
            summary.made,
            summary.kept,
            summary.tags,
            summary.seconds,
            summary.made as f64 / summary.seconds.max(1e-9),
            out.display()
        );
        crate::say!("{}", summary.table.to_text());
        if !args.no_preview {
            crate::say!("preview: {}", out.join("preview.png").display());
        }
    }
    Ok(())
}

/// Records the dataset's frames `range` (their PNGs and label files in `out`) as MCAP.
fn write_mcap(out: &Path, range: std::ops::Range<u64>, path: &Path) -> Result<()> {
    let mut rec = Recording::create(path)?;
    for index in range {
        let name = format!("frame_{index:06}");
        let label_path = out.join("labels").join(format!("{name}.json"));
        let label_bytes = std::fs::read(&label_path)
            .with_context(|| format!("cannot read {}", label_path.display()))?;
        let labels: DatasetLabels = serde_json::from_slice(&label_bytes)
            .with_context(|| format!("{}: not a dataset label file", label_path.display()))?;
        let png = out.join(&labels.frame.image);
        let img = image::open(&png)
            .with_context(|| format!("cannot read {}", png.display()))?
            .to_rgb8();
        let camera = labels.scenario.camera.model();
        let stamp = convert::time_from_secs(index as f64 * MCAP_FRAME_S);
        let header = convert::header(
            index as u32 + 1,
            stamp,
            &convert::camera_frame_id(MCAP_ROVER),
        );
        let image = convert::image_msg(img.width(), img.height(), img.into_raw(), header.clone());
        let info = convert::camera_info_msg(&camera, header);
        rec.camera_frame(MCAP_ROVER, &image, &info, &label_bytes)?;
    }
    rec.finish()?;
    Ok(())
}

/// Progress on standard error: an indicatif bar on a terminal, plain lines every few seconds
/// elsewhere, nothing when quiet.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    total: u64,
    done: u64,
    start: Instant,
    last_line: Instant,
}

impl Progress {
    fn new(total: u64, quiet: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} frames  {per_sec}  ETA {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
        Progress {
            bar,
            plain: !quiet && !terminal,
            total,
            done: 0,
            start: Instant::now(),
            last_line: Instant::now(),
        }
    }

    /// `done` of `total` frames made.
    fn tick(&mut self, done: u64, total: u64) {
        self.done = done;
        self.total = total;
        if let Some(b) = &self.bar {
            b.set_length(total);
            b.set_position(done);
        }
        if self.plain
            && (self.last_line.elapsed().as_secs_f64() >= PLAIN_PROGRESS_S
                || self.done == self.total)
        {
            self.last_line = Instant::now();
            let s = self.start.elapsed().as_secs_f64();
            let rate = self.done as f64 / s.max(1e-9);
            let eta = (self.total - self.done) as f64 / rate.max(1e-9);
            eprintln!(
                "dataset: {}/{} frames, {rate:.1} frames/s, ETA {eta:.0} s",
                self.done, self.total
            );
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// `swarmcam dataset merge`.
fn merge_cmd(args: &MergeArgs) -> Result<()> {
    let summary = dataset::merge(&args.shards, &args.out, !args.no_preview, args.resume)?;
    if !args.quiet {
        crate::say!(
            "dataset merge: {} frames from {} folders, {} tags, {:.1} s -> {}",
            summary.frames,
            args.shards.len(),
            summary.tags,
            summary.seconds,
            args.out.display()
        );
        crate::say!("{}", summary.table.to_text());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&str, &str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn shard_auto_from_slurm_and_kubernetes() {
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(shard_from_env(None, env(&slurm)).unwrap(), (2, 4));
        assert_eq!(shard_from_env(Some(4), env(&slurm)).unwrap(), (2, 4));
        assert!(shard_from_env(Some(3), env(&slurm)).is_err());
        // --array=1-7:2 is tasks 1, 3, 5, 7.
        let stepped = [
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ];
        assert_eq!(shard_from_env(None, env(&stepped)).unwrap(), (2, 4));
        let k8s = [("JOB_COMPLETION_INDEX", "15")];
        assert_eq!(shard_from_env(Some(16), env(&k8s)).unwrap(), (15, 16));
        let e = shard_from_env(None, env(&k8s)).unwrap_err().to_string();
        assert!(e.contains("--shards N"), "{e}");
        assert!(shard_from_env(Some(15), env(&k8s)).is_err());
        let e = shard_from_env(None, env(&[])).unwrap_err().to_string();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID") && e.contains("JOB_COMPLETION_INDEX"),
            "{e}"
        );
        let bad = [
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(shard_from_env(None, env(&bad))
            .unwrap_err()
            .to_string()
            .contains("`x`"));
    }
}
