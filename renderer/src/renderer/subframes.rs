//! The sub-frames an exposure's resolve adds (issue 19, item 3): which are re-projected from
//! the middle one and which drawn, their tiles' rectangles drawn directly near occluders, and
//! their batches' uniforms.

use glam::{DMat4, DVec2, DVec3};

use crate::gpu_scene::GpuScene;
use crate::passes::lens::{
    CoarseBatchUniforms, CoarseTileUniforms, TileRectsUniforms, COARSE_BATCH_STRIDE,
};
use crate::passes::scene::CoarseTile;
use crate::passes::sensor::filter_rows;
use crate::passes::subframe_offset;
use crate::shaders;

use super::frame::pixel_from_clip;
use super::occluders;
use super::shot::subframe_jitter;
use super::{RenderTarget, Renderer, Shading, Shot, SubFrames, COARSE_ATLAS_COLUMNS, COARSE_SCALE};

impl Renderer {
    /// Which sub-frames of an exposure of `n` (`coarse` or not, the middle one `reference`)
    /// the resolve adds, and how the others are re-projected from the middle one (see
    /// [`Renderer::reprojection`]; its clip from world through the fine pinhole
    /// `reference_clip`, each sub-frame's clip from world in `clips`, its lens in `lenses`).
    /// Re-projected coarse ones are marked with their rectangles drawn directly (those first);
    /// where those fill over [`occluders::DRAW_ALL_FROM`] of the tiles, every sub-frame is
    /// drawn instead, which then costs less. Fine ones have no such rectangles: one that would
    /// have any (bounded at the coarse scale, half an output pixel) is drawn whole instead,
    /// after the resolve (the third list); where that is all of them, the exposure is drawn.
    pub(super) fn resolved(
        &self,
        (scene, target): (&GpuScene, &RenderTarget),
        (n, coarse, reference): (usize, bool, usize),
        (reference_clip, clips, lenses): (DMat4, &[DMat4], &[DVec3]),
    ) -> (Option<Reprojection>, Vec<ResolvedSubframe>, Vec<usize>) {
        let mut reprojection = self.reprojection(target, (n, coarse), reference_clip);
        let mut resolved = resolved_subframes((n, coarse, reference), reprojection, clips);
        let mut drawn_after = Vec::new();
        if let Some(r) = reprojection {
            let area = drawn_directly(&mut resolved, scene, target, (lenses, reference));
            if r.fine {
                drawn_after = resolved
                    .iter()
                    .filter(|c| !c.drawn.is_empty())
                    .map(|c| c.k)
                    .collect();
                resolved.retain(|c| c.drawn.is_empty());
            }
            if resolved.is_empty() || (!r.fine && area > occluders::DRAW_ALL_FROM) {
                reprojection = None;
                resolved = resolved_subframes((n, coarse, reference), None, clips);
                drawn_after.clear();
            }
            // Those with rectangles drawn first: the resolve tests only theirs.
            resolved.sort_by_key(|c| c.drawn.is_empty());
        }
        (reprojection, resolved, drawn_after)
    }

    /// How an exposure of `n` sub-frames (`coarse` or not, its middle one's clip from world
    /// through the fine pinhole `reference_clip`) re-projects its sub-frames but the middle
    /// one: coarse ones, or a lightly blurred exposure's fine ones (supersampled when drawn;
    /// shaded forward: deferred shading draws its own), or none.
    fn reprojection(
        &self,
        target: &RenderTarget,
        (n, coarse): (usize, bool),
        reference_clip: DMat4,
    ) -> Option<Reprojection> {
        if self.subframes != SubFrames::Reprojected || n < 2 {
            return None;
        }
        let fine = !coarse;
        if fine && self.shading == Shading::Deferred {
            return None;
        }
        let size = if fine {
            (target.pinhole.width, target.pinhole.height)
        } else {
            target.coarse_tile
        };
        Some(Reprojection {
            fine,
            reference_clip,
            size,
        })
    }

    /// The batches of the sub-frames the resolve adds (coarse ones, or a lightly blurred
    /// exposure's fine ones re-projected), their uniforms written to the target's buffer: each
    /// sub-frame's tile, slice and jitter; and the coarse tiles drawn, a batch at a time: all
    /// of them, or, where they are re-projected from the reference at the fine pinhole, their
    /// rectangles drawn directly.
    pub(super) fn resolve_batches(
        &self,
        (target, view): (&RenderTarget, usize),
        shot: &Shot,
        (subframes, reprojection): (&[ResolvedSubframe], Option<Reprojection>),
        times: &[f64],
        slice: f64,
    ) -> Vec<Vec<CoarseTile>> {
        let (tw, th) = target.coarse_tile;
        let per_batch = shaders::COARSE_TILES as usize;
        let mut bytes =
            vec![0u8; subframes.len().div_ceil(per_batch) * COARSE_BATCH_STRIDE as usize];
        let origin = |t: usize| {
            let c = COARSE_ATLAS_COLUMNS as usize;
            ((t % c) as u32 * tw, (t / c) as u32 * th)
        };
        // A re-projected sub-frame's pixel from the fine reference's pixel and depth.
        let fine = pixel_from_clip((target.pinhole.width, target.pinhole.height));
        let from_reference = |c: &ResolvedSubframe| match reprojection {
            Some(r) => {
                let reference = r.reference_clip.inverse() * fine.inverse();
                (pixel_from_clip(r.size) * c.clip_from_world * reference).as_mat4()
            }
            None => glam::Mat4::IDENTITY,
        };
        let reprojected = reprojection.is_some();
        let mut batches = Vec::new();
        for (b, batch) in subframes.chunks(per_batch).enumerate() {
            let drawn = if reprojected { 0 } else { batch.len() };
            let uniforms: Vec<_> = batch
                .iter()
                .enumerate()
                .map(|(t, c)| {
                    let (x, y) = origin(t);
                    let (t0, t1) = (times[c.k] - slice / 2.0, times[c.k] + slice / 2.0);
                    let tile = CoarseTileUniforms {
                        jitter_px: [c.jitter.x as f32, c.jitter.y as f32],
                        origin_px: [x as f32, y as f32],
                        slice_s: [t0 as f32, t1 as f32],
                        _pad: [0.0; 2],
                        from_reference: from_reference(c).to_cols_array_2d(),
                    };
                    (tile, tile_rects(c))
                })
                .collect();
            let rects = batch.iter().take_while(|c| !c.drawn.is_empty()).count();
            let u = CoarseBatchUniforms::new(
                (&uniforms, drawn, rects),
                shot.exposure.exposure_s,
                shot.rolling_shutter_s,
                (tw, th),
                filter_rows(&shot.sensor),
            );
            let at = b * COARSE_BATCH_STRIDE as usize;
            bytes[at..at + std::mem::size_of::<CoarseBatchUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&u));
            // A tile drawn is one draw per rectangle: the whole tile's, or those drawn directly.
            let whole = [[0, 0, tw, th]];
            batches.push(
                batch
                    .iter()
                    .enumerate()
                    .flat_map(|(t, c)| {
                        let rects = if reprojected {
                            &c.drawn[..]
                        } else {
                            &whole[..]
                        };
                        rects.iter().map(move |&[x0, y0, x1, y1]| CoarseTile {
                            offset: RenderTarget::frame_base(view) + subframe_offset(c.k),
                            origin: origin(t),
                            index: t as u32,
                            scissor: (x0, y0, x1 - x0, y1 - y0),
                        })
                    })
                    .collect(),
            );
        }
        if !bytes.is_empty() {
            let at = RenderTarget::coarse_base(view) as u64;
            self.queue.write_buffer(&target.coarse_uniforms, at, &bytes);
        }
        batches
    }
}

/// One sub-frame the resolve adds: its index, its pinhole's jitter (coarse) and its clip from
/// world.
pub(super) struct ResolvedSubframe {
    k: usize,
    jitter: DVec2,
    clip_from_world: DMat4,
    /// Re-projected coarse: the rectangles of its tile drawn directly
    /// ([`occluders::drawn_rects`]).
    drawn: Vec<[u32; 4]>,
    /// Re-projected coarse: the reach of the stamp's edge test, fine pixels (the most its
    /// nearest occluder can move against its background, and one more).
    edge_px: f64,
}

/// A sub-frame's rectangles drawn directly as the resolve's uniforms take them, the rest
/// empty.
fn tile_rects(c: &ResolvedSubframe) -> TileRectsUniforms {
    let mut u = TileRectsUniforms {
        edge_px: c.edge_px as f32,
        ..Default::default()
    };
    for (o, r) in u.drawn.iter_mut().zip(&c.drawn) {
        *o = r.map(|v| v as f32);
    }
    u
}

/// Marks each of `subframes` (re-projected coarse, of an exposure whose sub-frames' lenses are
/// `lenses`, the middle one `reference`) with the rectangles of its tile drawn directly; their
/// area, a fraction of the tiles'.
fn drawn_directly(
    subframes: &mut [ResolvedSubframe],
    scene: &GpuScene,
    target: &RenderTarget,
    (lenses, reference): (&[DVec3], usize),
) -> f64 {
    let p = &target.pinhole;
    let (w, h) = (p.width as f64, p.height as f64);
    let widest = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .map(|(x, y)| ((DVec2::new(x, y) - p.centre_px) / p.focal_px).length_squared())
        .into_iter()
        .fold(0.0, f64::max);
    let to_pixel = pixel_from_clip(target.coarse_tile);
    let (tw, th) = target.coarse_tile;
    let tiles = (subframes.len() as u64 * tw as u64 * th as u64).max(1) as f64;
    let mut area = 0u64;
    for c in subframes.iter_mut() {
        let view = occluders::TileView {
            pixel_from_world: to_pixel * c.clip_from_world,
            lens: lenses[c.k],
            travel_m: lenses[c.k].distance(lenses[reference]),
            focal_px: p.focal_px * COARSE_SCALE * (1.0 + widest),
            size: target.coarse_tile,
        };
        let (rects, shift) = occluders::drawn_rects(&scene.occluders, &view);
        c.drawn = rects;
        c.edge_px = (shift + 1.0) / COARSE_SCALE;
        area += c
            .drawn
            .iter()
            .map(|r| ((r[2] - r[0]) * (r[3] - r[1])) as u64)
            .sum::<u64>();
    }
    area as f64 / tiles
}

/// How an exposure's sub-frames are re-projected from the reference (see
/// [`Renderer::reprojection`]).
#[derive(Clone, Copy)]
pub(super) struct Reprojection {
    /// The sub-frames are fine (a lightly blurred exposure's), not coarse.
    pub(super) fine: bool,
    /// The reference's clip from world through the fine pinhole.
    reference_clip: DMat4,
    /// The re-projected sub-frames' views, pixels: the coarse tile or the fine pinhole.
    size: (u32, u32),
}

/// The sub-frames the resolve adds, of an exposure of `n` (`coarse` or not, the middle one
/// `reference`, each's clip from world in `clips`): drawn coarse, all; re-projected, all but
/// the reference (coarse ones with their jitter); else none.
fn resolved_subframes(
    (n, coarse, reference): (usize, bool, usize),
    reprojection: Option<Reprojection>,
    clips: &[DMat4],
) -> Vec<ResolvedSubframe> {
    let subframe = |k: usize| ResolvedSubframe {
        k,
        jitter: if coarse {
            subframe_jitter(k, n)
        } else {
            DVec2::ZERO
        },
        clip_from_world: clips[k],
        drawn: Vec::new(),
        edge_px: 0.0,
    };
    match (coarse, reprojection) {
        (_, Some(_)) => (0..n).filter(|&k| k != reference).map(subframe).collect(),
        (true, None) => (0..n).map(subframe).collect(),
        (false, None) => Vec::new(),
    }
}
