//! A dataset folder's files: each frame's record and label file, the manifest, the frame
//! identity and hashes, reading frames back and checking them, and the COCO file and manifest
//! written from the label files.

use std::collections::BTreeSet;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use swarmcam_core::dataset::coco::{self, Coco, Image};
use swarmcam_core::dataset::{DatasetConfig, DatasetFile, Format, Scenario};
use swarmcam_core::labels::FrameLabels;

use super::preview::{preview, preview_indices};
use super::table::{DatasetTable, Tally};
use super::Run;
use crate::error::{Error, Result};
use crate::files::write_all_or_nothing;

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
    /// The frame's files in the export formats (`yolo/labels/...`, `bop/...`), written before
    /// the label file.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exports: Vec<FileRecord>,
}

/// A file of a dataset and its SHA-256.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileRecord {
    /// Relative to the dataset folder.
    pub path: String,
    /// SHA-256 of its bytes.
    pub sha256: String,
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
    /// The frame's BOP records (`bop/scene_*.json` are made from them), when BOP is among the
    /// formats.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bop: Option<swarmcam_core::dataset::bop::BopFrame>,
}

/// One frame in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct ManifestFrame {
    pub(super) index: u64,
    pub(super) image: String,
    pub(super) image_sha256: String,
    pub(super) labels: String,
    pub(super) labels_sha256: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) exr: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) exr_sha256: Option<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(super) exports: Vec<FileRecord>,
}

/// A shard of a dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(super) struct Shard {
    pub(super) index: u64,
    pub(super) of: u64,
}

/// `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Manifest {
    pub(super) swarmcam_version: String,
    /// The adapters that rendered the frames (sorted, comma-separated).
    pub(super) adapter: String,
    pub(super) seed: u64,
    /// Frames in the whole dataset.
    pub(super) count: u64,
    /// This folder's share, if it is a shard.
    pub(super) shard: Option<Shard>,
    pub(super) config_sha256: String,
    pub(super) config: DatasetFile,
    /// The dataset's own export files (`coco.json`, `yolo/data.yaml`, `bop/*.json`, ...) and
    /// `preview.png`.
    #[serde(default)]
    pub(super) files: Vec<FileRecord>,
    /// Its frames by lighting and blur, its tags labelled and read by lighting.
    #[serde(default)]
    pub(super) table: DatasetTable,
    pub(super) frames: Vec<ManifestFrame>,
}

pub(super) fn sha256_hex(data: &[u8]) -> String {
    hex(&Sha256::digest(data))
}

pub(super) fn canonical_config(config: &DatasetConfig) -> Result<String> {
    Ok(serde_json::to_string(config.file())?)
}

/// The version of what a frame's files hold, beside swarmcam's: raised when label files gain
/// what a resume must not keep frames without (2: each tag's `read`, the shot's `blur_px`).
pub(super) const FRAME_FORMAT: u32 = 2;

/// The identity of frame `index`: what it is made from (swarmcam's version, [`FRAME_FORMAT`],
/// the config, the seed and the index).
pub(super) fn identity(config_json: &str, seed: u64, index: u64) -> String {
    sha256_hex(
        format!(
            "swarmcam {} dataset frame\nformat {FRAME_FORMAT}\nconfig {config_json}\nseed {seed}\nindex {index}\n",
            env!("CARGO_PKG_VERSION")
        )
        .as_bytes(),
    )
}

pub(super) fn frame_name(index: u64) -> String {
    format!("frame_{index:06}")
}

/// Removes the hidden temporaries (`.NAME.tmpPID`) a killed run left in `dir`.
pub(super) fn remove_temporaries(dir: &Path) -> Result<usize> {
    let mut n = 0;
    let Ok(it) = std::fs::read_dir(dir) else {
        return Ok(0);
    };
    for e in it {
        let e = e.map_err(Error::io("read", dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".tmp") {
            std::fs::remove_file(e.path()).map_err(Error::io("remove", e.path()))?;
            n += 1;
        }
    }
    Ok(n)
}

/// Reads a frame's label file (its bytes and their parse) and checks it was made from
/// `identity`; `Ok(None)` when it is missing or unreadable as labels, an error when it was made
/// from something else.
pub(super) fn read_labels(
    out: &Path,
    index: u64,
    identity: &str,
) -> Result<Option<(DatasetLabels, Vec<u8>)>> {
    let label_path = out
        .join("labels")
        .join(format!("{}.json", frame_name(index)));
    let bytes = match std::fs::read(&label_path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io("read", label_path)(e)),
    };
    let Ok(labels) = serde_json::from_slice::<DatasetLabels>(&bytes) else {
        return Ok(None);
    };
    if labels.frame.identity != identity {
        return Err(Error::Folder {
            path: label_path,
            message: "this frame was made from another config, seed or swarmcam version; \
                      resume with the same --config and --seed, or write to a new folder"
                .into(),
        });
    }
    Ok(Some((labels, bytes)))
}

/// Whether frame `index` is complete: its label file was made from `identity` ([`read_labels`])
/// and its image (and EXR) match the hashes it records; false means it is to be made again.
pub(super) fn verify_frame(out: &Path, index: u64, identity: &str, exr: bool) -> Result<bool> {
    let Some((labels, _)) = read_labels(out, index, identity)? else {
        return Ok(false);
    };
    let matches = |rel: &str, hash: &str| {
        std::fs::read(out.join(rel))
            .map(|d| sha256_hex(&d) == hash)
            .unwrap_or(false)
    };
    let f = &labels.frame;
    let exr_ok = match (&f.exr, &f.exr_sha256) {
        (Some(r), Some(h)) => matches(r, h),
        _ => !exr,
    };
    // The identity covers the formats, so the recorded exports are the ones the config asks for.
    let exports_ok = f.exports.iter().all(|e| matches(&e.path, &e.sha256));
    Ok(matches(&f.image, &f.image_sha256) && exr_ok && exports_ok)
}

/// A writer that hashes what it writes.
struct Hashing<W> {
    inner: W,
    hash: Sha256,
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// A dataset file streamed to a temporary name (so that memory stays flat however many frames
/// there are), hashed as it goes, and renamed into place by [`Self::finish`].
struct Streamed {
    rel: String,
    path: std::path::PathBuf,
    tmp: std::path::PathBuf,
    w: Hashing<std::io::BufWriter<std::fs::File>>,
}

impl Streamed {
    fn create(out: &Path, rel: &str) -> Result<Self> {
        let path = out.join(rel);
        let tmp = crate::files::temp_name(&path);
        let file = std::fs::File::create(&tmp).map_err(Error::io("write", &path))?;
        Ok(Streamed {
            rel: rel.to_string(),
            path,
            tmp,
            w: Hashing {
                inner: std::io::BufWriter::new(file),
                hash: Sha256::new(),
            },
        })
    }

    fn write(&mut self, bytes: &[u8]) -> Result<()> {
        use std::io::Write;
        let r = self.w.write_all(bytes);
        r.map_err(Error::io("write", &self.path))
    }

    /// Syncs and renames the file into place: its record. On failure the temporary file is
    /// removed.
    fn finish(self) -> Result<FileRecord> {
        let Streamed { rel, path, tmp, w } = self;
        let Hashing { inner, hash } = w;
        let synced = inner
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .and_then(|_| std::fs::rename(&tmp, &path));
        if let Err(reason) = synced {
            let _ = std::fs::remove_file(&tmp);
            return Err(Error::Io {
                action: "write",
                path,
                reason,
            });
        }
        Ok(FileRecord {
            path: rel,
            sha256: hex(&hash.finalize()),
        })
    }

    /// Removes the temporary file.
    fn abandon(self) {
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// A frame's COCO annotations: its tags', then its other rovers'.
struct FrameAnnotations {
    tags: Vec<coco::Annotation>,
    rovers: Vec<coco::RoverAnnotation>,
}

/// `coco.json`, streamed: annotations as each label file is read.
struct CocoWriter {
    file: Streamed,
    images: Vec<Image>,
    /// Whether an annotation has been written (the next one needs a comma).
    any: bool,
}

impl CocoWriter {
    fn create(out: &Path) -> Result<Self> {
        let mut file = Streamed::create(out, "coco.json")?;
        let skeleton = Coco::new(env!("CARGO_PKG_VERSION"));
        let head = format!(
            "{{\"info\":{},\"categories\":{},\"annotations\":[",
            serde_json::to_string(&skeleton.info)?,
            serde_json::to_string(&skeleton.categories)?
        );
        file.write(head.as_bytes())?;
        Ok(CocoWriter {
            file,
            images: Vec::new(),
            any: false,
        })
    }

    /// Adds a frame's image and its annotations: its tags', then its rovers'.
    fn add(&mut self, image: Image, annotations: &FrameAnnotations) -> Result<()> {
        for a in &annotations.tags {
            self.write(a)?;
        }
        for a in &annotations.rovers {
            self.write(a)?;
        }
        self.images.push(image);
        Ok(())
    }

    fn write(&mut self, annotation: &impl serde::Serialize) -> Result<()> {
        let mut json = if self.any { vec![b','] } else { Vec::new() };
        serde_json::to_writer(&mut json, annotation)?;
        self.file.write(&json)?;
        self.any = true;
        Ok(())
    }

    fn finish(mut self) -> Result<FileRecord> {
        let tail = format!("],\"images\":{}}}\n", serde_json::to_string(&self.images)?);
        match self.file.write(tail.as_bytes()) {
            Ok(()) => self.file.finish(),
            Err(e) => {
                self.file.abandon();
                Err(e)
            }
        }
    }
}

/// BOP's scene files, streamed: `bop/scene_camera.json`, `bop/scene_gt.json` and
/// `bop/scene_gt_info.json`, each an object keyed by the image id (the frame's index).
struct BopWriter {
    files: [Streamed; 3],
    frames: u64,
}

impl BopWriter {
    fn create(out: &Path) -> Result<Self> {
        let file = |name: &str| Streamed::create(out, &format!("bop/{name}.json"));
        let camera = file("scene_camera")?;
        let gt = match file("scene_gt") {
            Ok(f) => f,
            Err(e) => {
                camera.abandon();
                return Err(e);
            }
        };
        match file("scene_gt_info") {
            Ok(info) => Ok(BopWriter {
                files: [camera, gt, info],
                frames: 0,
            }),
            Err(e) => {
                camera.abandon();
                gt.abandon();
                Err(e)
            }
        }
    }

    /// Adds frame `index`'s records.
    fn add(&mut self, index: u64, frame: &swarmcam_core::dataset::bop::BopFrame) -> Result<()> {
        let sep = if self.frames == 0 { "{" } else { "," };
        let parts = [
            serde_json::to_string(&frame.camera)?,
            serde_json::to_string(&frame.gt)?,
            serde_json::to_string(&frame.gt_info)?,
        ];
        for (f, json) in self.files.iter_mut().zip(parts) {
            f.write(format!("{sep}\n\"{index}\":{json}").as_bytes())?;
        }
        self.frames += 1;
        Ok(())
    }

    fn finish(self) -> Result<Vec<FileRecord>> {
        let close: &[u8] = if self.frames == 0 { b"{}\n" } else { b"\n}\n" };
        let mut records = Vec::new();
        let mut files = self.files.into_iter();
        for mut f in files.by_ref() {
            if let Err(e) = f
                .write(close)
                .and_then(|_| f.finish())
                .map(|r| records.push(r))
            {
                files.for_each(Streamed::abandon);
                return Err(e);
            }
        }
        Ok(records)
    }

    fn abandon(self) {
        self.files.into_iter().for_each(Streamed::abandon);
    }
}

/// BOP's `rgb/NNNNNN.png`: a link to each frame's image, so that `bop/` is a whole BOP scene
/// folder (`rgb`, `depth`, `mask_visib` and the scene files) for the BOP toolkit.
fn link_bop_images(out: &Path, frames: &[ManifestFrame]) -> Result<()> {
    let dir = out.join("bop/rgb");
    std::fs::create_dir_all(&dir).map_err(Error::io("create", &dir))?;
    for f in frames {
        let link = dir.join(format!("{:06}.png", f.index));
        if std::fs::symlink_metadata(&link).is_err() {
            #[cfg(unix)]
            std::os::unix::fs::symlink(Path::new("../..").join(&f.image), &link)
                .map_err(Error::io("write", &link))?;
        }
    }
    Ok(())
}

/// The BOP models: `bop/models/obj_NNNNNN.ply` and `models_info.json`.
fn write_bop_models(out: &Path) -> Result<Vec<FileRecord>> {
    let mut files = swarmcam_core::dataset::bop::models()
        .into_iter()
        .map(|(name, ply)| (format!("bop/models/{name}"), ply.into_bytes()))
        .collect::<Vec<_>>();
    let mut info = serde_json::to_vec_pretty(&swarmcam_core::dataset::bop::models_info())?;
    info.push(b'\n');
    files.push(("bop/models/models_info.json".into(), info));
    let records = files
        .iter()
        .map(|(rel, bytes)| FileRecord {
            path: rel.clone(),
            sha256: sha256_hex(bytes),
        })
        .collect();
    let files: Vec<_> = files
        .into_iter()
        .map(|(rel, b)| (out.join(rel), b))
        .collect();
    write_all_or_nothing(&files)?;
    Ok(records)
}

/// Lower-case hexadecimal.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The YOLO dataset files: `yolo/data.yaml` and the link `yolo/images` to `images/` (so that
/// Ultralytics, which finds a label by swapping `images` for `labels` in an image's path, finds
/// `yolo/labels/`). Returns the records of the files.
fn write_yolo(out: &Path) -> Result<Vec<FileRecord>> {
    let yaml = swarmcam_core::dataset::yolo::data_yaml().into_bytes();
    let record = FileRecord {
        path: "yolo/data.yaml".into(),
        sha256: sha256_hex(&yaml),
    };
    write_all_or_nothing(&[(out.join(&record.path), yaml)])?;
    let link = out.join("yolo/images");
    if std::fs::symlink_metadata(&link).is_err() {
        #[cfg(unix)]
        std::os::unix::fs::symlink("../images", &link).map_err(Error::io("write", &link))?;
    }
    Ok(vec![record])
}

/// The dataset files streamed from the label files: `coco.json` and BOP's scene files, each
/// when its format is asked for.
struct Streams {
    coco: Option<CocoWriter>,
    bop: Option<BopWriter>,
}

impl Streams {
    fn create(out: &Path, output: &swarmcam_core::dataset::OutputSection) -> Result<Self> {
        let mut s = Streams {
            coco: None,
            bop: None,
        };
        if output.has(Format::Coco) {
            s.coco = Some(CocoWriter::create(out)?);
        }
        if output.has(Format::Bop) {
            match BopWriter::create(out) {
                Ok(b) => s.bop = Some(b),
                Err(e) => {
                    s.abandon();
                    return Err(e);
                }
            }
        }
        Ok(s)
    }

    /// Adds frame `i`: its image and COCO annotations, its BOP records.
    fn add(
        &mut self,
        out: &Path,
        i: u64,
        (image, annotations): (Image, &FrameAnnotations),
        labels: &DatasetLabels,
    ) -> Result<()> {
        if let Some(c) = self.coco.as_mut() {
            c.add(image, annotations)?;
        }
        if let Some(b) = self.bop.as_mut() {
            let frame = labels.bop.as_ref().ok_or_else(|| Error::Folder {
                path: out.to_path_buf(),
                message: format!("frame {i}'s label file has no BOP records"),
            })?;
            b.add(i, frame)?;
        }
        Ok(())
    }

    /// Puts every file in place: their records.
    fn finish(mut self) -> Result<Vec<FileRecord>> {
        let mut files = Vec::new();
        if let Some(c) = self.coco.take() {
            match c.finish() {
                Ok(r) => files.push(r),
                Err(e) => {
                    self.abandon();
                    return Err(e);
                }
            }
        }
        if let Some(b) = self.bop.take() {
            files.extend(b.finish()?);
        }
        Ok(files)
    }

    /// Removes the temporary files.
    fn abandon(self) {
        if let Some(c) = self.coco {
            c.file.abandon();
        }
        if let Some(b) = self.bop {
            b.abandon();
        }
    }
}

/// Writes the dataset's own files from the label files of `range` on disk (every frame
/// verified): `coco.json` when COCO is among the formats, the YOLO and BOP files when they
/// are, `preview.png` unless the run says not to, then `manifest.json` last, marking the
/// dataset complete. Returns the number of labelled tags that show in their images (the COCO
/// annotations) and the dataset's table.
pub(super) fn finish(
    out: &Path,
    run: &Run,
    config_json: &str,
    range: std::ops::Range<u64>,
) -> Result<(u64, DatasetTable)> {
    let output = &run.config.file().output;
    let mut streams = Streams::create(out, output)?;
    let mut frames = Vec::new();
    let mut adapters = BTreeSet::new();
    let (mut tags, mut annotation_ids) = (0, 0);
    let mut tally = Tally::default();
    let picks = preview_indices(range.clone());
    let mut picked = Vec::new();
    let total = range.end - range.start;
    let read = (|| -> Result<()> {
        for i in range {
            // Every frame here was just written with these hashes, verified by the resume, or
            // checked against its shard's manifest by the merge: only its labels are read.
            let (labels, label_bytes) = read_labels(out, i, &identity(config_json, run.seed, i))?
                .ok_or_else(|| Error::Folder {
                path: out.to_path_buf(),
                message: format!("frame {i} is missing or damaged after writing it"),
            })?;
            adapters.insert(labels.labels.adapter.clone());
            let image = Image {
                id: i,
                file_name: labels.frame.image.clone(),
                width: labels.labels.camera.width,
                height: labels.labels.camera.height,
            };
            // Annotation ids count on from the last frame's, COCO or not.
            let l = &labels.labels;
            let tag_annotations = coco::annotations(&image, &l.tags, annotation_ids + 1);
            tags += tag_annotations.len() as u64;
            annotation_ids += tag_annotations.len() as u64;
            tally.add(&labels, &tag_annotations);
            let rovers = coco::rover_annotations(&image, &l.rovers, annotation_ids + 1);
            annotation_ids += rovers.len() as u64;
            let annotations = FrameAnnotations {
                tags: tag_annotations,
                rovers,
            };
            streams.add(out, i, (image, &annotations), &labels)?;
            if run.preview && picks.binary_search(&i).is_ok() {
                picked.push(labels.clone());
            }
            let f = labels.frame;
            frames.push(ManifestFrame {
                index: i,
                image: f.image,
                image_sha256: f.image_sha256,
                labels: format!("labels/{}.json", frame_name(i)),
                labels_sha256: sha256_hex(&label_bytes),
                exr: f.exr,
                exr_sha256: f.exr_sha256,
                exports: f.exports,
            });
        }
        Ok(())
    })();
    if let Err(e) = read {
        streams.abandon();
        return Err(e);
    }
    let mut files = streams.finish()?;
    if output.has(Format::Bop) {
        files.extend(write_bop_models(out)?);
        link_bop_images(out, &frames)?;
    }
    if output.has(Format::Yolo) {
        files.extend(write_yolo(out)?);
    }
    if run.preview {
        let png = preview(out, &picked, total)?;
        files.push(FileRecord {
            path: "preview.png".into(),
            sha256: sha256_hex(&png),
        });
        write_all_or_nothing(&[(out.join("preview.png"), png)])?;
    }
    let table = tally.table();
    let manifest = Manifest {
        swarmcam_version: env!("CARGO_PKG_VERSION").to_string(),
        adapter: adapters.into_iter().collect::<Vec<_>>().join(", "),
        seed: run.seed,
        count: run.count,
        shard: run.shard.map(|(index, of)| Shard { index, of }),
        config_sha256: sha256_hex(config_json.as_bytes()),
        config: run.config.file().clone(),
        files,
        table: table.clone(),
        frames,
    };
    let mut manifest_json = serde_json::to_vec_pretty(&manifest)?;
    manifest_json.push(b'\n');
    write_all_or_nothing(&[(out.join("manifest.json"), manifest_json)])?;
    Ok((tags, table))
}
