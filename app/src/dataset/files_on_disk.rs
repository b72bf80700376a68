//! A dataset folder's files: each frame's record and label file, the manifest, the frame
//! identity and hashes, reading frames back and checking them, and the COCO file and manifest
//! written from the label files.

use std::collections::BTreeSet;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use swarmcam_core::dataset::coco::{self, Coco, Image};
use swarmcam_core::dataset::{DatasetConfig, DatasetFile, Scenario};
use swarmcam_core::labels::FrameLabels;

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
    pub(super) frames: Vec<ManifestFrame>,
}

pub(super) fn sha256_hex(data: &[u8]) -> String {
    let digest = Sha256::digest(data);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

pub(super) fn canonical_config(config: &DatasetConfig) -> Result<String> {
    Ok(serde_json::to_string(config.file())?)
}

/// The identity of frame `index`: what it is made from.
pub(super) fn identity(config_json: &str, seed: u64, index: u64) -> String {
    sha256_hex(
        format!(
            "swarmcam {} dataset frame\nconfig {config_json}\nseed {seed}\nindex {index}\n",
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
    Ok(matches(&f.image, &f.image_sha256) && exr_ok)
}

/// Writes `coco.json` and `manifest.json` from the label files of `range` on disk (every frame
/// verified); returns the number of annotations. The COCO file is streamed (annotations as
/// each label file is read), so memory stays flat however many frames there are; the manifest
/// goes last, marking the dataset complete.
pub(super) fn finish(
    out: &Path,
    run: &Run,
    config_json: &str,
    range: std::ops::Range<u64>,
) -> Result<u64> {
    use std::io::Write;
    let skeleton = Coco::new(env!("CARGO_PKG_VERSION"));
    let coco_path = out.join("coco.json");
    let coco_tmp = out.join(format!(".coco.json.tmp{}", std::process::id()));
    let mut frames = Vec::new();
    let mut adapters = BTreeSet::new();
    let mut images = Vec::new();
    let mut next_id = 1u64;
    let cannot_write = |reason| Error::Io {
        action: "write",
        path: coco_path.clone(),
        reason,
    };
    let written = (|| -> Result<()> {
        let file = std::fs::File::create(&coco_tmp).map_err(cannot_write)?;
        let mut w = std::io::BufWriter::new(file);
        write!(
            w,
            "{{\"info\":{},\"categories\":{},\"annotations\":[",
            serde_json::to_string(&skeleton.info)?,
            serde_json::to_string(&skeleton.categories)?
        )
        .map_err(cannot_write)?;
        for i in range {
            // Every frame here was just written with these hashes, verified by the resume, or
            // checked against its shard's manifest by the merge: only its labels are read.
            let (labels, label_bytes) = read_labels(out, i, &identity(config_json, run.seed, i))?
                .ok_or_else(|| Error::Folder {
                path: out.to_path_buf(),
                message: format!("frame {i} is missing or damaged after writing it"),
            })?;
            let label_rel = format!("labels/{}.json", frame_name(i));
            adapters.insert(labels.labels.adapter.clone());
            let image = Image {
                id: i,
                file_name: labels.frame.image.clone(),
                width: labels.labels.camera.width,
                height: labels.labels.camera.height,
            };
            for a in coco::annotations(&image, &labels.labels.tags, next_id) {
                if next_id > 1 {
                    w.write_all(b",").map_err(cannot_write)?;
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
        writeln!(w, "],\"images\":{}}}", serde_json::to_string(&images)?).map_err(cannot_write)?;
        w.into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .map_err(cannot_write)?;
        std::fs::rename(&coco_tmp, &coco_path).map_err(cannot_write)?;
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
    write_all_or_nothing(&[(out.join("manifest.json"), manifest_json)])?;
    Ok(next_id - 1)
}
