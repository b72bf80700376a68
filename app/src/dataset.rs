//! Synthetic detection datasets (`swarmcam dataset`): many frames with exact labels, the same
//! bytes every time.
//!
//! Each frame depends only on (config, seed, index): its scenario comes from
//! `swarmcam_core::dataset`, its noise from a seed drawn there. Jobs, each with a device of its
//! own, take chunks of consecutive frames from a shared counter; shards take contiguous ranges
//! of the indices. Every file is written to a hidden temporary name and renamed; a frame's
//! label file goes last and records the SHA-256 of its image (and EXR), so a frame is complete
//! exactly when its label file is there and the hashes match (`files_on_disk`). `--resume` keeps such
//! frames and makes the rest. The COCO file and the manifest are written last, from the label
//! files on disk. `merge` combines shard folders.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use swarmcam_core::camera::PixelRays;
use swarmcam_core::dataset::{bop, yolo, DatasetConfig, Format, PathWorld};
use swarmcam_core::CameraModel;
use swarmcam_renderer::{assets, Frame, GpuScene, RenderTarget, Renderer, Shot, ShotSpec};

use crate::error::{Error, Result};
use crate::{files, frame};

mod files_on_disk;
mod merge;

use files_on_disk::{
    canonical_config, finish, frame_name, identity, remove_temporaries, sha256_hex, verify_frame,
    Manifest,
};
pub use files_on_disk::{DatasetLabels, FileRecord, FrameRecord};
pub use merge::merge;

/// Frames a job takes from the queue at a time (consecutive, so that a random-walk path's
/// scene is uploaded once for several of its frames).
const CHUNK: usize = 4;
/// The most frames one dataset may hold (six-digit file names).
pub const MAX_COUNT: u64 = 1_000_000;

/// A dataset run: what `swarmcam dataset`, the bench and the tests start.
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

/// The indices shard (i, n) of `count` frames holds: a contiguous range.
pub fn shard_range(count: u64, shard: Option<(u64, u64)>) -> std::ops::Range<u64> {
    match shard {
        None => 0..count,
        Some((i, n)) => {
            let at = |k: u64| ((count as u128 * k as u128) / n as u128) as u64;
            at(i)..at(i + 1)
        }
    }
}

/// Renders dataset frames by index: a renderer with its render targets (one a camera) and
/// the last random-walk path's world, kept on the GPU while consecutive frames share it. Each
/// frame depends only on (config, seed, index), whatever came before.
pub struct FrameMaker {
    renderer: Renderer,
    /// Each camera's render target and pixel rays, by camera name.
    targets: Vec<(String, RenderTarget, PixelRays)>,
    world: Option<(u64, PathWorld, GpuScene)>,
}

/// One dataset frame in memory: what made it, the rendered frame and its files' bytes.
pub struct DatasetFrame {
    /// The scenario drawn for the frame.
    pub scenario: swarmcam_core::dataset::Scenario,
    /// The rendered frame.
    pub frame: Frame,
    /// Its labels, as `render --labels` writes them.
    pub labels: swarmcam_core::labels::FrameLabels,
    /// The image as PNG (the bytes of `images/frame_NNNNNN.png`).
    pub png: Vec<u8>,
    /// The OpenEXR file, when the config asks for one.
    pub exr: Option<Vec<u8>>,
    /// The frame's files in the export formats, each with its path in the dataset folder.
    pub exports: Vec<(String, Vec<u8>)>,
    /// Its BOP records, when BOP is among the formats.
    pub bop: Option<bop::BopFrame>,
}

impl FrameMaker {
    /// A frame maker on the adapter whose name contains `adapter` (any, if `None`).
    pub fn new(adapter: Option<&str>) -> Result<Self> {
        let gpu = swarmcam_renderer::Gpu::new(adapter)?;
        Ok(FrameMaker {
            renderer: Renderer::new(&gpu, &assets::default_dir())?,
            targets: Vec::new(),
            world: None,
        })
    }

    /// The adapter it renders on.
    pub fn adapter_name(&self) -> &str {
        self.renderer.adapter_name()
    }

    /// The index in `targets` of the camera's render target, made on first use.
    fn target_index(&mut self, camera: &CameraModel) -> Result<usize> {
        if let Some(i) = self.targets.iter().position(|(n, ..)| *n == camera.name) {
            return Ok(i);
        }
        let t = self.renderer.target(camera)?;
        self.targets
            .push((camera.name.clone(), t, camera.pixel_rays()));
        Ok(self.targets.len() - 1)
    }

    /// Frame `index` of the dataset of `config` and `seed`.
    pub fn frame(&mut self, config: &DatasetConfig, seed: u64, index: u64) -> Result<DatasetFrame> {
        let (path, _) = config.path_of(index);
        // The path's world, kept from the last frame when it is the same path.
        let (world, gpu_scene) = match self.world.take() {
            Some((p, w, g)) if p == path => (w, g),
            _ => {
                let w = config.world(seed, path)?;
                let g = self.renderer.upload_scene(&w.scene)?;
                (w, g)
            }
        };
        let result = self.render(config, seed, index, &world, &gpu_scene);
        self.world = Some((path, world, gpu_scene));
        result
    }

    fn render(
        &mut self,
        config: &DatasetConfig,
        seed: u64,
        index: u64,
        world: &PathWorld,
        gpu_scene: &GpuScene,
    ) -> Result<DatasetFrame> {
        let scenario = config.scenario(seed, index, world)?;
        let camera = scenario.camera.model();
        let ti = self.target_index(&camera)?;
        let (_, target, rays) = &self.targets[ti];
        // A frame with other rovers has a scene of its own (they are drawn frame by frame).
        let own: Option<(swarmcam_core::Scene, GpuScene)> = match scenario.other_rovers.is_empty() {
            true => None,
            false => {
                let scene = scenario.scene(world);
                let g = self.renderer.upload_scene(&scene)?;
                Some((scene, g))
            }
        };
        let (scene, gpu_scene) = match &own {
            Some((s, g)) => (s, g),
            None => (&world.scene, gpu_scene),
        };
        let spec = ShotSpec {
            noise: scenario.noise,
            polarizer: scenario.polarizer,
            speed_mps: scenario.speed_mps,
            turn_degps: scenario.turn_degps,
            exposure_ms: scenario.exposure_ms,
            min_exposure_ms: scenario.min_exposure_ms,
            seed: scenario.noise_seed,
            rolling_shutter_ms: scenario.rolling_shutter_ms,
            jpeg_quality: scenario.jpeg_quality,
            // BOP's masks come from the instance ids, which come with the HDR output.
            hdr: config.file().output.exr || config.file().output.has(Format::Bop),
        };
        let shot = Shot::from_spec(scene, &camera, scenario.pose(), &spec)?;
        let frame = self.renderer.render_shot(gpu_scene, target, &shot)?;
        let labels = frame::labels(self.renderer.adapter_name(), scene, &camera, &shot, &frame);
        let png = files::encode_png(&frame.to_image())?;
        let exr = match config.file().output.exr {
            true => frame::exr(rays, &frame)?,
            false => None,
        };
        let mut exports = exports(config, index, &labels);
        let bop = match config.file().output.has(Format::Bop) {
            true => Some(bop_exports(
                scene,
                (&camera, rays),
                &shot,
                (&frame, &labels),
                index,
                &mut exports,
            )?),
            false => None,
        };
        Ok(DatasetFrame {
            scenario,
            frame,
            labels,
            png,
            exr,
            exports,
            bop,
        })
    }
}

/// Frame `index`'s BOP records, adding its depth PNG and visible masks to `exports`.
fn bop_exports(
    scene: &swarmcam_core::Scene,
    (camera, rays): (&CameraModel, &PixelRays),
    shot: &Shot,
    (frame, labels): (&Frame, &swarmcam_core::labels::FrameLabels),
    index: u64,
    exports: &mut Vec<(String, Vec<u8>)>,
) -> Result<bop::BopFrame> {
    let ids = frame.ids.as_deref().unwrap_or_default();
    let shows: Vec<bop::Shows> = ids
        .iter()
        .map(
            |&id| match swarmcam_renderer::gpu_scene::decode_instance_id(id) {
                Some(("cube", i)) => bop::Shows::Cube(i as usize),
                Some(("home_tag", i)) => bop::Shows::HomeTag(i as usize),
                _ => bop::Shows::Other,
            },
        )
        .collect();
    let (records, masks) = bop::frame(
        scene,
        camera,
        rays,
        &shot.pose,
        (&labels.tags, &frame.range, &shows),
    );
    let (w, h) = (frame.width, frame.height);
    let depth = frame::depth_m(rays, frame)
        .into_iter()
        .map(|z| bop::depth_units(z as f64))
        .collect();
    exports.push((
        format!("bop/depth/{index:06}.png"),
        files::encode_gray_png::<image::Luma<u16>>(w, h, depth)?,
    ));
    for (k, m) in masks.into_iter().enumerate() {
        exports.push((
            format!("bop/mask_visib/{index:06}_{k:06}.png"),
            files::encode_gray_png::<image::Luma<u8>>(w, h, m)?,
        ));
    }
    Ok(records)
}

/// Frame `index`'s files in the config's export formats: its YOLO label file.
fn exports(
    config: &DatasetConfig,
    index: u64,
    labels: &swarmcam_core::labels::FrameLabels,
) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let name = frame_name(index);
    if config.file().output.has(Format::Yolo) {
        let (w, h) = (labels.camera.width, labels.camera.height);
        out.push((
            format!("yolo/labels/{name}.txt"),
            yolo::label_file(&labels.tags, &labels.rovers, w, h).into_bytes(),
        ));
    }
    out
}

/// The label file of frame `index` made from `config_json` (the canonical config) and `seed`:
/// its record (identity, files, hashes), scenario and labels.
fn label_file(config_json: &str, seed: u64, index: u64, made: &DatasetFrame) -> DatasetLabels {
    let name = frame_name(index);
    DatasetLabels {
        frame: FrameRecord {
            index,
            identity: identity(config_json, seed, index),
            image: format!("images/{name}.png"),
            image_sha256: sha256_hex(&made.png),
            exr: made.exr.as_ref().map(|_| format!("exr/{name}.exr")),
            exr_sha256: made.exr.as_deref().map(sha256_hex),
            exports: made
                .exports
                .iter()
                .map(|(path, bytes)| FileRecord {
                    path: path.clone(),
                    sha256: sha256_hex(bytes),
                })
                .collect(),
        },
        scenario: made.scenario.clone(),
        labels: made.labels.clone(),
        bop: made.bop.clone(),
    }
}

/// A label file's bytes: pretty JSON and a newline.
fn label_bytes(labels: &DatasetLabels) -> Result<Vec<u8>> {
    let mut json = serde_json::to_vec_pretty(labels)?;
    json.push(b'\n');
    Ok(json)
}

impl FrameMaker {
    /// Frame `index` of the dataset of `config` and `seed` with its label file's bytes, as
    /// `swarmcam dataset` writes `labels/frame_NNNNNN.json`.
    pub fn labelled_frame(
        &mut self,
        config: &DatasetConfig,
        seed: u64,
        index: u64,
    ) -> Result<(DatasetFrame, Vec<u8>)> {
        let made = self.frame(config, seed, index)?;
        let labels = label_file(&canonical_config(config)?, seed, index, &made);
        Ok((made, label_bytes(&labels)?))
    }
}

/// Makes frame `index` and writes its image, EXR and label file (last: it marks the frame
/// complete).
fn make_frame(maker: &mut FrameMaker, run: &Run, config_json: &str, index: u64) -> Result<()> {
    let made = maker.frame(&run.config, run.seed, index)?;
    let labels = label_file(config_json, run.seed, index, &made);
    let mut files = Vec::new();
    if let (Some(rel), Some(bytes)) = (&labels.frame.exr, made.exr) {
        files.push((run.out.join(rel), bytes));
    }
    for (rel, bytes) in made.exports {
        files.push((run.out.join(rel), bytes));
    }
    files.push((run.out.join(&labels.frame.image), made.png));
    let name = frame_name(index);
    files.push((
        run.out.join("labels").join(format!("{name}.json")),
        label_bytes(&labels)?,
    ));
    files::write_all_or_nothing(&files)
}

/// Makes (or, with `resume`, finishes) a dataset folder; `progress(done, total)` after each
/// frame this run makes.
pub fn make(run: &Run, progress: &mut dyn FnMut(u64, u64)) -> Result<Summary> {
    let start = Instant::now();
    let out = &run.out;
    if files::non_empty(out)? && !run.resume {
        return Err(Error::Folder {
            path: out.clone(),
            message: "not empty: pass --resume to finish the dataset there, or choose a new folder"
                .into(),
        });
    }
    let exr = run.config.file().output.exr;
    let dirs = folders(out, &run.config);
    for d in &dirs {
        std::fs::create_dir_all(d).map_err(Error::io("create", d))?;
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
            let m: Manifest = serde_json::from_slice(&text).map_err(|_| Error::BadFile {
                path: out.join("manifest.json"),
                message: "not a swarmcam manifest".into(),
            })?;
            if m.count != run.count || m.shard.map(|s| (s.index, s.of)) != run.shard {
                return Err(Error::Folder {
                    path: out.clone(),
                    message: format!(
                        "this folder holds {} frames{} of a dataset; resume with the same --count and --shard",
                        m.count,
                        m.shard
                            .map(|s| format!(" (shard {}/{})", s.index, s.of))
                            .unwrap_or_default()
                    ),
                });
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
        render_frames(run, &config_json, &todo, progress)?;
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

/// The folders a dataset of `config` writes its files in.
fn folders(out: &std::path::Path, config: &DatasetConfig) -> Vec<PathBuf> {
    let output = &config.file().output;
    let mut dirs = vec![out.join("images"), out.join("labels")];
    if output.exr {
        dirs.push(out.join("exr"));
    }
    if output.has(Format::Yolo) {
        dirs.extend([out.join("yolo"), out.join("yolo/labels")]);
    }
    if output.has(Format::Bop) {
        for d in ["bop", "bop/depth", "bop/mask_visib", "bop/models"] {
            dirs.push(out.join(d));
        }
    }
    dirs
}

/// Renders and writes `todo` with `run.jobs` jobs.
fn render_frames(
    run: &Run,
    config_json: &str,
    todo: &[u64],
    progress: &mut dyn FnMut(u64, u64),
) -> Result<()> {
    let chunks: Vec<&[u64]> = todo.chunks(CHUNK).collect();
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Result<u64>>();
    let total = todo.len() as u64;
    let mut done = 0;
    let jobs = run.jobs.min(chunks.len()).max(1);
    let result = std::thread::scope(|s| -> Result<()> {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (chunks, next, stop) = (&chunks, &next, &stop);
            s.spawn(move || {
                let mut maker = match FrameMaker::new(run.adapter.as_deref()) {
                    Ok(m) => m,
                    Err(e) => {
                        let _ = tx.send(Err(e));
                        return;
                    }
                };
                while !stop.load(Ordering::Relaxed) {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(chunk) = chunks.get(k) else { break };
                    for &i in *chunk {
                        if stop.load(Ordering::Relaxed) {
                            return;
                        }
                        let r = make_frame(&mut maker, run, config_json, i)
                            .map(|_| i)
                            .map_err(|e| Error::Frame {
                                index: i,
                                source: Box::new(e),
                            });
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
                Ok(_) => {
                    done += 1;
                    progress(done, total);
                }
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    first_error.get_or_insert(e);
                }
            }
        }
        first_error.map_or(Ok(()), Err)
    });
    result
}
