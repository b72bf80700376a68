//! `swarmcam dataset`: many frames with exact labels, the same bytes every time.
//!
//! Each frame depends only on (config, seed, index): its scenario comes from
//! `swarmcam_core::dataset`, its noise from a seed drawn there. Jobs, each with a device of its
//! own, take chunks of consecutive frames from a shared counter; shards take contiguous ranges
//! of the indices. Every file is written to a hidden temporary name and renamed; a frame's
//! label file goes last and records the SHA-256 of its image (and EXR), so a frame is complete
//! exactly when its label file is there and the hashes match. `--resume` keeps such frames and makes the rest. The COCO
//! file and the manifest are written last, from the label files on disk.

use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use swarmcam_core::dataset::coco::{self, Coco, Image};
use swarmcam_core::dataset::{DatasetConfig, DatasetFile, PathWorld, Scenario};
use swarmcam_core::labels::FrameLabels;
use swarmcam_core::motion::Motion;
use swarmcam_core::CameraModel;
use swarmcam_renderer::{assets, GpuScene, RenderTarget, Renderer, Shot};

use crate::{frame_files, output};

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

/// Arguments of `swarmcam dataset merge`.
#[derive(Args)]
struct MergeArgs {
    /// Shard folders, each made by `swarmcam dataset --shard I/N`.
    #[arg(required = true, value_name = "DIR")]
    shards: Vec<PathBuf>,
    /// The merged folder (created; must be empty).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// No summary.
    #[arg(long)]
    quiet: bool,
}

/// What a dataset's files are: the same for every frame, whatever made it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Index in the dataset.
    pub index: u64,
    /// SHA-256 of (swarmcam version, config, seed, index): what the frame is made from.
    pub identity: String,
    /// The image, relative to the dataset folder.
    pub image: String,
    /// SHA-256 of the image file.
    pub image_sha256: String,
    /// The EXR file, if written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exr: Option<String>,
    /// SHA-256 of the EXR file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exr_sha256: Option<String>,
}

/// A dataset frame's label file: the frame record, the scenario that made it, and the labels
/// `swarmcam render --labels` writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetLabels {
    /// The files.
    pub frame: FrameRecord,
    /// What made the frame.
    pub scenario: Scenario,
    /// Pose, camera, shot, tags.
    #[serde(flatten)]
    pub labels: FrameLabels,
}

/// One frame in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ManifestFrame {
    index: u64,
    image: String,
    image_sha256: String,
    labels: String,
    labels_sha256: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    exr: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    exr_sha256: Option<String>,
}

/// A shard of a dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Shard {
    index: u64,
    of: u64,
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Manifest {
    swarmcam_version: String,
    /// The adapters that rendered the frames (sorted, comma-separated).
    adapter: String,
    seed: u64,
    /// Frames in the whole dataset.
    count: u64,
    /// This folder's share, if it is a shard.
    shard: Option<Shard>,
    config_sha256: String,
    config: DatasetFile,
    frames: Vec<ManifestFrame>,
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

fn sha256_hex(data: &[u8]) -> String {
    let digest = Sha256::digest(data);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

fn canonical_config(config: &DatasetConfig) -> Result<String> {
    Ok(serde_json::to_string(config.file())?)
}

/// The identity of frame `index`: what it is made from.
fn identity(config_json: &str, seed: u64, index: u64) -> String {
    sha256_hex(
        format!(
            "swarmcam {} dataset frame\nconfig {config_json}\nseed {seed}\nindex {index}\n",
            env!("CARGO_PKG_VERSION")
        )
        .as_bytes(),
    )
}

fn frame_name(index: u64) -> String {
    format!("frame_{index:06}")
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

/// Whether `dir` exists and holds anything.
fn non_empty(dir: &Path) -> Result<bool> {
    match std::fs::read_dir(dir) {
        Ok(mut it) => Ok(it.next().is_some()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(e).with_context(|| format!("cannot read {}", dir.display())),
    }
}

/// Removes the hidden temporaries (`.NAME.tmpPID`) a killed run left in `dir`.
fn remove_temporaries(dir: &Path) -> Result<usize> {
    let mut n = 0;
    let Ok(it) = std::fs::read_dir(dir) else {
        return Ok(0);
    };
    for e in it {
        let e = e.with_context(|| format!("cannot read {}", dir.display()))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".tmp") {
            std::fs::remove_file(e.path())
                .with_context(|| format!("cannot remove {}", e.path().display()))?;
            n += 1;
        }
    }
    Ok(n)
}

/// Reads a frame's label file and checks it against its identity and its files; `Ok(None)`
/// when the frame is missing or incomplete (to be made again), an error when it was made from
/// something else.
fn verify_frame(
    out: &Path,
    index: u64,
    identity: &str,
    exr: bool,
) -> Result<Option<DatasetLabels>> {
    let label_path = out
        .join("labels")
        .join(format!("{}.json", frame_name(index)));
    let text = match std::fs::read(&label_path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", label_path.display())),
    };
    let Ok(labels) = serde_json::from_slice::<DatasetLabels>(&text) else {
        return Ok(None);
    };
    if labels.frame.identity != identity {
        bail!(
            "{}: this frame was made from another config, seed or swarmcam version; \
             resume with the same --config and --seed, or write to a new folder",
            label_path.display()
        );
    }
    let matches = |rel: &Option<String>, hash: &Option<String>| -> bool {
        match (rel, hash) {
            (Some(r), Some(h)) => std::fs::read(out.join(r))
                .map(|d| sha256_hex(&d) == *h)
                .unwrap_or(false),
            _ => false,
        }
    };
    let image_ok = matches(
        &Some(labels.frame.image.clone()),
        &Some(labels.frame.image_sha256.clone()),
    );
    let exr_ok = !exr || matches(&labels.frame.exr, &labels.frame.exr_sha256);
    Ok((image_ok && exr_ok).then_some(labels))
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
    if job.world.as_ref().map(|w| w.0) != Some(path) {
        let world = config.world(run.seed, path)?;
        let gpu_scene = job.renderer.upload_scene(&world.scene)?;
        job.world = Some((path, world, gpu_scene));
    }
    let scenario = {
        let (_, world, _) = job.world.as_ref().expect("set above");
        config.scenario(run.seed, index, world)?
    };
    let camera = CameraModel::from_name_or_file(&scenario.camera)?;
    let exr = config.file().output.exr;
    let ti = job.target_index(&camera)?;
    let Job {
        renderer,
        targets,
        world,
    } = job;
    let target = &targets[ti].1;
    let (_, world, gpu_scene) = world.as_ref().expect("set above");
    let scene = &world.scene;
    let mut shot = Shot::still(scene, &camera, scenario.pose());
    if !scenario.noise {
        shot.sensor = shot.sensor.noise_free();
    }
    if scenario.polarizer {
        shot = shot.with_polarizer(scene);
    }
    shot.motion = Motion::new(scenario.speed_mps, scenario.turn_degps)?;
    if let Some(ms) = scenario.exposure_ms {
        shot.set_manual_exposure(scene, ms / 1e3)?;
    }
    shot.seed = scenario.noise_seed;
    shot.rolling_shutter_s = scenario.rolling_shutter_ms / 1e3;
    shot.jpeg_quality = scenario.jpeg_quality;
    shot.hdr = exr;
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
    if non_empty(out)? && !run.resume {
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
            match verify_frame(out, i, &identity(&config_json, run.seed, i), exr)? {
                Some(_) => kept += 1,
                None => todo.push(i),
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

/// Writes `coco.json` and `manifest.json` from the label files of `range` on disk (every frame
/// verified); returns the number of annotations. The COCO file is streamed (annotations as
/// each label file is read), so memory stays flat however many frames there are; the manifest
/// goes last, marking the dataset complete.
fn finish(out: &Path, run: &Run, config_json: &str, range: std::ops::Range<u64>) -> Result<u64> {
    use std::io::Write;
    let exr = run.config.file().output.exr;
    let skeleton = Coco::new(env!("CARGO_PKG_VERSION"));
    let coco_path = out.join("coco.json");
    let coco_tmp = out.join(format!(".coco.json.tmp{}", std::process::id()));
    let mut frames = Vec::new();
    let mut adapters = BTreeSet::new();
    let mut images = Vec::new();
    let mut next_id = 1u64;
    let written = (|| -> Result<()> {
        let file = std::fs::File::create(&coco_tmp)
            .with_context(|| format!("cannot write {}", coco_path.display()))?;
        let mut w = std::io::BufWriter::new(file);
        write!(
            w,
            "{{\"info\":{},\"categories\":{},\"annotations\":[",
            serde_json::to_string(&skeleton.info)?,
            serde_json::to_string(&skeleton.categories)?
        )?;
        for i in range {
            let labels = verify_frame(out, i, &identity(config_json, run.seed, i), exr)?
                .ok_or_else(|| anyhow!("frame {i} is missing or damaged after writing it"))?;
            let label_rel = format!("labels/{}.json", frame_name(i));
            let label_bytes = std::fs::read(out.join(&label_rel))
                .with_context(|| format!("cannot read {}", out.join(&label_rel).display()))?;
            adapters.insert(labels.labels.adapter.clone());
            let image = Image {
                id: i,
                file_name: labels.frame.image.clone(),
                width: labels.labels.camera.width,
                height: labels.labels.camera.height,
            };
            for a in coco::annotations(&image, &labels.labels.tags, next_id) {
                if next_id > 1 {
                    w.write_all(b",")?;
                }
                serde_json::to_writer(&mut w, &a)?;
                next_id += 1;
            }
            images.push(image);
            frames.push(ManifestFrame {
                index: i,
                image: labels.frame.image,
                image_sha256: labels.frame.image_sha256,
                labels: label_rel,
                labels_sha256: sha256_hex(&label_bytes),
                exr: labels.frame.exr,
                exr_sha256: labels.frame.exr_sha256,
            });
        }
        writeln!(w, "],\"images\":{}}}", serde_json::to_string(&images)?)?;
        w.into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .with_context(|| format!("cannot write {}", coco_path.display()))?;
        std::fs::rename(&coco_tmp, &coco_path)
            .with_context(|| format!("cannot write {}", coco_path.display()))?;
        Ok(())
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&coco_tmp);
        return Err(e);
    }
    let manifest = Manifest {
        swarmcam_version: env!("CARGO_PKG_VERSION").to_string(),
        adapter: adapters.into_iter().collect::<Vec<_>>().join(", "),
        seed: run.seed,
        count: run.count,
        shard: run.shard.map(|(index, of)| Shard { index, of }),
        config_sha256: sha256_hex(config_json.as_bytes()),
        config: run.config.file().clone(),
        frames,
    };
    let mut manifest_json = serde_json::to_vec_pretty(&manifest)?;
    manifest_json.push(b'\n');
    output::write_all_or_nothing(&[(out.join("manifest.json"), manifest_json)])?;
    Ok(next_id - 1)
}

/// `swarmcam dataset merge`.
fn merge(args: &MergeArgs) -> Result<()> {
    let start = Instant::now();
    if non_empty(&args.out)? {
        bail!(
            "--out {}: the merged folder must be new or empty",
            args.out.display()
        );
    }
    let mut manifests = Vec::new();
    for dir in &args.shards {
        let p = dir.join("manifest.json");
        let text = std::fs::read(&p).with_context(|| {
            format!(
                "cannot read {}: is {} a finished dataset folder (resume it first)?",
                p.display(),
                dir.display()
            )
        })?;
        let m: Manifest = serde_json::from_slice(&text)
            .with_context(|| format!("{}: not a swarmcam manifest", p.display()))?;
        manifests.push((dir.clone(), m));
    }
    let (first_dir, first) = &manifests[0];
    for (dir, m) in &manifests[1..] {
        if m.config_sha256 != first.config_sha256
            || m.seed != first.seed
            || m.count != first.count
            || m.swarmcam_version != first.swarmcam_version
        {
            bail!(
                "{} and {} are not shards of one dataset (their config, seed, count or swarmcam version differ)",
                first_dir.display(),
                dir.display()
            );
        }
    }
    let count = first.count;
    let mut owner: Vec<Option<usize>> = vec![None; count as usize];
    for (k, (dir, m)) in manifests.iter().enumerate() {
        for f in &m.frames {
            let slot = owner.get_mut(f.index as usize).ok_or_else(|| {
                anyhow!(
                    "{}: frame {} is past the count {count}",
                    dir.display(),
                    f.index
                )
            })?;
            if let Some(other) = slot {
                bail!(
                    "frame {} is in both {} and {}",
                    f.index,
                    manifests[*other].0.display(),
                    dir.display()
                );
            }
            *slot = Some(k);
        }
    }
    if let Some(missing) = owner.iter().position(Option::is_none) {
        bail!(
            "frame {missing} is in none of the folders: merge every shard 0/N .. N-1/N of the dataset"
        );
    }
    let exr = first.config.output.exr;
    let mut dirs = vec![args.out.join("images"), args.out.join("labels")];
    if exr {
        dirs.push(args.out.join("exr"));
    }
    for d in &dirs {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    for (dir, m) in &manifests {
        for f in &m.frames {
            let mut files = vec![
                (&f.image, Some(&f.image_sha256)),
                (&f.labels, Some(&f.labels_sha256)),
            ];
            if let (Some(e), Some(h)) = (&f.exr, &f.exr_sha256) {
                files.insert(0, (e, Some(h)));
            }
            let mut copies = Vec::new();
            for (rel, hash) in files {
                let src = dir.join(rel);
                let data = std::fs::read(&src)
                    .with_context(|| format!("cannot read {}", src.display()))?;
                if hash.is_some_and(|h| *h != sha256_hex(&data)) {
                    bail!(
                        "{}: its SHA-256 differs from {}'s manifest: the file is damaged; resume that shard",
                        src.display(),
                        dir.display()
                    );
                }
                copies.push((args.out.join(rel), data));
            }
            output::write_all_or_nothing(&copies)?;
        }
    }
    let config = first.config.clone().validate("merged manifest")?;
    let run = Run {
        out: args.out.clone(),
        count,
        seed: first.seed,
        config,
        jobs: 1,
        shard: None,
        resume: true,
        quiet: true,
        adapter: None,
    };
    let config_json = canonical_config(&run.config)?;
    let tags = finish(&args.out, &run, &config_json, 0..count)?;
    if !args.quiet {
        crate::say!(
            "dataset merge: {count} frames from {} folders, {tags} tags, {:.1} s -> {}",
            manifests.len(),
            start.elapsed().as_secs_f64(),
            args.out.display()
        );
    }
    Ok(())
}
