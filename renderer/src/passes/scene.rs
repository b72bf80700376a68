//! The scene pass: the glTF models instanced through the pinhole, shaded in linear radiance
//! (cd/m^2) with the sun, its shadow map, the sky, the ground's bounce and the glossy sheen,
//! with each pixel's range and instance id; at the fine pinhole, radiance only into the coarse
//! sub-frames' atlas, or the surface outputs alone. Its pipelines are built the first time a
//! frame needs them: one a pass, lighting (the sun up or not, the polariser or not) and
//! material (tag or base-coloured). What they switch is a pipeline constant of scene.wgsl, not a
//! uniform, because llvmpipe runs both sides of a uniform branch: a uniform that turned the
//! sun's terms off, or picked the tag texture over the base one, still cost every fragment both.

use std::sync::OnceLock;

use wgpu::util::DeviceExt;

use crate::assets::{Model, TextureData, Vertex, MODELS};
use crate::error::{RenderError, Result};
use crate::gpu_scene::{mip_chain_srgb, write_level, GpuScene, Instance};
use crate::renderer::{RenderTarget, SurfaceOutput, NO_HIT_CLEAR};
use crate::shaders;

use super::{
    attachment, bind_group_layout, draw_model, flag, pipeline_layout, sampler_entry, shader_module,
    subframe_uniform_entry, texture_entry, uniform_entry, D2, DEPTH_FORMAT, FLOAT, INSTANCE_FORMAT,
    RADIANCE_FORMAT,
};

/// Specular reflectance at normal incidence of a dielectric with n = 1.5 (laminate, paint).
pub(crate) const DIELECTRIC_F0: f32 = 0.04;

/// A material's GGX roughness as drawn (a mirror-smooth lobe would alias).
pub(crate) fn roughness(m: &crate::assets::MaterialData) -> f32 {
    m.roughness.clamp(0.02, 1.0)
}

/// The models in [`MODELS`] order, the order of their primitives' slots.
pub(crate) fn in_order(models: &[Model]) -> Result<Vec<&Model>> {
    MODELS
        .iter()
        .map(|name| {
            models
                .iter()
                .find(|m| m.name == *name)
                .ok_or_else(|| RenderError::AssetMissing {
                    path: format!("{name}.gltf").into(),
                })
        })
        .collect()
}

/// A scene pass's pipelines by material: `[0]` for a base-coloured (textured) one, `[1]` for a
/// tag (the shader's `TAG`).
pub(crate) type Materials = [wgpu::RenderPipeline; 2];

/// Which scene pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ScenePass {
    /// Shaded, at the fine pinhole, with the target's surface output.
    Fine(SurfaceOutput),
    /// Shaded, radiance only, into the coarse sub-frames' atlas.
    Coarse,
    /// The surface outputs alone, unshaded (lighting plays no part).
    Surface(SurfaceOutput),
    /// The visibility buffer and the surface outputs, unshaded (visibility.wgsl).
    Visibility(SurfaceOutput),
}

impl ScenePass {
    const COUNT: usize = 7;

    fn index(self) -> usize {
        match self {
            ScenePass::Fine(s) => s.index(),
            ScenePass::Coarse => 2,
            ScenePass::Surface(s) => 3 + s.index(),
            ScenePass::Visibility(s) => 5 + s.index(),
        }
    }
}

/// The visibility buffer's format: (instance table index + 1, slot << 20 | octahedral normal).
pub(crate) const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;
/// The visibility pass's texture coordinates, 16 bits each.
pub(crate) const TEXTURE_COORDS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

/// The lighting a scene pipeline is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Lighting {
    /// The sun is up (frame.sun_lux > 0): its direct light, shadow and glint (`SUN`).
    pub sun: bool,
    /// A polariser in front of the lens (`POLARIZED`).
    pub polarized: bool,
}

impl Lighting {
    pub(crate) fn index(self) -> usize {
        usize::from(self.sun) + 2 * usize::from(self.polarized)
    }
}

const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 8] = wgpu::vertex_attr_array![
    3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4,
    7 => Float32x4, 8 => Float32x4, 9 => Float32x4, 10 => Float32x4
];

/// The models' vertex buffers: vertices, then instances.
pub(crate) fn vertex_layouts() -> [Option<wgpu::VertexBufferLayout<'static>>; 2] {
    [
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &VERTEX_ATTRIBUTES,
        }),
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Instance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &INSTANCE_ATTRIBUTES,
        }),
    ]
}

/// The models' depth test: the nearest wins.
pub(crate) fn depth_less(bias: wgpu::DepthBiasState) -> Option<wgpu::DepthStencilState> {
    Some(wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: Default::default(),
        bias,
    })
}

/// The scene pipelines, built on first use.
pub(crate) struct ScenePipelines {
    device: wgpu::Device,
    module: wgpu::ShaderModule,
    /// visibility.wgsl.
    visibility: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    built: [[OnceLock<Materials>; 4]; ScenePass::COUNT],
}

impl ScenePipelines {
    pub(crate) fn new(
        device: &wgpu::Device,
        module: wgpu::ShaderModule,
        layout: wgpu::PipelineLayout,
    ) -> Self {
        let visibility = shader_module(device, "visibility.wgsl", shaders::visibility());
        ScenePipelines {
            device: device.clone(),
            module,
            visibility,
            layout,
            built: Default::default(),
        }
    }

    /// The pipelines (by material) of `pass` with `lighting`.
    pub(crate) fn get(&self, pass: ScenePass, lighting: Lighting) -> &Materials {
        // The surface outputs take no light: one set serves every lighting.
        let l = match pass {
            ScenePass::Surface(_) | ScenePass::Visibility(_) => 0,
            _ => lighting.index(),
        };
        self.built[pass.index()][l].get_or_init(|| self.build(pass, lighting))
    }

    fn build(&self, pass: ScenePass, lighting: Lighting) -> Materials {
        let radiance = Some(RADIANCE_FORMAT.into());
        let instance = Some(INSTANCE_FORMAT.into());
        let (entry, targets, coarse): (_, Vec<Option<wgpu::ColorTargetState>>, _) = match pass {
            ScenePass::Fine(s) => (
                "fs_scene",
                vec![radiance, Some(s.format().into()), instance],
                false,
            ),
            ScenePass::Coarse => ("fs_scene", vec![radiance, None, None], true),
            ScenePass::Surface(s) => (
                "fs_surface",
                vec![None, Some(s.format().into()), instance],
                false,
            ),
            ScenePass::Visibility(s) => (
                "fs_visibility",
                vec![
                    None,
                    Some(s.format().into()),
                    None,
                    Some(VISIBILITY_FORMAT.into()),
                    Some(TEXTURE_COORDS_FORMAT.into()),
                ],
                false,
            ),
        };
        let module = match pass {
            ScenePass::Visibility(_) => &self.visibility,
            _ => &self.module,
        };
        let buffers = vertex_layouts();
        [false, true].map(|tag| {
            let constants = [
                ("COARSE", flag(coarse)),
                ("TAG", flag(tag)),
                ("SUN", flag(lighting.sun)),
                ("POLARIZED", flag(lighting.polarized)),
            ];
            self.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("scene pipeline"),
                    layout: Some(&self.layout),
                    vertex: wgpu::VertexState {
                        module,
                        entry_point: Some("vs_scene"),
                        compilation_options: Default::default(),
                        buffers: &buffers,
                    },
                    primitive: wgpu::PrimitiveState::default(),
                    depth_stencil: depth_less(Default::default()),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module,
                        entry_point: Some(entry),
                        compilation_options: wgpu::PipelineCompilationOptions {
                            constants: &constants,
                            ..Default::default()
                        },
                        targets: &targets,
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        })
    }
}

/// A primitive's material (scene.wgsl's `Material`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct MaterialUniforms {
    pub(crate) base_color: [f32; 4],
    pub(crate) roughness: f32,
    pub(crate) f0: f32,
    /// The primitive's slot in the models' tables (the visibility buffer's).
    pub(crate) slot: u32,
    pub(crate) _pad: f32,
}

/// One uploaded primitive of a model: its buffers and its material's bind group.
pub(crate) struct GpuPrimitive {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) index_count: u32,
    pub(crate) material: wgpu::BindGroup,
    /// Drawn with a tag material (the scene pipelines' index: see [`Materials`]).
    pub(crate) tag: bool,
    /// Its slot among every model's primitives (what the visibility buffer names).
    pub(crate) slot: u32,
}

/// The scene pass's layouts and pipelines.
pub(crate) struct ScenePasses {
    /// Group 0: the sub-frame uniforms, the shadow map and its sampler.
    pub(crate) frame_layout: wgpu::BindGroupLayout,
    /// Group 1: the scene's tag textures.
    pub(crate) tag_layout: wgpu::BindGroupLayout,
    /// Group 2: a primitive's material.
    material_layout: wgpu::BindGroupLayout,
    pipelines: ScenePipelines,
}

/// Where one coarse sub-frame goes: its uniform slot's offset, its tile's origin in the atlas
/// and its index in its batch, and the part of the tile drawn (x, y, width, height, tile
/// pixels): all of it, or, re-projected, one of its rectangles drawn directly.
pub(crate) struct CoarseTile {
    pub(crate) offset: u32,
    pub(crate) origin: (u32, u32),
    pub(crate) index: u32,
    pub(crate) scissor: (u32, u32, u32, u32),
}

impl ScenePasses {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let frag = wgpu::ShaderStages::FRAGMENT;
        let frame_layout = bind_group_layout(
            device,
            "frame layout",
            &[
                subframe_uniform_entry(wgpu::ShaderStages::VERTEX_FRAGMENT),
                texture_entry(1, wgpu::TextureSampleType::Depth, D2),
                sampler_entry(2, wgpu::SamplerBindingType::Comparison),
            ],
        );
        let tag_layout = bind_group_layout(
            device,
            "tag layout",
            &[
                texture_entry(0, FLOAT, wgpu::TextureViewDimension::D2Array),
                sampler_entry(1, wgpu::SamplerBindingType::Filtering),
            ],
        );
        let material_layout = bind_group_layout(
            device,
            "material layout",
            &[
                uniform_entry(0, frag),
                texture_entry(1, FLOAT, D2),
                sampler_entry(2, wgpu::SamplerBindingType::Filtering),
            ],
        );
        let pipelines = ScenePipelines::new(
            device,
            shader_module(device, "scene.wgsl", shaders::scene()),
            pipeline_layout(
                device,
                "scene pipeline layout",
                &[
                    Some(&frame_layout),
                    Some(&tag_layout),
                    Some(&material_layout),
                ],
            ),
        );
        ScenePasses {
            frame_layout,
            tag_layout,
            material_layout,
            pipelines,
        }
    }

    /// Uploads the models (in [`MODELS`] order) with their materials.
    pub(crate) fn upload_models(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        models: &[Model],
    ) -> Result<Vec<Vec<GpuPrimitive>>> {
        let mut gpu_models = Vec::new();
        let mut slot = 0;
        for model in in_order(models)? {
            let mut prims = Vec::new();
            for (i, p) in model.primitives.iter().enumerate() {
                let label = format!("{}[{i}]", model.name);
                prims.push(self.upload_primitive(device, queue, &label, p, slot));
                slot += 1;
            }
            gpu_models.push(prims);
        }
        Ok(gpu_models)
    }

    fn upload_primitive(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        label: &str,
        p: &crate::assets::Primitive,
        slot: u32,
    ) -> GpuPrimitive {
        let material = self.material_bind_group(device, queue, label, &p.material, slot);
        GpuPrimitive {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{label} vertices")),
                contents: bytemuck::cast_slice::<Vertex, u8>(&p.vertices),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{label} indices")),
                contents: bytemuck::cast_slice(&p.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count: p.indices.len() as u32,
            material,
            tag: p.material.is_tag(),
            slot,
        }
    }

    /// A material's bind group (group 2): its uniforms (with primitive `slot`, which the
    /// visibility buffer names) and its base-colour texture (white where it has none).
    pub(crate) fn material_bind_group(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        label: &str,
        m: &crate::assets::MaterialData,
        slot: u32,
    ) -> wgpu::BindGroup {
        let white = TextureData {
            width: 1,
            height: 1,
            rgba: vec![255; 4],
            repeat: false,
        };
        let tex_data = m.texture.as_ref().unwrap_or(&white);
        let (view, sampler) = upload_texture(device, queue, label, tex_data);
        let uniforms = MaterialUniforms {
            base_color: m.base_color,
            roughness: roughness(m),
            f0: DIELECTRIC_F0,
            slot,
            _pad: 0.0,
        };
        let ub = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{label} material")),
            contents: bytemuck::bytes_of(&uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("{label} material bind group")),
            layout: &self.material_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: ub.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
            ],
        })
    }

    /// Draws the scene of `at` with `pipelines`, with sub-frame uniforms at `offset`.
    fn draw(
        pass: &mut wgpu::RenderPass<'_>,
        pipelines: &Materials,
        at: &SceneDraw<'_>,
        offset: u32,
    ) {
        pass.set_bind_group(0, &at.target.frame_bind_group, &[offset]);
        pass.set_bind_group(1, &at.scene.tag_bind_group, &[]);
        // Near things first (cubes and tags before the plate, the walls and the ground), so
        // that the depth test rejects hidden fragments before shading.
        for m in (0..MODELS.len()).rev() {
            draw_model(pass, at.models, at.scene, m, Some(pipelines));
        }
    }

    /// One sub-frame at the fine pinhole (uniforms at `offset`), cleared first: shaded, with
    /// radiance cleared to `background`, or (`None`) the surface outputs alone, unshaded (the
    /// reference of an exposure drawn coarse); with `keep_depth`, its depth kept (the reference
    /// that re-projected sub-frames are found in).
    pub(crate) fn record_pinhole(
        &self,
        enc: &mut wgpu::CommandEncoder,
        at: &SceneDraw<'_>,
        offset: u32,
        (background, keep_depth): (Option<wgpu::Color>, bool),
    ) {
        let surface = at.target.surface;
        let (label, pass) = match background {
            Some(_) => ("scene pass", ScenePass::Fine(surface)),
            None => ("surface pass", ScenePass::Surface(surface)),
        };
        let mut render = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(label),
            color_attachments: &pinhole_targets(at.target, background),
            depth_stencil_attachment: depth(&at.target.depth_view, keep_depth),
            ..Default::default()
        });
        let pipelines = self.pipelines.get(pass, at.lighting);
        Self::draw(&mut render, pipelines, at, offset);
    }

    /// One sub-frame's visibility buffer and surface outputs at the fine pinhole (uniforms at
    /// `offset`), cleared first.
    pub(crate) fn record_visibility(
        &self,
        enc: &mut wgpu::CommandEncoder,
        at: &SceneDraw<'_>,
        offset: u32,
    ) {
        let [_, range, _] = pinhole_targets(at.target, None);
        let zero = wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT);
        let mut render = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("visibility pass"),
            color_attachments: &[
                None,
                range,
                None,
                attachment(&at.target.pinhole_vis_view, zero),
                attachment(&at.target.pinhole_uv_view, zero),
            ],
            depth_stencil_attachment: depth(&at.target.depth_view, false),
            ..Default::default()
        });
        let pipelines = self
            .pipelines
            .get(ScenePass::Visibility(at.target.surface), at.lighting);
        Self::draw(&mut render, pipelines, at, offset);
    }

    /// A batch of coarse sub-frames' radiance, each into its tile of the atlas (the part
    /// [`CoarseTile::scissor`] says), in one pass; `masked`: only where the stamp
    /// (`LensPass::record_stamp`) opened the depth, the rest left at alpha 0.
    pub(crate) fn record_coarse(
        &self,
        enc: &mut wgpu::CommandEncoder,
        at: &SceneDraw<'_>,
        tiles: &[CoarseTile],
        (background, masked): (wgpu::Color, bool),
    ) {
        let target = at.target;
        let (clear, depth_load) = match masked {
            true => (
                wgpu::Color {
                    a: 0.0,
                    ..background
                },
                wgpu::LoadOp::Load,
            ),
            false => (background, wgpu::LoadOp::Clear(1.0)),
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("coarse scene pass"),
            color_attachments: &[
                attachment(&target.coarse_view, wgpu::LoadOp::Clear(clear)),
                None,
                None,
            ],
            depth_stencil_attachment: depth_with(&target.coarse_depth_view, depth_load, false),
            ..Default::default()
        });
        let (tw, th) = target.coarse_tile;
        let pipelines = self.pipelines.get(ScenePass::Coarse, at.lighting);
        for tile in tiles {
            let ((ox, oy), (x, y, w, h)) = (tile.origin, tile.scissor);
            pass.set_viewport(ox as f32, oy as f32, tw as f32, th as f32, 0.0, 1.0);
            pass.set_scissor_rect(ox + x, oy + y, w, h);
            Self::draw(&mut pass, pipelines, at, tile.offset);
        }
    }
}

/// What every scene pass of one exposure draws: the scene on its models into the target, with
/// the exposure's lighting.
pub(crate) struct SceneDraw<'a> {
    pub(crate) target: &'a RenderTarget,
    pub(crate) models: &'a [Vec<GpuPrimitive>],
    pub(crate) scene: &'a GpuScene,
    pub(crate) lighting: Lighting,
}

/// A depth attachment, cleared, and discarded unless `keep`.
fn depth(
    view: &wgpu::TextureView,
    keep: bool,
) -> Option<wgpu::RenderPassDepthStencilAttachment<'_>> {
    depth_with(view, wgpu::LoadOp::Clear(1.0), keep)
}

/// A depth attachment, loaded as `load` says, and discarded unless `keep`.
fn depth_with(
    view: &wgpu::TextureView,
    load: wgpu::LoadOp<f32>,
    keep: bool,
) -> Option<wgpu::RenderPassDepthStencilAttachment<'_>> {
    Some(wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(wgpu::Operations {
            load,
            store: if keep {
                wgpu::StoreOp::Store
            } else {
                wgpu::StoreOp::Discard
            },
        }),
        stencil_ops: None,
    })
}

/// The pinhole image's targets, cleared: radiance (if drawn, to `background`), range, instance
/// ids.
fn pinhole_targets(
    target: &RenderTarget,
    background: Option<wgpu::Color>,
) -> [Option<wgpu::RenderPassColorAttachment<'_>>; 3] {
    let no_hit = wgpu::Color {
        r: NO_HIT_CLEAR,
        g: 0.0,
        b: 0.0,
        a: 0.0,
    };
    [
        background.and_then(|bg| attachment(&target.pinhole_view, wgpu::LoadOp::Clear(bg))),
        attachment(&target.pinhole_range_view, wgpu::LoadOp::Clear(no_hit)),
        attachment(
            &target.pinhole_instance_view,
            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
        ),
    ]
}

/// A model's base-colour texture (sRGB, with its mips) and its sampler.
fn upload_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    tex_data: &TextureData,
) -> (wgpu::TextureView, wgpu::Sampler) {
    let levels = mip_chain_srgb(tex_data);
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(&format!("{label} base colour")),
        size: wgpu::Extent3d {
            width: tex_data.width,
            height: tex_data.height,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (level, (w, h, data)) in levels.iter().enumerate() {
        write_level(queue, &texture, (level, 0), data, (*w, *h), 4);
    }
    let address = if tex_data.repeat {
        wgpu::AddressMode::Repeat
    } else {
        wgpu::AddressMode::ClampToEdge
    };
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(&format!("{label} sampler")),
        address_mode_u: address,
        address_mode_v: address,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        anisotropy_clamp: 1,
        ..Default::default()
    });
    (texture.create_view(&Default::default()), sampler)
}
