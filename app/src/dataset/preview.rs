//! A dataset's `preview.png`: a mosaic of [`PREVIEW_FRAMES`] frames spread evenly over the
//! run, each with its labels drawn on it ([`crate::overlay`]) and a caption (its index,
//! lighting, blur and how many of its labelled tags the detection core read), the legend below.

use std::path::Path;

use swarmcam_core::labels::BlurClass;

use super::DatasetLabels;
use crate::error::{Error, Result};
use crate::overlay::{self, OverlayStyle};
use crate::sheet::{self, Panel};

/// Frames in a preview (fewer when the run has fewer).
pub const PREVIEW_FRAMES: u64 = 16;
/// Its columns.
const COLUMNS: usize = 4;

/// The indices a preview of `range` shows: [`PREVIEW_FRAMES`] spread evenly from its first
/// frame to its last (all of them, when there are fewer).
pub fn preview_indices(range: std::ops::Range<u64>) -> Vec<u64> {
    let n = range.end.saturating_sub(range.start);
    if n <= PREVIEW_FRAMES {
        return range.collect();
    }
    (0..PREVIEW_FRAMES)
        .map(|k| range.start + k * (n - 1) / (PREVIEW_FRAMES - 1))
        .collect()
}

/// One frame of a preview: its index, lighting, labels and image.
pub struct PreviewFrame<'a> {
    /// Its index in the dataset.
    pub index: u64,
    /// Its lighting preset.
    pub lighting: swarmcam_core::scene::Lighting,
    /// Its labels.
    pub labels: &'a swarmcam_core::labels::FrameLabels,
    /// Its image, as its PNG holds it.
    pub image: &'a image::RgbImage,
}

/// The preview of `frames` (those [`preview_indices`] picks) of a dataset of `total` frames:
/// the mosaic `preview.png` holds.
pub fn preview_image(frames: &[PreviewFrame<'_>], total: u64) -> Result<image::RgbImage> {
    let style = OverlayStyle {
        scale: 1,
        legend: false,
    };
    let mut panels = Vec::with_capacity(frames.len());
    for f in frames {
        let (w, h) = f.image.dimensions();
        let drawn = overlay::overlay(w, h, f.image.as_raw(), f.labels, style)?;
        let shown = f.labels.tags.iter().filter(|t| t.shows_in_image());
        let (tags, read) = shown.fold((0, 0), |(n, r), t| (n + 1, r + usize::from(t.read)));
        let shot = &f.labels.shot;
        panels.push(Panel {
            image: drawn,
            caption: vec![
                format!(
                    "frame {}: {}, {:.2} ms",
                    f.index,
                    f.lighting.name(),
                    shot.exposure_s * 1e3
                ),
                format!(
                    "blur {:.1} px ({}), {read} of {tags} tags read",
                    shot.blur_px,
                    BlurClass::of(shot.blur_px).name()
                ),
            ],
        });
    }
    let title = format!(
        "swarmcam dataset preview: {} of {total} frames, labels drawn",
        frames.len()
    );
    let (_, width, _) = sheet::layout(&panels, COLUMNS, 0);
    let legend = overlay::legend(width.saturating_sub(16).max(400), 1)?;
    sheet::sheet(&title, &panels, COLUMNS, Some(&legend))
}

/// The preview's PNG bytes from the frames `picked` (their label files; images read from
/// `out`), `total` being the frames in the folder.
pub(super) fn preview(out: &Path, picked: &[DatasetLabels], total: u64) -> Result<Vec<u8>> {
    let mut images = Vec::with_capacity(picked.len());
    for l in picked {
        let path = out.join(&l.frame.image);
        let img = image::open(&path).map_err(|e| Error::BadFile {
            path: path.clone(),
            message: format!("cannot read it for the preview ({e})"),
        })?;
        images.push(img.to_rgb8());
    }
    let frames: Vec<PreviewFrame<'_>> = picked
        .iter()
        .zip(&images)
        .map(|(l, image)| PreviewFrame {
            index: l.frame.index,
            lighting: l.scenario.lighting,
            labels: &l.labels,
            image,
        })
        .collect();
    crate::files::encode_png(&preview_image(&frames, total)?)
}
