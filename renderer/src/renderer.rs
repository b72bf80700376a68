//! The long-lived renderer: pipelines, layouts and models, built once from a device. Its
//! per-camera state is in `target` (the pinhole camera, lens look-up tables, textures); what
//! an exposure is and how its shutter is sampled in `shot`; and an exposure's passes in `frame`:
//! shadow map, the sub-frames' scene and lens passes (or the coarse ones' atlas and resolve),
//! sensor, readback, all in one submission.

use glam::{DMat4, DVec2, DVec3, DVec4};
use wgpu::util::DeviceExt;

use swarmcam_core::frames::{world_from_camera, Pose2};
use swarmcam_core::labels::RangeImage;
use swarmcam_core::motion::{subframe_count, subframe_times, Motion, MAX_SUBFRAMES};
use swarmcam_core::sensor::{Exposure, Sensor};
use swarmcam_core::CameraModel;

use crate::assets::{self, Model, TextureData, Vertex, MODELS};
use crate::device::Gpu;
use crate::error::{RenderError, Result};
use crate::gpu_scene::{mip_chain_srgb, GpuScene, Instance};
use crate::shaders;
use pipelines::{Lighting, ScenePass, ScenePipelines};

/// Pinhole pixels per output pixel at the image centre: with the lens pass's 2 x 2 taps, the
/// supersampling that anti-aliases the image (cheaper than MSAA on lavapipe; BENCHMARKS.md).
pub const PINHOLE_SCALE: f64 = 2.0;
pub use crate::shaders::DISTORT_TAPS;
/// A coarse sub-frame's pinhole pixels per fine pinhole pixel (about one an output pixel): its
/// jitter anti-aliases instead (`coarse.wgsl`; docs/camera-realism.md#motion-blur-by-shutter-integration).
pub const COARSE_SCALE: f64 = 1.0 / PINHOLE_SCALE;
/// Tiles a row of the coarse sub-frames' atlas (of `COARSE_TILES`, 20, a batch).
pub const COARSE_ATLAS_COLUMNS: u32 = 5;
/// Coarse sub-frames (point samples) every row must see: 16 make an edge's blur smooth to 6 %
/// (fewer read fewer tags in `sweep --param turn`).
pub const COARSE_SAMPLES: usize = 16;
/// The supersampled sub-frame count from which coarse ones are cheaper: each costs about a
/// quarter of a supersampled one on lavapipe (BENCHMARKS.md).
pub const COARSE_FROM: usize = 7;
/// Extra pinhole pixels around the warped image's footprint (bilinear support).
const PINHOLE_MARGIN_PX: f64 = 2.0;
/// Range written where no surface is hit (the shaders' NO_HIT).
const NO_HIT_CLEAR: f64 = 3.0e38;
/// Near and far clip distances of the pinhole view.
const NEAR_M: f64 = 0.01;
const FAR_M: f64 = 300.0;
/// Shadow map side, texels.
pub const SHADOW_MAP_TEXELS: u32 = 1024;
/// Half side of the ground square the shadow map covers, centred ahead of the lens.
pub const SHADOW_HALF_M: f64 = 2.5;
/// How far ahead of the lens the shadow map's square is centred.
const SHADOW_AHEAD_M: f64 = 1.0;
/// The shadow map's centre snaps to a grid this fine, so that it is redrawn only when the
/// rover's view moves to another cell.
const SHADOW_SNAP_M: f64 = 0.5;
/// Depth range of the sun's orthographic view either side of its centre.
const SHADOW_DEPTH_M: f64 = 30.0;
/// Specular reflectance at normal incidence of a dielectric with n = 1.5 (laminate, paint).
const DIELECTRIC_F0: f32 = 0.04;
/// Mean albedo of the ground for the light it reflects onto other surfaces: the mean of
/// `assets/ground.png` (the generator's 0.30).
const GROUND_ALBEDO: f64 = 0.30;
/// Sky tint (relative, luminance-preserving) of the background outdoors.
const SKY_TINT: [f64; 3] = [0.75, 0.9, 1.2];

const RADIANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const OUTPUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Instance ids: (model + 1) << 24 | object index, 0 for nothing.
const INSTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
/// What the renderer reports of the surface seen at each pixel, beside its radiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceOutput {
    /// The range from the lens (enough for labels): one float a pixel.
    Range,
    /// The range and the world position, as the rasteriser found them: four floats a pixel.
    World,
}

impl SurfaceOutput {
    /// The texture format: range in the first channel, then the world position.
    fn format(self) -> wgpu::TextureFormat {
        match self {
            SurfaceOutput::Range => wgpu::TextureFormat::R32Float,
            SurfaceOutput::World => wgpu::TextureFormat::Rgba32Float,
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Ranges above this in the range output mean "no surface".
const NO_HIT_M: f32 = 1.0e30;

/// One sub-frame's uniforms (frame.wgsl's `FrameUniforms`, which says what each field means).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniforms {
    clip_from_world: [[f32; 4]; 4],
    sun_clip_from_world: [[f32; 4]; 4],
    sun_direction: [f32; 3],
    sun_lux: f32,
    lens_world: [f32; 3],
    sky_lux: f32,
    background: [f32; 3],
    sun_shadows: u32,
    ground_bounce_lux: f32,
    slice_start_s: f32,
    slice_end_s: f32,
    exposure_s: f32,
    readout_s: f32,
    _pad: [f32; 3],
}

/// A primitive's material (scene.wgsl's `Material`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MaterialUniforms {
    base_color: [f32; 4],
    roughness: f32,
    f0: f32,
    _pad: [f32; 2],
}

/// The sensor's parameters for one frame (sensor.wgsl's `SensorParams`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SensorUniforms {
    electrons_per_nit: f32,
    full_well_e: f32,
    read_noise_e: f32,
    gain: f32,
    output_noise: f32,
    shot_noise: u32,
    vignetting: u32,
    veiling_glare: f32,
    seed_lo: u32,
    seed_hi: u32,
}

/// Bytes between sub-frames' uniforms in the frame uniform buffer (the dynamic-offset
/// alignment).
const FRAME_UNIFORM_STRIDE: u32 = 256;

/// One batch of coarse sub-frames, for their resolve (coarse.wgsl's `CoarseBatch`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CoarseBatchUniforms {
    tile_count: u32,
    coarse_scale: f32,
    exposure_s: f32,
    readout_s: f32,
    tile_size_px: [f32; 2],
    _pad: [f32; 2],
    tiles: [CoarseTileUniforms; shaders::COARSE_TILES as usize],
}

/// One coarse sub-frame of a batch (coarse.wgsl's `CoarseTile`).
#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct CoarseTileUniforms {
    jitter_px: [f32; 2],
    origin_px: [f32; 2],
    slice_s: [f32; 2],
    _pad: [f32; 2],
}

/// Bytes between batches' uniforms (a multiple of the dynamic-offset alignment).
const COARSE_BATCH_STRIDE: u32 =
    (std::mem::size_of::<CoarseBatchUniforms>() as u32).div_ceil(256) * 256;

struct GpuPrimitive {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    material: wgpu::BindGroup,
    /// Drawn with a tag material (the scene pipelines' index: see [`pipelines::Materials`]).
    tag: bool,
}

/// The index into the sensor's pipelines: with output noise (the official simulator's), and
/// with the sensor's own shot or read noise (pipeline constants, as the scene's lighting is:
/// see [`pipelines`]).
fn sensor_variant(output_noise: bool, sensor_noise: bool) -> usize {
    usize::from(output_noise) + 2 * usize::from(sensor_noise)
}

/// The long-lived renderer: pipelines, layouts and models, built once from a device.
pub struct Renderer {
    errors: crate::device::ErrorSink,
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_name: String,
    models: Vec<Vec<GpuPrimitive>>,
    frame_layout: wgpu::BindGroupLayout,
    shadow_layout: wgpu::BindGroupLayout,
    tag_layout: wgpu::BindGroupLayout,
    distort_layout: wgpu::BindGroupLayout,
    sensor_layout: wgpu::BindGroupLayout,
    glare_layout: wgpu::BindGroupLayout,
    shadow_pipeline: wgpu::RenderPipeline,
    /// The scene passes', built on first use.
    scenes: ScenePipelines,
    /// By [`SurfaceOutput`], then by whether the sub-frame writes the surface output.
    distort_pipelines: [[wgpu::RenderPipeline; 2]; 2],
    /// By [`sensor_variant`].
    sensor_pipelines: [wgpu::RenderPipeline; 4],
    /// Veiling glare: block means, horizontal and vertical blur.
    glare_pipelines: [wgpu::RenderPipeline; 3],
    /// By [`SurfaceOutput`]: the lens pass of the surface outputs alone (the middle sub-frame
    /// of an exposure drawn coarse).
    distort_surface_pipelines: [wgpu::RenderPipeline; 2],
    /// The coarse sub-frames' resolve.
    coarse_layout: wgpu::BindGroupLayout,
    coarse_resolve_pipeline: wgpu::RenderPipeline,
    shadow_sampler: wgpu::Sampler,
    linear_clamp: wgpu::Sampler,
    nearest_clamp: wgpu::Sampler,
}

fn uniform_entry(binding: u32, vis: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: vis,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The per-sub-frame uniforms: one slot a sub-frame, picked by a dynamic offset.
fn subframe_uniform_entry(vis: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: vis,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<FrameUniforms>() as u64),
        },
        count: None,
    }
}

fn texture_entry(
    binding: u32,
    sample_type: wgpu::TextureSampleType,
    dim: wgpu::TextureViewDimension,
    multisampled: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: dim,
            multisampled,
        },
        count: None,
    }
}

fn subframe_binding(buffer: &wgpu::Buffer) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: 0,
        size: wgpu::BufferSize::new(std::mem::size_of::<FrameUniforms>() as u64),
    })
}

fn entry(binding: u32, resource: wgpu::BindingResource<'_>) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource }
}

fn sampler_entry(binding: u32, ty: wgpu::SamplerBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(ty),
        count: None,
    }
}

const FLOAT: wgpu::TextureSampleType = wgpu::TextureSampleType::Float { filterable: true };
const UNFILTERABLE: wgpu::TextureSampleType = wgpu::TextureSampleType::Float { filterable: false };
const D2: wgpu::TextureViewDimension = wgpu::TextureViewDimension::D2;

impl Renderer {
    /// Builds pipelines and uploads the models from the assets folder `assets_dir`.
    pub fn new(gpu: &Gpu, assets_dir: &std::path::Path) -> Result<Self> {
        let models = assets::load_all(assets_dir)?;
        Self::with_models(gpu, &models)
    }

    /// Builds pipelines and uploads already loaded models (in [`MODELS`] order).
    pub fn with_models(gpu: &Gpu, models: &[Model]) -> Result<Self> {
        let device = gpu.device.clone();
        let queue = gpu.queue.clone();
        let frag = wgpu::ShaderStages::FRAGMENT;
        let vert_frag = wgpu::ShaderStages::VERTEX_FRAGMENT;

        let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow layout"),
            entries: &[subframe_uniform_entry(wgpu::ShaderStages::VERTEX)],
        });
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame layout"),
            entries: &[
                subframe_uniform_entry(vert_frag),
                texture_entry(1, wgpu::TextureSampleType::Depth, D2, false),
                sampler_entry(2, wgpu::SamplerBindingType::Comparison),
            ],
        });
        let tag_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tag layout"),
            entries: &[
                texture_entry(0, FLOAT, wgpu::TextureViewDimension::D2Array, false),
                sampler_entry(1, wgpu::SamplerBindingType::Filtering),
            ],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material layout"),
            entries: &[
                uniform_entry(0, frag),
                texture_entry(1, FLOAT, D2, false),
                sampler_entry(2, wgpu::SamplerBindingType::Filtering),
            ],
        });
        let distort_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("distort layout"),
            entries: &[
                texture_entry(0, FLOAT, D2, false),
                sampler_entry(1, wgpu::SamplerBindingType::Filtering),
                texture_entry(2, UNFILTERABLE, D2, false),
                texture_entry(3, UNFILTERABLE, D2, false),
                texture_entry(4, UNFILTERABLE, D2, false),
                texture_entry(5, wgpu::TextureSampleType::Uint, D2, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 6,
                    ..subframe_uniform_entry(frag)
                },
                sampler_entry(7, wgpu::SamplerBindingType::NonFiltering),
            ],
        });
        let sensor_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sensor layout"),
            entries: &[
                texture_entry(0, UNFILTERABLE, D2, false),
                uniform_entry(1, frag),
                texture_entry(2, UNFILTERABLE, D2, false),
                texture_entry(3, FLOAT, D2, false),
                sampler_entry(4, wgpu::SamplerBindingType::Filtering),
            ],
        });
        let glare_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("glare layout"),
            entries: &[texture_entry(0, UNFILTERABLE, D2, false)],
        });
        let coarse_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("coarse layout"),
            entries: &[
                texture_entry(0, UNFILTERABLE, D2, false),
                texture_entry(1, UNFILTERABLE, D2, false),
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
        });

        let module = |label: &str, src: String| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(src.into()),
            })
        };
        let shadow_module = module("shadow.wgsl", shaders::shadow());
        let scene_module = module("scene.wgsl", shaders::scene());
        let distort_module = module("distort.wgsl", shaders::distort());
        let sensor_module = module("sensor.wgsl", shaders::sensor());
        let glare_module = module("glare.wgsl", shaders::glare());
        let coarse_module = module("coarse.wgsl", shaders::coarse());

        let vertex_layouts = pipelines::vertex_layouts();
        let layout = |label: &str, groups: &[Option<&wgpu::BindGroupLayout>]| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: groups,
                immediate_size: 0,
            })
        };
        let shadow_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("shadow pipeline"),
            layout: Some(&layout("shadow pipeline layout", &[Some(&shadow_layout)])),
            vertex: wgpu::VertexState {
                module: &shadow_module,
                entry_point: Some("vs_shadow"),
                compilation_options: Default::default(),
                buffers: &vertex_layouts,
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: pipelines::depth_less(wgpu::DepthBiasState {
                constant: 2,
                slope_scale: 2.0,
                clamp: 0.0,
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        let scenes = ScenePipelines::new(
            &device,
            scene_module,
            layout(
                "scene pipeline layout",
                &[
                    Some(&frame_layout),
                    Some(&tag_layout),
                    Some(&material_layout),
                ],
            ),
        );
        let flag = pipelines::flag;
        let surfaces = [SurfaceOutput::Range, SurfaceOutput::World];
        let surface_targets = |surface: SurfaceOutput| {
            [
                None,
                Some(surface.format().into()),
                Some(INSTANCE_FORMAT.into()),
            ]
        };
        // A full-screen pass's pipeline, with the fragment stage's pipeline constants.
        let fullscreen_with = |label: &str,
                               module: &wgpu::ShaderModule,
                               entry: &str,
                               bgl: &wgpu::BindGroupLayout,
                               targets: &[Option<wgpu::ColorTargetState>],
                               constants: &[(&str, f64)]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout(label, &[Some(bgl)])),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_fullscreen"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants,
                        ..Default::default()
                    },
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let fullscreen = |label: &str,
                          module: &wgpu::ShaderModule,
                          entry: &str,
                          bgl: &wgpu::BindGroupLayout,
                          targets: &[Option<wgpu::ColorTargetState>]| {
            fullscreen_with(label, module, entry, bgl, targets, &[])
        };
        // Sub-frames add their share of radiance (weighted in the shader by the overlap of their
        // slice of time with each row's exposure); the surface output is written by one
        // sub-frame only.
        let add_share = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent::REPLACE,
        };
        let distort_pipeline = |surface: SurfaceOutput, writes_surface: bool| {
            let surface_writes = if writes_surface {
                wgpu::ColorWrites::ALL
            } else {
                wgpu::ColorWrites::empty()
            };
            fullscreen_with(
                "distort pipeline",
                &distort_module,
                "fs_distort",
                &distort_layout,
                &[
                    Some(wgpu::ColorTargetState {
                        format: RADIANCE_FORMAT,
                        blend: Some(add_share),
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
                ],
                &[
                    ("WORLD", flag(surface == SurfaceOutput::World)),
                    ("SURFACE", flag(writes_surface)),
                ],
            )
        };
        let distort_pipelines = [
            [
                distort_pipeline(SurfaceOutput::Range, false),
                distort_pipeline(SurfaceOutput::Range, true),
            ],
            [
                distort_pipeline(SurfaceOutput::World, false),
                distort_pipeline(SurfaceOutput::World, true),
            ],
        ];
        let distort_surface_pipelines = surfaces.map(|s| {
            fullscreen_with(
                "distort surface pipeline",
                &distort_module,
                "fs_distort_surface",
                &distort_layout,
                &surface_targets(s),
                &[("WORLD", flag(s == SurfaceOutput::World))],
            )
        });
        let coarse_resolve_pipeline = fullscreen(
            "coarse resolve pipeline",
            &coarse_module,
            "fs_resolve_coarse",
            &coarse_layout,
            &[Some(wgpu::ColorTargetState {
                format: RADIANCE_FORMAT,
                blend: Some(add_share),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        );
        let sensor_pipelines = [0, 1, 2, 3].map(|v: usize| {
            let constants = [
                ("OUTPUT_NOISE", flag(v & 1 == 1)),
                ("SENSOR_NOISE", flag(v & 2 == 2)),
            ];
            fullscreen_with(
                "sensor pipeline",
                &sensor_module,
                "fs_sensor",
                &sensor_layout,
                &[Some(OUTPUT_FORMAT.into())],
                &constants,
            )
        });
        let glare_pipelines = ["fs_glare_down", "fs_glare_h", "fs_glare_v"].map(|entry| {
            fullscreen(
                "glare pipeline",
                &glare_module,
                entry,
                &glare_layout,
                &[Some(RADIANCE_FORMAT.into())],
            )
        });

        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let linear_clamp = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("linear clamp sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let nearest_clamp = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("nearest clamp sampler"),
            ..Default::default()
        });

        let white = TextureData {
            width: 1,
            height: 1,
            rgba: vec![255; 4],
            repeat: false,
        };
        let mut gpu_models = Vec::new();
        for name in MODELS {
            let model = models.iter().find(|m| m.name == name).ok_or_else(|| {
                RenderError::AssetMissing {
                    path: format!("{name}.gltf").into(),
                }
            })?;
            let mut prims = Vec::new();
            for (i, p) in model.primitives.iter().enumerate() {
                let label = format!("{name}[{i}]");
                let tex_data = p.material.texture.as_ref().unwrap_or(&white);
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
                    queue.write_texture(
                        wgpu::TexelCopyTextureInfo {
                            texture: &texture,
                            mip_level: level as u32,
                            origin: wgpu::Origin3d::ZERO,
                            aspect: wgpu::TextureAspect::All,
                        },
                        data,
                        wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(w * 4),
                            rows_per_image: Some(*h),
                        },
                        wgpu::Extent3d {
                            width: *w,
                            height: *h,
                            depth_or_array_layers: 1,
                        },
                    );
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
                let uniforms = MaterialUniforms {
                    base_color: p.material.base_color,
                    roughness: p.material.roughness.clamp(0.02, 1.0),
                    f0: DIELECTRIC_F0,
                    _pad: [0.0; 2],
                };
                let ub = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&format!("{label} material")),
                    contents: bytemuck::bytes_of(&uniforms),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let view = texture.create_view(&Default::default());
                let material = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some(&format!("{label} material bind group")),
                    layout: &material_layout,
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
                });
                prims.push(GpuPrimitive {
                    vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(&format!("{label} vertices")),
                        contents: bytemuck::cast_slice(&p.vertices),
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
                });
            }
            gpu_models.push(prims);
        }

        if let Some(e) = gpu.errors.take() {
            return Err(RenderError::Gpu(e));
        }
        Ok(Renderer {
            errors: gpu.errors.clone(),
            device,
            queue,
            adapter_name: gpu.adapter_name.clone(),
            models: gpu_models,
            frame_layout,
            shadow_layout,
            tag_layout,
            distort_layout,
            sensor_layout,
            glare_layout,
            shadow_pipeline,
            scenes,
            distort_pipelines,
            sensor_pipelines,
            glare_pipelines,
            distort_surface_pipelines,
            coarse_layout,
            coarse_resolve_pipeline,
            shadow_sampler,
            linear_clamp,
            nearest_clamp,
        })
    }

    /// Fails with the first error the device reported since the last check.
    fn check(&self) -> Result<()> {
        match self.errors.take() {
            Some(e) => Err(RenderError::Gpu(e)),
            None => Ok(()),
        }
    }

    /// The adapter this renderer draws with.
    pub fn adapter_name(&self) -> &str {
        &self.adapter_name
    }

    /// Uploads a scene.
    pub fn upload_scene(&self, scene: &swarmcam_core::Scene) -> Result<GpuScene> {
        GpuScene::new(&self.device, &self.queue, &self.tag_layout, scene)
    }

    /// Draws model `m`'s instances; with `materials`, each primitive with its material's
    /// pipeline and bind group (else with the pipeline the pass has set, untextured).
    fn draw_model(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        m: usize,
        materials: Option<&pipelines::Materials>,
    ) {
        let (Some(instances), count) = &scene.instances[m] else {
            return;
        };
        for prim in &self.models[m] {
            if let Some(pipelines) = materials {
                pass.set_pipeline(&pipelines[usize::from(prim.tag)]);
                pass.set_bind_group(2, &prim.material, &[]);
            }
            pass.set_vertex_buffer(0, prim.vertices.slice(..));
            pass.set_vertex_buffer(1, instances.slice(..));
            pass.set_index_buffer(prim.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..prim.index_count, 0, 0..*count);
        }
    }
}

mod frame;
mod pipelines;
mod shot;
mod target;

pub use frame::{Frame, Hdr};
pub use shot::{subframe_jitter, Shot, ShotSpec, MAX_ROLLING_SHUTTER_MS, POLARIZER_UNPOLARISED_T};
pub use target::{Pinhole, RenderTarget};

#[cfg(test)]
mod uniform_layout_tests {
    //! Every uniform struct's WGSL layout, as naga lays it out, against its Rust twin: the same
    //! members in the same order, at the same offsets, of the same sizes, and the same total size.
    use super::*;

    /// (name, offset, size) of each named field of a Rust struct, leaving out `_pad`.
    macro_rules! rust_fields {
        ($t:ty { $($f:ident),* $(,)? }) => {{
            let z: $t = bytemuck::Zeroable::zeroed();
            let all = vec![$((
                stringify!($f),
                std::mem::offset_of!($t, $f),
                std::mem::size_of_val(&z.$f),
            )),*];
            (std::mem::size_of::<$t>(), all)
        }};
    }

    fn check(
        module_name: &str,
        src: &str,
        wgsl_struct: &str,
        rust: (usize, Vec<(&str, usize, usize)>),
    ) {
        let module = naga::front::wgsl::parse_str(src)
            .unwrap_or_else(|e| panic!("{module_name}: {}", e.emit_to_string(src)));
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).expect("layout");
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(wgsl_struct))
            .map(|(_, t)| t)
            .unwrap_or_else(|| panic!("{module_name}: no struct {wgsl_struct}"));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{wgsl_struct} is not a struct");
        };
        let (rust_size, rust_fields) = rust;
        let rust_fields: Vec<_> = rust_fields
            .into_iter()
            .filter(|(n, _, _)| !n.starts_with('_'))
            .collect();
        let wgsl: Vec<(String, usize, usize)> = members
            .iter()
            .map(|m| {
                (
                    m.name.clone().unwrap_or_default(),
                    m.offset as usize,
                    layouter[m.ty].size as usize,
                )
            })
            .collect();
        let rust_named: Vec<(String, usize, usize)> = rust_fields
            .iter()
            .map(|(n, o, s)| (n.to_string(), *o, *s))
            .collect();
        assert_eq!(
            wgsl, rust_named,
            "{wgsl_struct}: WGSL (left) and Rust (right) members"
        );
        assert_eq!(*span as usize, rust_size, "{wgsl_struct}: size");
    }

    #[test]
    fn issue_16_uniform_structs_match_their_wgsl_layout() {
        let scene = shaders::scene();
        check(
            "scene",
            &scene,
            "FrameUniforms",
            rust_fields!(FrameUniforms {
                clip_from_world,
                sun_clip_from_world,
                sun_direction,
                sun_lux,
                lens_world,
                sky_lux,
                background,
                sun_shadows,
                ground_bounce_lux,
                slice_start_s,
                slice_end_s,
                exposure_s,
                readout_s,
                _pad,
            }),
        );
        check(
            "scene",
            &scene,
            "Material",
            rust_fields!(MaterialUniforms {
                base_color,
                roughness,
                f0,
                _pad,
            }),
        );
        check(
            "sensor",
            &shaders::sensor(),
            "SensorParams",
            rust_fields!(SensorUniforms {
                electrons_per_nit,
                full_well_e,
                read_noise_e,
                gain,
                output_noise,
                shot_noise,
                vignetting,
                veiling_glare,
                seed_lo,
                seed_hi,
            }),
        );
        let coarse = shaders::coarse();
        check(
            "coarse",
            &coarse,
            "CoarseBatch",
            rust_fields!(CoarseBatchUniforms {
                tile_count,
                coarse_scale,
                exposure_s,
                readout_s,
                tile_size_px,
                _pad,
                tiles,
            }),
        );
        check(
            "coarse",
            &coarse,
            "CoarseTile",
            rust_fields!(CoarseTileUniforms {
                jitter_px,
                origin_px,
                slice_s,
                _pad,
            }),
        );
    }
}
