//! A frame's labels drawn on its image (`swarmcam overlay`, `render --overlay`, the dataset's
//! preview, Python's `Frame.overlay()`): each tag's quad in the colour of whether the detection
//! core read it, its first corner marked (so the order shows), its hidden corners crossed, its
//! id and visible fraction; each other rover's mask tinted and its box drawn; and a legend in a
//! band below the image. Text is set in the plots' shipped DejaVu Sans.

use glam::DVec2;
use plotters::coord::Shift;
use plotters::prelude::*;

use swarmcam_core::labels::{FrameLabels, RoverLabel, TagLabel};

use crate::error::{Error, Result};
use crate::plot::{font, plot_error, FAMILY};

/// A tag the detection core read in the frame.
pub const READ: RGBColor = RGBColor(40, 220, 90);
/// A labelled tag it did not read.
pub const NOT_READ: RGBColor = RGBColor(255, 60, 40);
/// Another rover's box and mask.
pub const ROVER: RGBColor = RGBColor(60, 150, 255);
/// The legend band's background.
const BAND: RGBColor = RGBColor(30, 30, 30);
/// How much of a rover's colour a pixel of its mask takes.
pub const MASK_TINT: f64 = 0.35;

/// How an overlay is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlayStyle {
    /// Output pixels per image pixel (nearest-neighbour): a label at image point p is drawn at
    /// `p * scale`.
    pub scale: u32,
    /// Whether the legend band goes below the image.
    pub legend: bool,
}

impl Default for OverlayStyle {
    /// Twice the image's size, where the labels' text is readable, with the legend.
    fn default() -> Self {
        OverlayStyle {
            scale: 2,
            legend: true,
        }
    }
}

/// The legend band's height at `scale`, pixels.
pub fn legend_height(scale: u32) -> u32 {
    10 + 8 * scale
}

/// The most output pixels per image pixel an overlay takes.
pub const MAX_SCALE: u32 = 8;
/// The most pixels an overlay may have (a 1080p frame at scale 4 is 33 million).
pub const MAX_OVERLAY_PX: u64 = 64 << 20;

/// `rgb` (`width` x `height`, row-major RGB8) with `labels` drawn on it: the image scaled by
/// `style.scale`, then the legend band below it if asked for. The labels must be of an image
/// of this size.
pub fn overlay(
    width: u32,
    height: u32,
    rgb: &[u8],
    labels: &FrameLabels,
    style: OverlayStyle,
) -> Result<image::RgbImage> {
    if (labels.camera.width, labels.camera.height) != (width, height) {
        return Err(Error::invalid(
            "labels",
            format!("{} x {}", labels.camera.width, labels.camera.height),
            format!(
                "the labels are of a {} x {} frame but the image is {width} x {height}; \
                 give the labels file written with this image",
                labels.camera.width, labels.camera.height
            ),
        ));
    }
    if !(1..=MAX_SCALE).contains(&style.scale) {
        return Err(Error::invalid(
            "scale",
            style.scale,
            format!("use 1 to {MAX_SCALE}"),
        ));
    }
    let pixels = (width as u64 * style.scale as u64) * (height as u64 * style.scale as u64);
    if pixels > MAX_OVERLAY_PX {
        return Err(Error::invalid(
            "scale",
            style.scale,
            format!(
                "a {width} x {height} image drawn {}x would be {pixels} pixels, over the \
                 {MAX_OVERLAY_PX} an overlay may have; use a smaller scale",
                style.scale
            ),
        ));
    }
    if rgb.len() as u64 != width as u64 * height as u64 * 3 {
        return Err(Error::Plot(
            "the image's pixels do not fill its size".into(),
        ));
    }
    let s = style.scale;
    let (w, h) = (width * s, height * s);
    let band = if style.legend { legend_height(s) } else { 0 };
    let mut out = vec![0u8; (w * (h + band) * 3) as usize];
    for (i, px) in tinted(rgb, width, height, &labels.rovers)
        .into_iter()
        .enumerate()
    {
        let (x, y) = (i as u32 % width, i as u32 / width);
        for dy in 0..s {
            let row = ((y * s + dy) * w + x * s) as usize * 3;
            for dx in 0..s as usize {
                out[row + dx * 3..row + dx * 3 + 3].copy_from_slice(&px);
            }
        }
    }
    font()?;
    {
        let root = BitMapBackend::with_buffer(&mut out, (w, h + band)).into_drawing_area();
        let (image_area, band_area) = root.split_vertically(h);
        for r in &labels.rovers {
            draw_rover(&image_area, r, s)?;
        }
        for t in &labels.tags {
            draw_tag(&image_area, t, s)?;
        }
        if style.legend {
            draw_legend(&band_area, s)?;
        }
        root.present().map_err(plot_error)?;
    }
    image::RgbImage::from_raw(w, h + band, out)
        .ok_or_else(|| Error::Plot("the overlay has the wrong size".into()))
}

/// One channel moved [`MASK_TINT`] of the way to the rover colour's.
fn blend(a: u8, b: u8) -> u8 {
    (a as f64 + (b as f64 - a as f64) * MASK_TINT).round() as u8
}

/// The image's pixels, those of each rover's mask moved [`MASK_TINT`] of the way to
/// [`ROVER`].
fn tinted(rgb: &[u8], width: u32, height: u32, rovers: &[RoverLabel]) -> Vec<[u8; 3]> {
    let mut px: Vec<[u8; 3]> = rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let colour = [ROVER.0, ROVER.1, ROVER.2];
    for r in rovers.iter().filter(|r| r.mask.size == [height, width]) {
        // COCO's run lengths, column by column, starting with a run of 0.
        let mut start = 0u64;
        for (k, &run) in r.mask.counts.iter().enumerate() {
            let end = start + run as u64;
            if k % 2 == 1 {
                for j in start..end.min(width as u64 * height as u64) {
                    let (x, y) = (j / height as u64, j % height as u64);
                    let p = &mut px[(y * width as u64 + x) as usize];
                    *p = [0, 1, 2].map(|c| blend(p[c], colour[c]));
                }
            }
            start = end;
        }
    }
    px
}

/// An image point (label pixels, AprilTag convention) on the scaled canvas, held within a
/// margin of it (text and marks placed from it stay near; lines are clipped by [`segment`]).
fn at(p: DVec2, s: u32) -> (i32, i32) {
    let q = (p * s as f64).clamp(DVec2::splat(-1e5), DVec2::splat(1e5));
    (q.x.floor() as i32, q.y.floor() as i32)
}

/// Draws the segment from image point `a` to `b` (label pixels) on the scaled canvas, clipped
/// to it first (Liang-Barsky), so that a corner far off the image costs nothing.
fn segment(area: &Area<'_>, (a, b): (DVec2, DVec2), s: u32, colour: RGBColor) -> Result<()> {
    let (w, h) = area.dim_in_pixel();
    let (p, q) = (a * s as f64, b * s as f64);
    let d = q - p;
    let (lo, hi) = (DVec2::ZERO, DVec2::new(w as f64 - 1.0, h as f64 - 1.0));
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (den, num) in [
        (-d.x, p.x - lo.x),
        (d.x, hi.x - p.x),
        (-d.y, p.y - lo.y),
        (d.y, hi.y - p.y),
    ] {
        if den == 0.0 {
            if num < 0.0 {
                return Ok(());
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0
        .partial_cmp(&t1)
        .is_none_or(|o| o == std::cmp::Ordering::Greater)
    {
        return Ok(()); // outside, or not finite
    }
    let pt = |t: f64| {
        let v = p + d * t;
        (v.x.floor() as i32, v.y.floor() as i32)
    };
    // Bresenham: whole pixels of the colour itself (plotters' thin lines are anti-aliased).
    let ((mut x, mut y), (x1, y1)) = (pt(t0), pt(t1));
    let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
    let (sx, sy) = ((x1 - x).signum(), (y1 - y).signum());
    let mut err = dx + dy;
    loop {
        area.draw_pixel((x, y), &colour).map_err(plot_error)?;
        if x == x1 && y == y1 {
            return Ok(());
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A tag's quad, first corner, hidden corners and caption.
fn draw_tag(area: &Area<'_>, t: &TagLabel, s: u32) -> Result<()> {
    let colour = if t.read { READ } else { NOT_READ };
    let exact = t.corners_px.map(DVec2::from);
    if !exact.iter().all(|c| c.is_finite()) {
        return Ok(());
    }
    for k in 0..4 {
        segment(area, (exact[k], exact[(k + 1) % 4]), s, colour)?;
    }
    let corners = exact.map(|c| at(c, s));
    if t.short_side_px() < MARKED_SIDE_PX {
        return Ok(()); // too small for its marks and caption to show more than clutter
    }
    let r = (2 + s as i32).min(6);
    area.draw(&Circle::new(corners[0], r, colour.filled()))
        .map_err(plot_error)?;
    for (k, &seen) in t.corners_visible.iter().enumerate() {
        if !seen {
            let (x, y) = corners[k];
            for (dx, dy) in [(r, r), (r, -r)] {
                let line = vec![(x - dx, y - dy), (x + dx, y + dy)];
                area.draw(&PathElement::new(line, WHITE.stroke_width(1)))
                    .map_err(plot_error)?;
            }
        }
    }
    if t.short_side_px() < CAPTIONED_SIDE_PX && !t.read {
        return Ok(());
    }
    let caption = format!("{} {:.0}%", t.id, t.visible_fraction * 100.0);
    let top = corners.iter().map(|c| c.1).min().unwrap_or(0);
    let left = corners.iter().map(|c| c.0).min().unwrap_or(0);
    label(area, &caption, (left, top - 2), colour, s)
}

/// Tags whose shorter side is under this many image pixels get their quad only: no corner
/// marks, no caption (far tags, which no detector reads, would bury the near ones).
pub const MARKED_SIDE_PX: f64 = 8.0;

/// Tags the detection core did not read get their id and visible fraction written only from
/// this shorter side on, image pixels (read tags always do).
pub const CAPTIONED_SIDE_PX: f64 = 16.0;

/// Text with a dark box behind it, its bottom-left at `pos` (kept inside the area).
fn label(area: &Area<'_>, text: &str, pos: (i32, i32), colour: RGBColor, s: u32) -> Result<()> {
    let size = 6.0 + 3.0 * s as f64;
    let style = (FAMILY, size).into_font().color(&colour);
    let (tw, th) = area.estimate_text_size(text, &style).map_err(plot_error)?;
    let (aw, ah) = area.dim_in_pixel();
    let x = pos.0.clamp(0, (aw as i32 - tw as i32 - 2).max(0));
    let y = (pos.1 - th as i32).clamp(0, (ah as i32 - th as i32 - 1).max(0));
    area.draw(&Rectangle::new(
        [(x - 1, y), (x + tw as i32 + 1, y + th as i32)],
        RGBColor(0, 0, 0).mix(0.6).filled(),
    ))
    .map_err(plot_error)?;
    area.draw(&Text::new(text.to_string(), (x, y), style))
        .map_err(plot_error)
}

/// A rover's box and its index and distance.
fn draw_rover(area: &Area<'_>, r: &RoverLabel, s: u32) -> Result<()> {
    let [x, y, w, h] = r.bbox_px;
    let box_corners = [
        DVec2::new(x, y),
        DVec2::new(x + w, y),
        DVec2::new(x + w, y + h),
        DVec2::new(x, y + h),
    ];
    if !box_corners.iter().all(|c| c.is_finite()) {
        return Ok(());
    }
    for k in 0..4 {
        segment(area, (box_corners[k], box_corners[(k + 1) % 4]), s, ROVER)?;
    }
    let lo = at(box_corners[0], s);
    let text = format!("rover {} {:.1} m", r.index, r.distance_m);
    label(area, &text, (lo.0, lo.1 - 1), ROVER, s)
}

/// The legend: what the colours and marks mean.
fn draw_legend(area: &Area<'_>, s: u32) -> Result<()> {
    area.fill(&BAND).map_err(plot_error)?;
    let size = 6.0 + 3.0 * s as f64;
    let (_, bh) = area.dim_in_pixel();
    let mid = bh as i32 / 2;
    let mut x = 6;
    let entries: [(&str, RGBColor, Mark); 5] = [
        ("read", READ, Mark::Square),
        ("not read", NOT_READ, Mark::Square),
        ("first corner", READ, Mark::Dot),
        ("hidden corner", WHITE, Mark::Cross),
        ("rover", ROVER, Mark::Square),
    ];
    let r = (2 + s as i32).min(6);
    for (text, colour, mark) in entries {
        match mark {
            Mark::Square => area
                .draw(&Rectangle::new(
                    [(x, mid - r), (x + 2 * r, mid + r)],
                    colour.stroke_width(1),
                ))
                .map_err(plot_error)?,
            Mark::Dot => area
                .draw(&Circle::new((x + r, mid), r, colour.filled()))
                .map_err(plot_error)?,
            Mark::Cross => {
                for (dx, dy) in [(r, r), (r, -r)] {
                    let line = vec![(x + r - dx, mid - dy), (x + r + dx, mid + dy)];
                    area.draw(&PathElement::new(line, colour.stroke_width(1)))
                        .map_err(plot_error)?;
                }
            }
        }
        x += 2 * r + 4;
        let style = (FAMILY, size).into_font().color(&WHITE);
        let (tw, th) = area.estimate_text_size(text, &style).map_err(plot_error)?;
        area.draw(&Text::new(text, (x, mid - th as i32 / 2), style))
            .map_err(plot_error)?;
        x += tw as i32 + 10;
    }
    Ok(())
}

/// A legend entry's mark.
#[derive(Clone, Copy)]
enum Mark {
    Square,
    Dot,
    Cross,
}

/// A frame's labels from `path`: the JSON `render --labels` writes, or a dataset's label file
/// (which holds the same keys). One line naming the file when it is missing or not labels.
pub fn read_labels(path: &std::path::Path) -> Result<FrameLabels> {
    let bytes = std::fs::read(path).map_err(Error::io("read", path))?;
    let de = &mut serde_json::Deserializer::from_slice(&bytes);
    serde_path_to_error::deserialize(de).map_err(|e| Error::BadFile {
        path: path.to_path_buf(),
        message: format!(
            "not a frame's labels ({}{}); give the JSON that `swarmcam render --labels` or a \
             dataset's labels/ folder holds",
            match e.path().to_string().as_str() {
                "." => String::new(),
                p => format!("at `{p}`: "),
            },
            e.inner()
        ),
    })
}

/// The image at `path` and its labels drawn on it ([`overlay`]): the image must be the frame
/// the labels were written with (the same size).
pub fn overlay_files(
    image: &std::path::Path,
    labels: &std::path::Path,
    style: OverlayStyle,
) -> Result<image::RgbImage> {
    let labels_of = read_labels(labels)?;
    let img = crate::vision::read_rgb(image)?;
    let (w, h) = img.dimensions();
    if (labels_of.camera.width, labels_of.camera.height) != (w, h) {
        return Err(Error::BadFile {
            path: image.to_path_buf(),
            message: format!(
                "is {w} x {h} but {} labels a {} x {} frame; give the image those labels were \
                 written with",
                labels.display(),
                labels_of.camera.width,
                labels_of.camera.height
            ),
        });
    }
    overlay(w, h, img.as_raw(), &labels_of, style)
}

/// The legend band alone, `width` pixels wide, with its text at `scale` (the dataset preview's
/// footer).
pub fn legend(width: u32, scale: u32) -> Result<image::RgbImage> {
    font()?;
    let h = legend_height(scale);
    let mut rgb = vec![0u8; (width * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, h)).into_drawing_area();
        draw_legend(&root, scale)?;
        root.present().map_err(plot_error)?;
    }
    image::RgbImage::from_raw(width, h, rgb)
        .ok_or_else(|| Error::Plot("the legend has the wrong size".into()))
}
