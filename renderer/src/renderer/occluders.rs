//! Where a re-projected coarse sub-frame is drawn directly (issue 19, item 3).
//!
//! A re-projected sub-frame finds its samples in the middle sub-frame by a search on its depth
//! (`coarse.wgsl`). That is exact where the lens's travel between the two moves every surface
//! alike, and fails near an occluder's edge, where the occluder moves against what lies behind
//! it: the middle sub-frame may not see the sample's surface (a disocclusion), or the search
//! finds the farther surface that the occluder covers in this sub-frame. Over a lens travel of
//! `b`, a surface at distance `z` moves against anything behind it by at most `f b / z` pixels
//! (times `1 + r^2` at `r`, the tangent of the view's widest angle off the axis). Where that is
//! over [`DRAWN_FROM_PX`], the occluder's part of the tile, widened by that much, is drawn
//! directly: up to [`DRAWN_RECTS`] rectangles a tile holding every such occluder's. Surfaces that move less
//! against their background than that are left to the search.

use glam::{DMat4, DVec2, DVec3, DVec4};

use crate::assets::MODELS;
use crate::gpu_scene::Instance;
use crate::shaders;

/// Coarse pixels an occluder may move against what lies behind it, over the lens's travel from
/// the middle sub-frame, from which its part of a re-projected tile is drawn directly.
pub(crate) const DRAWN_FROM_PX: f64 = 0.5;

/// The share of its re-projected tiles' area, in rectangles drawn directly, above which an
/// exposure's coarse sub-frames are all drawn instead: the break-even on lavapipe, where a
/// re-projected exposure costs about its share of rectangles times twice a drawn one's
/// (`blur16_near`: 52 ms with no rectangles, 105 ms at a share of 0.5, 86 ms all drawn).
pub(crate) const DRAW_ALL_FROM: f64 = 0.3;

/// The most shift [`drawn_rects`] reports (an occluder at the lens moves without bound): the
/// reach of the stamp's edge test, which looks that far from each sample.
const MOST_SHIFT_PX: f64 = 16.0;

/// Rectangles a tile drawn directly at most (coarse.wgsl's).
const DRAWN_RECTS: usize = shaders::DRAWN_RECTS as usize;

/// The nearest distance along the view's axis an occluder's projection is bounded at: a box
/// reaching nearer is cut there (its cut edges project far out, and the rectangle reaches the
/// tile's side).
const AT_THE_LENS_M: f64 = 0.02;

/// An occluder's world bounds: (min, max) corners of an axis-aligned box.
pub type Bounds = (DVec3, DVec3);

/// The world bounds of every instance (by model, in [`MODELS`] order) that can hide another
/// surface, each model's own bounds `model_bounds` placed as the instance is. Not the ground
/// and the home plate (a mat a few millimetres thick): flat, they hide nothing a lens's travel
/// over an exposure would show. A wall hides things only along its top edge (seen from inside
/// the arena, its ends meet in concave corners): its top face alone.
pub(crate) fn occluders(
    per_model: &[Vec<Instance>],
    model_bounds: &[([f32; 3], [f32; 3])],
) -> Vec<Bounds> {
    let mut out = Vec::new();
    for ((instances, &(lo, hi)), name) in per_model.iter().zip(model_bounds).zip(MODELS) {
        if matches!(name, "ground" | "home_plate") {
            continue;
        }
        let (mut lo, hi) = (
            DVec3::from(lo.map(f64::from)),
            DVec3::from(hi.map(f64::from)),
        );
        if name == "wall" {
            lo.z = hi.z;
        }
        for i in instances {
            let m = glam::Mat4::from_cols_array_2d(&i.model).as_dmat4();
            let b = placed((lo, hi), &m);
            match name {
                "wall" => out.extend(pieces(b, WALL_PIECE_M)),
                _ => out.push(b),
            }
        }
    }
    out
}

/// A wall's top edge is bounded in pieces this long: what is far from the lens along it moves
/// too little to be drawn.
const WALL_PIECE_M: f64 = 0.25;

/// Box `(min, max)` cut along its longer horizontal side into pieces at most `piece` long.
fn pieces((min, max): Bounds, piece: f64) -> impl Iterator<Item = Bounds> {
    let axis = if max.x - min.x >= max.y - min.y { 0 } else { 1 };
    let n = ((max[axis] - min[axis]) / piece).ceil().max(1.0) as usize;
    (0..n).map(move |i| {
        let (mut a, mut b) = (min, max);
        let step = (max[axis] - min[axis]) / n as f64;
        a[axis] = min[axis] + step * i as f64;
        b[axis] = min[axis] + step * (i + 1) as f64;
        (a, b)
    })
}

/// The world bounds of box `(lo, hi)` through `world_from_model`: its corners'.
fn placed((lo, hi): Bounds, world_from_model: &DMat4) -> Bounds {
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    for corner in corners((lo, hi)) {
        let p = world_from_model.transform_point3(corner);
        min = min.min(p);
        max = max.max(p);
    }
    (min, max)
}

/// The eight corners of box `(min, max)`.
fn corners((min, max): Bounds) -> impl Iterator<Item = DVec3> {
    (0..8).map(move |i| {
        let pick = |bit: usize, a: f64, b: f64| if i & bit == 0 { a } else { b };
        DVec3::new(
            pick(1, min.x, max.x),
            pick(2, min.y, max.y),
            pick(4, min.z, max.z),
        )
    })
}

/// One re-projected coarse sub-frame's view, for [`drawn_rect`].
pub(crate) struct TileView {
    /// The tile's pixel (homogeneous: x w, y w, depth, w) from world.
    pub(crate) pixel_from_world: DMat4,
    /// The sub-frame's lens, world.
    pub(crate) lens: DVec3,
    /// How far the lens is from the middle sub-frame's.
    pub(crate) travel_m: f64,
    /// The tile's focal length, pixels, times `1 + r^2` (see the module's text).
    pub(crate) focal_px: f64,
    /// The tile's size, pixels.
    pub(crate) size: (u32, u32),
}

/// The rectangles of the tile `view` drawn directly (each x0, y0, x1, y1, tile pixels; x1 and
/// y1 not included): one around each of `occluders` that moves against its background by more
/// than [`DRAWN_FROM_PX`], widened by that much, and those merged (the pair whose union adds
/// the least area first) down to [`DRAWN_RECTS`]; and the most any of them moves (at most
/// [`MOST_SHIFT_PX`]).
pub(crate) fn drawn_rects(occluders: &[Bounds], view: &TileView) -> (Vec<[u32; 4]>, f64) {
    let size = DVec2::new(view.size.0 as f64, view.size.1 as f64);
    let mut rects: Vec<(DVec2, DVec2)> = Vec::new();
    let mut most = 0.0f64;
    for &(min, max) in occluders {
        let z = (min - view.lens)
            .max(view.lens - max)
            .max(DVec3::ZERO)
            .length();
        let shift = view.focal_px * view.travel_m / z.max(1e-9);
        if shift <= DRAWN_FROM_PX {
            continue;
        }
        let margin = shift.ceil() + 1.0;
        if let Some((a, b)) = projected((min, max), &view.pixel_from_world) {
            let (a, b) = ((a - margin).max(DVec2::ZERO), (b + margin).min(size));
            if a.x < b.x && a.y < b.y {
                rects.push((a, b));
                most = most.max(shift.min(MOST_SHIFT_PX));
            }
        }
    }
    let area = |(a, b): (DVec2, DVec2)| (b - a).x * (b - a).y;
    let union = |(a, b): (DVec2, DVec2), (c, d): (DVec2, DVec2)| (a.min(c), b.max(d));
    while rects.len() > DRAWN_RECTS {
        let mut best = (f64::INFINITY, 0, 1);
        for i in 0..rects.len() {
            for j in i + 1..rects.len() {
                let grows = area(union(rects[i], rects[j])) - area(rects[i]) - area(rects[j]);
                if grows < best.0 {
                    best = (grows, i, j);
                }
            }
        }
        let (_, i, j) = best;
        let merged = union(rects[i], rects[j]);
        rects.swap_remove(j);
        rects[i] = merged;
    }
    let rects = rects
        .into_iter()
        .map(|(a, b)| {
            let (a, b) = (a.floor(), b.ceil());
            [a.x as u32, a.y as u32, b.x as u32, b.y as u32]
        })
        .collect();
    (rects, most)
}

/// The pixel bounds of what the lens sees of box `(min, max)` through `pixel_from_world`: of
/// its edges' ends in front of the lens, and where an edge crosses [`AT_THE_LENS_M`] (the
/// box's projection lies within them); `None` where it is wholly behind.
fn projected((min, max): Bounds, pixel_from_world: &DMat4) -> Option<(DVec2, DVec2)> {
    let at: Vec<DVec4> = corners((min, max))
        .map(|c| *pixel_from_world * c.extend(1.0))
        .collect();
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    let mut add = |p: DVec4| {
        let px = DVec2::new(p.x, p.y) / p.w;
        lo = lo.min(px);
        hi = hi.max(px);
    };
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit != 0 {
                continue;
            }
            let (p, q) = (at[i], at[i | bit]);
            match (p.w > AT_THE_LENS_M, q.w > AT_THE_LENS_M) {
                (true, true) => {
                    add(p);
                    add(q);
                }
                (false, false) => {}
                (front, _) => {
                    let (f, b) = if front { (p, q) } else { (q, p) };
                    add(f);
                    add(f.lerp(b, (f.w - AT_THE_LENS_M) / (f.w - b.w)));
                }
            }
        }
    }
    lo.x.is_finite().then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec4;

    /// A pinhole looking along +z from the origin, 100 x 100 pixels, focal 100 pixels (in the
    /// pixel-from-world form: x w, y w, depth, w).
    fn view(travel_m: f64) -> TileView {
        TileView {
            pixel_from_world: DMat4::from_cols(
                DVec4::new(100.0, 0.0, 0.0, 0.0),
                DVec4::new(0.0, 100.0, 0.0, 0.0),
                DVec4::new(50.0, 50.0, 1.0, 1.0),
                DVec4::ZERO,
            ),
            lens: DVec3::ZERO,
            travel_m,
            focal_px: 100.0,
            size: (100, 100),
        }
    }

    #[test]
    fn issue_19_a_near_box_is_drawn_around_its_projection_widened_by_its_shift() {
        // A 0.1 m box 1 m ahead projects to 45..55 a side; 2 cm of travel moves it 2 px.
        let cube = (DVec3::new(-0.05, -0.05, 1.0), DVec3::new(0.05, 0.05, 1.1));
        // Its near face spans 45..55 at 1 m, 45.5..54.5 at 1.1 m; widened by 2 + 1 px.
        assert_eq!(drawn_rects(&[cube], &view(0.02)).0, [[42, 42, 58, 58]]);
        // Under half a pixel of shift (4 mm at 1 m): left to the search.
        assert!(drawn_rects(&[cube], &view(0.004)).0.is_empty());
        assert!(drawn_rects(&[], &view(0.02)).0.is_empty());
    }

    #[test]
    fn issue_19_a_box_reaching_the_lens_is_cut_there_and_one_behind_is_left_out() {
        // Around the lens: cut at the near distance, its sides project far out.
        let around = (DVec3::splat(-0.5), DVec3::splat(0.5));
        assert_eq!(drawn_rects(&[around], &view(0.01)).0, [[0, 0, 100, 100]]);
        // Beside the lens and reaching behind it: its front part, out to the tile's side.
        let beside = (DVec3::new(0.3, -0.05, -1.0), DVec3::new(0.4, 0.05, 1.0));
        assert_eq!(drawn_rects(&[beside], &view(0.01)).0, [[75, 0, 100, 100]]);
        let behind = (DVec3::new(-0.05, -0.05, -1.1), DVec3::new(0.05, 0.05, -1.0));
        assert!(drawn_rects(&[behind], &view(0.02)).0.is_empty());
        // Far to the right (beyond the tile): nothing.
        let right = (DVec3::new(2.0, -0.05, 1.0), DVec3::new(2.1, 0.05, 1.1));
        assert!(drawn_rects(&[right], &view(0.02)).0.is_empty());
    }

    #[test]
    fn issue_19_many_rectangles_merge_where_that_adds_least() {
        // Five small boxes 1 m ahead: four in a row near the top, one low; at most four
        // rectangles, the two nearest merged.
        let at = |x: f64, y: f64| (DVec3::new(x, y, 1.0), DVec3::new(x + 0.02, y + 0.02, 1.02));
        let boxes = [
            at(-0.4, -0.4),
            at(-0.36, -0.4),
            at(0.0, -0.4),
            at(0.3, -0.4),
            at(0.0, 0.3),
        ];
        let (rects, shift) = drawn_rects(&boxes, &view(0.02));
        // The most: the low box, nearest the lens (0.3 m off the axis).
        assert!((shift - 100.0 * 0.02 / (0.3f64.powi(2) + 1.0).sqrt()).abs() < 1e-9);
        assert_eq!(rects.len(), DRAWN_RECTS);
        assert!(rects.contains(&[7, 7, 20, 16]), "{rects:?}");
        // Every box lies in one of them.
        for (min, max) in boxes {
            let (a, b) = projected((min, max), &view(0.0).pixel_from_world).unwrap();
            assert!(rects.iter().any(|r| a.x >= r[0] as f64
                && a.y >= r[1] as f64
                && b.x <= r[2] as f64
                && b.y <= r[3] as f64));
        }
    }

    #[test]
    fn issue_19_a_wall_is_bounded_in_pieces() {
        let wall = (DVec3::new(-1.0, 2.0, 0.33), DVec3::new(1.0, 2.05, 0.33));
        let p: Vec<Bounds> = pieces(wall, 0.25).collect();
        assert_eq!(p.len(), 8);
        assert_eq!(p[0].0, wall.0);
        assert_eq!(p[7].1, wall.1);
        assert!((p[3].1.x - 0.0).abs() < 1e-12 && p[3].1.y == 2.05);
    }
}
