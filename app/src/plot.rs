//! Plots as PNG: the sweep's read fraction, the visible ground from above, the mapping models'
//! error maps.

use glam::DVec2;

use swarmcam_core::fov::{self, Trapezoid};

use crate::error::Result;
use crate::files;
use crate::sweep::Point;

/// Fraction read (0 to 1, up) against the value (left to right), a point a value, on a grid of
/// tenths.
pub fn sweep(points: &[Point]) -> Result<Vec<u8>> {
    use image::{Rgb, RgbImage};
    use imageproc::drawing::{draw_filled_circle_mut, draw_line_segment_mut};
    let (w, h, m) = (480u32, 320u32, 30.0f32);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let lo = points.iter().map(|p| p.value).fold(f64::INFINITY, f64::min);
    let hi = points
        .iter()
        .map(|p| p.value)
        .fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let to = |v: f64, f: f64| {
        (
            m + ((v - lo) / span) as f32 * (w as f32 - 2.0 * m),
            h as f32 - m - f as f32 * (h as f32 - 2.0 * m),
        )
    };
    for i in 0..=10 {
        let f = i as f64 / 10.0;
        draw_line_segment_mut(&mut img, to(lo, f), to(hi, f), Rgb([225, 225, 225]));
    }
    draw_line_segment_mut(&mut img, to(lo, 0.0), to(lo, 1.0), Rgb([0, 0, 0]));
    draw_line_segment_mut(&mut img, to(lo, 0.0), to(hi, 0.0), Rgb([0, 0, 0]));
    let blue = Rgb([30, 90, 220]);
    for pair in points.windows(2) {
        draw_line_segment_mut(
            &mut img,
            to(pair[0].value, pair[0].fraction_read),
            to(pair[1].value, pair[1].fraction_read),
            blue,
        );
    }
    for p in points {
        let (x, y) = to(p.value, p.fraction_read);
        draw_filled_circle_mut(&mut img, (x as i32, y as i32), 4, blue);
    }
    files::encode_png(&img)
}

/// The view from above: the rendered footprint (the image border's ground points) in blue,
/// the measured trapezoid's points in green, the report's tape-measure points and trapezoid in
/// red, a 0.1 m grid in grey. x^r runs right, y^r up; 1 px = 2.5 mm.
pub fn fov(pts: &[Option<DVec2>], w: u32, h: u32, t: &Trapezoid) -> Result<Vec<u8>> {
    use image::{Rgb, RgbImage};
    use imageproc::drawing::{draw_filled_circle_mut, draw_line_segment_mut};
    const SIZE: u32 = 640;
    const M_PER_PX: f64 = 0.0025;
    let mut img = RgbImage::from_pixel(SIZE, SIZE, Rgb([255, 255, 255]));
    let to_px = |p: DVec2| {
        (
            (SIZE as f64 / 2.0 + p.x / M_PER_PX) as f32,
            (SIZE as f64 - 20.0 - p.y / M_PER_PX) as f32,
        )
    };
    let grey = Rgb([220, 220, 220]);
    for i in -8..=8 {
        let x = i as f64 * 0.1;
        draw_line_segment_mut(
            &mut img,
            to_px(DVec2::new(x, 0.0)),
            to_px(DVec2::new(x, 1.6)),
            grey,
        );
    }
    for i in 0..=16 {
        let y = i as f64 * 0.1;
        draw_line_segment_mut(
            &mut img,
            to_px(DVec2::new(-0.8, y)),
            to_px(DVec2::new(0.8, y)),
            grey,
        );
    }
    // Footprint: the pixel-centre ground points along the image border.
    let idx = |x: u32, y: u32| pts[(y * w + x) as usize];
    let mut border: Vec<DVec2> = Vec::new();
    border.extend((0..w).filter_map(|x| idx(x, h - 1)));
    border.extend((0..h).rev().filter_map(|y| idx(w - 1, y)));
    border.extend((0..w).rev().filter_map(|x| idx(x, 0)));
    border.extend((0..h).filter_map(|y| idx(0, y)));
    let blue = Rgb([30, 90, 220]);
    for pair in border.windows(2) {
        draw_line_segment_mut(&mut img, to_px(pair[0]), to_px(pair[1]), blue);
    }
    let red = Rgb([220, 30, 30]);
    let r = fov::REPORT;
    let hw = r.half_width_at_1_27_m.unwrap_or(0.56);
    let report_pts = [
        DVec2::new(-r.half_width_near_m, r.near_m),
        DVec2::new(r.half_width_near_m, r.near_m),
        DVec2::new(hw, 1.27),
        DVec2::new(-hw, 1.27),
    ];
    for i in 0..4 {
        draw_line_segment_mut(
            &mut img,
            to_px(report_pts[i]),
            to_px(report_pts[(i + 1) % 4]),
            red,
        );
        let (x, y) = to_px(report_pts[i]);
        draw_filled_circle_mut(&mut img, (x as i32, y as i32), 4, red);
    }
    let (x, y) = to_px(DVec2::new(0.0, r.far_m));
    draw_filled_circle_mut(&mut img, (x as i32, y as i32), 4, red);
    let green = Rgb([20, 160, 60]);
    let mut ours = vec![
        DVec2::new(0.0, t.near_m),
        DVec2::new(0.0, t.far_m),
        DVec2::new(-t.half_width_near_m, t.near_m),
        DVec2::new(t.half_width_near_m, t.near_m),
    ];
    if let Some(hw) = t.half_width_at_1_27_m {
        ours.push(DVec2::new(-hw, 1.27));
        ours.push(DVec2::new(hw, 1.27));
    }
    for p in ours {
        let (x, y) = to_px(p);
        draw_filled_circle_mut(&mut img, (x as i32, y as i32), 3, green);
    }
    files::encode_png(&img)
}

/// A colour for t in 0..1: dark blue through green to yellow (a viridis-like ramp).
fn ramp(t: f64) -> [u8; 3] {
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
    [c(0), c(1), c(2)]
}

/// An error map: each pixel coloured by its error over `max` (black where none).
pub fn heat_map(w: u32, h: u32, err: &[Option<f64>], max: f64) -> Result<Vec<u8>> {
    let mut img = image::RgbImage::new(w, h);
    for (i, e) in err.iter().enumerate() {
        let (x, y) = (i as u32 % w, i as u32 / w);
        let c = match e {
            Some(e) => ramp(e / max),
            None => [0, 0, 0],
        };
        img.put_pixel(x, y, image::Rgb(c));
    }
    files::encode_png(&img)
}
