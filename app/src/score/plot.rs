//! `score --plot`: recall against each binned quantity, a panel a quantity, a curve a
//! detector.

use plotters::prelude::*;

use swarmcam_core::score::Quantity;

use super::ScoreReport;
use crate::error::Result;
use crate::plot::{canvas, legend_at, plot_error, FAMILY, GRID};

/// One colour a detector, in the order given.
const COLOURS: [RGBColor; 6] = [
    RGBColor(30, 90, 220),
    RGBColor(220, 30, 30),
    RGBColor(20, 160, 60),
    RGBColor(200, 120, 0),
    RGBColor(140, 40, 180),
    RGBColor(0, 150, 160),
];

/// The axis text of a quantity, with its unit; `swept` names a sweep's parameter.
fn axis(q: Quantity, swept: Option<&str>) -> String {
    if q == Quantity::Value {
        return match swept {
            Some(p) => format!("the swept value: {p}"),
            None => "the swept value".into(),
        };
    }
    match q {
        Quantity::BlurPx => "the tag's blur (px)",
        Quantity::DistanceM => "distance from the lens (m)",
        Quantity::SizePx => "the tag's shorter side (px)",
        Quantity::VisibleFraction => "visible fraction",
        Quantity::Lighting => "lighting",
        Quantity::ExposureMs => "exposure (ms)",
        Quantity::Value => "the swept value",
    }
    .into()
}

/// A bin with fewer labelled tags is left out of the curves (its recall is mostly noise); the
/// table and the JSON keep it.
pub const MIN_PLOTTED: usize = 5;

const PANEL_W: u32 = 520;
const PANEL_H: u32 = 340;

/// The recall curves of every detector of `r`: one panel each for the quantities with more
/// than one bin, the bins along x (labelled by their ranges), recall up; bins of fewer than
/// [`MIN_PLOTTED`] labelled tags left out.
pub fn recall_curves(r: &ScoreReport) -> Result<Vec<u8>> {
    let Some(first) = r.detectors.first() else {
        return canvas(PANEL_W, PANEL_H, |_| Ok(()));
    };
    let panels: Vec<usize> = (0..first.bins.len())
        .filter(|&k| first.bins[k].bins.len() > 1)
        .collect();
    let cols = 2.min(panels.len().max(1));
    let rows = panels.len().div_ceil(cols).max(1);
    canvas(PANEL_W * cols as u32, PANEL_H * rows as u32, |root| {
        let areas = root.split_evenly((rows, cols));
        for (area, &k) in areas.iter().zip(&panels) {
            panel(area, r, k)?;
        }
        Ok(())
    })
}

/// The panel of the `k`th quantity.
fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    r: &ScoreReport,
    k: usize,
) -> Result<()> {
    let q = &r.detectors[0].bins[k];
    let labels: Vec<String> = q.bins.iter().map(|b| b.label.clone()).collect();
    let n = labels.len();
    let mut chart = ChartBuilder::on(area)
        .caption(format!("Recall by {}", q.quantity.name()), (FAMILY, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..1.0)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(axis(q.quantity, r.swept.as_deref()))
        .y_desc("recall")
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .label_style((FAMILY, 11))
        .light_line_style(GRID)
        .draw()
        .map_err(plot_error)?;
    for (c, d) in r.detectors.iter().enumerate() {
        let colour = COLOURS[c % COLOURS.len()];
        let xy: Vec<(f64, f64)> = d.bins[k]
            .bins
            .iter()
            .enumerate()
            .filter(|(_, b)| b.labelled >= MIN_PLOTTED)
            .filter_map(|(i, b)| Some((i as f64, b.recall?)))
            .collect();
        chart
            .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))
            .map_err(plot_error)?
            .label(format!("{} ({} labelled)", d.name, d.summary.labelled))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(xy.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(plot_error)?;
    }
    // Recall rises with size and visibility: the legend goes where the curves are not.
    let position = match q.quantity {
        Quantity::SizePx | Quantity::VisibleFraction => SeriesLabelPosition::UpperLeft,
        _ => SeriesLabelPosition::UpperRight,
    };
    legend_at(&mut chart, position, 13)
}
