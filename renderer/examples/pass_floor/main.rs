//! The floor under `swarmcam bench`: what this machine's Vulkan driver charges for the passes of a
//! `still` and a `blur16` frame when their shaders do nothing.
//!
//! Each frame is the renderer's pass structure at the renderer's sizes and formats (the swarmie
//! camera's pinhole image and coarse atlas, its colour targets, depth, the glare passes, the
//! sensor pass, the copies and the readback), but every fragment shader writes a constant or
//! copies one texel: no geometry but one triangle a pass, no lighting, no shadow, no filtering.
//! So its time is a lower bound on any renderer with that structure, whatever its shading.
//!
//! Beside today's structures it builds two that issue 19 proposes, to put a floor under them
//! before they are built: 16 stills as tiles of shared targets (one pass a stage for all of
//! them) against 16 stills each in targets of its own, and a blur16 frame whose sub-frames
//! re-project the reference sub-frame's radiance instead of being shaded; and, since it was
//! built, the re-projected blur16 with near occluders drawn directly (a stamp and a masked
//! scene pass over rectangles of the tiles).
//!
//! ```text
//! cargo run --release -p swarmcam-renderer --example pass_floor [-- FRAMES]
//! ```
//!
//! Results and their reading: `BENCHMARKS.md`, "The floor".

mod probe;

use swarmcam_core::CameraModel;
use swarmcam_renderer::renderer::{COARSE_ATLAS_COLUMNS, PINHOLE_SCALE};
use swarmcam_renderer::shaders::COARSE_TILES;
use swarmcam_renderer::{assets, Gpu, Renderer};

use probe::{Pass, Probe, Tex, DEPTH, F16, R32F, R32U, RG32U, RGBA8};

fn full(size: (u32, u32)) -> Vec<[u32; 4]> {
    vec![[0, 0, size.0, size.1]]
}

/// How the re-projected blur16 finds each sub-frame's pixels in the reference (see
/// `Floor::blur16_reused`).
#[derive(Clone, Copy)]
enum Reuse {
    Raster,
    Search,
}

/// Tiles a row of the shared targets when views are tiled.
const TILE_COLUMNS: u32 = 4;

/// The probe at the sizes the renderer draws the swarmie camera at, and the frames a case.
#[derive(Clone, Copy)]
struct Floor<'a> {
    probe: &'a Probe,
    /// The renderer's pinhole image.
    pinhole: swarmcam_renderer::renderer::Pinhole,
    /// The output image's size.
    out: (u32, u32),
    /// The glare halo's size.
    glare: (u32, u32),
    frames: u32,
}

impl Floor<'_> {
    /// Every frame ends the same way: the lens's outputs (radiance, range, instance ids), the
    /// glare halo's two textures, the sensor's 8-bit image. Returns the first's index.
    fn tail(&self, texs: &mut Vec<Tex>) -> usize {
        let first = texs.len();
        for (size, format) in [
            (self.out, F16),
            (self.out, R32F),
            (self.out, R32U),
            (self.glare, F16),
            (self.glare, F16),
            (self.out, RGBA8),
        ] {
            texs.push(self.probe.tex(size, format));
        }
        first
    }

    /// The halo's three passes from the lens's radiance, and the sensor pass, each drawn into
    /// `glare` and `out` (the whole targets, or a tile a view).
    fn tail_passes(
        &self,
        texs: &[Tex],
        t: usize,
        glare: Vec<[u32; 4]>,
        out: Vec<[u32; 4]>,
    ) -> Vec<Pass> {
        let copy = |read: usize, scale: f32, write: usize, at: &Vec<[u32; 4]>| {
            self.probe.pass(
                texs,
                "fs_copy",
                (read, scale, 1),
                &[Some(write)],
                None,
                at.clone(),
            )
        };
        vec![
            copy(t, 16.0, t + 3, &glare),
            copy(t + 3, 1.0, t + 4, &glare),
            copy(t + 4, 1.0, t + 3, &glare),
            copy(t, 1.0, t + 5, &out),
        ]
    }

    /// The still at `scale` pinhole pixels an output pixel (the renderer's is PINHOLE_SCALE),
    /// with or without the surface outputs (range and instance ids) the labels are made from.
    fn still(&self, scale: f64, surface: bool) -> f64 {
        self.stills(scale, surface, 1, false)
    }

    /// `views` stills in one submission, milliseconds a view: each in targets of its own (its
    /// own passes, as `Renderer::render_shots` draws them), or `tiled`, as the tiles of shared
    /// targets (issue 19, item 2): one pass a stage for all views, a viewport a view, one copy
    /// of each output for the readback.
    fn stills(&self, scale: f64, surface: bool, views: u32, tiled: bool) -> f64 {
        let s = scale / PINHOLE_SCALE;
        let ph = (
            (self.pinhole.width as f64 * s).ceil() as u32,
            (self.pinhole.height as f64 * s).ceil() as u32,
        );
        let (cols, rows) = if tiled {
            (TILE_COLUMNS.min(views), views.div_ceil(TILE_COLUMNS))
        } else {
            (1, 1)
        };
        let atlas = |(w, h): (u32, u32)| (w * cols, h * rows);
        let tiles = |(w, h): (u32, u32)| -> Vec<[u32; 4]> {
            (0..if tiled { views } else { 1 })
                .map(|k| [(k % cols) * w, (k / cols) * h, w, h])
                .collect()
        };
        let floor = Floor {
            out: atlas(self.out),
            glare: atlas(self.glare),
            ..*self
        };
        let mut texs = Vec::new();
        let mut passes = Vec::new();
        let mut copies = Vec::new();
        for _ in 0..if tiled { 1 } else { views } {
            // The pinhole image (radiance, range, instance, depth), then the tail.
            let p = texs.len();
            for f in [F16, R32F, R32U, DEPTH] {
                texs.push(self.probe.tex(atlas(ph), f));
            }
            let t = floor.tail(&mut texs);
            let on = |i: usize| surface.then_some(i);
            passes.push(self.probe.pass(
                &texs,
                "fs_scene",
                (t, 1.0, 1),
                &[Some(p), on(p + 1), on(p + 2)],
                Some(p + 3),
                tiles(ph),
            ));
            passes.push(self.probe.pass(
                &texs,
                "fs_lens",
                (p, scale as f32, 1),
                &[Some(t), on(t + 1), on(t + 2)],
                None,
                tiles(self.out),
            ));
            passes.extend(floor.tail_passes(&texs, t, tiles(self.glare), tiles(self.out)));
            copies.extend([Some(t + 5), on(t + 1)].into_iter().flatten());
        }
        self.probe.time(&texs, &passes, &copies, self.frames) / views as f64
    }

    /// The still drawn as issue 19's deferred shading does: the visibility pass at 2x (range,
    /// surface id, texture coordinates), then a shading pass at the output's size that reads
    /// `fetches` texels a pixel and an edge pass that reads `edge_fetches`, then the same tail.
    fn still_deferred(&self, fetches: u32, edge_fetches: u32) -> f64 {
        let ph = (self.pinhole.width, self.pinhole.height);
        // 0-3 the visibility pass's targets (range, id, texture coordinates, depth), then the
        // tail.
        let mut texs: Vec<Tex> = [R32F, RG32U, R32U, DEPTH]
            .into_iter()
            .map(|f| self.probe.tex(ph, f))
            .collect();
        let t = self.tail(&mut texs);
        let mut passes = vec![
            self.probe.pass(
                &texs,
                "fs_visibility",
                (t, 1.0, 1),
                &[None, Some(0), None, Some(1), Some(2)],
                Some(3),
                full(ph),
            ),
            self.probe.pass(
                &texs,
                "fs_shade",
                (0, PINHOLE_SCALE as f32, fetches),
                &[Some(t), Some(t + 1), Some(t + 2)],
                None,
                full(self.out),
            ),
        ];
        if edge_fetches > 0 {
            passes.push(self.sum_into_radiance(&texs, t, PINHOLE_SCALE as f32, edge_fetches));
        }
        self.time_with_tail(&texs, passes, t)
    }

    /// A pass that sums `taps` texels of texture 0 into the lens radiance (texture `t`).
    fn sum_into_radiance(&self, texs: &[Tex], t: usize, scale: f32, taps: u32) -> Pass {
        self.probe.pass(
            texs,
            "fs_copy",
            (0, scale, taps),
            &[Some(t)],
            None,
            full(self.out),
        )
    }

    /// The frame of `passes` and the tail (glare, sensor, copies of the image and range).
    fn time_with_tail(&self, texs: &[Tex], mut passes: Vec<Pass>, t: usize) -> f64 {
        passes.extend(self.tail_passes(texs, t, full(self.glare), full(self.out)));
        self.probe.time(texs, &passes, &[t + 5, t + 1], self.frames)
    }

    /// A coarse sub-frame's tile and the atlas of [`COARSE_TILES`] of them, as the renderer
    /// sizes them for the pinhole image.
    fn coarse_atlas(&self) -> ((u32, u32), (u32, u32)) {
        let tile = (
            self.pinhole.width.div_ceil(2) + 1,
            self.pinhole.height.div_ceil(2) + 1,
        );
        let cols = COARSE_ATLAS_COLUMNS;
        (tile, (tile.0 * cols, tile.1 * COARSE_TILES.div_ceil(cols)))
    }

    /// The viewports of the atlas's tiles `k`.
    fn coarse_tiles(tile: (u32, u32), k: std::ops::Range<u32>) -> Vec<[u32; 4]> {
        let cols = COARSE_ATLAS_COLUMNS;
        k.map(|k| [(k % cols) * tile.0, (k / cols) * tile.1, tile.0, tile.1])
            .collect()
    }

    /// blur16: 17 coarse sub-frames in the atlas, the middle one's surface outputs at 2x, the
    /// resolve summing the tiles, then the same glare, sensor and copies.
    fn blur16(&self) -> f64 {
        let (tile, atlas) = self.coarse_atlas();
        let ph = (self.pinhole.width, self.pinhole.height);
        // 0-1 the atlas and its depth, 2-4 the 2x surface outputs and depth, then the tail.
        let mut texs = vec![
            self.probe.tex(atlas, F16),
            self.probe.tex(atlas, DEPTH),
            self.probe.tex(ph, R32F),
            self.probe.tex(ph, R32U),
            self.probe.tex(ph, DEPTH),
        ];
        let t = self.tail(&mut texs);
        let tiles = Self::coarse_tiles(tile, 0..17);
        let passes = vec![
            self.probe.pass(
                &texs,
                "fs_scene",
                (t, 1.0, 1),
                &[Some(0), None, None],
                Some(1),
                tiles,
            ),
            self.probe.pass(
                &texs,
                "fs_surface",
                (t, 1.0, 1),
                &[None, Some(2), Some(3)],
                Some(4),
                full(ph),
            ),
            self.probe.pass(
                &texs,
                "fs_lens_surface",
                (2, 2.0, 1),
                &[None, Some(t + 1), Some(t + 2)],
                None,
                full(self.out),
            ),
            self.sum_into_radiance(&texs, t, 1.0, 17),
        ];
        self.time_with_tail(&texs, passes, t)
    }

    /// blur16 as issue 19's item 3 would draw it: only the reference sub-frame shaded (at 2x
    /// when `fine`, else in its coarse tile); the other 16 each re-project the reference's
    /// radiance, then the reference's lens pass, the resolve and the same tail. `Raster`: each
    /// sub-frame rasterised (a depth pre-pass, a pass that reads the reference's range and four
    /// bilinear taps of its radiance where its surface falls there, and a pass that would shade
    /// what the reference did not see, here its depth test alone); `Search`: no geometry, each
    /// pixel found in the reference by a fixed-point search on its range (three range reads,
    /// four taps), disocclusions taking the reference's nearer surface.
    fn blur16_reused(&self, fine: bool, reuse: Reuse) -> f64 {
        let (tile, atlas) = self.coarse_atlas();
        let ph = (self.pinhole.width, self.pinhole.height);
        // 0-1 the atlas and its depth; 2 the reference's radiance (2x or a coarse tile); 3-5 the
        // 2x surface outputs and depth; 6 the coarse reference's depth; then the tail.
        let mut texs = vec![
            self.probe.tex(atlas, F16),
            self.probe.tex(atlas, DEPTH),
            self.probe.tex(if fine { ph } else { tile }, F16),
            self.probe.tex(ph, R32F),
            self.probe.tex(ph, R32U),
            self.probe.tex(ph, DEPTH),
            self.probe.tex(tile, DEPTH),
        ];
        let t = self.tail(&mut texs);
        let others = Self::coarse_tiles(tile, 1..17);
        let mut passes = if fine {
            vec![self.probe.pass(
                &texs,
                "fs_scene",
                (t, 1.0, 1),
                &[Some(2), Some(3), Some(4)],
                Some(5),
                full(ph),
            )]
        } else {
            vec![
                self.probe.pass(
                    &texs,
                    "fs_scene",
                    (t, 1.0, 1),
                    &[Some(2), None, None],
                    Some(6),
                    full(tile),
                ),
                self.probe.pass(
                    &texs,
                    "fs_surface",
                    (t, 1.0, 1),
                    &[None, Some(3), Some(4)],
                    Some(5),
                    full(ph),
                ),
            ]
        };
        let scale = if fine { 2.0 } else { 1.0 };
        match reuse {
            Reuse::Raster => passes.extend([
                self.probe
                    .pass(&texs, "fs_depth", (t, 1.0, 1), &[], Some(1), others.clone()),
                self.probe.pass(
                    &texs,
                    "fs_reproject",
                    (2, scale, 5),
                    &[Some(0)],
                    Some(1),
                    others.clone(),
                ),
                self.probe
                    .pass(&texs, "fs_depth", (t, 1.0, 1), &[], Some(1), others),
            ]),
            Reuse::Search => passes.push(self.probe.pass(
                &texs,
                "fs_reproject",
                (2, scale, 7),
                &[Some(0)],
                None,
                others,
            )),
        }
        passes.push(if fine {
            self.probe.pass(
                &texs,
                "fs_lens",
                (2, 2.0, 1),
                &[Some(t), Some(t + 1), Some(t + 2)],
                None,
                full(self.out),
            )
        } else {
            self.probe.pass(
                &texs,
                "fs_lens_surface",
                (3, 2.0, 1),
                &[None, Some(t + 1), Some(t + 2)],
                None,
                full(self.out),
            )
        });
        passes.push(self.sum_into_radiance(&texs, t, 1.0, 17));
        self.time_with_tail(&texs, passes, t)
    }

    /// The reference sub-frame's targets at 2x: radiance, range, instance ids, depth.
    fn reference_textures(&self) -> Vec<Tex> {
        let ph = (self.pinhole.width, self.pinhole.height);
        [F16, R32F, R32U, DEPTH]
            .into_iter()
            .map(|f| self.probe.tex(ph, f))
            .collect()
    }

    /// The reference sub-frame shaded at 2x (textures 0-3: radiance, range, instance ids,
    /// depth) and through the lens into the tail's outputs (from texture `t`).
    fn reference_shaded(&self, texs: &[Tex], t: usize) -> [Pass; 2] {
        let ph = (self.pinhole.width, self.pinhole.height);
        [
            self.probe.pass(
                texs,
                "fs_scene",
                (t, 1.0, 1),
                &[Some(0), Some(1), Some(2)],
                Some(3),
                full(ph),
            ),
            self.probe.pass(
                texs,
                "fs_lens",
                (0, 2.0, 1),
                &[Some(t), Some(t + 1), Some(t + 2)],
                None,
                full(self.out),
            ),
        ]
    }

    /// blur16 as the renderer draws it since issue 19's item 3: the reference sub-frame shaded
    /// at 2x (as a still's) and through the lens, then one resolve pass in which each output
    /// pixel finds each of the 16 other sub-frames' samples in the reference (two depth reads
    /// and a bilinear tap each: 48 fetches), and the same tail.
    fn blur16_searched_in_resolve(&self) -> f64 {
        // 0-3 the 2x radiance, surface outputs and depth, then the tail.
        let mut texs = self.reference_textures();
        let t = self.tail(&mut texs);
        let [scene, lens] = self.reference_shaded(&texs, t);
        let passes = vec![
            scene,
            lens,
            self.probe.pass(
                &texs,
                "fs_reproject",
                (0, 2.0, 48),
                &[Some(t)],
                None,
                full(self.out),
            ),
        ];
        self.time_with_tail(&texs, passes, t)
    }

    /// [`Self::blur16_searched_in_resolve`] with near occluders drawn directly, their
    /// rectangles `share` of each of the 16 other sub-frames' coarse tiles (the renderer draws
    /// the whole exposure above 0.3): the stamp over the rectangles (the search and its edge
    /// test, 11 depth reads a texel, writing the atlas's depth), the scene through it into the
    /// rectangles (the depth loaded), and the resolve taking an atlas texel more a tile where
    /// the rectangles cover the sample (`share` of 16 taps).
    fn blur16_near_drawn(&self, share: f64) -> f64 {
        let (tile, atlas) = self.coarse_atlas();
        // 0-3 the 2x radiance, surface outputs and depth, 4-5 the atlas and its depth, then the
        // tail.
        let mut texs = self.reference_textures();
        texs.extend([self.probe.tex(atlas, F16), self.probe.tex(atlas, DEPTH)]);
        let w = ((tile.0 as f64 * share).round() as u32).max(1);
        let rects: Vec<_> = Self::coarse_tiles(tile, 0..16)
            .into_iter()
            .map(|[x, y, _, h]| [x, y, w, h])
            .collect();
        let t = self.tail(&mut texs);
        let always = (false, true, wgpu::CompareFunction::Always);
        let through = (true, false, wgpu::CompareFunction::Less);
        let [scene, lens] = self.reference_shaded(&texs, t);
        let passes = vec![
            scene,
            lens,
            self.probe.depth_pass(
                &texs,
                "fs_stamp",
                (0, 2.0, 11),
                &[],
                Some((5, always)),
                rects.clone(),
            ),
            self.probe.depth_pass(
                &texs,
                "fs_scene_radiance",
                (t, 1.0, 1),
                &[Some(4)],
                Some((5, through)),
                rects,
            ),
            self.probe.pass(
                &texs,
                "fs_reproject",
                (0, 2.0, 48 + (16.0 * share).ceil() as u32),
                &[Some(t)],
                None,
                full(self.out),
            ),
        ];
        self.time_with_tail(&texs, passes, t)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: u32 = match std::env::args().nth(1) {
        Some(s) => s
            .parse()
            .ok()
            .filter(|&n: &u32| n > 0)
            .ok_or_else(|| format!("FRAMES {s}: give a whole number of frames, 1 or more"))?,
        None => 300,
    };
    let gpu = Gpu::new(None)?;
    // The sizes the renderer draws the swarmie camera at.
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let camera = CameraModel::swarmie();
    let out = (camera.resolution.width, camera.resolution.height);
    let probe = Probe::new(&gpu);
    let floor = Floor {
        probe: &probe,
        pinhole: renderer.target(&camera)?.pinhole(),
        out,
        glare: (out.0.div_ceil(16), out.1.div_ceil(16)),
        frames,
    };
    println!("adapter: {}", gpu.adapter_name);
    println!("frames timed a case: {frames}, after 20 of warm-up");
    println!("case                                    ms/frame   frames/s");
    for (name, ms) in [
        ("still, 2x pinhole (the renderer's)", floor.still(2.0, true)),
        ("still, 2x, radiance alone", floor.still(2.0, false)),
        ("still, 1.5x pinhole", floor.still(1.5, true)),
        (
            "still, 1x pinhole (no anti-aliasing)",
            floor.still(1.0, true),
        ),
        ("still, 1x, radiance alone", floor.still(1.0, false)),
        (
            "still deferred, 4 fetches a pixel",
            floor.still_deferred(4, 0),
        ),
        (
            "still deferred, 16 + 6 fetches",
            floor.still_deferred(16, 6),
        ),
        ("blur16 (17 coarse sub-frames)", floor.blur16()),
        (
            "blur16 re-projected, 2x reference",
            floor.blur16_reused(true, Reuse::Raster),
        ),
        (
            "blur16 re-projected, coarse reference",
            floor.blur16_reused(false, Reuse::Raster),
        ),
        (
            "blur16 searched, 2x reference",
            floor.blur16_reused(true, Reuse::Search),
        ),
        (
            "blur16 searched, coarse reference",
            floor.blur16_reused(false, Reuse::Search),
        ),
        (
            "blur16 searched in the resolve (built)",
            floor.blur16_searched_in_resolve(),
        ),
        (
            "blur16 near, rectangles 0.1 of tiles",
            floor.blur16_near_drawn(0.1),
        ),
        (
            "blur16 near, rectangles 0.3 of tiles",
            floor.blur16_near_drawn(0.3),
        ),
        (
            "16 stills, own targets, a view",
            floor.stills(2.0, true, 16, false),
        ),
        ("16 stills tiled, a view", floor.stills(2.0, true, 16, true)),
    ] {
        println!("{name:39} {ms:9.3} {:10.1}", 1e3 / ms);
    }
    // (The device reports validation errors here rather than panicking.)
    match gpu.errors.take() {
        Some(e) => Err(format!("the device reported: {e}").into()),
        None => Ok(()),
    }
}
