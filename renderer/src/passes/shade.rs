//! The shading passes (`shade.wgsl`): the visibility pass's surfaces (scene.rs,
//! `ScenePass::Visibility`) shaded once per output pixel through the lens, where the scene pass
//! shades every supersampled fragment; then, on geometry edges only, the pixels' other
//! surfaces. They read every primitive's material from one table ([`ShadePass::materials`],
//! built once with the renderer), the scene's instance table (`GpuScene`), and the target's
//! visibility buffer; they add the sub-frame's share of radiance, and the middle sub-frame writes
//! the range and instance outputs, as the lens pass does.

use std::sync::OnceLock;

use crate::assets::{Model, TextureData};
use crate::error::{RenderError, Result};
use crate::gpu_scene::{mip_chain_srgb, table_texture, write_level, GpuScene};
use crate::renderer::{RenderTarget, SurfaceOutput};
use crate::shaders::{self, NORMAL_BITS};

use super::lens::ADD_PHOTOSITES;
use super::scene::{in_order, roughness, Lighting, DIELECTRIC_F0};
use super::{
    attachment, bind_group_layout, clear_first, clear_photosites_first, flag,
    fullscreen_pipeline_with, pipeline_layout, sampler_entry, shader_module, texture_entry,
    ADD_SHARE, D2, FLOAT, INSTANCE_FORMAT, RADIANCE_FORMAT, UNFILTERABLE,
};

/// A primitive's material, as the shading passes read it (a column of shade.wgsl's
/// `materials`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PrimEntry {
    pub(crate) base_color: [f32; 4],
    pub(crate) roughness: f32,
    pub(crate) f0: f32,
    pub(crate) tag: bool,
    pub(crate) repeat: bool,
    pub(crate) base_layer: u32,
}

/// The most primitives the visibility buffer can name.
const MAX_SLOTS: usize = 1 << (32 - NORMAL_BITS);

/// Every primitive's material, in slot order, and the base-colour textures (one layer each, at
/// the largest one's size; a white one for the primitives without).
pub(crate) struct MaterialTables {
    pub(crate) prims: Vec<PrimEntry>,
    pub(crate) textures: Vec<TextureData>,
}

impl MaterialTables {
    /// The tables of `models` (in [`crate::assets::MODELS`] order, as the scene pass's slots).
    pub(crate) fn new(models: &[Model]) -> Result<Self> {
        let side = models
            .iter()
            .flat_map(|m| &m.primitives)
            .filter_map(|p| p.material.texture.as_ref())
            .map(|tex| tex.width.max(tex.height))
            .max()
            .unwrap_or(1);
        let white = TextureData {
            width: side,
            height: side,
            rgba: vec![255; (side * side * 4) as usize],
            repeat: false,
        };
        let mut t = MaterialTables {
            prims: Vec::new(),
            textures: vec![white],
        };
        for model in in_order(models)? {
            for p in &model.primitives {
                let base_layer = match &p.material.texture {
                    Some(tex) => {
                        t.textures.push(square(tex, side));
                        t.textures.len() as u32 - 1
                    }
                    None => 0,
                };
                t.prims.push(PrimEntry {
                    base_color: p.material.base_color,
                    roughness: roughness(&p.material),
                    f0: DIELECTRIC_F0,
                    tag: p.material.is_tag(),
                    repeat: p.material.texture.as_ref().is_some_and(|x| x.repeat),
                    base_layer,
                });
            }
        }
        if t.prims.len() > MAX_SLOTS {
            return Err(RenderError::TooManyPrimitives {
                count: t.prims.len(),
                max: MAX_SLOTS,
            });
        }
        Ok(t)
    }
}

/// `tex` resampled to `side` x `side` texels (bilinear, in sRGB) where it is not that size, so
/// that every base texture fits one layer of the array.
fn square(tex: &TextureData, side: u32) -> TextureData {
    if tex.width == side && tex.height == side {
        return tex.clone();
    }
    let rgba = image::RgbaImage::from_raw(tex.width, tex.height, tex.rgba.clone())
        .map(|img| {
            image::imageops::resize(&img, side, side, image::imageops::FilterType::Triangle)
                .into_raw()
        })
        .unwrap_or_else(|| vec![255; (side * side * 4) as usize]);
    TextureData {
        width: side,
        height: side,
        rgba,
        repeat: tex.repeat,
    }
}

/// The shading passes' layouts and pipelines.
pub(crate) struct ShadePass {
    /// Group 1: the scene's instance table (binding 2) and its tags' black sums (binding 3, a
    /// texel a cell: `gpu_scene::black_sums`).
    pub(crate) scene_layout: wgpu::BindGroupLayout,
    /// Group 2: the materials' table, the base textures and their sampler.
    materials_layout: wgpu::BindGroupLayout,
    /// Group 3: the target's visibility and surface textures and the lens's look-up tables.
    pub(crate) target_layout: wgpu::BindGroupLayout,
    /// Group 3 of the edge pass: the same, and the first pass's edge mask.
    pub(crate) edge_layout: wgpu::BindGroupLayout,
    device: wgpu::Device,
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    edge_pipeline_layout: wgpu::PipelineLayout,
    /// `fs_shade` by lighting, [`SurfaceOutput`], whether the sub-frame writes the surface
    /// outputs and whether it writes a colour sensor's photosites.
    shade: [[[[OnceLock<wgpu::RenderPipeline>; 2]; 2]; 2]; 4],
    /// `fs_shade_edge` by lighting and whether it writes the photosites.
    edge: [[OnceLock<wgpu::RenderPipeline>; 2]; 4],
}

/// What one sub-frame's shading reads: the target, the scene, the renderer's materials, and
/// the exposure's lighting.
pub(crate) struct ShadeAt<'a> {
    pub(crate) target: &'a RenderTarget,
    pub(crate) scene: &'a GpuScene,
    pub(crate) materials: &'a wgpu::BindGroup,
    pub(crate) lighting: Lighting,
    /// The sensor has a colour filter: the passes write its photosites' light.
    pub(crate) photosites: bool,
}

/// The first shading pass's mark of the pixels the edge pass shades (a quarter a sub-pixel).
pub(crate) const EDGE_MASK_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;

/// The radiance target, adding the sub-frame's share.
const ADD_RADIANCE: wgpu::ColorTargetState = wgpu::ColorTargetState {
    format: RADIANCE_FORMAT,
    blend: Some(ADD_SHARE),
    write_mask: wgpu::ColorWrites::ALL,
};

impl ShadePass {
    /// The passes, their group 0 being the scene pass's `frame_layout`.
    pub(crate) fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout) -> Self {
        let array = wgpu::TextureViewDimension::D2Array;
        let filtering = wgpu::SamplerBindingType::Filtering;
        let scene_layout = bind_group_layout(
            device,
            "shade scene layout",
            &[
                texture_entry(2, wgpu::TextureSampleType::Uint, D2),
                texture_entry(3, wgpu::TextureSampleType::Uint, array),
            ],
        );
        let materials_layout = bind_group_layout(
            device,
            "shade materials layout",
            &[
                texture_entry(0, UNFILTERABLE, D2),
                texture_entry(1, FLOAT, array),
                sampler_entry(2, filtering),
            ],
        );
        let target_entries = [
            texture_entry(0, wgpu::TextureSampleType::Uint, D2),
            texture_entry(1, UNFILTERABLE, D2),
            texture_entry(2, UNFILTERABLE, D2),
            texture_entry(3, UNFILTERABLE, D2),
            sampler_entry(4, wgpu::SamplerBindingType::NonFiltering),
            texture_entry(5, wgpu::TextureSampleType::Uint, D2),
            texture_entry(6, UNFILTERABLE, D2),
        ];
        let target_layout = bind_group_layout(device, "shade target layout", &target_entries[..6]);
        let edge_layout = bind_group_layout(device, "shade edge layout", &target_entries);
        let layouts = |label: &str, target: &wgpu::BindGroupLayout| {
            pipeline_layout(
                device,
                label,
                &[
                    Some(frame_layout),
                    Some(&scene_layout),
                    Some(&materials_layout),
                    Some(target),
                ],
            )
        };
        let layout = layouts("shade pipeline layout", &target_layout);
        let edge_pipeline_layout = layouts("shade edge pipeline layout", &edge_layout);
        ShadePass {
            scene_layout,
            materials_layout,
            target_layout,
            edge_layout,
            device: device.clone(),
            module: shader_module(device, "shade.wgsl", shaders::shade()),
            layout,
            edge_pipeline_layout,
            shade: Default::default(),
            edge: Default::default(),
        }
    }

    fn pipeline(
        &self,
        lighting: Lighting,
        surface: SurfaceOutput,
        [writes_surface, photosites]: [bool; 2],
    ) -> &wgpu::RenderPipeline {
        let slot = &self.shade[lighting.index()][surface.index()][usize::from(writes_surface)]
            [usize::from(photosites)];
        slot.get_or_init(|| {
            let surface_writes = if writes_surface {
                wgpu::ColorWrites::ALL
            } else {
                wgpu::ColorWrites::empty()
            };
            let written = |format| {
                Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: surface_writes,
                })
            };
            fullscreen_pipeline_with(
                &self.device,
                "shade pipeline",
                &self.module,
                "fs_shade",
                &self.layout,
                &[
                    Some(ADD_RADIANCE),
                    written(surface.format()),
                    written(INSTANCE_FORMAT),
                    Some(EDGE_MASK_FORMAT.into()),
                    photosites.then_some(ADD_PHOTOSITES),
                ],
                &[
                    ("WORLD", flag(surface == SurfaceOutput::World)),
                    ("SURFACE", flag(writes_surface)),
                    ("SUN", flag(lighting.sun)),
                    ("POLARIZED", flag(lighting.polarized)),
                    ("PHOTOSITES", flag(photosites)),
                ],
            )
        })
    }

    fn edge_pipeline(&self, lighting: Lighting, photosites: bool) -> &wgpu::RenderPipeline {
        self.edge[lighting.index()][usize::from(photosites)].get_or_init(|| {
            fullscreen_pipeline_with(
                &self.device,
                "shade edge pipeline",
                &self.module,
                "fs_shade_edge",
                &self.edge_pipeline_layout,
                &[Some(ADD_RADIANCE), photosites.then_some(ADD_PHOTOSITES)],
                &[
                    ("SUN", flag(lighting.sun)),
                    ("POLARIZED", flag(lighting.polarized)),
                    ("PHOTOSITES", flag(photosites)),
                ],
            )
        })
    }

    /// Uploads the materials' table and the base textures: the passes' group 2.
    pub(crate) fn materials(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        models: &[Model],
    ) -> Result<wgpu::BindGroup> {
        let t = MaterialTables::new(models)?;
        let prims = material_texture(device, queue, &t.prims);
        let view = upload_layers(device, queue, &t.textures);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("base texture sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        use wgpu::BindingResource as R;
        Ok(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shade materials bind group"),
            layout: &self.materials_layout,
            entries: &[
                super::entry(0, R::TextureView(&prims)),
                super::entry(1, R::TextureView(&view)),
                super::entry(2, R::Sampler(&sampler)),
            ],
        }))
    }

    /// One sub-frame's shading through the lens (uniforms at `offset`), adding its share of
    /// radiance: every pixel's first surface, then the edges' others. `first` starts the sum,
    /// and a sub-frame that `writes_surface` writes every pixel of the range and instance
    /// outputs.
    pub(crate) fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        at: &ShadeAt<'_>,
        offset: u32,
        first: bool,
        writes_surface: bool,
    ) {
        let target = at.target;
        let surface_load = clear_first(writes_surface || first);
        let photosites = |load| {
            at.photosites
                .then(|| attachment(&target.photosites_view, load))
                .flatten()
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shade pass"),
            color_attachments: &[
                attachment(&target.radiance_view, clear_first(first)),
                attachment(&target.range_view, surface_load),
                attachment(&target.instance_view, surface_load),
                attachment(
                    &target.edge_mask_view,
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                ),
                photosites(clear_photosites_first(first)),
            ],
            ..Default::default()
        });
        let variant = [writes_surface, at.photosites];
        pass.set_pipeline(self.pipeline(at.lighting, target.surface, variant));
        self.bind(&mut pass, at, offset, &target.shade_bind_group);
        pass.draw(0..3, 0..1);
        drop(pass);
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shade edge pass"),
            color_attachments: &[
                attachment(&target.radiance_view, wgpu::LoadOp::Load),
                photosites(wgpu::LoadOp::Load),
            ],
            ..Default::default()
        });
        pass.set_pipeline(self.edge_pipeline(at.lighting, at.photosites));
        self.bind(&mut pass, at, offset, &target.shade_edge_bind_group);
        pass.draw(0..3, 0..1);
    }

    fn bind(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        at: &ShadeAt<'_>,
        offset: u32,
        target_group: &wgpu::BindGroup,
    ) {
        pass.set_bind_group(0, &at.target.frame_bind_group, &[offset]);
        pass.set_bind_group(1, &at.scene.shade_bind_group, &[]);
        pass.set_bind_group(2, at.materials, &[]);
        pass.set_bind_group(3, target_group, &[]);
    }
}

/// The materials as a texture: a column a slot, the base colour above (roughness, f0, flags,
/// base layer).
fn material_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    prims: &[PrimEntry],
) -> wgpu::TextureView {
    let width = prims.len().max(1);
    let mut texels = vec![[0.0f32; 4]; 2 * width];
    for (i, p) in prims.iter().enumerate() {
        texels[i] = p.base_color;
        let flags = u32::from(p.tag) | (u32::from(p.repeat) << 1);
        texels[width + i] = [p.roughness, p.f0, flags as f32, p.base_layer as f32];
    }
    table_texture(
        device,
        queue,
        "materials",
        (width as u32, 2),
        wgpu::TextureFormat::Rgba32Float,
        bytemuck::cast_slice(&texels),
    )
}

/// The base-colour textures as one sRGB array with mips, every layer the same size.
fn upload_layers(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layers: &[TextureData],
) -> wgpu::TextureView {
    let (w, h) = (layers[0].width, layers[0].height);
    let chains: Vec<_> = layers.iter().map(mip_chain_srgb).collect();
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("base colour textures"),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: layers.len() as u32,
        },
        mip_level_count: chains[0].len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (layer, chain) in chains.iter().enumerate() {
        for (level, (lw, lh, data)) in chain.iter().enumerate() {
            write_level(queue, &texture, (level, layer), data, (*lw, *lh), 4);
        }
    }
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}
