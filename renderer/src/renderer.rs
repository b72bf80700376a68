//! The long-lived renderer: pipelines, layouts and models, built once from a device. Its
//! per-camera state is in `target` (textures, buffers, bind groups, with room for the views of
//! one submission) and `pinhole` (the pinhole camera and the lens look-up tables); what an
//! exposure is and how its shutter is sampled in `shot`; and an exposure's passes in `frame`:
//! shadow map, the sub-frames' scene and lens passes (or the coarse ones' atlas and resolve),
//! sensor, readback, one exposure or many in one submission.

use crate::assets::{self, MaterialData, Model, TextureData, MODELS};
use crate::device::Gpu;
use crate::error::{RenderError, Result};
use crate::gpu_scene::GpuScene;
use crate::passes::glare::GlarePass;
use crate::passes::lens::LensPass;
use crate::passes::scene::{GpuPrimitive, ScenePasses};
use crate::passes::sensor::SensorPass;
use crate::passes::shade::ShadePass;
use crate::passes::shadow::ShadowPass;
use swarmcam_core::scene::{GroundMaterial, WallMaterial, GROUND_TEXELS};

/// The most views one submission of [`Renderer::render_many`] draws through a target (more
/// are drawn a submission of this many at a time): each view's uniforms have slots of their
/// own in the target's buffers, made for this many.
pub const VIEWS_A_SUBMISSION: usize = 16;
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
pub(crate) const NO_HIT_CLEAR: f64 = 3.0e38;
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
/// Mean albedo of the ground for the light it reflects onto other surfaces: the mean of
/// `assets/ground.png` (the generator's 0.30).
const GROUND_ALBEDO: f64 = 0.30;
/// Sky tint (relative, luminance-preserving) of the background outdoors.
const SKY_TINT: [f64; 3] = [0.75, 0.9, 1.2];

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
    pub(crate) fn format(self) -> wgpu::TextureFormat {
        match self {
            SurfaceOutput::Range => wgpu::TextureFormat::R32Float,
            SurfaceOutput::World => wgpu::TextureFormat::Rgba32Float,
        }
    }

    pub(crate) fn index(self) -> usize {
        self as usize
    }
}

/// Ranges above this in the range output mean "no surface".
pub(crate) const NO_HIT_M: f32 = 1.0e30;

/// The environment variable that picks the renderer's [`Shading`]: `forward` (the default) or
/// `deferred`, for every front end at once.
pub const SHADING_ENV: &str = "SWARMCAM_SHADING";
/// The environment variable that picks the renderer's [`SubFrames`]: `reprojected` (the
/// default) or `drawn`, for every front end at once.
pub const SUBFRAMES_ENV: &str = "SWARMCAM_SUBFRAMES";
/// How many floor materials (material and seed) a renderer keeps made.
pub const SURFACE_CACHE: usize = 24;

/// How the supersampled sub-frames (a still's one, a lightly blurred exposure's few) are shaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shading {
    /// Every supersampled pinhole fragment shaded by the scene pass, then warped through the
    /// lens (the renderer before issue 19).
    Forward,
    /// The visibility pass writes what identifies each supersampled fragment's surface, and the
    /// shading pass shades each surface once per output pixel, through the lens.
    Deferred,
}

impl Shading {
    /// The shading [`SHADING_ENV`] names, [`Shading::Forward`] where it is unset.
    pub fn from_env() -> Result<Self> {
        let choices = [
            ("forward", Shading::Forward),
            ("deferred", Shading::Deferred),
        ];
        env_choice(SHADING_ENV, &choices, |value| RenderError::Shading {
            value,
        })
    }
}

/// Which of `choices` the environment variable `var` names (the first where it is unset), or
/// `bad` of what it holds.
fn env_choice<T: Copy>(
    var: &str,
    choices: &[(&str, T)],
    bad: fn(String) -> RenderError,
) -> Result<T> {
    match std::env::var(var) {
        Err(std::env::VarError::NotPresent) => Ok(choices[0].1),
        Ok(v) => match choices.iter().find(|(name, _)| *name == v) {
            Some(&(_, choice)) => Ok(choice),
            None => Err(bad(v)),
        },
        Err(std::env::VarError::NotUnicode(v)) => Err(bad(v.to_string_lossy().into_owned())),
    }
}

/// How the coarse sub-frames of a motion-blurred exposure get their radiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SubFrames {
    /// Every sub-frame drawn and shaded in its own tile of the coarse atlas (the renderer
    /// before issue 19's item 3).
    Drawn,
    /// Only the middle sub-frame drawn and shaded, at the fine pinhole as a still's; every
    /// other one finds, for each of its samples, the place in the middle one that sees the same
    /// point (a fixed-point search on the middle one's depth) and takes its radiance there: the
    /// lighting does not change over an exposure, only the camera moves (issue 19, item 3).
    Reprojected,
}

impl SubFrames {
    /// The sub-frames [`SUBFRAMES_ENV`] names, [`SubFrames::Reprojected`] where it is unset.
    pub fn from_env() -> Result<Self> {
        let choices = [
            ("reprojected", SubFrames::Reprojected),
            ("drawn", SubFrames::Drawn),
        ];
        env_choice(SUBFRAMES_ENV, &choices, |value| RenderError::SubFrames {
            value,
        })
    }
}

/// The long-lived renderer: the device, the models, and each pass's pipelines and layouts,
/// built once.
pub struct Renderer {
    errors: crate::device::ErrorSink,
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    adapter_name: String,
    device_type: wgpu::DeviceType,
    pub(crate) models: Vec<Vec<GpuPrimitive>>,
    /// Each model's bounds (in [`MODELS`] order): what a scene's occluders are made of.
    model_bounds: Vec<([f32; 3], [f32; 3])>,
    /// Floor materials made so far, by material and seed (at most [`SURFACE_CACHE`]).
    #[allow(clippy::type_complexity)]
    surfaces: std::sync::Mutex<Vec<((GroundMaterial, u64), wgpu::BindGroup)>>,
    pub(crate) shadow: ShadowPass,
    pub(crate) scene: ScenePasses,
    pub(crate) lens: LensPass,
    pub(crate) shade: ShadePass,
    /// The shading pass's materials (its group 2).
    pub(crate) materials: wgpu::BindGroup,
    /// How supersampled sub-frames are shaded.
    pub(crate) shading: Shading,
    /// How coarse sub-frames get their radiance.
    pub(crate) subframes: SubFrames,
    pub(crate) glare: GlarePass,
    pub(crate) sensor: SensorPass,
    pub(crate) shadow_sampler: wgpu::Sampler,
    pub(crate) linear_clamp: wgpu::Sampler,
    pub(crate) nearest_clamp: wgpu::Sampler,
}

impl Renderer {
    /// Builds pipelines and uploads the models from the assets folder `assets_dir`.
    pub fn new(gpu: &Gpu, assets_dir: &std::path::Path) -> Result<Self> {
        let models = assets::load_all(assets_dir)?;
        Self::with_models(gpu, &models)
    }

    /// Builds pipelines and uploads already loaded models (in [`assets::MODELS`] order). Its
    /// shading is the one [`SHADING_ENV`] names (forward where unset), its sub-frames the ones
    /// [`SUBFRAMES_ENV`] names (re-projected where unset).
    pub fn with_models(gpu: &Gpu, models: &[Model]) -> Result<Self> {
        let device = gpu.device.clone();
        let queue = gpu.queue.clone();
        let scene = ScenePasses::new(&device);
        let gpu_models = scene.upload_models(&device, &queue, models)?;
        let shade = ShadePass::new(&device, &scene.frame_layout);
        let materials = shade.materials(&device, &queue, models)?;
        let sampler = |label: &str, filter: wgpu::FilterMode, compare| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                mag_filter: filter,
                min_filter: filter,
                compare,
                ..Default::default()
            })
        };
        let renderer = Renderer {
            errors: gpu.errors.clone(),
            shadow: ShadowPass::new(&device),
            scene,
            lens: LensPass::new(&device),
            shade,
            materials,
            shading: Shading::from_env()?,
            subframes: SubFrames::from_env()?,
            glare: GlarePass::new(&device),
            sensor: SensorPass::new(&device),
            shadow_sampler: sampler(
                "shadow sampler",
                wgpu::FilterMode::Linear,
                Some(wgpu::CompareFunction::LessEqual),
            ),
            linear_clamp: sampler("linear clamp sampler", wgpu::FilterMode::Linear, None),
            nearest_clamp: sampler("nearest clamp sampler", wgpu::FilterMode::Nearest, None),
            models: gpu_models,
            model_bounds: models.iter().map(Model::bounds).collect(),
            surfaces: std::sync::Mutex::new(Vec::new()),
            adapter_name: gpu.adapter_name.clone(),
            device_type: gpu.device_type,
            device,
            queue,
        };
        if let Some(e) = gpu.errors.take() {
            return Err(RenderError::Gpu(e));
        }
        Ok(renderer)
    }

    /// Fails with the first error the device reported since the last check.
    pub(crate) fn check(&self) -> Result<()> {
        match self.errors.take() {
            Some(e) => Err(RenderError::Gpu(e)),
            None => Ok(()),
        }
    }

    /// The adapter this renderer draws with.
    pub fn adapter_name(&self) -> &str {
        &self.adapter_name
    }

    /// Whether it renders on the CPU (lavapipe), where several views a submission save no
    /// time (BENCHMARKS.md, "Batched views") and cost each view's readback memory.
    pub fn on_cpu(&self) -> bool {
        self.device_type == wgpu::DeviceType::Cpu
    }

    /// Uploads a scene.
    pub fn upload_scene(&self, scene: &swarmcam_core::Scene) -> Result<GpuScene> {
        let materials = self.surface_materials(scene);
        GpuScene::new(
            &self.device,
            (
                &self.queue,
                &self.scene.tag_layout,
                &self.shade.scene_layout,
            ),
            scene,
            materials,
            &self.model_bounds,
        )
    }

    /// The scene's own floor and wall materials, where they are not the models' (concrete
    /// and painted): each floor texture made once for its material and seed (the last
    /// [`SURFACE_CACHE`] kept).
    fn surface_materials(
        &self,
        scene: &swarmcam_core::Scene,
    ) -> Vec<((usize, usize), wgpu::BindGroup)> {
        let model = |name: &str| MODELS.iter().position(|m| *m == name).unwrap_or(0);
        let mut out = Vec::new();
        let (ground, seed) = scene.ground;
        let (g, w) = (model("ground"), model("wall"));
        if ground != GroundMaterial::Concrete {
            let mut cache = self.surfaces.lock().unwrap_or_else(|e| e.into_inner());
            let bind = match cache.iter().find(|(k, _)| *k == (ground, seed)) {
                Some((_, b)) => b.clone(),
                None => {
                    let texture = ground.texture(seed).map(|rgba| TextureData {
                        width: GROUND_TEXELS,
                        height: GROUND_TEXELS,
                        rgba,
                        repeat: true,
                    });
                    let m = MaterialData {
                        name: ground.name().into(),
                        base_color: [1.0; 4],
                        roughness: ground.roughness(),
                        texture,
                    };
                    let slot = self.models[g][0].slot;
                    let b = self.scene.material_bind_group(
                        &self.device,
                        &self.queue,
                        "ground",
                        &m,
                        slot,
                    );
                    if cache.len() >= SURFACE_CACHE {
                        cache.remove(0);
                    }
                    cache.push(((ground, seed), b.clone()));
                    b
                }
            };
            out.push(((g, 0), bind));
        }
        if scene.walls != WallMaterial::Painted {
            let (albedo, roughness) = scene.walls.finish();
            let m = MaterialData {
                name: scene.walls.name().into(),
                base_color: [albedo[0], albedo[1], albedo[2], 1.0],
                roughness,
                texture: None,
            };
            let slot = self.models[w][0].slot;
            let b = self
                .scene
                .material_bind_group(&self.device, &self.queue, "wall", &m, slot);
            out.push(((w, 0), b));
        }
        out
    }

    /// How supersampled sub-frames are shaded now.
    pub fn shading(&self) -> Shading {
        self.shading
    }

    /// Shades supersampled sub-frames as `shading` says.
    pub fn set_shading(&mut self, shading: Shading) {
        self.shading = shading;
    }

    /// How coarse sub-frames get their radiance now.
    pub fn subframes(&self) -> SubFrames {
        self.subframes
    }

    /// Gives coarse sub-frames their radiance as `subframes` says.
    pub fn set_subframes(&mut self, subframes: SubFrames) {
        self.subframes = subframes;
    }
}

mod frame;
mod occluders;
pub(crate) use occluders::occluders;
mod pinhole;
mod shot;
mod subframes;
mod target;

pub use frame::{Frame, Hdr};
pub use pinhole::Pinhole;
pub use shot::{subframe_jitter, Shot, ShotSpec, MAX_ROLLING_SHUTTER_MS, POLARIZER_UNPOLARISED_T};
pub use target::RenderTarget;
