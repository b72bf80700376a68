//! `swarmcam dataset`: many frames with exact labels, the same bytes every time.
//!
//! Each frame depends only on (config, seed, index): its scenario comes from
//! `swarmcam_core::dataset`, its noise from a seed drawn there. Jobs, each with a device of its
//! own, take chunks of consecutive frames from a shared counter; shards take contiguous ranges
//! of the indices. Every file is written to a hidden temporary name and renamed; a frame's
//! label file goes last and records the SHA-256 of its image (and EXR), so a frame is complete
//! exactly when its label file is there and the hashes match (`files`). `--resume` keeps such
//! frames and makes the rest. The COCO file and the manifest are written last, from the label
//! files on disk. `merge` combines shard folders.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};

use swarmcam_core::dataset::{DatasetConfig, DatasetFile, PathWorld};
use swarmcam_core::CameraModel;
use swarmcam_renderer::{assets, GpuScene, RenderTarget, Renderer};

use crate::{frame_files, output};

mod files;
mod merge;

use files::{
    canonical_config, finish, frame_name, identity, remove_temporaries, sha256_hex, verify_frame,
    Manifest,
};
pub use files::{DatasetLabels, FrameRecord};
use merge::{merge, MergeArgs};

/// Frames a job takes from the queue at a time (consecutive, so that a random-walk path's
/// scene is uploaded once for several of its frames).
const CHUNK: usize = 4;
/// Seconds between progress lines when standard error is not a terminal.
const PLAIN_PROGRESS_S: f64 = 5.0;
/// The most frames one dataset may hold (six-digit file names).
const MAX_COUNT: u64 = 1_000_000;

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
    /// Frames in flight at once, each job with its own device and renderer.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Make only shard I of N (a contiguous share of the indices), e.g. `--shard 0/4`.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Finish a dataset in --out: keep its complete, verified frames, make the rest.
    #[arg(long)]
    resume: bool,
    /// Also write `exr/frame_NNNNNN.exr` (as `[output] exr = true`).
    #[arg(long)]
    exr: bool,
    /// No progress and no summary.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    gpu: crate::GpuArgs,
}

#[derive(Subcommand)]
enum DatasetCommand {
    /// Combine shard folders into one dataset with a single COCO file and manifest.
    Merge(MergeArgs),
    /// Print the built-in dataset config, every key with its default.
    PrintConfig,
}

/// A dataset run as the bench and the tests start it.
pub struct Run {
    /// The folder.
    pub out: PathBuf,
    /// Frames in the whole dataset.
    pub count: u64,
    /// Seed.
    pub seed: u64,
    /// Config.
    pub config: DatasetConfig,
    /// Jobs.
    pub jobs: usize,
    /// (I, N), if a shard.
    pub shard: Option<(u64, u64)>,
    /// Keep verified frames.
    pub resume: bool,
    /// No output.
    pub quiet: bool,
    /// Adapter name filter.
    pub adapter: Option<String>,
}

/// What a run did.
#[derive(Clone, Copy, Debug, Default)]
pub struct Summary {
    /// Frames in the folder's range.
    pub frames: u64,
    /// Frames rendered by this run.
    pub made: u64,
    /// Frames a resume found complete and kept.
    pub kept: u64,
    /// Labelled tag faces over all frames (the COCO annotations).
    pub tags: u64,
    /// Wall time.
    pub seconds: f64,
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

/// The indices shard (i, n) of `count` frames holds: a contiguous range.
fn shard_range(count: u64, shard: Option<(u64, u64)>) -> std::ops::Range<u64> {
    match shard {
        None => 0..count,
        Some((i, n)) => {
            let at = |k: u64| ((count as u128 * k as u128) / n as u128) as u64;
            at(i)..at(i + 1)
        }
    }
}

/// Runs `swarmcam dataset`.
pub fn run(args: &DatasetArgs) -> Result<()> {
    match &args.command {
        Some(DatasetCommand::Merge(m)) => return merge(m),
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
    let ctx = args
        .config
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "built-in dataset config".into());
    let config = file.validate(&ctx)?;
    let summary = make(&Run {
        out: out.clone(),
        count,
        seed: args.seed,
        config,
        jobs: args.jobs,
        shard: args.shard.as_deref().map(parse_shard).transpose()?,
        resume: args.resume,
        quiet: args.quiet,
        adapter: args.gpu.adapter.clone(),
    })?;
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
    }
    Ok(())
}

/// One job's renderer and its caches.
struct Job {
    renderer: Renderer,
    targets: Vec<(String, RenderTarget)>,
    world: Option<(u64, PathWorld, GpuScene)>,
}

impl Job {
    /// The index in `targets` of the camera's render target, made on first use.
    fn target_index(&mut self, camera: &CameraModel) -> Result<usize> {
        if let Some(i) = self.targets.iter().position(|(n, _)| *n == camera.name) {
            return Ok(i);
        }
        let t = self.renderer.target(camera)?;
        self.targets.push((camera.name.clone(), t));
        Ok(self.targets.len() - 1)
    }
}

/// Makes frame `index`: renders it and writes its image, EXR and label file (last).
fn make_frame(job: &mut Job, run: &Run, config_json: &str, index: u64) -> Result<DatasetLabels> {
    let config = &run.config;
    let (path, _) = config.path_of(index);
    // The path's world, kept from the last frame when it is the same path.
    let (world, gpu_scene) = match job.world.take() {
        Some((p, w, g)) if p == path => (w, g),
        _ => {
            let w = config.world(run.seed, path)?;
            let g = job.renderer.upload_scene(&w.scene)?;
            (w, g)
        }
    };
    let result = render_frame(job, run, config_json, index, &world, &gpu_scene);
    job.world = Some((path, world, gpu_scene));
    result
}

fn render_frame(
    job: &mut Job,
    run: &Run,
    config_json: &str,
    index: u64,
    world: &PathWorld,
    gpu_scene: &GpuScene,
) -> Result<DatasetLabels> {
    let scenario = run.config.scenario(run.seed, index, world)?;
    let camera = CameraModel::from_name_or_file(&scenario.camera)?;
    let ti = job.target_index(&camera)?;
    let target = &job.targets[ti].1;
    let renderer = &job.renderer;
    let scene = &world.scene;
    let shot = crate::build_shot(
        scene,
        &camera,
        scenario.pose(),
        &crate::ShotSpec {
            noise: scenario.noise,
            polarizer: scenario.polarizer,
            speed_mps: scenario.speed_mps,
            turn_degps: scenario.turn_degps,
            exposure_ms: scenario.exposure_ms,
            min_exposure_ms: scenario.min_exposure_ms,
            seed: scenario.noise_seed,
            rolling_shutter_ms: scenario.rolling_shutter_ms,
            jpeg_quality: scenario.jpeg_quality,
            hdr: run.config.file().output.exr,
        },
    )?;
    let frame = renderer.render_shot(gpu_scene, target, &shot)?;
    let labels = frame_files::labels(renderer.adapter_name(), scene, &camera, &shot, &frame);
    let name = frame_name(index);
    let image_rel = format!("images/{name}.png");
    let png = output::encode_png(&frame.to_image())?;
    let mut files = Vec::new();
    let mut record = FrameRecord {
        index,
        identity: identity(config_json, run.seed, index),
        image: image_rel.clone(),
        image_sha256: sha256_hex(&png),
        exr: None,
        exr_sha256: None,
    };
    if let Some(bytes) = frame_files::exr(&camera, &frame)? {
        let rel = format!("exr/{name}.exr");
        record.exr = Some(rel.clone());
        record.exr_sha256 = Some(sha256_hex(&bytes));
        files.push((run.out.join(rel), bytes));
    }
    files.push((run.out.join(&image_rel), png));
    let dataset_labels = DatasetLabels {
        frame: record,
        scenario,
        labels,
    };
    let mut json = serde_json::to_vec_pretty(&dataset_labels)?;
    json.push(b'\n');
    // The label file last: it marks the frame complete.
    files.push((run.out.join("labels").join(format!("{name}.json")), json));
    output::write_all_or_nothing(&files)?;
    Ok(dataset_labels)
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

    fn tick(&mut self) {
        self.done += 1;
        if let Some(b) = &self.bar {
            b.inc(1);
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

/// Makes (or, with `resume`, finishes) a dataset folder.
pub fn make(run: &Run) -> Result<Summary> {
    let start = Instant::now();
    let out = &run.out;
    if output::non_empty(out)? && !run.resume {
        bail!(
            "{} is not empty: pass --resume to finish the dataset there, or choose a new folder",
            out.display()
        );
    }
    let exr = run.config.file().output.exr;
    let mut dirs = vec![out.join("images"), out.join("labels")];
    if exr {
        dirs.push(out.join("exr"));
    }
    for d in &dirs {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    for d in dirs.iter().chain(std::iter::once(out)) {
        remove_temporaries(d)?;
    }
    let config_json = canonical_config(&run.config)?;
    let range = shard_range(run.count, run.shard);
    let mut todo = Vec::new();
    let mut kept = 0;
    if run.resume {
        if let Ok(text) = std::fs::read(out.join("manifest.json")) {
            let m: Manifest = serde_json::from_slice(&text).with_context(|| {
                format!(
                    "{}: not a swarmcam manifest",
                    out.join("manifest.json").display()
                )
            })?;
            if m.count != run.count || m.shard.map(|s| (s.index, s.of)) != run.shard {
                bail!(
                    "{}: this folder holds {} frames{} of a dataset; resume with the same --count and --shard",
                    out.display(),
                    m.count,
                    m.shard.map(|s| format!(" (shard {}/{})", s.index, s.of)).unwrap_or_default()
                );
            }
        }
        for i in range.clone() {
            if verify_frame(out, i, &identity(&config_json, run.seed, i), exr)? {
                kept += 1;
            } else {
                todo.push(i);
            }
        }
    } else {
        todo.extend(range.clone());
    }

    let made = todo.len() as u64;
    if !todo.is_empty() {
        render_frames(run, &config_json, &todo)?;
    }
    let tags = finish(out, run, &config_json, range.clone())?;
    Ok(Summary {
        frames: range.end - range.start,
        made,
        kept,
        tags,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Renders and writes `todo` with `run.jobs` jobs.
fn render_frames(run: &Run, config_json: &str, todo: &[u64]) -> Result<()> {
    let chunks: Vec<&[u64]> = todo.chunks(CHUNK).collect();
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Result<u64>>();
    let mut progress = Progress::new(todo.len() as u64, run.quiet);
    let jobs = run.jobs.min(chunks.len()).max(1);
    let result = std::thread::scope(|s| -> Result<()> {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (chunks, next, stop) = (&chunks, &next, &stop);
            s.spawn(move || {
                let renderer = match swarmcam_renderer::Gpu::new(run.adapter.as_deref())
                    .and_then(|gpu| Renderer::new(&gpu, &assets::default_dir()))
                {
                    Ok(r) => r,
                    Err(e) => {
                        let _ = tx.send(Err(e.into()));
                        return;
                    }
                };
                let mut job = Job {
                    renderer,
                    targets: Vec::new(),
                    world: None,
                };
                while !stop.load(Ordering::Relaxed) {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(chunk) = chunks.get(k) else { break };
                    for &i in *chunk {
                        if stop.load(Ordering::Relaxed) {
                            return;
                        }
                        let r = make_frame(&mut job, run, config_json, i)
                            .map(|_| i)
                            .with_context(|| format!("frame {i}"));
                        let failed = r.is_err();
                        let _ = tx.send(r);
                        if failed {
                            return;
                        }
                    }
                }
            });
        }
        drop(tx);
        let mut first_error = None;
        for r in rx {
            match r {
                Ok(_) => progress.tick(),
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    first_error.get_or_insert(e);
                }
            }
        }
        first_error.map_or(Ok(()), Err)
    });
    progress.finish();
    result
}
