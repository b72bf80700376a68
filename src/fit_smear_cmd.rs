//! `swarmcam fit-smear`: the visibility model's smear curve fitted, by maximum likelihood, to
//! the side tags a camera read in sweeps (`swarmcam sweep --by-smear --smear-tags FILE.json`),
//! beside the curve the model uses now.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use swarmcam_sim_bridge::trial::{smear_bin, SmearCurve, SmearTag, SMEAR_BINS_CELLS};

/// `swarmcam fit-smear`.
#[derive(Args)]
pub struct FitSmearArgs {
    /// Files `sweep --by-smear --smear-tags` wrote; their tags are pooled.
    #[arg(value_name = "FILE.json", required = true)]
    files: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// A `--smear-tags` file: only its tags are read.
#[derive(Deserialize)]
struct TagsFile {
    tags: Vec<SmearTag>,
}

/// A curve and how likely it makes what the camera read.
#[derive(Serialize)]
struct Scored {
    #[serde(flatten)]
    curve: SmearCurve,
    log_likelihood: f64,
}

/// One smear bin: the camera's reads beside both curves' mean chances.
#[derive(Serialize)]
struct Bin {
    cells: [Option<f64>; 2],
    tags: usize,
    camera: f64,
    model: f64,
    fitted: f64,
}

/// What `fit-smear` prints.
#[derive(Serialize)]
struct Fit {
    tags: usize,
    read: usize,
    model: Scored,
    fitted: Scored,
    bins: Vec<Bin>,
}

/// The tags of one `--smear-tags` file, each checked.
fn read_tags(path: &Path) -> Result<Vec<SmearTag>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let file: TagsFile = serde_json::from_slice(&bytes).map_err(|e| {
        anyhow::anyhow!(
            "{}: not a smear-tags file ({e}); write one with `swarmcam sweep --by-smear \
             --smear-tags FILE.json`",
            path.display()
        )
    })?;
    for (i, t) in file.tags.iter().enumerate() {
        if !(t.smear_cells.is_finite() && t.smear_cells >= 0.0) {
            bail!(
                "{}: tags[{i}].smear_cells = {}: use a finite smear of 0 or more",
                path.display(),
                t.smear_cells
            );
        }
        if !(t.cell_px.is_finite() && t.cell_px > 0.0) {
            bail!(
                "{}: tags[{i}].cell_px = {}: use a finite cell size over 0",
                path.display(),
                t.cell_px
            );
        }
    }
    Ok(file.tags)
}

/// The fit of `tags`, scored beside the model's curve, by bin.
fn fit(tags: &[SmearTag]) -> Result<Fit> {
    let read = tags.iter().filter(|t| t.read).count();
    let Some(fitted) = SmearCurve::fit(tags) else {
        bail!(
            "{} side tags, {read} read: too few, or all read or none, to fit a curve; sweep \
             turn rates that smear some tags past reading (`--param turn --values \
             0,30,60,90,120`)",
            tags.len()
        );
    };
    let model = SmearCurve::MODEL;
    let mut sums = [(0usize, 0usize, 0.0, 0.0); SMEAR_BINS_CELLS.len()];
    for t in tags {
        let s = &mut sums[smear_bin(t.smear_cells)];
        s.0 += 1;
        s.1 += usize::from(t.read);
        s.2 += model.chance(t.smear_cells, t.cell_px);
        s.3 += fitted.chance(t.smear_cells, t.cell_px);
    }
    let bins = sums
        .iter()
        .enumerate()
        .filter(|(_, s)| s.0 > 0)
        .map(|(i, &(n, r, m, f))| Bin {
            cells: [
                Some(SMEAR_BINS_CELLS[i]),
                SMEAR_BINS_CELLS.get(i + 1).copied(),
            ],
            tags: n,
            camera: r as f64 / n as f64,
            model: m / n as f64,
            fitted: f / n as f64,
        })
        .collect();
    Ok(Fit {
        tags: tags.len(),
        read,
        model: Scored {
            curve: model,
            log_likelihood: model.log_likelihood(tags),
        },
        fitted: Scored {
            curve: fitted,
            log_likelihood: fitted.log_likelihood(tags),
        },
        bins,
    })
}

/// Runs `swarmcam fit-smear`.
pub fn run(args: &FitSmearArgs) -> Result<()> {
    let mut tags = Vec::new();
    for path in &args.files {
        tags.extend(read_tags(path)?);
    }
    let f = fit(&tags)?;
    if args.json {
        crate::say!("{}", serde_json::to_string_pretty(&f)?);
        return Ok(());
    }
    crate::say!(
        "{} side tags ({} read) from {} file(s)",
        f.tags,
        f.read,
        args.files.len()
    );
    crate::say!(
        "{:<8} {:>6} {:>11} {:>13} {:>14} {:>15}",
        "curve",
        "still",
        "read_cells",
        "unread_cells",
        "image_blur_px",
        "log_likelihood"
    );
    for (name, s) in [("model", &f.model), ("fitted", &f.fitted)] {
        let c = &s.curve;
        crate::say!(
            "{:<8} {:>6.3} {:>11.3} {:>13.3} {:>14.2} {:>15.1}",
            name,
            c.still,
            c.read_cells,
            c.unread_cells,
            c.image_blur_px,
            s.log_likelihood
        );
    }
    crate::say!(
        "{:<12} {:>6} {:>7} {:>6} {:>7}",
        "smear cells",
        "tags",
        "camera",
        "model",
        "fitted"
    );
    for b in &f.bins {
        crate::say!(
            "{:<12} {:>6} {:>7.2} {:>6.2} {:>7.2}",
            crate::sweep_cmd::smear_range(b.cells),
            b.tags,
            b.camera,
            b.model,
            b.fitted
        );
    }
    Ok(())
}
