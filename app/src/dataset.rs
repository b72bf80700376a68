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
use std::sync::{mpsc, Arc};
use std::time::Instant;

use swarmcam_core::dataset::{DatasetConfig, Format};

use crate::error::{Error, Result};
use crate::files;

mod files_on_disk;
mod maker;
mod merge;
mod preview;
mod table;

use files_on_disk::{
    canonical_config, finish, frame_name, identity, remove_temporaries, sha256_hex, verify_frame,
    Manifest,
};
pub use files_on_disk::{DatasetLabels, FileRecord, FrameRecord};
pub use maker::{DatasetFrame, FrameMaker};
pub use merge::merge;
pub use preview::{preview_image, preview_indices, PreviewFrame, PREVIEW_FRAMES};
pub use table::{BlurCounts, DatasetTable, TableRow};

/// The most frames a job takes from the queue at a time on a GPU (consecutive, so that a
/// random-walk path's scene is uploaded once for several of its frames), rendered in one
/// submission. On lavapipe a view costs the same alone as in a batch (BENCHMARKS.md,
/// "`render_many`") and each view in flight holds its readback region and its files' bytes,
/// so there a job takes one frame at a time (BENCHMARKS.md, "Dataset memory").
const CHUNK: usize = 8;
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
    /// Write `preview.png` (a mosaic of frames with their labels drawn).
    pub preview: bool,
}

/// What a run did.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Frames in the folder's range.
    pub frames: u64,
    /// Frames rendered by this run.
    pub made: u64,
    /// Frames a resume found complete and kept.
    pub kept: u64,
    /// Labelled tag faces over all frames (the COCO annotations).
    pub tags: u64,
    /// Frames by lighting and blur, tags labelled and read by lighting (as in the manifest).
    pub table: DatasetTable,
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
        let mut made = self.labelled_frames(config, seed, &[index])?;
        made.pop().ok_or_else(|| {
            swarmcam_renderer::RenderError::Gpu("a frame went missing".into()).into()
        })
    }

    /// [`Self::labelled_frame`] of each of `indices`, rendered together
    /// ([`FrameMaker::frames`]): each the bytes it has alone.
    pub fn labelled_frames(
        &mut self,
        config: &DatasetConfig,
        seed: u64,
        indices: &[u64],
    ) -> Result<Vec<(DatasetFrame, Vec<u8>)>> {
        let config_json = canonical_config(config)?;
        let made = self.frames(config, seed, indices).map_err(|(_, e)| e)?;
        made.into_iter()
            .zip(indices)
            .map(|(made, &index)| {
                let labels = label_file(&config_json, seed, index, &made);
                Ok((made, label_bytes(&labels)?))
            })
            .collect()
    }
}

/// Writes made frame `index`'s image, EXR and label file (last: it marks the frame complete).
fn write_frame(run: &Run, config_json: &str, index: u64, made: DatasetFrame) -> Result<()> {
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

/// Makes the frames of `chunk` (in one submission) and writes each, sending its index, or the
/// first failure, to `tx`; false after a failure.
fn make_chunk(
    maker: &mut FrameMaker,
    (run, config_json): (&Run, &str),
    chunk: &[u64],
    stop: &AtomicBool,
    tx: &mpsc::Sender<Result<u64>>,
) -> bool {
    let failed = |index: u64, e: Error| Error::Frame {
        index,
        source: Box::new(e),
    };
    let made = match maker.frames(&run.config, run.seed, chunk) {
        Ok(made) => made,
        Err((index, e)) => {
            let _ = tx.send(Err(failed(index, e)));
            return false;
        }
    };
    for (&i, frame) in chunk.iter().zip(made) {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let r = write_frame(run, config_json, i, frame);
        let ok = r.is_ok();
        let _ = tx.send(r.map(|_| i).map_err(|e| failed(i, e)));
        if !ok {
            return false;
        }
    }
    true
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
    let (tags, table) = finish(out, run, &config_json, range.clone())?;
    Ok(Summary {
        frames: range.end - range.start,
        made,
        kept,
        tags,
        table,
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
    // One device and renderer for every job (each job its own targets): a device a job cost
    // about 110 MB more (BENCHMARKS.md, "Dataset memory").
    let renderer = Arc::new(FrameMaker::renderer(run.adapter.as_deref())?);
    let most = if renderer.on_cpu() { 1 } else { CHUNK };
    // Smaller chunks where there are too few frames for every job to have a whole one.
    let chunk = most.min(todo.len().div_ceil(run.jobs.max(1))).max(1);
    let chunks: Vec<&[u64]> = todo.chunks(chunk).collect();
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
            let renderer = Arc::clone(&renderer);
            s.spawn(move || {
                let mut maker = FrameMaker::sharing(renderer);
                while !stop.load(Ordering::Relaxed) {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(chunk) = chunks.get(k) else { break };
                    if !make_chunk(&mut maker, (run, config_json), chunk, stop, &tx) {
                        return;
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
