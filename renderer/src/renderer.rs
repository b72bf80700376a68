//! The long-lived renderer (pipelines, layouts, models) and the per-camera render target, and
//! the frame: shadow map, pinhole scene pass, lens distortion, sensor, readback, all in one
//! submission.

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
use crate::gpu_scene::{GpuScene, Instance};
use crate::shaders;

/// Pinhole render's pixels per output pixel at the image centre: with the lens pass's 2 x 2
/// taps a pixel, the supersampling that anti-aliases the image. (Supersampling rather than
/// MSAA: on lavapipe 4x MSAA cost 6 ms a frame more than this whole pipeline without it. A box
/// filter to half size and one tap was 1.5 ms faster but blurred tag edges enough to move the
/// detector's corners 0.6 px.)
pub const PINHOLE_SCALE: f64 = 2.0;
pub use crate::shaders::DISTORT_TAPS;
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

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniforms {
    clip_from_world: [[f32; 4]; 4],
    sun_clip_from_world: [[f32; 4]; 4],
    sun: [f32; 4],
    eye: [f32; 4],
    background: [f32; 4],
    bounce: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MaterialUniforms {
    base_color: [f32; 4],
    params: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SensorUniforms {
    chain: [f32; 4],
    noise: [f32; 4],
    seed: [u32; 4],
}

/// Bytes between sub-frames' uniforms in the frame uniform buffer (the dynamic-offset
/// alignment).
const FRAME_UNIFORM_STRIDE: u32 = 256;

struct GpuPrimitive {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    material: wgpu::BindGroup,
}

/// The pinhole camera the scene is first drawn with: wide enough to cover the lens's whole
/// field once undistorted. Pixel coordinates in the corner convention.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Focal length, pixels (square pixels).
    pub focal_px: f64,
    /// Principal point (corner convention).
    pub centre_px: DVec2,
}

impl Pinhole {
    /// Pinhole pixel of an undistorted normalised coordinate.
    pub fn pixel(&self, n: DVec2) -> DVec2 {
        n * self.focal_px + self.centre_px
    }

    /// Clip from camera (OpenCV axes), depth 0 at [`NEAR_M`] and 1 at [`FAR_M`].
    fn clip_from_camera(&self) -> DMat4 {
        let (w, h) = (self.width as f64, self.height as f64);
        let (f, c) = (self.focal_px, self.centre_px);
        let a = FAR_M / (FAR_M - NEAR_M);
        DMat4::from_cols(
            DVec4::new(2.0 * f / w, 0.0, 0.0, 0.0),
            DVec4::new(0.0, -2.0 * f / h, 0.0, 0.0),
            DVec4::new(2.0 * c.x / w - 1.0, 1.0 - 2.0 * c.y / h, a, 1.0),
            DVec4::new(0.0, 0.0, -a * NEAR_M, 0.0),
        )
    }
}

/// Pinhole pixel positions, for one camera, of each output pixel centre and of each of its
/// [`DISTORT_TAPS`] x [`DISTORT_TAPS`] sub-pixels.
struct Luts {
    pinhole: Pinhole,
    centre: Vec<[f32; 2]>,
    /// cos^4 of each pixel centre's off-axis angle (natural vignetting).
    vignette: Vec<f32>,
    subpixel: Vec<[f32; 2]>,
}

fn build_luts(cam: &CameraModel) -> Result<Luts> {
    let (w, h) = (cam.resolution.width, cam.resolution.height);
    let undist = |px: DVec2| {
        cam.undistort(px).map_err(|e| {
            RenderError::Gpu(format!(
                "camera `{}`: pixel ({:.1}, {:.1}) cannot be undistorted: {e}",
                cam.name, px.x, px.y
            ))
        })
    };
    let mut centre = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            centre.push(undist(DVec2::new(x as f64 + 0.5, y as f64 + 0.5))?);
        }
    }
    let s = DISTORT_TAPS;
    let mut subpixel = Vec::with_capacity((w * s * h * s) as usize);
    for y in 0..h * s {
        for x in 0..w * s {
            let px = DVec2::new((x as f64 + 0.5) / s as f64, (y as f64 + 0.5) / s as f64);
            subpixel.push(undist(px)?);
        }
    }
    // The image's outer edge bounds the footprint.
    let mut lo = DVec2::INFINITY;
    let mut hi = DVec2::NEG_INFINITY;
    let (wf, hf) = (w as f64, h as f64);
    let steps = 64;
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        for p in [
            DVec2::new(t * wf, 0.0),
            DVec2::new(t * wf, hf),
            DVec2::new(0.0, t * hf),
            DVec2::new(wf, t * hf),
        ] {
            let n = undist(p)?;
            lo = lo.min(n);
            hi = hi.max(n);
        }
    }
    for n in centre.iter().chain(&subpixel) {
        lo = lo.min(*n);
        hi = hi.max(*n);
    }
    let focal_px = cam.intrinsics.fx_px.max(cam.intrinsics.fy_px) * PINHOLE_SCALE;
    let m = PINHOLE_MARGIN_PX;
    let pinhole = Pinhole {
        width: ((hi.x - lo.x) * focal_px + 2.0 * m).ceil() as u32,
        height: ((hi.y - lo.y) * focal_px + 2.0 * m).ceil() as u32,
        focal_px,
        centre_px: DVec2::new(m - lo.x * focal_px, m - lo.y * focal_px),
    };
    let map = |v: &[DVec2]| -> Vec<[f32; 2]> {
        v.iter()
            .map(|n| pinhole.pixel(*n).as_vec2().to_array())
            .collect()
    };
    let vignette = centre
        .iter()
        .map(|n| {
            let c2 = 1.0 / (1.0 + n.length_squared());
            (c2 * c2) as f32
        })
        .collect();
    Ok(Luts {
        vignette,
        centre: map(&centre),
        subpixel: map(&subpixel),
        pinhole,
    })
}

/// One exposure: where the rover is at the frame's time (the shutter's middle), how it moves,
/// the sensor and its exposure, and the seed of the sensor's noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Shot {
    /// Rover pose at the middle of the exposure.
    pub pose: Pose2,
    /// Forward speed and turn rate during the exposure.
    pub motion: Motion,
    /// The sensor.
    pub sensor: Sensor,
    /// Exposure time and gain.
    pub exposure: Exposure,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Sub-frames; `None` for as many as the image motion needs.
    pub subframes: Option<usize>,
}

impl Shot {
    /// A still frame: the camera's sensor at its auto-exposure for the scene, seed 0.
    pub fn still(scene: &swarmcam_core::Scene, camera: &CameraModel, pose: Pose2) -> Self {
        let sensor = Sensor::for_camera(&camera.name);
        let exposure = sensor.auto_exposure(scene.horizontal_illuminance_lux());
        Shot {
            pose,
            motion: Motion::default(),
            sensor,
            exposure,
            seed: 0,
            subframes: None,
        }
    }

    /// Sub-frames to render: as given, else as the image motion needs; odd, so that the middle
    /// one falls on the frame's time; at most [`MAX_SUBFRAMES`].
    pub fn subframes(&self, camera: &CameraModel) -> usize {
        let n = self
            .subframes
            .unwrap_or_else(|| subframe_count(camera, &self.motion, self.exposure.exposure_s));
        let n = n.clamp(1, MAX_SUBFRAMES);
        if n % 2 == 0 {
            (n + 1).min(MAX_SUBFRAMES - 1 + MAX_SUBFRAMES % 2)
        } else {
            n
        }
    }
}

/// A rendered frame, on the host.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// 8-bit sRGB, RGB, row-major.
    pub rgb: Vec<u8>,
    /// Range from the lens of the surface at each pixel centre.
    pub range: RangeImage,
    /// World position of that surface point, metres, row-major; NaN where nothing was hit.
    /// Measured by the rasteriser, independently of the core camera model. Only from targets
    /// made with [`SurfaceOutput::World`].
    pub world_m: Option<Vec<[f32; 3]>>,
}

impl Frame {
    /// As an `image` RGB buffer.
    pub fn to_image(&self) -> image::RgbImage {
        image::RgbImage::from_raw(self.width, self.height, self.rgb.clone())
            .unwrap_or_else(|| image::RgbImage::new(self.width, self.height))
    }
}

/// Everything that belongs to one camera: its targets, look-up tables and readback buffers.
pub struct RenderTarget {
    surface: SurfaceOutput,
    camera: CameraModel,
    pinhole: Pinhole,
    frame_uniforms: wgpu::Buffer,
    sensor_uniforms: wgpu::Buffer,
    shadow_view: wgpu::TextureView,
    shadow_bind_group: wgpu::BindGroup,
    frame_bind_group: wgpu::BindGroup,
    /// (scene id, shadow cell) the shadow map holds, so that a rover that stays put reuses it.
    shadow_key: std::cell::Cell<Option<(u64, i64, i64)>>,
    pinhole_view: wgpu::TextureView,
    pinhole_range_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    radiance_view: wgpu::TextureView,
    range: wgpu::Texture,
    range_view: wgpu::TextureView,
    output: wgpu::Texture,
    output_view: wgpu::TextureView,
    distort_bind_group: wgpu::BindGroup,
    sensor_bind_group: wgpu::BindGroup,
    readback: wgpu::Buffer,
    /// Bytes a row of the 8-bit image and of the surface image in the readback buffer.
    row_bytes: [u32; 2],
}

impl RenderTarget {
    /// The camera this target renders.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The intermediate pinhole camera.
    pub fn pinhole(&self) -> Pinhole {
        self.pinhole
    }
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
    shadow_pipeline: wgpu::RenderPipeline,
    /// By [`SurfaceOutput`].
    scene_pipelines: [wgpu::RenderPipeline; 2],
    /// By [`SurfaceOutput`], then by whether the sub-frame writes the surface output.
    distort_pipelines: [[wgpu::RenderPipeline; 2]; 2],
    sensor_pipeline: wgpu::RenderPipeline,
    shadow_sampler: wgpu::Sampler,
    linear_clamp: wgpu::Sampler,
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

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(l: f32) -> u8 {
    let s = if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (s.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Mip chain of an sRGB RGBA texture, box-filtered in linear light.
fn mip_chain_srgb(t: &TextureData) -> Vec<(u32, u32, Vec<u8>)> {
    let mut levels = vec![(t.width, t.height, t.rgba.clone())];
    loop {
        let (w, h, src) = levels.last().cloned().unwrap_or_default();
        if w <= 1 && h <= 1 {
            break;
        }
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut dst = vec![0u8; (nw * nh * 4) as usize];
        for y in 0..nh {
            for x in 0..nw {
                for c in 0..4 {
                    let mut sum = 0.0;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let sx = (2 * x + dx).min(w - 1);
                        let sy = (2 * y + dy).min(h - 1);
                        let v = src[((sy * w + sx) * 4 + c) as usize];
                        sum += if c == 3 {
                            v as f32 / 255.0
                        } else {
                            srgb_to_linear(v)
                        };
                    }
                    let avg = sum / 4.0;
                    dst[((y * nw + x) * 4 + c) as usize] = if c == 3 {
                        (avg * 255.0).round() as u8
                    } else {
                        linear_to_srgb(avg)
                    };
                }
            }
        }
        levels.push((nw, nh, dst));
    }
    levels
}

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
            ],
        });
        let sensor_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sensor layout"),
            entries: &[
                texture_entry(0, UNFILTERABLE, D2, false),
                uniform_entry(1, frag),
                texture_entry(2, UNFILTERABLE, D2, false),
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

        let vertex_layouts = [
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Instance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![
                    3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4,
                    7 => Float32x4, 8 => Float32x4, 9 => Float32x4, 10 => Float32x4
                ],
            }),
        ];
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
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: wgpu::DepthBiasState {
                    constant: 2,
                    slope_scale: 2.0,
                    clamp: 0.0,
                },
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        let scene_pipeline = |surface: SurfaceOutput| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("scene pipeline"),
                layout: Some(&layout(
                    "scene pipeline layout",
                    &[
                        Some(&frame_layout),
                        Some(&tag_layout),
                        Some(&material_layout),
                    ],
                )),
                vertex: wgpu::VertexState {
                    module: &scene_module,
                    entry_point: Some("vs_scene"),
                    compilation_options: Default::default(),
                    buffers: &vertex_layouts,
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &scene_module,
                    entry_point: Some("fs_scene"),
                    compilation_options: Default::default(),
                    targets: &[Some(RADIANCE_FORMAT.into()), Some(surface.format().into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let scene_pipelines = [
            scene_pipeline(SurfaceOutput::Range),
            scene_pipeline(SurfaceOutput::World),
        ];
        let fullscreen = |label: &str,
                          module: &wgpu::ShaderModule,
                          entry: &str,
                          bgl: &wgpu::BindGroupLayout,
                          targets: &[Option<wgpu::ColorTargetState>]| {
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
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        // Sub-frames add their share of radiance (the blend constant, 1/n); the surface output
        // is written by one sub-frame only.
        let add_share = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Constant,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent::REPLACE,
        };
        let distort_pipeline = |surface: SurfaceOutput, writes_surface: bool| {
            fullscreen(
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
                        write_mask: if writes_surface {
                            wgpu::ColorWrites::ALL
                        } else {
                            wgpu::ColorWrites::empty()
                        },
                    }),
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
        let sensor_pipeline = fullscreen(
            "sensor pipeline",
            &sensor_module,
            "fs_sensor",
            &sensor_layout,
            &[Some(OUTPUT_FORMAT.into())],
        );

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
                    params: [
                        p.material.roughness.clamp(0.02, 1.0),
                        DIELECTRIC_F0,
                        if p.material.is_tag() { 1.0 } else { 0.0 },
                        0.0,
                    ],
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
            shadow_pipeline,
            scene_pipelines,
            distort_pipelines,
            sensor_pipeline,
            shadow_sampler,
            linear_clamp,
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

    /// Creates the targets, look-up tables and readback buffers for one camera.
    pub fn target(&self, camera: &CameraModel) -> Result<RenderTarget> {
        self.target_with(camera, SurfaceOutput::Range)
    }

    /// [`Renderer::target`], choosing what the frames report of the surface at each pixel.
    pub fn target_with(
        &self,
        camera: &CameraModel,
        surface: SurfaceOutput,
    ) -> Result<RenderTarget> {
        camera.validate(&camera.name)?;
        let luts = build_luts(camera)?;
        let d = &self.device;
        let (w, h) = (camera.resolution.width, camera.resolution.height);
        let p = luts.pinhole;
        let tex = |label: &str,
                   width: u32,
                   height: u32,
                   format: wgpu::TextureFormat,
                   samples: u32,
                   usage: wgpu::TextureUsages| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        use wgpu::TextureUsages as U;
        let shadow = tex(
            "shadow map",
            SHADOW_MAP_TEXELS,
            SHADOW_MAP_TEXELS,
            DEPTH_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let pinhole = tex(
            "pinhole radiance",
            p.width,
            p.height,
            RADIANCE_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let pinhole_range = tex(
            "pinhole range",
            p.width,
            p.height,
            surface.format(),
            1,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let depth = tex(
            "pinhole depth",
            p.width,
            p.height,
            DEPTH_FORMAT,
            1,
            U::RENDER_ATTACHMENT,
        );
        let radiance = tex(
            "radiance",
            w,
            h,
            RADIANCE_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC,
        );
        let range = tex(
            "range",
            w,
            h,
            surface.format(),
            1,
            U::RENDER_ATTACHMENT | U::COPY_SRC,
        );
        let output = tex(
            "sensor output",
            w,
            h,
            OUTPUT_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::COPY_SRC,
        );
        let upload_lut = |label: &str, width: u32, height: u32, data: &[[f32; 2]]| {
            let t = tex(
                label,
                width,
                height,
                wgpu::TextureFormat::Rg32Float,
                1,
                U::TEXTURE_BINDING | U::COPY_DST,
            );
            self.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &t,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(data),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(width * 8),
                    rows_per_image: Some(height),
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
            t
        };
        let s = DISTORT_TAPS;
        let subpixel_lut = upload_lut("subpixel lut", w * s, h * s, &luts.subpixel);
        let vignette = tex(
            "vignetting",
            w,
            h,
            wgpu::TextureFormat::R32Float,
            1,
            U::TEXTURE_BINDING | U::COPY_DST,
        );
        self.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &vignette,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&luts.vignette),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 4),
                rows_per_image: Some(h),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        let vignette_view = vignette.create_view(&Default::default());
        let centre_lut = upload_lut("centre lut", w, h, &luts.centre);

        let frame_uniforms = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms, one slot a sub-frame"),
            size: (MAX_SUBFRAMES as u32 * FRAME_UNIFORM_STRIDE) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let sensor_uniforms = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sensor uniforms"),
            size: std::mem::size_of::<SensorUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let shadow_view = view(&shadow);
        let pinhole_view = view(&pinhole);
        let depth_view = view(&depth);
        let pinhole_range_view = view(&pinhole_range);
        let radiance_view = view(&radiance);
        let subpixel_view = view(&subpixel_lut);
        let centre_view = view(&centre_lut);
        use wgpu::BindingResource as R;
        let shadow_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow bind group"),
            layout: &self.shadow_layout,
            entries: &[entry(0, subframe_binding(&frame_uniforms))],
        });
        let frame_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame bind group"),
            layout: &self.frame_layout,
            entries: &[
                entry(0, subframe_binding(&frame_uniforms)),
                entry(1, R::TextureView(&shadow_view)),
                entry(2, R::Sampler(&self.shadow_sampler)),
            ],
        });
        let distort_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("distort bind group"),
            layout: &self.distort_layout,
            entries: &[
                entry(0, R::TextureView(&pinhole_view)),
                entry(1, R::Sampler(&self.linear_clamp)),
                entry(2, R::TextureView(&pinhole_range_view)),
                entry(3, R::TextureView(&centre_view)),
                entry(4, R::TextureView(&subpixel_view)),
            ],
        });
        let sensor_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sensor bind group"),
            layout: &self.sensor_layout,
            entries: &[
                entry(0, R::TextureView(&radiance_view)),
                entry(1, sensor_uniforms.as_entire_binding()),
                entry(2, R::TextureView(&vignette_view)),
            ],
        });
        // Both read-backs (RGBA8 and R32F) have 4 bytes a pixel: one buffer, two halves.
        let align = |b: u32| {
            b.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
        };
        let texel = surface.format().block_copy_size(None).unwrap_or(16);
        let row_bytes = [align(w * 4), align(w * texel)];
        let readback = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: ((row_bytes[0] + row_bytes[1]) * h) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.check()?;
        Ok(RenderTarget {
            surface,
            camera: camera.clone(),
            pinhole: p,
            frame_uniforms,
            sensor_uniforms,
            shadow_view,
            shadow_bind_group,
            frame_bind_group,
            shadow_key: std::cell::Cell::new(None),
            pinhole_view,
            pinhole_range_view,
            depth_view,
            range_view: view(&range),
            output_view: view(&output),
            radiance_view,
            range,
            output,
            distort_bind_group,
            sensor_bind_group,
            readback,
            row_bytes,
        })
    }

    /// The shadow map's cell for a rover at `pose` (if the sun is up): the ground ahead of the
    /// lens, snapped.
    fn shadow_cell(
        &self,
        scene: &GpuScene,
        target: &RenderTarget,
        pose: &Pose2,
    ) -> Option<(i64, i64)> {
        scene.scene.sun?;
        let world_from_cam = world_from_camera(pose, &target.camera.mount);
        let fwd = world_from_cam.transform_vector3(DVec3::Z);
        let flat = DVec3::new(fwd.x, fwd.y, 0.0).normalize_or_zero();
        let lens = world_from_cam.translation;
        let ahead = DVec3::new(lens.x, lens.y, 0.0) + flat * SHADOW_AHEAD_M;
        Some((
            (ahead.x / SHADOW_SNAP_M).round() as i64,
            (ahead.y / SHADOW_SNAP_M).round() as i64,
        ))
    }

    /// A sub-frame's uniforms, its shadow map centred on `cell`.
    fn frame_uniforms(
        &self,
        scene: &GpuScene,
        target: &RenderTarget,
        pose: &Pose2,
        cell: Option<(i64, i64)>,
    ) -> FrameUniforms {
        let cam = &target.camera;
        let world_from_cam = world_from_camera(pose, &cam.mount);
        let cam_from_world = DMat4::from(world_from_cam.inverse());
        let clip_from_world = target.pinhole.clip_from_camera() * cam_from_world;
        let s = &scene.scene;
        let (sun_dir, sun_lux, sun_clip) = match (s.sun, cell) {
            (Some(sun), Some(cell)) => {
                let l = sun.direction();
                let focus = DVec3::new(cell.0 as f64, cell.1 as f64, 0.0) * SHADOW_SNAP_M;
                (l, sun.illuminance_lux, sun_clip_from_world(l, focus))
            }
            _ => (DVec3::Z, 0.0, DMat4::IDENTITY),
        };
        let amb = s.ambient_lux;
        let tint = if s.sun.is_some() { SKY_TINT } else { [1.0; 3] };
        let bg = |k: usize| (amb / std::f64::consts::PI * tint[k]) as f32;
        let lens = world_from_cam.translation;
        FrameUniforms {
            clip_from_world: clip_from_world.as_mat4().to_cols_array_2d(),
            sun_clip_from_world: sun_clip.as_mat4().to_cols_array_2d(),
            sun: [
                sun_dir.x as f32,
                sun_dir.y as f32,
                sun_dir.z as f32,
                sun_lux as f32,
            ],
            eye: [lens.x as f32, lens.y as f32, lens.z as f32, amb as f32],
            background: [bg(0), bg(1), bg(2), if s.sun.is_some() { 1.0 } else { 0.0 }],
            bounce: [
                (GROUND_ALBEDO * s.horizontal_illuminance_lux()) as f32,
                0.0,
                0.0,
                0.0,
            ],
        }
    }

    /// Renders a still frame of `scene` from the rover at `pose` with the camera's sensor at
    /// its auto-exposure, seed 0, and reads it back. One submission.
    pub fn render(&self, scene: &GpuScene, target: &RenderTarget, pose: &Pose2) -> Result<Frame> {
        let shot = Shot::still(&scene.scene, &target.camera, *pose);
        self.render_shot(scene, target, &shot)
    }

    /// Renders one exposure: the sub-frames along the rover's motion, averaged in linear
    /// radiance, then the sensor; reads back the 8-bit image and the surface output (of the
    /// sub-frame at the frame's time, the exposure's middle). One submission.
    pub fn render_shot(
        &self,
        scene: &GpuScene,
        target: &RenderTarget,
        shot: &Shot,
    ) -> Result<Frame> {
        let n = shot.subframes(&target.camera);
        let times = subframe_times(shot.exposure.exposure_s, n);
        // The middle sub-frame (n is odd) is the frame's own time: it writes the surface output
        // and sets the shadow map's cell for all.
        let reference = n / 2;
        let shadow_cell = self.shadow_cell(scene, target, &shot.pose);
        let mut data = vec![0u8; n * FRAME_UNIFORM_STRIDE as usize];
        for (k, t) in times.iter().enumerate() {
            let pose = shot.motion.pose_at(&shot.pose, *t);
            let u = self.frame_uniforms(scene, target, &pose, shadow_cell);
            let at = k * FRAME_UNIFORM_STRIDE as usize;
            data[at..at + std::mem::size_of::<FrameUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&u));
        }
        self.queue.write_buffer(&target.frame_uniforms, 0, &data);
        let sensor = &shot.sensor;
        self.queue.write_buffer(
            &target.sensor_uniforms,
            0,
            bytemuck::bytes_of(&SensorUniforms {
                chain: [
                    sensor.electrons_per_nit(&shot.exposure) as f32,
                    sensor.full_well_e as f32,
                    sensor.read_noise_e as f32,
                    shot.exposure.gain as f32,
                ],
                noise: [
                    sensor.output_noise_stddev as f32,
                    if sensor.shot_noise { 1.0 } else { 0.0 },
                    if sensor.vignetting { 1.0 } else { 0.0 },
                    0.0,
                ],
                seed: [shot.seed as u32, (shot.seed >> 32) as u32, 0, 0],
            }),
        );
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let offset = |k: usize| (k as u32) * FRAME_UNIFORM_STRIDE;
        // The shadow map depends only on the scene and the shadow cell: redraw it when either
        // changes.
        let shadow_key = shadow_cell.map(|(x, y)| (scene.id, x, y));
        if shadow_key.is_some() && target.shadow_key.get() != shadow_key {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow pass"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.shadow_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(&self.shadow_pipeline);
            pass.set_bind_group(0, &target.shadow_bind_group, &[offset(reference)]);
            for (m, name) in MODELS.iter().enumerate() {
                // Flat things on the ground cast no shadow worth a pass.
                if matches!(*name, "ground" | "home_plate" | "home_tag") {
                    continue;
                }
                self.draw_model(&mut pass, scene, m, false);
            }
            drop(pass);
            target.shadow_key.set(shadow_key);
        }
        let bg = self
            .frame_uniforms(scene, target, &shot.pose, shadow_cell)
            .background;
        for k in 0..n {
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("scene pass"),
                    color_attachments: &[
                        Some(wgpu::RenderPassColorAttachment {
                            view: &target.pinhole_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(wgpu::Color {
                                    r: bg[0] as f64,
                                    g: bg[1] as f64,
                                    b: bg[2] as f64,
                                    a: 1.0,
                                }),
                                store: wgpu::StoreOp::Store,
                            },
                        }),
                        Some(wgpu::RenderPassColorAttachment {
                            view: &target.pinhole_range_view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(wgpu::Color {
                                    r: NO_HIT_CLEAR,
                                    g: 0.0,
                                    b: 0.0,
                                    a: 0.0,
                                }),
                                store: wgpu::StoreOp::Store,
                            },
                        }),
                    ],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &target.depth_view,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    ..Default::default()
                });
                pass.set_pipeline(&self.scene_pipelines[target.surface.index()]);
                pass.set_bind_group(0, &target.frame_bind_group, &[offset(k)]);
                pass.set_bind_group(1, &scene.tag_bind_group, &[]);
                // Near things first (cubes and tags before the plate, the walls and the
                // ground), so that the depth test rejects hidden fragments before shading.
                for m in (0..MODELS.len()).rev() {
                    self.draw_model(&mut pass, scene, m, true);
                }
            }
            // Each sub-frame adds 1/n of its radiance; only the reference writes the surface.
            let load = |clear: bool| {
                if clear {
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK)
                } else {
                    wgpu::LoadOp::Load
                }
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("distort pass"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &target.radiance_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: load(k == 0),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                    Some(wgpu::RenderPassColorAttachment {
                        view: &target.range_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: load(k == 0),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                ],
                ..Default::default()
            });
            let writes_surface = usize::from(k == reference);
            pass.set_pipeline(&self.distort_pipelines[target.surface.index()][writes_surface]);
            let w = 1.0 / n as f64;
            pass.set_blend_constant(wgpu::Color {
                r: w,
                g: w,
                b: w,
                a: w,
            });
            pass.set_bind_group(0, &target.distort_bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sensor pass"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.output_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            pass.set_pipeline(&self.sensor_pipeline);
            pass.set_bind_group(0, &target.sensor_bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        let (w, h) = (
            target.camera.resolution.width,
            target.camera.resolution.height,
        );
        let offsets = [0, (target.row_bytes[0] * h) as u64];
        for (i, texture) in [&target.output, &target.range].into_iter().enumerate() {
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &target.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: offsets[i],
                        bytes_per_row: Some(target.row_bytes[i]),
                        rows_per_image: Some(h),
                    },
                },
                wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
            );
        }
        self.queue.submit([enc.finish()]);
        let slice = target.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        self.check()?;
        rx.recv()
            .map_err(|e| RenderError::Gpu(e.to_string()))?
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let mut rgb = Vec::with_capacity((w * h * 3) as usize);
        let mut range_m = Vec::with_capacity((w * h) as usize);
        let world = target.surface == SurfaceOutput::World;
        let mut world_m = Vec::with_capacity(if world { (w * h) as usize } else { 0 });
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            let [rb0, rb1] = target.row_bytes.map(|b| b as usize);
            let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            for y in 0..h as usize {
                let row = &data[y * rb0..y * rb0 + w as usize * 4];
                for px in row.chunks_exact(4) {
                    rgb.extend_from_slice(&px[..3]);
                }
                let off = offsets[1] as usize + y * rb1;
                let texel = if world { 16 } else { 4 };
                for v in data[off..off + w as usize * texel].chunks_exact(texel) {
                    let r = f(v);
                    let hit = r <= NO_HIT_M;
                    range_m.push(if hit { r } else { f32::INFINITY });
                    if world {
                        world_m.push(if hit {
                            [f(&v[4..]), f(&v[8..]), f(&v[12..])]
                        } else {
                            [f32::NAN; 3]
                        });
                    }
                }
            }
        }
        target.readback.unmap();
        Ok(Frame {
            width: w,
            height: h,
            rgb,
            range: RangeImage {
                width: w,
                height: h,
                range_m,
            },
            world_m: world.then_some(world_m),
        })
    }

    fn draw_model(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        scene: &GpuScene,
        m: usize,
        materials: bool,
    ) {
        let (Some(instances), count) = &scene.instances[m] else {
            return;
        };
        for prim in &self.models[m] {
            if materials {
                pass.set_bind_group(2, &prim.material, &[]);
            }
            pass.set_vertex_buffer(0, prim.vertices.slice(..));
            pass.set_vertex_buffer(1, instances.slice(..));
            pass.set_index_buffer(prim.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..prim.index_count, 0, 0..*count);
        }
    }
}

/// Orthographic clip from world for the sun `l` (unit, towards the sun), centred on `focus`.
fn sun_clip_from_world(l: DVec3, focus: DVec3) -> DMat4 {
    let forward = -l;
    let hint = if forward.z.abs() > 0.99 {
        DVec3::X
    } else {
        DVec3::Z
    };
    let right = forward.cross(hint).normalize();
    let up = right.cross(forward);
    let r = SHADOW_HALF_M;
    let dz = SHADOW_DEPTH_M;
    // Rows: x = right.(p - focus) / r, y = up.(p - focus) / r, z = (forward.(p - focus) + dz) / 2dz.
    let row =
        |v: DVec3, s: f64, o: f64| DVec4::new(v.x * s, v.y * s, v.z * s, o - v.dot(focus) * s);
    DMat4::from_cols_array_2d(&[
        row(right, 1.0 / r, 0.0).to_array(),
        row(up, 1.0 / r, 0.0).to_array(),
        row(forward, 0.5 / dz, 0.5).to_array(),
        [0.0, 0.0, 0.0, 1.0],
    ])
    .transpose()
}
