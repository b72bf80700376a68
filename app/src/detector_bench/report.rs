//! The report card as Markdown and as a plot: a panel an axis, the detector's recall against
//! the reference's.

use std::fmt::Write as _;

use plotters::prelude::*;

use swarmcam_core::score::Summary;

use super::{param_unit, ReportCard};
use crate::error::Result;
use crate::plot::{canvas, legend_at, plot_error, FAMILY, GRID};
use crate::score::fig;

/// A summary's row: recall, false detections a frame, wrong ids, corner error.
fn summary_row(name: &str, s: &Summary) -> String {
    format!(
        "| {name} | {} ({}/{}) | {:.3} | {} | {} | {} |",
        fig(s.recall),
        s.found,
        s.labelled,
        s.false_per_frame,
        s.wrong_ids,
        fig(s.corner_rmse_px),
        fig(s.corner_p95_px)
    )
}

/// The report card as Markdown: the suite, the whole-suite figures beside the reference's,
/// and a table an axis.
pub fn markdown(card: &ReportCard) -> String {
    let s = &card.suite;
    let mut md = String::new();
    let _ = writeln!(md, "# Detector report card: {}\n", card.detector);
    let _ = writeln!(
        md,
        "Suite version {} (hash `{}`), swarmcam {}, rendered on {}: {} frames, {} labelled tags \
         (images SHA-256 `{}`). Reference: `{}`, the detection core. The detector took {:.2} s \
         over the suite.\n",
        s.version,
        &s.hash[..16.min(s.hash.len())],
        s.swarmcam_version,
        s.adapter,
        s.frames,
        s.labelled,
        &s.images_sha256[..16.min(s.images_sha256.len())],
        card.reference,
        card.detect_s
    );
    md.push_str("| detector | recall (found/labelled) | false/frame | wrong ids | corner RMSE (px) | corner p95 (px) |\n");
    md.push_str("|---|---|---|---|---|---|\n");
    let _ = writeln!(md, "{}", summary_row(&card.detector, &card.summary));
    let _ = writeln!(
        md,
        "{}",
        summary_row(&card.reference, &card.reference_summary)
    );
    for a in &card.axes {
        let x = &a.axis;
        let turning = if x.turn_degps != 0.0 {
            format!(", turning {} deg/s", x.turn_degps)
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "\n## {}\n\n{} ({}), {}{}{turning}, camera `{}`.\n",
            x.name,
            x.param.name(),
            param_unit(x.param),
            x.lighting.name(),
            if x.polarizer { ", polarised" } else { "" },
            x.camera
        );
        let _ = writeln!(
            md,
            "| {} | labelled | {} recall | {} recall | {} corner RMSE (px) |",
            x.param.name(),
            card.detector,
            card.reference,
            card.detector
        );
        md.push_str("|---|---|---|---|---|\n");
        for v in &a.values {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} |",
                v.value,
                v.labelled,
                fig(v.recall),
                fig(v.reference_recall),
                fig(v.corner_rmse_px)
            );
        }
    }
    md
}

const PANEL_W: u32 = 440;
const PANEL_H: u32 = 300;
const DETECTOR: RGBColor = RGBColor(30, 90, 220);
const REFERENCE: RGBColor = RGBColor(150, 150, 150);

/// The report card as a plot: a panel an axis, recall against the axis's value, the
/// detector's curve over the reference's (grey).
pub fn plot(card: &ReportCard) -> Result<Vec<u8>> {
    let cols = 3usize;
    let rows = card.axes.len().div_ceil(cols).max(1);
    canvas(PANEL_W * cols as u32, PANEL_H * rows as u32, |root| {
        for (area, a) in root.split_evenly((rows, cols)).iter().zip(&card.axes) {
            let xs: Vec<f64> = a.values.iter().map(|v| v.value).collect();
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
            let mut chart = ChartBuilder::on(area)
                .caption(a.axis.name, (FAMILY, 15))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(40)
                .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..1.0)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc(format!(
                    "{} ({})",
                    a.axis.param.name(),
                    param_unit(a.axis.param)
                ))
                .y_desc("recall")
                .label_style((FAMILY, 11))
                .light_line_style(GRID)
                .draw()
                .map_err(plot_error)?;
            let curve = |pick: fn(&super::ValueRow) -> Option<f64>| -> Vec<(f64, f64)> {
                a.values
                    .iter()
                    .filter_map(|v| Some((v.value, pick(v)?)))
                    .collect()
            };
            for (xy, colour, name) in [
                (
                    curve(|v| v.reference_recall),
                    REFERENCE,
                    card.reference.as_str(),
                ),
                (curve(|v| v.recall), DETECTOR, card.detector.as_str()),
            ] {
                chart
                    .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))
                    .map_err(plot_error)?
                    .label(name.to_string())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                chart
                    .draw_series(xy.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                    .map_err(plot_error)?;
            }
            legend_at(&mut chart, SeriesLabelPosition::UpperRight, 11)?;
        }
        Ok(())
    })
}
