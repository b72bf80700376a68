//! Plots as PNG, drawn with `plotters`: every one with a title, labelled axes with units and
//! ticks, a legend, and the error maps a colour bar in metres. Text is set in DejaVu Sans,
//! shipped in `assets/fonts/` and embedded in the binary, so a plot looks the same on every
//! machine.

use std::sync::Once;

use glam::DVec2;
use plotters::coord::Shift;
use plotters::prelude::*;

use swarmcam_core::fov::{self, Trapezoid};

use crate::error::{Error, Result};
use crate::files;
use crate::sweep::{Param, Point};

/// The font every plot's text is set in.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// The family name plots ask for.
pub(crate) const FAMILY: &str = "sans-serif";
/// Plot colours: the measured (rendered) data, the report's, the fitted or derived.
const RENDERED: RGBColor = RGBColor(30, 90, 220);
const REPORT: RGBColor = RGBColor(220, 30, 30);
const MEASURED: RGBColor = RGBColor(20, 160, 60);
pub(crate) const GRID: RGBColor = RGBColor(225, 225, 225);

/// Registers the shipped font once.
pub(crate) fn font() -> Result<()> {
    static REGISTER: Once = Once::new();
    let mut result = Ok(());
    REGISTER.call_once(|| {
        result = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| Error::Plot("the shipped DejaVu Sans font did not load".into()));
    });
    result
}

/// A plotters error as this crate's.
pub(crate) fn plot_error(e: impl std::fmt::Display) -> Error {
    Error::Plot(e.to_string())
}

/// Draws `draw` onto a white `w` x `h` canvas and encodes it as PNG.
pub(crate) fn canvas(
    w: u32,
    h: u32,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<Vec<u8>> {
    font()?;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        draw(&root)?;
        root.present().map_err(plot_error)?;
    }
    let img = image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| Error::Plot("the canvas has the wrong size".into()))?;
    files::encode_png(&img)
}

/// The axis label of a swept parameter, with its unit.
fn param_axis(param: Param) -> &'static str {
    match param {
        Param::Speed => "forward speed (m/s)",
        Param::Turn => "turn rate (deg/s)",
        Param::Exposure => "exposure (ms)",
        Param::MinExposure => "the auto-exposure's shortest exposure (ms)",
        Param::SunElevation => "sun elevation (deg)",
        Param::SunBearing => "sun bearing from the heading (deg)",
        Param::Distance => "distance ahead of the lens (m)",
        Param::RollingShutter => "rolling-shutter read-out (ms)",
    }
}

/// The sweep's fraction of labelled tags read against the swept value: a point a value, joined.
pub fn sweep(param: Param, points: &[Point]) -> Result<Vec<u8>> {
    let lo = points.iter().map(|p| p.value).fold(f64::INFINITY, f64::min);
    let hi = points
        .iter()
        .map(|p| p.value)
        .fold(f64::NEG_INFINITY, f64::max);
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
    let labelled: usize = points.iter().map(|p| p.labelled).sum();
    canvas(640, 420, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("Tags read by the detector, by {}", param.name()),
                (FAMILY, 20),
            )
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..1.0)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc(param_axis(param))
            .y_desc("fraction of labelled tags read")
            .label_style((FAMILY, 13))
            .light_line_style(GRID)
            .draw()
            .map_err(plot_error)?;
        let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.value, p.fraction_read)).collect();
        chart
            .draw_series(LineSeries::new(xy.clone(), RENDERED.stroke_width(2)))
            .map_err(plot_error)?
            .label(if points.iter().any(|p| p.external.is_some()) {
                format!("the detection core ({labelled} labelled tags)")
            } else {
                format!("rendered frames ({labelled} labelled tags)")
            })
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RENDERED.stroke_width(2)));
        chart
            .draw_series(xy.iter().map(|&p| Circle::new(p, 4, RENDERED.filled())))
            .map_err(plot_error)?;
        let other: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|p| Some((p.value, p.external.as_ref()?.fraction_read)))
            .collect();
        if let Some(name) = points.iter().find_map(|p| Some(&p.external.as_ref()?.name)) {
            chart
                .draw_series(LineSeries::new(other.clone(), MEASURED.stroke_width(2)))
                .map_err(plot_error)?
                .label(format!("{name}, the same frames"))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], MEASURED.stroke_width(2))
                });
            chart
                .draw_series(
                    other
                        .iter()
                        .map(|&p| TriangleMarker::new(p, 5, MEASURED.filled())),
                )
                .map_err(plot_error)?;
        }
        legend(&mut chart)
    })
}

/// Draws a chart's legend in its upper right corner.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<()> {
    legend_at(chart, SeriesLabelPosition::UpperRight, 13)
}

/// Draws a chart's legend at `position`, its text `size` px: on a white ground, framed.
pub(crate) fn legend_at<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    size: u32,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FAMILY, size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)
}

/// The visible ground from above, robot frame (x^r right, y^r forward, metres): the rendered
/// footprint (the image border's ground points), the points measured on it, and the report's
/// tape-measure points and trapezoid.
pub fn fov(pts: &[Option<DVec2>], w: u32, h: u32, t: &Trapezoid) -> Result<Vec<u8>> {
    // Footprint: the pixel-centre ground points along the image border.
    let idx = |x: u32, y: u32| pts[(y * w + x) as usize];
    let mut border: Vec<DVec2> = Vec::new();
    border.extend((0..w).filter_map(|x| idx(x, h - 1)));
    border.extend((0..h).rev().filter_map(|y| idx(w - 1, y)));
    border.extend((0..w).rev().filter_map(|x| idx(x, 0)));
    border.extend((0..h).filter_map(|y| idx(0, y)));
    let r = fov::REPORT;
    let hw = r.half_width_at_1_27_m.unwrap_or(0.56);
    let report = [
        (-r.half_width_near_m, r.near_m),
        (r.half_width_near_m, r.near_m),
        (hw, 1.27),
        (-hw, 1.27),
        (-r.half_width_near_m, r.near_m),
    ];
    let mut ours = vec![
        (0.0, t.near_m),
        (0.0, t.far_m),
        (-t.half_width_near_m, t.near_m),
        (t.half_width_near_m, t.near_m),
    ];
    if let Some(hw) = t.half_width_at_1_27_m {
        ours.extend([(-hw, 1.27), (hw, 1.27)]);
    }
    canvas(640, 720, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption("Visible ground, seen from above", (FAMILY, 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(-0.8..0.8, 0.0..1.6)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("x, right of the lens (m)")
            .y_desc("y, ahead of the lens (m)")
            .label_style((FAMILY, 13))
            .light_line_style(GRID)
            .draw()
            .map_err(plot_error)?;
        let foot: Vec<(f64, f64)> = border.iter().map(|p| (p.x, p.y)).collect();
        chart
            .draw_series(LineSeries::new(foot, RENDERED.stroke_width(2)))
            .map_err(plot_error)?
            .label("rendered footprint")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RENDERED.stroke_width(2)));
        chart
            .draw_series(ours.iter().map(|&p| Circle::new(p, 4, MEASURED.filled())))
            .map_err(plot_error)?
            .label("measured on the render")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, MEASURED.filled()));
        chart
            .draw_series(LineSeries::new(report, REPORT.stroke_width(2)))
            .map_err(plot_error)?
            .label("report (tape measure)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], REPORT.stroke_width(2)));
        let report_pts = report[..4].iter().copied().chain([(0.0, r.far_m)]);
        chart
            .draw_series(report_pts.map(|p| Circle::new(p, 4, REPORT.filled())))
            .map_err(plot_error)?;
        legend(&mut chart)
    })
}

/// A colour for t in 0..1: dark blue through green to yellow (a viridis-like ramp).
fn ramp(t: f64) -> RGBColor {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let c = |k: usize| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// An error map of a `w` x `h` image: each pixel coloured by its ground error from 0 to `max_m`
/// metres (grey where the pixel sees no ground), titled `title`, with a colour bar in metres.
pub fn heat_map(title: &str, w: u32, h: u32, err: &[Option<f64>], max_m: f64) -> Result<Vec<u8>> {
    const SCALE: u32 = 2;
    let (cw, ch) = (w * SCALE + 320, h * SCALE + 110);
    canvas(cw, ch, |root| {
        let (map_area, bar_area) = root.split_horizontally(w * SCALE + 90);
        let mut chart = ChartBuilder::on(&map_area)
            .caption(title, (FAMILY, 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..w as f64, h as f64..0.0)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("column (px)")
            .y_desc("row (px)")
            .label_style((FAMILY, 13))
            .draw()
            .map_err(plot_error)?;
        let cells = err.iter().enumerate().map(|(i, e)| {
            let (x, y) = ((i as u32 % w) as f64, (i as u32 / w) as f64);
            let colour = e.map_or(RGBColor(150, 150, 150), |e| ramp(e / max_m));
            Rectangle::new([(x, y), (x + 1.0, y + 1.0)], colour.filled())
        });
        chart.draw_series(cells).map_err(plot_error)?;
        colour_bar(&bar_area, max_m)
    })
}

/// A vertical colour bar from 0 to `max_m` metres, labelled.
fn colour_bar(area: &DrawingArea<BitMapBackend<'_>, Shift>, max_m: f64) -> Result<()> {
    let mut bar = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(50)
        .margin_left(10)
        .margin_right(90)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..1.0, 0.0..max_m)
        .map_err(plot_error)?;
    let digits = if max_m >= 1.0 { 1 } else { 3 };
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.digits$}"))
        .y_desc("ground error (m)")
        .label_style((FAMILY, 13))
        .draw()
        .map_err(plot_error)?;
    const STEPS: usize = 100;
    bar.draw_series((0..STEPS).map(|k| {
        let (a, b) = (k as f64 / STEPS as f64, (k + 1) as f64 / STEPS as f64);
        // From 0.3: a gap between the tick labels and the bar.
        Rectangle::new([(0.3, a * max_m), (1.0, b * max_m)], ramp(a).filled())
    }))
    .map_err(plot_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(png: &[u8]) -> image::RgbImage {
        image::load_from_memory_with_format(png, image::ImageFormat::Png)
            .expect("a PNG")
            .to_rgb8()
    }

    /// Pixels in the box (x0, y0, x1, y1) that are neither white nor the plot's own colours:
    /// dark grey to black, as text is set.
    fn dark_pixels(img: &image::RgbImage, b: (u32, u32, u32, u32)) -> usize {
        let mut n = 0;
        for y in b.1..b.3 {
            for x in b.0..b.2 {
                let p = img.get_pixel(x, y).0;
                n += usize::from(p.iter().all(|&c| c < 110));
            }
        }
        n
    }

    fn point(value: f64, fraction_read: f64) -> Point {
        Point {
            value,
            frames: 1,
            labelled: 10,
            detected: (fraction_read * 10.0) as usize,
            fraction_read,
            mean_blur_px: 0.0,
            mean_world_error_m: None,
            mean_exposure_ms: 10.0,
            blobs: None,
            deblurred: None,
            external: None,
        }
    }

    /// Issue 16: plots decode as PNGs of their size, with text set in the title band and along
    /// both axes (tick labels and axis names), and the data drawn in its colour.
    #[test]
    fn issue_16_plots_have_titles_axes_and_legends() {
        let points = [point(0.0, 0.8), point(30.0, 0.6), point(60.0, 0.2)];
        let img = decode(&sweep(Param::Turn, &points).unwrap());
        assert_eq!(img.dimensions(), (640, 420));
        // Title band, x-axis band, y-axis band.
        assert!(dark_pixels(&img, (100, 0, 540, 34)) > 150, "title");
        assert!(dark_pixels(&img, (70, 380, 630, 420)) > 150, "x axis text");
        assert!(dark_pixels(&img, (0, 40, 60, 380)) > 150, "y axis text");
        let blue = img.pixels().filter(|p| p.0 == [30, 90, 220]).count();
        assert!(blue > 100, "the data line: {blue}");

        let (mw, mh) = (160u32, 120u32);
        let err: Vec<Option<f64>> = (0..mw * mh)
            .map(|i| (i % mw > 2).then_some(i as f64 / (mw * mh) as f64))
            .collect();
        let img = decode(&heat_map("Paper model", mw, mh, &err, 1.0).unwrap());
        assert_eq!(img.dimensions(), (mw * 2 + 320, mh * 2 + 110));
        let (w, h) = img.dimensions();
        assert!(dark_pixels(&img, (0, 0, w, 30)) > 50, "title");
        assert!(
            dark_pixels(&img, (w - 230, 30, w, h)) > 100,
            "colour bar text"
        );
        assert!(dark_pixels(&img, (0, 30, 60, h)) > 50, "row axis text");
        // The colour bar holds the ramp from end to end, beside the map's own pixels.
        let bar = image::imageops::crop_imm(&img, w - 230, 0, 230, h).to_image();
        let colours: std::collections::HashSet<[u8; 3]> = bar.pixels().map(|p| p.0).collect();
        let ramp_colours = (0..=20)
            .map(|k| ramp(k as f64 / 20.0))
            .filter(|c| {
                colours.iter().any(|p| {
                    p.iter()
                        .zip([c.0, c.1, c.2])
                        .all(|(a, b)| a.abs_diff(b) <= 6)
                })
            })
            .count();
        assert!(
            ramp_colours >= 19,
            "{ramp_colours} of 21 ramp colours in the bar"
        );
    }
}
