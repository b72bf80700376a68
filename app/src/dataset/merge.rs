//! `dataset merge`: shard folders into one dataset, every file checked against its shard's
//! manifest, with one COCO file and one manifest, those of an unsharded run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::files_on_disk::{canonical_config, finish, remove_temporaries, sha256_hex, Manifest};
use super::{Run, Summary};
use crate::error::{Error, Result};
use crate::files::{non_empty, write_all_or_nothing};

/// An error about folder `path`.
fn folder(path: &Path, message: impl Into<String>) -> Error {
    Error::Folder {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads the manifest of a finished shard folder.
fn read_manifest(dir: &Path) -> Result<Manifest> {
    let p = dir.join("manifest.json");
    let text = std::fs::read(&p).map_err(|reason| Error::BadFile {
        path: p.clone(),
        message: format!(
            "cannot read it ({reason}): is {} a finished dataset folder (resume it first)?",
            dir.display()
        ),
    })?;
    serde_json::from_slice(&text).map_err(|_| Error::BadFile {
        path: p,
        message: "not a swarmcam manifest".into(),
    })
}

/// Merges `shards` (folders made by `dataset --shard I/N`) into the new or empty folder `out`,
/// with its `preview.png` when `preview` holds; with `resume`, finishes a merge into `out` that
/// was cut off (its temporaries removed, the files already there with their manifest's hash
/// kept, the rest copied), to the bytes an uninterrupted merge writes.
pub fn merge(shards: &[PathBuf], out: &Path, preview: bool, resume: bool) -> Result<Summary> {
    let start = Instant::now();
    if !resume && non_empty(out)? {
        return Err(folder(
            out,
            "not empty: the merged folder must be new or empty (--resume finishes a merge that was cut off there)",
        ));
    }
    let Some(first_dir) = shards.first() else {
        return Err(folder(out, "give the shard folders to merge"));
    };
    let mut manifests = Vec::new();
    for dir in shards {
        manifests.push((dir.clone(), read_manifest(dir)?));
    }
    let first = &manifests[0].1;
    for (dir, m) in &manifests[1..] {
        if m.config_sha256 != first.config_sha256
            || m.seed != first.seed
            || m.count != first.count
            || m.swarmcam_version != first.swarmcam_version
        {
            return Err(folder(
                dir,
                format!(
                    "not a shard of the dataset in {} (their config, seed, count or swarmcam version differ)",
                    first_dir.display()
                ),
            ));
        }
    }
    let count = first.count;
    let mut owner: Vec<Option<usize>> = vec![None; count as usize];
    for (k, (dir, m)) in manifests.iter().enumerate() {
        for f in &m.frames {
            let slot = owner.get_mut(f.index as usize).ok_or_else(|| {
                folder(dir, format!("frame {} is past the count {count}", f.index))
            })?;
            if let Some(other) = slot {
                return Err(folder(
                    dir,
                    format!(
                        "frame {} is in {} too: merge each shard once",
                        f.index,
                        manifests[*other].0.display()
                    ),
                ));
            }
            *slot = Some(k);
        }
    }
    if let Some(missing) = owner.iter().position(Option::is_none) {
        return Err(folder(
            out,
            format!(
                "frame {missing} is in none of the folders: merge every shard 0/N .. N-1/N of the dataset"
            ),
        ));
    }
    let config = first.config.clone().validate("merged manifest")?;
    let dirs = super::folders(out, &config);
    for d in &dirs {
        std::fs::create_dir_all(d).map_err(Error::io("create", d))?;
    }
    if resume {
        for d in dirs.iter().map(PathBuf::as_path).chain([out]) {
            remove_temporaries(d)?;
        }
    }
    let mut made = 0;
    for (dir, m) in &manifests {
        for f in &m.frames {
            let mut files = vec![
                (&f.image, Some(&f.image_sha256)),
                (&f.labels, Some(&f.labels_sha256)),
            ];
            if let (Some(e), Some(h)) = (&f.exr, &f.exr_sha256) {
                files.insert(0, (e, Some(h)));
            }
            for (k, e) in f.exports.iter().enumerate() {
                files.insert(k, (&e.path, Some(&e.sha256)));
            }
            let mut copies = Vec::new();
            for (rel, hash) in files {
                let dst = out.join(rel);
                if resume
                    && hash.is_some_and(|h| std::fs::read(&dst).is_ok_and(|d| sha256_hex(&d) == *h))
                {
                    continue;
                }
                let src = dir.join(rel);
                let data = std::fs::read(&src).map_err(Error::io("read", &src))?;
                if hash.is_some_and(|h| *h != sha256_hex(&data)) {
                    return Err(Error::BadFile {
                        path: src,
                        message: format!(
                            "its SHA-256 differs from {}'s manifest: the file is damaged; resume that shard",
                            dir.display()
                        ),
                    });
                }
                copies.push((dst, data));
            }
            made += u64::from(!copies.is_empty());
            write_all_or_nothing(&copies)?;
        }
    }
    let run = Run {
        out: out.to_path_buf(),
        count,
        seed: first.seed,
        config,
        jobs: 1,
        shard: None,
        resume: true,
        adapter: None,
        preview,
    };
    let config_json = canonical_config(&run.config)?;
    let (tags, table) = finish(out, &run, &config_json, 0..count)?;
    Ok(Summary {
        frames: count,
        made,
        kept: count - made,
        tags,
        table,
        seconds: start.elapsed().as_secs_f64(),
    })
}
