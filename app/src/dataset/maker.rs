//! The frame maker: a dataset's frames by index, rendered a batch at a time.

use std::sync::Arc;

use swarmcam_core::camera::PixelRays;
use swarmcam_core::dataset::{bop, yolo, DatasetConfig, Format, PathWorld};
use swarmcam_core::CameraModel;
use swarmcam_renderer::{assets, Frame, GpuScene, RenderTarget, Renderer, Shot, ShotSpec};

use crate::error::{Error, Result};
use crate::{files, frame};

use super::files_on_disk::frame_name;

/// Renders dataset frames by index: a renderer with its render targets (one a camera) and
/// the last random-walk path's world, kept on the GPU while consecutive frames share it. Each
/// frame depends only on (config, seed, index), whatever came before.
pub struct FrameMaker {
    /// The renderer, which frame makers on one device may share (each has its own targets).
    renderer: Arc<Renderer>,
    /// Each camera's render target and pixel rays, by camera name.
    targets: Vec<(String, RenderTarget, PixelRays)>,
    world: Option<(u64, PathWorld, GpuScene)>,
}

/// One dataset frame in memory: what made it, the rendered frame and its files' bytes.
pub struct DatasetFrame {
    /// The scenario drawn for the frame.
    pub scenario: swarmcam_core::dataset::Scenario,
    /// The rendered frame.
    pub frame: Frame,
    /// Its labels, as `render --labels` writes them.
    pub labels: swarmcam_core::labels::FrameLabels,
    /// The image as PNG (the bytes of `images/frame_NNNNNN.png`).
    pub png: Vec<u8>,
    /// The OpenEXR file, when the config asks for one.
    pub exr: Option<Vec<u8>>,
    /// The frame's files in the export formats, each with its path in the dataset folder.
    pub exports: Vec<(String, Vec<u8>)>,
    /// Its BOP records, when BOP is among the formats.
    pub bop: Option<bop::BopFrame>,
}

impl FrameMaker {
    /// A frame maker on the adapter whose name contains `adapter` (any, if `None`).
    pub fn new(adapter: Option<&str>) -> Result<Self> {
        Ok(Self::sharing(Arc::new(Self::renderer(adapter)?)))
    }

    /// A renderer for frame makers to share: on the adapter whose name contains `adapter`
    /// (any, if `None`), with the built-in assets.
    pub fn renderer(adapter: Option<&str>) -> Result<Renderer> {
        let gpu = swarmcam_renderer::Gpu::new(adapter)?;
        Ok(Renderer::new(&gpu, &assets::default_dir())?)
    }

    /// A frame maker rendering with `renderer`, shared with other makers: its device,
    /// pipelines, assets and ground textures are made once, and each maker has its own render
    /// targets and worlds, so makers on different threads render at once.
    pub fn sharing(renderer: Arc<Renderer>) -> Self {
        FrameMaker {
            renderer,
            targets: Vec::new(),
            world: None,
        }
    }

    /// The adapter it renders on.
    pub fn adapter_name(&self) -> &str {
        self.renderer.adapter_name()
    }

    /// The index in `targets` of the camera's render target, made on first use.
    fn target_index(&mut self, camera: &CameraModel) -> Result<usize> {
        if let Some(i) = self.targets.iter().position(|(n, ..)| *n == camera.name) {
            return Ok(i);
        }
        let t = self.renderer.target(camera)?;
        self.targets
            .push((camera.name.clone(), t, camera.pixel_rays()));
        Ok(self.targets.len() - 1)
    }

    /// Frame `index` of the dataset of `config` and `seed`.
    pub fn frame(&mut self, config: &DatasetConfig, seed: u64, index: u64) -> Result<DatasetFrame> {
        let mut made = self.frames(config, seed, &[index]).map_err(|(_, e)| e)?;
        made.pop().ok_or_else(|| {
            swarmcam_renderer::RenderError::Gpu("a frame went missing".into()).into()
        })
    }

    /// Frames `indices` of the dataset of `config` and `seed`, those of one camera in a row
    /// rendered together ([`Renderer::render_many`]): each the bytes [`Self::frame`] gives it
    /// alone. A failure names the frame it came from.
    pub fn frames(
        &mut self,
        config: &DatasetConfig,
        seed: u64,
        indices: &[u64],
    ) -> std::result::Result<Vec<DatasetFrame>, (u64, Error)> {
        // The paths' worlds these frames need, starting with the one kept from the last call.
        let mut worlds: Vec<(u64, PathWorld, GpuScene)> = self.world.take().into_iter().collect();
        let made = self.make(config, seed, indices, &mut worlds);
        self.world = worlds.pop();
        made
    }

    fn make(
        &mut self,
        config: &DatasetConfig,
        seed: u64,
        indices: &[u64],
        worlds: &mut Vec<(u64, PathWorld, GpuScene)>,
    ) -> std::result::Result<Vec<DatasetFrame>, (u64, Error)> {
        let mut ready = Vec::with_capacity(indices.len());
        for &index in indices {
            let r = self.prepare(config, seed, index, worlds);
            ready.push(r.map_err(|e| (index, e))?);
        }
        let mut frames = Vec::with_capacity(ready.len());
        for group in ready.chunk_by(|a, b| a.target == b.target) {
            let views: Vec<_> = group
                .iter()
                .map(|r| {
                    let scene = match &r.own {
                        Some((_, g)) => g,
                        None => &worlds[r.world].2,
                    };
                    (scene, &r.shot)
                })
                .collect();
            let target = &self.targets[group[0].target].1;
            let rendered = self.renderer.render_many(target, &views);
            frames.extend(rendered.map_err(|e| (group[0].index, e.into()))?);
        }
        ready
            .into_iter()
            .zip(frames)
            .map(|(r, frame)| {
                let index = r.index;
                self.finish(config, r, frame, worlds)
                    .map_err(|e| (index, e))
            })
            .collect()
    }

    /// Frame `index`'s scenario, target and shot, its path's world added to `worlds` if it is
    /// not there (the last one kept while consecutive frames share it).
    fn prepare(
        &mut self,
        config: &DatasetConfig,
        seed: u64,
        index: u64,
        worlds: &mut Vec<(u64, PathWorld, GpuScene)>,
    ) -> Result<Ready> {
        let (path, _) = config.path_of(index);
        let world = match worlds.iter().position(|(p, ..)| *p == path) {
            Some(w) => w,
            None => {
                let w = config.world(seed, path)?;
                let g = self.renderer.upload_scene(&w.scene)?;
                worlds.push((path, w, g));
                worlds.len() - 1
            }
        };
        let (_, world_of_path, _) = &worlds[world];
        let scenario = config.scenario(seed, index, world_of_path)?;
        let camera = scenario.camera.model();
        let target = self.target_index(&camera)?;
        // A frame with other rovers has a scene of its own (they are drawn frame by frame).
        let own = match scenario.other_rovers.is_empty() {
            true => None,
            false => {
                let scene = scenario.scene(world_of_path);
                let g = self.renderer.upload_scene(&scene)?;
                Some((scene, g))
            }
        };
        let scene = own.as_ref().map_or(&world_of_path.scene, |(s, _)| s);
        let spec = ShotSpec {
            noise: scenario.noise,
            polarizer: scenario.polarizer,
            speed_mps: scenario.speed_mps,
            turn_degps: scenario.turn_degps,
            exposure_ms: scenario.exposure_ms,
            min_exposure_ms: scenario.min_exposure_ms,
            seed: scenario.noise_seed,
            rolling_shutter_ms: scenario.rolling_shutter_ms,
            jpeg_quality: scenario.jpeg_quality,
            // BOP's masks come from the instance ids, which come with the HDR output.
            hdr: config.file().output.exr || config.file().output.has(Format::Bop),
        };
        let shot = Shot::from_spec(scene, &camera, scenario.pose(), &spec)?;
        Ok(Ready {
            index,
            scenario,
            camera,
            target,
            world,
            own,
            shot,
        })
    }

    /// Frame `r`'s labels and files from its rendered `frame`.
    fn finish(
        &self,
        config: &DatasetConfig,
        r: Ready,
        frame: Frame,
        worlds: &[(u64, PathWorld, GpuScene)],
    ) -> Result<DatasetFrame> {
        let scene = r.own.as_ref().map_or(&worlds[r.world].1.scene, |(s, _)| s);
        let (camera, shot, index) = (&r.camera, &r.shot, r.index);
        let rays = &self.targets[r.target].2;
        let labels = frame::labels(self.renderer.adapter_name(), scene, camera, shot, &frame)?;
        let png = files::encode_png(&frame.to_image())?;
        let exr = match config.file().output.exr {
            true => frame::exr(rays, &frame)?,
            false => None,
        };
        let mut exports = exports(config, index, &labels);
        let bop = match config.file().output.has(Format::Bop) {
            true => Some(bop_exports(
                scene,
                (camera, rays),
                shot,
                (&frame, &labels),
                index,
                &mut exports,
            )?),
            false => None,
        };
        Ok(DatasetFrame {
            scenario: r.scenario,
            frame,
            labels,
            png,
            exr,
            exports,
            bop,
        })
    }
}

/// A frame ready to render: its scenario, camera and target (index into the maker's), its
/// path's world (index into the call's), its own scene if it has other rovers, and its shot.
struct Ready {
    index: u64,
    scenario: swarmcam_core::dataset::Scenario,
    camera: CameraModel,
    target: usize,
    world: usize,
    own: Option<(swarmcam_core::Scene, GpuScene)>,
    shot: Shot,
}

/// Frame `index`'s BOP records, adding its depth PNG and visible masks to `exports`.
fn bop_exports(
    scene: &swarmcam_core::Scene,
    (camera, rays): (&CameraModel, &PixelRays),
    shot: &Shot,
    (frame, labels): (&Frame, &swarmcam_core::labels::FrameLabels),
    index: u64,
    exports: &mut Vec<(String, Vec<u8>)>,
) -> Result<bop::BopFrame> {
    let ids = frame.ids.as_deref().unwrap_or_default();
    let shows: Vec<bop::Shows> = ids
        .iter()
        .map(
            |&id| match swarmcam_renderer::gpu_scene::decode_instance_id(id) {
                Some(("cube", i)) => bop::Shows::Cube(i as usize),
                Some(("home_tag", i)) => bop::Shows::HomeTag(i as usize),
                _ => bop::Shows::Other,
            },
        )
        .collect();
    let (records, masks) = bop::frame(
        scene,
        camera,
        rays,
        &shot.pose,
        (&labels.tags, &frame.range, &shows),
    );
    let (w, h) = (frame.width, frame.height);
    let depth = frame::depth_m(rays, frame)
        .into_iter()
        .map(|z| bop::depth_units(z as f64))
        .collect();
    exports.push((
        format!("bop/depth/{index:06}.png"),
        files::encode_gray_png::<image::Luma<u16>>(w, h, depth)?,
    ));
    for (k, m) in masks.into_iter().enumerate() {
        exports.push((
            format!("bop/mask_visib/{index:06}_{k:06}.png"),
            files::encode_gray_png::<image::Luma<u8>>(w, h, m)?,
        ));
    }
    Ok(records)
}

/// Frame `index`'s files in the config's export formats: its YOLO label file.
fn exports(
    config: &DatasetConfig,
    index: u64,
    labels: &swarmcam_core::labels::FrameLabels,
) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let name = frame_name(index);
    if config.file().output.has(Format::Yolo) {
        let (w, h) = (labels.camera.width, labels.camera.height);
        out.push((
            format!("yolo/labels/{name}.txt"),
            yolo::label_file(&labels.tags, &labels.rovers, w, h).into_bytes(),
        ));
    }
    out
}
