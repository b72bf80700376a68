//! One exposure: its sub-frames' uniforms, the passes that draw them in one submission (a
//! frame is the list of them), and the readback.

use glam::{DMat4, DVec3, DVec4};

use swarmcam_core::colour::{light_rgb, luminance};
use swarmcam_core::frames::{world_from_camera, Pose2};
use swarmcam_core::labels::RangeImage;
use swarmcam_core::motion::subframe_times;
use swarmcam_core::scene::GroundMaterial;

use crate::error::{RenderError, Result};
use crate::gpu_scene::GpuScene;
use crate::passes::lens::COARSE_BATCH_STRIDE;
use crate::passes::scene::{CoarseTile, Lighting, SceneDraw};
use crate::passes::sensor::filter_rows;
use crate::passes::shade::ShadeAt;
use crate::passes::{readback, subframe_offset, FrameUniforms, FRAME_UNIFORM_STRIDE};

use super::pinhole::Pinhole;
use super::shot::subframe_jitter;
use super::{
    RenderTarget, Renderer, Shading, Shot, GROUND_ALBEDO, SHADOW_AHEAD_M, SHADOW_DEPTH_M,
    SHADOW_HALF_M, SHADOW_SNAP_M, SKY_TINT, VIEWS_A_SUBMISSION,
};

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
    /// made with [`SurfaceOutput::World`](super::SurfaceOutput::World).
    pub world_m: Option<Vec<[f32; 3]>>,
    /// Linear radiance, when the shot asked for it ([`Shot::hdr`]).
    pub hdr: Option<Hdr>,
    /// Instance id of the surface at each pixel centre, row-major (see
    /// `gpu_scene::instance_id`; 0 for nothing), when the shot asked for them ([`Shot::ids`] or
    /// [`Shot::hdr`]).
    pub ids: Option<Vec<u32>>,
}

/// The frame before the sensor, for HDR output.
#[derive(Clone, Debug, PartialEq)]
pub struct Hdr {
    /// Linear radiance (cd/m^2) averaged over the exposure, RGB, row-major.
    pub radiance: Vec<[f32; 3]>,
    /// For a colour sensor: the light each photosite of the RGGB quad behind each pixel (red,
    /// green on the red row, green on the blue row, blue) receives through its filter, its
    /// response row (`ColourFilter::response`) times the lens image's radiance at the
    /// photosite's centre, averaged over the exposure; row-major.
    pub photosites: Option<Vec<[f32; 4]>>,
}

impl Frame {
    /// As an `image` RGB buffer.
    pub fn to_image(&self) -> image::RgbImage {
        image::RgbImage::from_raw(self.width, self.height, self.rgb.clone())
            .unwrap_or_else(|| image::RgbImage::new(self.width, self.height))
    }
}

/// What a shot reads back beside its image and surface output.
fn wanted(shot: &Shot) -> readback::Wanted {
    readback::Wanted {
        ids: shot.ids || shot.hdr,
        radiance: shot.hdr,
        photosites: shot.hdr && shot.sensor.colour.is_some(),
    }
}

impl Renderer {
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

    /// A sub-frame's uniforms with the view of `pinhole`, its shadow map centred on `cell`,
    /// its lights of `colours`.
    fn frame_uniforms(
        &self,
        scene: &GpuScene,
        target: &RenderTarget,
        pose: &Pose2,
        cell: Option<(i64, i64)>,
        pinhole: &Pinhole,
        colours: &LightColours,
    ) -> FrameUniforms {
        let world_from_cam = world_from_camera(pose, &target.camera.mount);
        let clip_from_world = clip_from_world(target, pose, pinhole);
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
        let bg = |k: usize| (amb / std::f64::consts::PI * colours.background[k]) as f32;
        let lens = world_from_cam.translation;
        let axis = |a: DVec3| world_from_cam.transform_vector3(a).as_vec3().to_array();
        FrameUniforms {
            clip_from_world: clip_from_world.as_mat4().to_cols_array_2d(),
            sun_clip_from_world: sun_clip.as_mat4().to_cols_array_2d(),
            sun_direction: sun_dir.as_vec3().to_array(),
            sun_lux: sun_lux as f32,
            lens_world: lens.as_vec3().to_array(),
            sky_lux: amb as f32,
            background: [bg(0), bg(1), bg(2)],
            sun_shadows: u32::from(s.sun.is_some()),
            ground_bounce_lux: colours.bounce_lux as f32,
            // A still's single slice; render_shot sets each sub-frame's.
            slice_start_s: -0.5,
            slice_end_s: 0.5,
            exposure_s: 1.0,
            readout_s: 0.0,
            pinhole_focal_px: pinhole.focal_px as f32,
            pinhole_cx: pinhole.centre_px.x as f32,
            pinhole_cy: pinhole.centre_px.y as f32,
            camera_x: axis(DVec3::X),
            _pad_x: 0.0,
            camera_y: axis(DVec3::Y),
            _pad_y: 0.0,
            camera_z: axis(DVec3::Z),
            _pad_z: 0.0,
            sun_rgb: colours.sun.map(|c| c as f32),
            _pad_sun: 0.0,
            sky_rgb: colours.sky.map(|c| c as f32),
            _pad_sky: 0.0,
            bounce_rgb: colours.bounce.map(|c| c as f32),
            _pad_bounce: 0.0,
            // A colour sensor's: render_shot sets them.
            photosite_r: [0.0; 4],
            photosite_g: [0.0; 4],
            photosite_b: [0.0; 4],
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
    /// sub-frame at the frame's time, the exposure's middle). One submission: shadow map,
    /// scene and lens passes (supersampled, or the coarse atlas and its resolve), glare,
    /// sensor, readback.
    pub fn render_shot(
        &self,
        scene: &GpuScene,
        target: &RenderTarget,
        shot: &Shot,
    ) -> Result<Frame> {
        let mut frames = self.render_many(target, &[(scene, shot)])?;
        frames
            .pop()
            .ok_or_else(|| RenderError::Gpu("a frame went missing".into()))
    }

    /// Renders many exposures through one target, each of its own scene and shot (the same
    /// camera), [`VIEWS_A_SUBMISSION`] to a submission: the views share the target's textures
    /// (each view's passes run after the last's), each with its own uniforms and region of one
    /// readback buffer, mapped once a submission. So the submission's and the wait's fixed cost
    /// is paid once a batch, and the memory is one target's whatever the count. Each frame has
    /// the bytes [`Self::render_shot`] gives for its view alone.
    pub fn render_many(
        &self,
        target: &RenderTarget,
        views: &[(&GpuScene, &Shot)],
    ) -> Result<Vec<Frame>> {
        let mut frames = Vec::with_capacity(views.len());
        for batch in views.chunks(VIEWS_A_SUBMISSION) {
            for (scene, _) in batch {
                self.check_shading(scene)?;
            }
            let buffer = target.readback_for(&self.device, batch.len());
            let mut enc = self.encoder();
            for (v, (scene, shot)) in batch.iter().enumerate() {
                self.record_shot(&mut enc, scene, (target, v, &buffer), shot);
            }
            self.queue.submit([enc.finish()]);
            let wanted: Vec<_> = batch.iter().map(|(_, shot)| wanted(shot)).collect();
            let read = readback::read(&self.device, || self.check(), (target, &buffer), &wanted)?;
            for (frame, (_, shot)) in read.into_iter().zip(batch) {
                frames.push(compressed(frame, shot)?);
            }
        }
        Ok(frames)
    }

    /// Renders several exposures of `scene` in one submission, each into its own target, and
    /// reads them all back. Each frame has the bytes [`Self::render_shot`] gives for its view
    /// alone. A target may appear once only (its uniforms and shadow map hold one view's);
    /// [`Self::render_many`] renders many views through one target.
    pub fn render_shots(
        &self,
        scene: &GpuScene,
        views: &[(&RenderTarget, &Shot)],
    ) -> Result<Vec<Frame>> {
        for (i, (t, _)) in views.iter().enumerate() {
            if let Some(j) = views[..i].iter().position(|(u, _)| std::ptr::eq(*u, *t)) {
                return Err(RenderError::SharedTarget { view: i, other: j });
            }
        }
        self.check_shading(scene)?;
        let buffers: Vec<wgpu::Buffer> = views
            .iter()
            .map(|(target, _)| target.readback_for(&self.device, 1))
            .collect();
        let mut enc = self.encoder();
        for ((target, shot), buffer) in views.iter().zip(&buffers) {
            self.record_shot(&mut enc, scene, (target, 0, buffer), shot);
        }
        self.queue.submit([enc.finish()]);
        views
            .iter()
            .zip(&buffers)
            .map(|((target, shot), buffer)| {
                let mut frame = readback::read(
                    &self.device,
                    || self.check(),
                    (target, buffer),
                    &[wanted(shot)],
                )?;
                let frame = frame
                    .pop()
                    .ok_or_else(|| RenderError::Gpu("a frame went missing".into()))?;
                compressed(frame, shot)
            })
            .collect()
    }

    /// A command encoder for a submission of frames.
    fn encoder(&self) -> wgpu::CommandEncoder {
        self.device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frames"),
            })
    }

    /// Refuses a scene deferred shading cannot draw.
    fn check_shading(&self, scene: &GpuScene) -> Result<()> {
        let default_print = scene.scene.tags == swarmcam_core::scene::TagPrint::default();
        if self.shading == Shading::Deferred && (!scene.materials.is_empty() || !default_print) {
            return Err(RenderError::DeferredSurfaces {
                ground: scene.scene.ground.0.name().into(),
                walls: scene.scene.walls.name().into(),
            });
        }
        Ok(())
    }

    /// Records one exposure into `enc` as view `view` of `target`: shadow map, scene and lens
    /// passes (supersampled, or the coarse atlas and its resolve), glare, sensor, and the
    /// copies into the view's region of `readback`.
    fn record_shot(
        &self,
        enc: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        (target, view, readback): (&RenderTarget, usize, &wgpu::Buffer),
        shot: &Shot,
    ) {
        let plan = self.plan(scene, (target, view), shot);
        let base = RenderTarget::frame_base(view);
        let models = &self.models;
        let draw = SceneDraw {
            target,
            models,
            scene,
            lighting: plan.lighting,
        };
        self.sensor.write_uniforms(&self.queue, target, view, shot);
        let reference = base + subframe_offset(plan.reference);
        self.shadow
            .record(enc, target, models, scene, plan.shadow_key, reference);
        // The supersampled sub-frames (none when they are coarse, the reference alone when the
        // others are re-projected from it, its depth kept): the first starts the sum, every one
        // adds its share, and only the reference writes the surface outputs.
        let keep_depth = plan.reprojection == Reprojected::Fine;
        for k in plan.supersampled() {
            let offset = base + subframe_offset(k);
            let (first, writes_surface) = (k == plan.supersampled().start, k == plan.reference);
            if self.shading == Shading::Deferred {
                self.scene.record_visibility(enc, &draw, offset);
                let at = ShadeAt {
                    target,
                    scene,
                    materials: &self.materials,
                    lighting: plan.lighting,
                    photosites: plan.photosites,
                };
                self.shade.record(enc, &at, offset, first, writes_surface);
            } else {
                let variant = [first, writes_surface, plan.photosites];
                self.record_shaded(enc, &draw, offset, (plan.background, keep_depth), variant);
            }
        }
        // An exposure drawn coarse takes its surface outputs from the reference at 2x: unshaded,
        // or, re-projected, shaded (its depth kept), adding its share as a still does.
        if plan.coarse {
            let offset = base + subframe_offset(plan.surface_slot);
            if plan.reprojection != Reprojected::No {
                let variant = [true, true, plan.photosites];
                self.record_shaded(enc, &draw, offset, (plan.background, true), variant);
            } else {
                self.scene.record_pinhole(enc, &draw, offset, (None, false));
                self.lens.record_surface(enc, target, offset);
            }
        }
        // The coarse sub-frames a batch at a time: each into its tile of the atlas in one pass
        // (re-projected, only the rectangles drawn directly, near occluders), then one pass
        // that adds all their shares.
        for (b, tiles) in plan.resolve_batches.iter().enumerate() {
            let at = RenderTarget::coarse_base(view) + b as u32 * COARSE_BATCH_STRIDE;
            let masked = plan.reprojection != Reprojected::No;
            if !tiles.is_empty() {
                if masked {
                    self.lens.record_stamp(enc, target, tiles, at);
                }
                self.scene
                    .record_coarse(enc, &draw, tiles, (plan.background, masked));
            }
            let first = b == 0 && plan.reprojection == Reprojected::No;
            let rects = masked && !tiles.is_empty();
            let variant = [
                first,
                plan.reprojection == Reprojected::Fine,
                plan.photosites,
                rects,
            ];
            self.lens.record_coarse_resolve(enc, target, variant, at);
        }
        // A lightly blurred exposure's sub-frames that are not re-projected: drawn as the
        // drawn path draws them, once the resolve has read the reference they draw over.
        for &k in &plan.drawn_after {
            let offset = base + subframe_offset(k);
            let variant = [false, false, plan.photosites];
            self.record_shaded(enc, &draw, offset, (plan.background, false), variant);
        }
        if shot.sensor.veiling_glare > 0.0 {
            self.glare.record(enc, target);
        }
        self.sensor.record(enc, target, view, shot);
        readback::record(enc, target, (readback, view), wanted(shot));
    }

    /// One sub-frame shaded forward at the fine pinhole (its uniforms at `offset`; its depth
    /// kept if `keep_depth`) and added through the lens as `variant` says (first, writes the
    /// surface outputs, photosites).
    fn record_shaded(
        &self,
        enc: &mut wgpu::CommandEncoder,
        draw: &SceneDraw,
        offset: u32,
        (background, keep_depth): (wgpu::Color, bool),
        variant: [bool; 3],
    ) {
        self.scene
            .record_pinhole(enc, draw, offset, (Some(background), keep_depth));
        self.lens.record_subframe(enc, draw.target, offset, variant);
    }

    /// How `shot` is drawn as view `view`: its sub-frames, their uniforms and the coarse
    /// batches' (both written to the view's slots of the target's buffers here), the lighting
    /// and the shadow map's key.
    fn plan(&self, scene: &GpuScene, (target, view): (&RenderTarget, usize), shot: &Shot) -> Plan {
        let (n, coarse) = shot.sampling(&target.camera);
        // The sub-frames cover the exposure of every row: the exposure plus the read-out time.
        let span = shot.exposure.exposure_s + shot.rolling_shutter_s;
        let times = subframe_times(span, n);
        let slice = span / n as f64;
        // The middle sub-frame (n is odd) is the frame's own time: it writes the surface output
        // and sets the shadow map's cell for all.
        let reference = n / 2;
        let shadow_cell = self.shadow_cell(scene, target, &shot.pose);
        let colours = LightColours::of(&scene.scene, shot.sensor.colour.is_some());
        let photosite_rows = filter_rows(&shot.sensor);
        // One slot a sub-frame, and one more (slot n) for the surface outputs of an exposure
        // drawn coarse: the reference's pose through the fine pinhole.
        let surface_slot = n;
        let mut data = vec![0u8; (n + 1) * FRAME_UNIFORM_STRIDE as usize];
        let mut bg = [0.0f32; 3];
        let mut sun_lux = 0.0f32;
        // Each sub-frame's clip from world (a coarse one's through its jittered coarse pinhole),
        // and the reference's through the fine pinhole: re-projected sub-frames are found there.
        let mut clips = Vec::with_capacity(n);
        let mut lenses = Vec::with_capacity(n);
        let mut reference_clip = DMat4::IDENTITY;
        let mut put = |slot: usize, u: &FrameUniforms| {
            let at = slot * FRAME_UNIFORM_STRIDE as usize;
            data[at..at + std::mem::size_of::<FrameUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(u));
        };
        for (k, t) in times.iter().enumerate() {
            let pose = shot.motion.pose_at(&shot.pose, *t);
            // A coarse sub-frame's view is its coarse pinhole, shifted by its jitter.
            let pinhole = match coarse {
                true => target.pinhole.coarse(subframe_jitter(k, n)),
                false => target.pinhole,
            };
            clips.push(clip_from_world(target, &pose, &pinhole));
            lenses.push(world_from_camera(&pose, &target.camera.mount).translation);
            if k == reference {
                reference_clip = clip_from_world(target, &pose, &target.pinhole);
            }
            let mut u = self.frame_uniforms(scene, target, &pose, shadow_cell, &pinhole, &colours);
            [u.photosite_r, u.photosite_g, u.photosite_b] = photosite_rows;
            u.slice_start_s = (t - slice / 2.0) as f32;
            u.slice_end_s = (t + slice / 2.0) as f32;
            u.exposure_s = shot.exposure.exposure_s as f32;
            u.readout_s = shot.rolling_shutter_s as f32;
            if k == reference {
                bg = u.background;
                sun_lux = u.sun_lux;
            }
            put(k, &u);
            // (Only an exposure drawn coarse uses the surface slot.)
            if coarse && k == reference {
                let mut fine = self.frame_uniforms(
                    scene,
                    target,
                    &pose,
                    shadow_cell,
                    &target.pinhole,
                    &colours,
                );
                fine.slice_start_s = u.slice_start_s;
                fine.slice_end_s = u.slice_end_s;
                fine.exposure_s = u.exposure_s;
                fine.readout_s = u.readout_s;
                [fine.photosite_r, fine.photosite_g, fine.photosite_b] = photosite_rows;
                put(surface_slot, &fine);
            }
        }
        let base = RenderTarget::frame_base(view) as u64;
        self.queue.write_buffer(&target.frame_uniforms, base, &data);
        let (reprojection, resolved, drawn_after) = self.resolved(
            (scene, target),
            (n, coarse, reference),
            (reference_clip, &clips, &lenses),
        );
        let resolve_batches = self.resolve_batches(
            (target, view),
            shot,
            (&resolved, reprojection),
            &times,
            slice,
        );
        Plan {
            n,
            coarse,
            reprojection: match reprojection {
                None => Reprojected::No,
                Some(r) if r.fine => Reprojected::Fine,
                Some(_) => Reprojected::Coarse,
            },
            reference,
            surface_slot,
            // The pipelines' constants for what every sub-frame shares: the sun (the shader's
            // test of its illuminance, here once) and the polariser.
            lighting: Lighting {
                sun: sun_lux > 0.0,
                polarized: shot.polarizer,
            },
            // The shadow map depends only on the scene and the shadow cell.
            shadow_key: shadow_cell.map(|(x, y)| (scene.id, x, y)),
            background: wgpu::Color {
                r: bg[0] as f64,
                g: bg[1] as f64,
                b: bg[2] as f64,
                a: 1.0,
            },
            resolve_batches,
            drawn_after,
            photosites: shot.sensor.colour.is_some(),
        }
    }
}

/// How one exposure is drawn (see [`Renderer::render_shot`]).
struct Plan {
    /// Sub-frames.
    n: usize,
    /// Drawn coarse.
    coarse: bool,
    /// Which sub-frames but the reference are re-projected from it.
    reprojection: Reprojected,
    /// The sub-frame at the frame's time.
    reference: usize,
    /// The uniform slot of the surface outputs of an exposure drawn coarse.
    surface_slot: usize,
    lighting: Lighting,
    shadow_key: Option<(u64, i64, i64)>,
    /// Where no surface is hit.
    background: wgpu::Color,
    /// The sub-frames the resolve adds, a batch at a time, with the coarse tiles drawn.
    resolve_batches: Vec<Vec<CoarseTile>>,
    /// A lightly blurred exposure's sub-frames drawn (supersampled) after the resolve, where
    /// the others are re-projected: those with near occluders that move against their
    /// background.
    drawn_after: Vec<usize>,
    /// The sensor has a colour filter: the lens passes write its photosites' light.
    photosites: bool,
}

impl Plan {
    /// The supersampled sub-frames: all; none when they are coarse; the reference alone when
    /// the others are fine and re-projected from it.
    fn supersampled(&self) -> std::ops::Range<usize> {
        match (self.coarse, self.reprojection) {
            (true, _) => 0..0,
            (false, Reprojected::Fine) => self.reference..self.reference + 1,
            (false, _) => 0..self.n,
        }
    }
}

/// Which of an exposure's sub-frames but the middle one are re-projected from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reprojected {
    /// None: all drawn.
    No,
    /// Its coarse sub-frames (a blurred exposure's).
    Coarse,
    /// Its fine sub-frames (a lightly blurred exposure's, supersampled when drawn).
    Fine,
}

/// Clip from world for `target`'s camera on the rover at `pose`, through `pinhole`.
fn clip_from_world(target: &RenderTarget, pose: &Pose2, pinhole: &Pinhole) -> DMat4 {
    let world_from_cam = world_from_camera(pose, &target.camera.mount);
    pinhole.clip_from_camera() * DMat4::from(world_from_cam.inverse())
}

/// A pixel (homogeneous: x w, y w, depth, w) from clip coordinates: the viewport's map for a
/// view of `size` pixels (a coarse tile, or the fine pinhole).
pub(super) fn pixel_from_clip((w, h): (u32, u32)) -> DMat4 {
    let (w, h) = (w as f64, h as f64);
    DMat4::from_cols(
        DVec4::new(w / 2.0, 0.0, 0.0, 0.0),
        DVec4::new(0.0, -h / 2.0, 0.0, 0.0),
        DVec4::new(0.0, 0.0, 1.0, 0.0),
        DVec4::new(w / 2.0, h / 2.0, 0.0, 1.0),
    )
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

/// The frame as its shot delivers it: through the JPEG encoder if the shot asks for one.
fn compressed(mut frame: Frame, shot: &Shot) -> Result<Frame> {
    if let Some(q) = shot.jpeg_quality {
        frame.rgb = jpeg_round_trip(&frame.rgb, frame.width, frame.height, q)?;
    }
    Ok(frame)
}

/// The image through a JPEG encoder at `quality` and back (what an MJPEG webcam delivers).
fn jpeg_round_trip(rgb: &[u8], w: u32, h: u32, quality: u8) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, quality.clamp(1, 100)).encode(
        rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )?;
    let img = image::load_from_memory_with_format(&buf, image::ImageFormat::Jpeg)?;
    Ok(img.to_rgb8().into_raw())
}

/// The colours of a scene's lights, each linear sRGB of unit luminance, and the light the
/// ground reflects.
struct LightColours {
    sun: [f64; 3],
    sky: [f64; 3],
    /// What the background (sky or ceiling) radiance is tinted by.
    background: [f64; 3],
    /// The ground's reflected light: its colour and its illuminance on a surface facing down.
    bounce: [f64; 3],
    bounce_lux: f64,
}

impl LightColours {
    /// The lights of `scene`: their colour temperatures' colours where the sensor sees colour;
    /// white otherwise (the official simulator's lights are white), the sky still tinted.
    fn of(scene: &swarmcam_core::Scene, colour: bool) -> Self {
        let horizontal = scene.horizontal_illuminance_lux();
        if !colour {
            return LightColours {
                sun: [1.0; 3],
                sky: [1.0; 3],
                background: if scene.sun.is_some() {
                    SKY_TINT
                } else {
                    [1.0; 3]
                },
                bounce: [1.0; 3],
                bounce_lux: ground_albedo(scene) * horizontal,
            };
        }
        let sun = scene
            .sun
            .map_or([1.0; 3], |s| light_rgb(s.colour_temperature_k));
        let sky = light_rgb(scene.ambient_cct_k);
        let sun_lux = scene
            .sun
            .map_or(0.0, |s| s.illuminance_lux * s.elevation_rad.sin().max(0.0));
        let albedo = ground_albedo_rgb(scene);
        let reflected: [f64; 3] =
            std::array::from_fn(|k| albedo[k] * (sun[k] * sun_lux + sky[k] * scene.ambient_lux));
        let bounce_lux = luminance(reflected);
        LightColours {
            sun,
            sky,
            background: sky,
            bounce: reflected.map(|c| c / bounce_lux.max(1e-12)),
            bounce_lux,
        }
    }
}

/// The ground's mean albedo in each channel: the concrete texture's [`GROUND_ALBEDO`], or
/// another floor's mean.
fn ground_albedo_rgb(scene: &swarmcam_core::Scene) -> [f64; 3] {
    match scene.ground.0 {
        GroundMaterial::Concrete => [GROUND_ALBEDO; 3],
        g => g.albedo().map(f64::from),
    }
}

/// The ground's mean albedo for the light it reflects onto other surfaces under white light:
/// [`GROUND_ALBEDO`] on concrete, else the luminance of its mean (the bounce is grey).
fn ground_albedo(scene: &swarmcam_core::Scene) -> f64 {
    match scene.ground.0 {
        GroundMaterial::Concrete => GROUND_ALBEDO,
        _ => luminance(ground_albedo_rgb(scene)),
    }
}
