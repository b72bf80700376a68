//! One exposure: its sub-frames, the passes that draw them in one submission, and the
//! readback.

use super::*;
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
    /// Linear radiance and instance ids, when the shot asked for them.
    pub hdr: Option<Hdr>,
}

/// The frame before the sensor, for HDR output.
#[derive(Clone, Debug, PartialEq)]
pub struct Hdr {
    /// Linear radiance (cd/m^2) averaged over the exposure, RGB, row-major.
    pub radiance: Vec<[f32; 3]>,
    /// Instance id of the surface at each pixel centre (see `gpu_scene::instance_id`); 0 for
    /// nothing.
    pub instance: Vec<u32>,
}

impl Frame {
    /// As an `image` RGB buffer.
    pub fn to_image(&self) -> image::RgbImage {
        image::RgbImage::from_raw(self.width, self.height, self.rgb.clone())
            .unwrap_or_else(|| image::RgbImage::new(self.width, self.height))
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

    /// Draws the scene into a scene pass with `pipelines`, with sub-frame uniforms at
    /// `offset`.
    fn draw_scene(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipelines: &pipelines::Materials,
        scene: &GpuScene,
        target: &RenderTarget,
        offset: u32,
    ) {
        pass.set_bind_group(0, &target.frame_bind_group, &[offset]);
        pass.set_bind_group(1, &scene.tag_bind_group, &[]);
        // Near things first (cubes and tags before the plate, the walls and the ground), so
        // that the depth test rejects hidden fragments before shading.
        for m in (0..MODELS.len()).rev() {
            self.draw_model(pass, scene, m, Some(pipelines));
        }
    }

    /// A sub-frame's uniforms with the view of `pinhole`, its shadow map centred on `cell`.
    fn frame_uniforms(
        &self,
        scene: &GpuScene,
        target: &RenderTarget,
        pose: &Pose2,
        cell: Option<(i64, i64)>,
        pinhole: &Pinhole,
    ) -> FrameUniforms {
        let cam = &target.camera;
        let world_from_cam = world_from_camera(pose, &cam.mount);
        let cam_from_world = DMat4::from(world_from_cam.inverse());
        let clip_from_world = pinhole.clip_from_camera() * cam_from_world;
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
            sun_direction: sun_dir.as_vec3().to_array(),
            sun_lux: sun_lux as f32,
            lens_world: lens.as_vec3().to_array(),
            sky_lux: amb as f32,
            background: [bg(0), bg(1), bg(2)],
            sun_shadows: u32::from(s.sun.is_some()),
            ground_bounce_lux: (GROUND_ALBEDO * s.horizontal_illuminance_lux()) as f32,
            // A still's single slice; render_shot sets each sub-frame's.
            slice_start_s: -0.5,
            slice_end_s: 0.5,
            exposure_s: 1.0,
            readout_s: 0.0,
            _pad: [0.0; 3],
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
        let (n, coarse) = shot.sampling(&target.camera);
        // The sub-frames cover the exposure of every row: the exposure plus the read-out time.
        let span = shot.exposure.exposure_s + shot.rolling_shutter_s;
        let times = subframe_times(span, n);
        let slice = span / n as f64;
        // The middle sub-frame (n is odd) is the frame's own time: it writes the surface output
        // and sets the shadow map's cell for all.
        let reference = n / 2;
        let shadow_cell = self.shadow_cell(scene, target, &shot.pose);
        // One slot a sub-frame, and one more (slot n) for the surface outputs of an exposure
        // drawn coarse: the reference's pose through the fine pinhole.
        let surface_slot = n;
        let mut data = vec![0u8; (n + 1) * FRAME_UNIFORM_STRIDE as usize];
        let mut bg = [0.0f32; 3];
        let mut sun_lux = 0.0f32;
        // Drawn coarse, every sub-frame's radiance is (with its own jitter), and the reference
        // still draws the surface outputs at 2x: (sub-frame, jitter).
        let coarse_subframes: Vec<(usize, DVec2)> = if coarse {
            (0..n).map(|k| (k, subframe_jitter(k, n))).collect()
        } else {
            Vec::new()
        };
        for (k, t) in times.iter().enumerate() {
            let pose = shot.motion.pose_at(&shot.pose, *t);
            // A coarse sub-frame's view is its coarse pinhole, shifted by its jitter.
            let pinhole = match coarse_subframes.get(k) {
                Some(&(_, jitter)) => target.pinhole.coarse(jitter),
                None => target.pinhole,
            };
            let mut u = self.frame_uniforms(scene, target, &pose, shadow_cell, &pinhole);
            u.slice_start_s = (t - slice / 2.0) as f32;
            u.slice_end_s = (t + slice / 2.0) as f32;
            u.exposure_s = shot.exposure.exposure_s as f32;
            u.readout_s = shot.rolling_shutter_s as f32;
            if k == reference {
                bg = u.background;
                sun_lux = u.sun_lux;
            }
            let mut put = |slot: usize, u: &FrameUniforms| {
                let at = slot * FRAME_UNIFORM_STRIDE as usize;
                data[at..at + std::mem::size_of::<FrameUniforms>()]
                    .copy_from_slice(bytemuck::bytes_of(u));
            };
            put(k, &u);
            // (Only an exposure drawn coarse uses the surface slot.)
            if coarse && k == reference {
                let mut fine =
                    self.frame_uniforms(scene, target, &pose, shadow_cell, &target.pinhole);
                fine.slice_start_s = u.slice_start_s;
                fine.slice_end_s = u.slice_end_s;
                fine.exposure_s = u.exposure_s;
                fine.readout_s = u.readout_s;
                put(surface_slot, &fine);
            }
        }
        self.queue.write_buffer(&target.frame_uniforms, 0, &data);
        // The pipelines' constants for what every sub-frame shares: the sun (the shader's test
        // of its illuminance, here once) and the polariser.
        let lighting = Lighting {
            sun: sun_lux > 0.0,
            polarized: shot.polarizer,
        };
        let sensor = &shot.sensor;
        self.queue.write_buffer(
            &target.sensor_uniforms,
            0,
            bytemuck::bytes_of(&SensorUniforms {
                electrons_per_nit: sensor.electrons_per_nit(&shot.exposure) as f32,
                full_well_e: sensor.full_well_e as f32,
                read_noise_e: sensor.read_noise_e as f32,
                gain: shot.exposure.gain as f32,
                output_noise: sensor.output_noise_stddev as f32,
                shot_noise: u32::from(sensor.shot_noise),
                vignetting: u32::from(sensor.vignetting),
                veiling_glare: sensor.veiling_glare as f32,
                seed_lo: shot.seed as u32,
                seed_hi: (shot.seed >> 32) as u32,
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
                self.draw_model(&mut pass, scene, m, None);
            }
            drop(pass);
            target.shadow_key.set(shadow_key);
        }
        let clear_bg = wgpu::LoadOp::Clear(wgpu::Color {
            r: bg[0] as f64,
            g: bg[1] as f64,
            b: bg[2] as f64,
            a: 1.0,
        });
        let depth = |view| {
            Some(wgpu::RenderPassDepthStencilAttachment {
                view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            })
        };
        // The pinhole image's targets, cleared: radiance (if drawn), range, instance ids.
        let pinhole_targets = |radiance: bool| {
            let no_hit = wgpu::Color {
                r: NO_HIT_CLEAR,
                g: 0.0,
                b: 0.0,
                a: 0.0,
            };
            [
                if radiance {
                    attachment(&target.pinhole_view, clear_bg)
                } else {
                    None
                },
                attachment(&target.pinhole_range_view, wgpu::LoadOp::Clear(no_hit)),
                attachment(
                    &target.pinhole_instance_view,
                    wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                ),
            ]
        };
        // The supersampled sub-frames first (none when they are coarse):
        // the first starts the sum, every one adds its share, and only the reference writes
        // the surface outputs (every pixel of them).
        let supersampled = if coarse { 0..0 } else { 0..n };
        for k in supersampled {
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("scene pass"),
                    color_attachments: &pinhole_targets(true),
                    depth_stencil_attachment: depth(&target.depth_view),
                    ..Default::default()
                });
                let pipelines = self.scenes.get(ScenePass::Fine(target.surface), lighting);
                self.draw_scene(&mut pass, pipelines, scene, target, offset(k));
            }
            let writes_surface = k == reference;
            let load = |clear: bool| {
                if clear {
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK)
                } else {
                    wgpu::LoadOp::Load
                }
            };
            let surface_load = load(writes_surface || k == 0);
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("distort pass"),
                color_attachments: &[
                    attachment(&target.radiance_view, load(k == 0)),
                    attachment(&target.range_view, surface_load),
                    attachment(&target.instance_view, surface_load),
                ],
                ..Default::default()
            });
            pass.set_pipeline(
                &self.distort_pipelines[target.surface.index()][usize::from(writes_surface)],
            );
            pass.set_bind_group(0, &target.distort_bind_group, &[offset(k)]);
            pass.draw(0..3, 0..1);
        }
        // An exposure drawn coarse still takes its surface outputs from the reference at 2x,
        // unshaded.
        if coarse {
            let s = target.surface.index();
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("surface pass"),
                    color_attachments: &pinhole_targets(false),
                    depth_stencil_attachment: depth(&target.depth_view),
                    ..Default::default()
                });
                let pipelines = self
                    .scenes
                    .get(ScenePass::Surface(target.surface), lighting);
                self.draw_scene(&mut pass, pipelines, scene, target, offset(surface_slot));
            }
            let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("distort surface pass"),
                color_attachments: &[
                    None,
                    attachment(&target.range_view, clear),
                    attachment(&target.instance_view, clear),
                ],
                ..Default::default()
            });
            pass.set_pipeline(&self.distort_surface_pipelines[s]);
            pass.set_bind_group(0, &target.distort_bind_group, &[offset(surface_slot)]);
            pass.draw(0..3, 0..1);
        }
        // Then the coarse ones, a batch at a time: each into its tile of the atlas, all in one
        // pass, then one pass that adds all their shares (the first starts the sum).
        let (tw, th) = target.coarse_tile;
        let tiles = shaders::COARSE_TILES as usize;
        let mut batches =
            vec![0u8; coarse_subframes.len().div_ceil(tiles) * COARSE_BATCH_STRIDE as usize];
        for (b, batch) in coarse_subframes.chunks(tiles).enumerate() {
            let origin = |t: usize| {
                let c = COARSE_ATLAS_COLUMNS as usize;
                ((t % c) as u32 * tw, (t / c) as u32 * th)
            };
            let mut u = CoarseBatchUniforms {
                tile_count: batch.len() as u32,
                coarse_scale: COARSE_SCALE as f32,
                exposure_s: shot.exposure.exposure_s as f32,
                readout_s: shot.rolling_shutter_s as f32,
                tile_size_px: [tw as f32, th as f32],
                _pad: [0.0; 2],
                tiles: [CoarseTileUniforms::default(); shaders::COARSE_TILES as usize],
            };
            for (t, (k, jitter)) in batch.iter().enumerate() {
                let (x, y) = origin(t);
                let (t0, t1) = (times[*k] - slice / 2.0, times[*k] + slice / 2.0);
                u.tiles[t] = CoarseTileUniforms {
                    jitter_px: [jitter.x as f32, jitter.y as f32],
                    origin_px: [x as f32, y as f32],
                    slice_s: [t0 as f32, t1 as f32],
                    _pad: [0.0; 2],
                };
            }
            let at = b * COARSE_BATCH_STRIDE as usize;
            batches[at..at + std::mem::size_of::<CoarseBatchUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&u));
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("coarse scene pass"),
                    color_attachments: &[attachment(&target.coarse_view, clear_bg), None, None],
                    depth_stencil_attachment: depth(&target.coarse_depth_view),
                    ..Default::default()
                });
                for (t, (k, _)) in batch.iter().enumerate() {
                    let (x, y) = origin(t);
                    pass.set_viewport(x as f32, y as f32, tw as f32, th as f32, 0.0, 1.0);
                    pass.set_scissor_rect(x, y, tw, th);
                    let pipelines = self.scenes.get(ScenePass::Coarse, lighting);
                    self.draw_scene(&mut pass, pipelines, scene, target, offset(*k));
                }
            }
            let load = if b == 0 {
                wgpu::LoadOp::Clear(wgpu::Color::BLACK)
            } else {
                wgpu::LoadOp::Load
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("coarse resolve pass"),
                color_attachments: &[attachment(&target.radiance_view, load)],
                ..Default::default()
            });
            pass.set_pipeline(&self.coarse_resolve_pipeline);
            pass.set_bind_group(0, &target.coarse_bind_group, &[at as u32]);
            pass.draw(0..3, 0..1);
        }
        if !batches.is_empty() {
            self.queue
                .write_buffer(&target.coarse_uniforms, 0, &batches);
        }
        if sensor.veiling_glare > 0.0 {
            // The halo: radiance to A (block means), A to B (across), B to A (down).
            let targets = [0, 1, 0];
            for (i, (pipeline, group)) in self
                .glare_pipelines
                .iter()
                .zip(&target.glare_bind_groups)
                .enumerate()
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("glare pass"),
                    color_attachments: &[attachment(
                        &target.glare_views[targets[i]],
                        wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    )],
                    ..Default::default()
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, group, &[]);
                pass.draw(0..3, 0..1);
            }
        }
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sensor pass"),
                color_attachments: &[attachment(
                    &target.output_view,
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                )],
                ..Default::default()
            });
            let variant = sensor_variant(
                sensor.output_noise_stddev > 0.0,
                sensor.shot_noise || sensor.read_noise_e > 0.0,
            );
            pass.set_pipeline(&self.sensor_pipelines[variant]);
            pass.set_bind_group(0, &target.sensor_bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        let (w, h) = (
            target.camera.resolution.width,
            target.camera.resolution.height,
        );
        let mut offsets = [0u64; 4];
        for i in 1..4 {
            offsets[i] = offsets[i - 1] + (target.row_bytes[i - 1] * h) as u64;
        }
        let copies: &[&wgpu::Texture] = if shot.hdr {
            &[
                &target.output,
                &target.range,
                &target.instance,
                &target.radiance,
            ]
        } else {
            &[&target.output, &target.range]
        };
        for (i, texture) in copies.iter().enumerate() {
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
        let mut hdr = None;
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Gpu(e.to_string()))?;
            let [rb0, rb1, rb2, rb3] = target.row_bytes.map(|b| b as usize);
            if shot.hdr {
                let mut radiance = Vec::with_capacity((w * h) as usize);
                let mut instance = Vec::with_capacity((w * h) as usize);
                let half = |b: &[u8]| half::f16::from_le_bytes([b[0], b[1]]).to_f32();
                for y in 0..h as usize {
                    let off = offsets[2] as usize + y * rb2;
                    for v in data[off..off + w as usize * 4].chunks_exact(4) {
                        instance.push(u32::from_le_bytes([v[0], v[1], v[2], v[3]]));
                    }
                    let off = offsets[3] as usize + y * rb3;
                    for v in data[off..off + w as usize * 8].chunks_exact(8) {
                        radiance.push([half(&v[0..]), half(&v[2..]), half(&v[4..])]);
                    }
                }
                hdr = Some(Hdr { radiance, instance });
            }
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
        if let Some(q) = shot.jpeg_quality {
            rgb = jpeg_round_trip(&rgb, w, h, q)?;
        }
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
            hdr,
        })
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

/// A colour attachment that is stored, loaded as `load`.
fn attachment(
    view: &wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
) -> Option<wgpu::RenderPassColorAttachment<'_>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load,
            store: wgpu::StoreOp::Store,
        },
    })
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
