//! Sheets of captioned frames: the dataset's `preview.png` and the quick start's contact sheet.
//! Each panel is an image with a few caption lines below it, in a grid under a title, with an
//! optional footer (a legend) across the bottom. Text is set in the plots' DejaVu Sans.

use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::plot::{font, plot_error, FAMILY};

/// One captioned image of a sheet.
#[derive(Clone, Debug)]
pub struct Panel {
    /// The image.
    pub image: image::RgbImage,
    /// Lines below it.
    pub caption: Vec<String>,
}

/// The space between panels and around the sheet, pixels.
const GAP: u32 = 8;
/// Caption text size, pixels.
const CAPTION_PX: u32 = 13;
/// Title text size, pixels.
const TITLE_PX: u32 = 18;
/// The sheet's background.
const PAPER: RGBColor = RGBColor(245, 245, 245);

/// Where panel `k` of a sheet lies: its image's top-left corner and size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PanelPlace {
    /// Left edge of the panel's image, sheet pixels.
    pub x: u32,
    /// Top edge of the panel's image, sheet pixels.
    pub y: u32,
}

/// The sheet's layout: each panel's place and the sheet's size.
pub fn layout(panels: &[Panel], columns: usize, footer_h: u32) -> (Vec<PanelPlace>, u32, u32) {
    let columns = columns.max(1) as u32;
    let tile_w = panels.iter().map(|p| p.image.width()).max().unwrap_or(0);
    let tile_h = panels.iter().map(|p| p.image.height()).max().unwrap_or(0);
    let lines = panels.iter().map(|p| p.caption.len()).max().unwrap_or(0) as u32;
    let caption_h = lines * (CAPTION_PX + 3) + 4;
    let rows = (panels.len() as u32).div_ceil(columns);
    let head = GAP + TITLE_PX + GAP;
    let places = (0..panels.len() as u32)
        .map(|k| PanelPlace {
            x: GAP + (k % columns) * (tile_w + GAP),
            y: head + (k / columns) * (tile_h + caption_h + GAP),
        })
        .collect();
    let width = GAP + columns.min(panels.len().max(1) as u32) * (tile_w + GAP);
    let height = head + rows * (tile_h + caption_h + GAP) + footer_h;
    (places, width, height)
}

/// The sheet: `title` on top, `panels` in `columns`, each with its caption below, then
/// `footer` (drawn at its own size, left-aligned) at the bottom.
pub fn sheet(
    title: &str,
    panels: &[Panel],
    columns: usize,
    footer: Option<&image::RgbImage>,
) -> Result<image::RgbImage> {
    let footer_h = footer.map_or(0, |f| f.height() + GAP);
    let (places, width, height) = layout(panels, columns, footer_h);
    let width = width.max(footer.map_or(0, |f| f.width() + 2 * GAP));
    let mut canvas =
        image::RgbImage::from_pixel(width, height, image::Rgb([PAPER.0, PAPER.1, PAPER.2]));
    for (p, at) in panels.iter().zip(&places) {
        image::imageops::replace(&mut canvas, &p.image, at.x as i64, at.y as i64);
    }
    if let Some(f) = footer {
        image::imageops::replace(
            &mut canvas,
            f,
            GAP as i64,
            (height - f.height() - GAP) as i64,
        );
    }
    font()?;
    let mut rgb = canvas.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        let title_style = (FAMILY, TITLE_PX as f64).into_font().color(&BLACK);
        root.draw(&Text::new(
            title.to_string(),
            (GAP as i32, GAP as i32),
            title_style,
        ))
        .map_err(plot_error)?;
        let style = (FAMILY, CAPTION_PX as f64).into_font().color(&BLACK);
        for (p, at) in panels.iter().zip(&places) {
            for (k, line) in p.caption.iter().enumerate() {
                let y = at.y + p.image.height() + 3 + k as u32 * (CAPTION_PX + 3);
                root.draw(&Text::new(
                    line.clone(),
                    (at.x as i32, y as i32),
                    style.clone(),
                ))
                .map_err(plot_error)?;
            }
        }
        root.present().map_err(plot_error)?;
    }
    image::RgbImage::from_raw(width, height, rgb)
        .ok_or_else(|| Error::Plot("the sheet has the wrong size".into()))
}
