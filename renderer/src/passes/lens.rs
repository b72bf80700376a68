//! The lens pass: every output pixel averages bilinear taps of the pinhole image where the
//! `plumb_bob` model maps its sub-pixels (look-up tables from `swarmcam-core`), adding its
//! sub-frame's share of radiance; the middle sub-frame also writes the range and instance
//! outputs. For an exposure drawn coarse, the surface outputs alone, and the resolve that adds
//! a batch of coarse sub-frames' shares from their atlas in one pass (`coarse.wgsl`).

use crate::renderer::{RenderTarget, SurfaceOutput, COARSE_SCALE};
use crate::shaders;

use super::scene::CoarseTile;
use super::{
    attachment, bind_group_layout, clear_first, clear_photosites_first, flag, fullscreen_draw,
    fullscreen_pipeline, pipeline_layout, sampler_entry, shader_module, subframe_uniform_entry,
    texture_entry, ADD_SHARE, D2, DEPTH_FORMAT, FLOAT, INSTANCE_FORMAT, PHOTOSITES_FORMAT,
    RADIANCE_FORMAT, UNFILTERABLE,
};

/// A colour sensor's photosites' light, summed over the sub-frames as the radiance is: all four
/// channels (the blue photosite is the fourth; a blend that replaced alpha, as the radiance's
/// does, kept only the last sub-frame's share of blue).
pub(crate) const ADD_PHOTOSITES: wgpu::ColorTargetState = wgpu::ColorTargetState {
    format: PHOTOSITES_FORMAT,
    blend: Some(wgpu::BlendState {
        color: ADD_SHARE.color,
        alpha: ADD_SHARE.color,
    }),
    write_mask: wgpu::ColorWrites::ALL,
};

/// One batch of coarse sub-frames, for their resolve (coarse.wgsl's `CoarseBatch`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CoarseBatchUniforms {
    pub(crate) tile_count: u32,
    pub(crate) coarse_scale: f32,
    pub(crate) exposure_s: f32,
    pub(crate) readout_s: f32,
    pub(crate) tile_size_px: [f32; 2],
    pub(crate) _pad_size: [f32; 2],
    pub(crate) photosite_r: [f32; 4],
    pub(crate) photosite_g: [f32; 4],
    pub(crate) photosite_b: [f32; 4],
    pub(crate) drawn_tiles: u32,
    pub(crate) rect_tiles: u32,
    pub(crate) _pad: [u32; 2],
    pub(crate) tiles: [CoarseTileUniforms; shaders::COARSE_TILES as usize],
    pub(crate) rects: [TileRectsUniforms; shaders::COARSE_TILES as usize],
}

/// A re-projected tile's rectangles drawn directly (coarse.wgsl's `TileRects`).
#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct TileRectsUniforms {
    /// The reach of the stamp's edge test, fine pixels.
    pub(crate) edge_px: f32,
    pub(crate) _pad: [f32; 3],
    /// x0, y0, x1, y1, tile pixels; none where empty.
    pub(crate) drawn: [[f32; 4]; shaders::DRAWN_RECTS as usize],
}

/// One coarse sub-frame of a batch (coarse.wgsl's `CoarseTile`).
#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct CoarseTileUniforms {
    pub(crate) jitter_px: [f32; 2],
    pub(crate) origin_px: [f32; 2],
    pub(crate) slice_s: [f32; 2],
    pub(crate) _pad: [f32; 2],
    /// A re-projected tile's pixel (x w, y w, depth, w) from the fine reference's pixel and
    /// depth (x, y, depth, 1), columns (coarse.wgsl's `from_reference`).
    pub(crate) from_reference: [[f32; 4]; 4],
}

impl CoarseBatchUniforms {
    /// A batch of `tiles` (each its jitter, atlas origin and slice of time; the first `drawn`
    /// drawn in their own tiles, the rest re-projected from the reference, the first `rects`
    /// of those with rectangles drawn directly) of an exposure of
    /// `exposure_s` read out over `readout_s`, in tiles of `tile` pixels, for a sensor whose
    /// colour filters' rows are `photosite_rows` ([`super::sensor::filter_rows`]).
    pub(crate) fn new(
        (tiles, drawn, rects): (&[(CoarseTileUniforms, TileRectsUniforms)], usize, usize),
        exposure_s: f64,
        readout_s: f64,
        tile: (u32, u32),
        [photosite_r, photosite_g, photosite_b]: [[f32; 4]; 3],
    ) -> Self {
        let mut u = CoarseBatchUniforms {
            tile_count: tiles.len() as u32,
            coarse_scale: COARSE_SCALE as f32,
            exposure_s: exposure_s as f32,
            readout_s: readout_s as f32,
            tile_size_px: [tile.0 as f32, tile.1 as f32],
            _pad_size: [0.0; 2],
            photosite_r,
            photosite_g,
            photosite_b,
            drawn_tiles: drawn as u32,
            rect_tiles: rects as u32,
            _pad: [0; 2],
            tiles: [CoarseTileUniforms::default(); shaders::COARSE_TILES as usize],
            rects: [TileRectsUniforms::default(); shaders::COARSE_TILES as usize],
        };
        for (k, (tile, rects)) in tiles.iter().enumerate() {
            (u.tiles[k], u.rects[k]) = (*tile, *rects);
        }
        u
    }
}

/// Bytes between batches' uniforms (a multiple of the dynamic-offset alignment).
pub(crate) const COARSE_BATCH_STRIDE: u32 =
    (std::mem::size_of::<CoarseBatchUniforms>() as u32).div_ceil(256) * 256;

/// The lens pass's layouts and pipelines.
pub(crate) struct LensPass {
    /// The warp's bind group: pinhole radiance, its sampler, the look-up tables, the pinhole
    /// range and ids, the sub-frame uniforms.
    pub(crate) layout: wgpu::BindGroupLayout,
    /// The coarse resolve's: the atlas, the centre look-up table, the batch uniforms, the
    /// pinhole's radiance, its sampler and its depth, the sub-pixel look-up table.
    pub(crate) coarse_layout: wgpu::BindGroupLayout,
    /// By [`SurfaceOutput`], by whether the sub-frame writes the surface output, by whether it
    /// writes a colour sensor's photosites.
    pipelines: [[[wgpu::RenderPipeline; 2]; 2]; 2],
    /// By [`SurfaceOutput`]: the surface outputs alone.
    surface_pipelines: [wgpu::RenderPipeline; 2],
    /// By whether the sub-frames are coarse or fine (re-projected at the fine pinhole, each
    /// pixel's sub-pixels as the warp takes them), by whether it writes a colour sensor's
    /// photosites, by whether re-projected tiles have rectangles drawn directly.
    coarse_resolve: [[[wgpu::RenderPipeline; 2]; 2]; 2],
    /// The stamp, in re-projected tiles' rectangles drawn directly, of the texels drawn.
    stamp: wgpu::RenderPipeline,
}

impl LensPass {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let frag = wgpu::ShaderStages::FRAGMENT;
        let layout = bind_group_layout(
            device,
            "distort layout",
            &[
                texture_entry(0, FLOAT, D2),
                sampler_entry(1, wgpu::SamplerBindingType::Filtering),
                texture_entry(2, UNFILTERABLE, D2),
                texture_entry(3, UNFILTERABLE, D2),
                texture_entry(4, UNFILTERABLE, D2),
                texture_entry(5, wgpu::TextureSampleType::Uint, D2),
                wgpu::BindGroupLayoutEntry {
                    binding: 6,
                    ..subframe_uniform_entry(frag)
                },
                sampler_entry(7, wgpu::SamplerBindingType::NonFiltering),
            ],
        );
        let coarse_layout = bind_group_layout(
            device,
            "coarse layout",
            &[
                texture_entry(0, UNFILTERABLE, D2),
                texture_entry(1, UNFILTERABLE, D2),
                texture_entry(3, FLOAT, D2),
                sampler_entry(4, wgpu::SamplerBindingType::Filtering),
                texture_entry(5, wgpu::TextureSampleType::Depth, D2),
                texture_entry(6, UNFILTERABLE, D2),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: frag,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<
                            CoarseBatchUniforms,
                        >() as u64),
                    },
                    count: None,
                },
            ],
        );
        let distort = shader_module(device, "distort.wgsl", shaders::distort());
        let pipeline = |surface: SurfaceOutput, writes_surface: bool, photosites: bool| {
            let surface_writes = if writes_surface {
                wgpu::ColorWrites::ALL
            } else {
                wgpu::ColorWrites::empty()
            };
            fullscreen_pipeline(
                device,
                "distort pipeline",
                &distort,
                "fs_distort",
                &layout,
                &[
                    Some(wgpu::ColorTargetState {
                        format: RADIANCE_FORMAT,
                        blend: Some(ADD_SHARE),
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                    Some(wgpu::ColorTargetState {
                        format: surface.format(),
                        blend: None,
                        write_mask: surface_writes,
                    }),
                    Some(wgpu::ColorTargetState {
                        format: INSTANCE_FORMAT,
                        blend: None,
                        write_mask: surface_writes,
                    }),
                    photosites.then_some(ADD_PHOTOSITES),
                ],
                &[
                    ("WORLD", flag(surface == SurfaceOutput::World)),
                    ("SURFACE", flag(writes_surface)),
                    ("PHOTOSITES", flag(photosites)),
                ],
            )
        };
        let surfaces = [SurfaceOutput::Range, SurfaceOutput::World];
        let pipelines = surfaces.map(|s| {
            [false, true].map(|writes| [false, true].map(|colour| pipeline(s, writes, colour)))
        });
        let surface_pipelines = surfaces.map(|s| {
            fullscreen_pipeline(
                device,
                "distort surface pipeline",
                &distort,
                "fs_distort_surface",
                &layout,
                &[None, Some(s.format().into()), Some(INSTANCE_FORMAT.into())],
                &[("WORLD", flag(s == SurfaceOutput::World))],
            )
        });
        let coarse = shader_module(device, "coarse.wgsl", shaders::coarse());
        let coarse_resolve = ["fs_resolve_coarse", "fs_resolve_fine"].map(|entry| {
            [false, true].map(|photosites| {
                [false, true].map(|rects| {
                    fullscreen_pipeline(
                        device,
                        "coarse resolve pipeline",
                        &coarse,
                        entry,
                        &coarse_layout,
                        &[
                            Some(wgpu::ColorTargetState {
                                format: RADIANCE_FORMAT,
                                blend: Some(ADD_SHARE),
                                write_mask: wgpu::ColorWrites::ALL,
                            }),
                            photosites.then_some(ADD_PHOTOSITES),
                        ],
                        &[("PHOTOSITES", flag(photosites)), ("RECTS", flag(rects))],
                    )
                })
            })
        });
        let stamp = stamp_pipeline(device, &coarse, &coarse_layout);
        LensPass {
            layout,
            coarse_layout,
            pipelines,
            surface_pipelines,
            coarse_resolve,
            stamp,
        }
    }

    /// Opens the atlas's depth, in `tiles`' rectangles (of the batch whose uniforms are at byte
    /// `at`), where their samples are drawn directly, and shuts it everywhere else: what
    /// [`super::scene::ScenePasses::record_coarse`] then draws `masked`.
    pub(crate) fn record_stamp(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        tiles: &[CoarseTile],
        at: u32,
    ) {
        let mut pass =
            super::depth_only_pass(enc, "coarse stamp pass", &target.coarse_depth_view, 0.0);
        pass.set_pipeline(&self.stamp);
        pass.set_bind_group(0, &target.coarse_bind_group, &[at]);
        let (tw, th) = target.coarse_tile;
        for tile in tiles {
            let ((ox, oy), (x, y, w, h)) = (tile.origin, tile.scissor);
            pass.set_viewport(ox as f32, oy as f32, tw as f32, th as f32, 0.0, 1.0);
            pass.set_scissor_rect(ox + x, oy + y, w, h);
            pass.draw(0..3, tile.index..tile.index + 1);
        }
    }

    /// A supersampled sub-frame through the lens (uniforms at `offset`), adding its share of
    /// radiance (and, with `photosites`, of a colour sensor's photosites' light); `first`
    /// starts the sum, and a sub-frame that `writes_surface` writes every pixel of the range
    /// and instance outputs.
    pub(crate) fn record_subframe(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        offset: u32,
        [first, writes_surface, photosites]: [bool; 3],
    ) {
        let surface_load = clear_first(writes_surface || first);
        fullscreen_draw(
            enc,
            "distort pass",
            &[
                attachment(&target.radiance_view, clear_first(first)),
                attachment(&target.range_view, surface_load),
                attachment(&target.instance_view, surface_load),
                photosites
                    .then(|| attachment(&target.photosites_view, clear_photosites_first(first)))
                    .flatten(),
            ],
            &self.pipelines[target.surface.index()][usize::from(writes_surface)]
                [usize::from(photosites)],
            &target.distort_bind_group,
            &[offset],
        );
    }

    /// The surface outputs alone through the lens (uniforms at `offset`).
    pub(crate) fn record_surface(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        offset: u32,
    ) {
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        fullscreen_draw(
            enc,
            "distort surface pass",
            &[
                None,
                attachment(&target.range_view, clear),
                attachment(&target.instance_view, clear),
            ],
            &self.surface_pipelines[target.surface.index()],
            &target.distort_bind_group,
            &[offset],
        );
    }

    /// Adds a batch of coarse sub-frames' shares (its uniforms at byte `at`; `fine`: the
    /// sub-frames re-projected at the fine pinhole; with `photosites`, to a colour sensor's
    /// photosites too; `rects`: re-projected tiles have rectangles drawn directly); `first`
    /// starts the sum.
    pub(crate) fn record_coarse_resolve(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        [first, fine, photosites, rects]: [bool; 4],
        at: u32,
    ) {
        fullscreen_draw(
            enc,
            "coarse resolve pass",
            &[
                attachment(&target.radiance_view, clear_first(first)),
                photosites
                    .then(|| attachment(&target.photosites_view, clear_photosites_first(first)))
                    .flatten(),
            ],
            &self.coarse_resolve[usize::from(fine)][usize::from(photosites)][usize::from(rects)],
            &target.coarse_bind_group,
            &[at],
        );
    }
}

/// The stamp's pipeline: a tile's rectangle at a time (its viewport and scissor, its index
/// the instance), depth alone, written everywhere it covers.
fn stamp_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::BindGroupLayout,
) -> wgpu::RenderPipeline {
    let layout = pipeline_layout(device, "coarse stamp pipeline", &[Some(layout)]);
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("coarse stamp pipeline"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_stamp"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs_stamp"),
            compilation_options: Default::default(),
            targets: &[],
        }),
        multiview_mask: None,
        cache: None,
    })
}
