//! `swarmcam dataset merge`: shard folders into one dataset, every file checked against its
//! shard's manifest, with one COCO file and one manifest, those of an unsharded run.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;

use super::files::{canonical_config, finish, sha256_hex, Manifest};
use super::Run;
use crate::output;

/// Arguments of `swarmcam dataset merge`.
#[derive(Args)]
pub(super) struct MergeArgs {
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

/// `swarmcam dataset merge`.
pub(super) fn merge(args: &MergeArgs) -> Result<()> {
    let start = Instant::now();
    if output::non_empty(&args.out)? {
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
