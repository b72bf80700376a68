//! The per-camera render target: the pinhole camera the scene is drawn with, the lens
//! look-up tables, and every texture, buffer and bind group one camera needs.

use super::*;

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

    /// The coarse sub-frames' pinhole: the same view at [`COARSE_SCALE`] of the pixels a side,
    /// its principal point shifted by `jitter` (its own pixels), with room for that shift.
    pub fn coarse(&self, jitter: DVec2) -> Pinhole {
        Pinhole {
            width: (self.width as f64 * COARSE_SCALE).ceil() as u32 + 1,
            height: (self.height as f64 * COARSE_SCALE).ceil() as u32 + 1,
            focal_px: self.focal_px * COARSE_SCALE,
            centre_px: self.centre_px * COARSE_SCALE + jitter,
        }
    }

    /// Clip from camera (OpenCV axes), depth 0 at [`NEAR_M`] and 1 at [`FAR_M`].
    pub(super) fn clip_from_camera(&self) -> DMat4 {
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
        cam.undistort(px)
            .map_err(|source| RenderError::Undistortion {
                camera: cam.name.clone(),
                x_px: px.x,
                y_px: px.y,
                source,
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

/// Everything that belongs to one camera: its targets, look-up tables and readback buffers.
pub struct RenderTarget {
    pub(super) surface: SurfaceOutput,
    pub(super) camera: CameraModel,
    pub(super) pinhole: Pinhole,
    pub(super) frame_uniforms: wgpu::Buffer,
    pub(super) sensor_uniforms: wgpu::Buffer,
    pub(super) shadow_view: wgpu::TextureView,
    pub(super) shadow_bind_group: wgpu::BindGroup,
    pub(super) frame_bind_group: wgpu::BindGroup,
    /// (scene id, shadow cell) the shadow map holds, so that a rover that stays put reuses it.
    pub(super) shadow_key: std::cell::Cell<Option<(u64, i64, i64)>>,
    pub(super) pinhole_view: wgpu::TextureView,
    /// The coarse sub-frames' atlas (radiance and depth; [`COARSE_ATLAS_COLUMNS`] tiles a row
    /// of one coarse pinhole image each), the size of a tile, their batches' uniforms (one slot
    /// of [`COARSE_BATCH_STRIDE`] bytes a batch) and their resolve's bind group.
    pub(super) coarse_view: wgpu::TextureView,
    pub(super) coarse_depth_view: wgpu::TextureView,
    pub(super) coarse_tile: (u32, u32),
    pub(super) coarse_uniforms: wgpu::Buffer,
    pub(super) coarse_bind_group: wgpu::BindGroup,
    pub(super) pinhole_range_view: wgpu::TextureView,
    pub(super) depth_view: wgpu::TextureView,
    pub(super) radiance_view: wgpu::TextureView,
    pub(super) range: wgpu::Texture,
    pub(super) range_view: wgpu::TextureView,
    pub(super) output: wgpu::Texture,
    pub(super) output_view: wgpu::TextureView,
    pub(super) distort_bind_group: wgpu::BindGroup,
    pub(super) sensor_bind_group: wgpu::BindGroup,
    /// The veiling-glare halo's two textures (one texel a GLARE_BLOCK square) and the bind
    /// groups of its three passes: radiance to halo A, A to B, B to A.
    pub(super) glare_views: [wgpu::TextureView; 2],
    pub(super) glare_bind_groups: [wgpu::BindGroup; 3],
    pub(super) readback: wgpu::Buffer,
    /// Bytes a row of the 8-bit image and of the surface image in the readback buffer.
    /// Bytes a row in the readback buffer of: the 8-bit image, the surface output, the
    /// instance ids, the radiance.
    pub(super) row_bytes: [u32; 4],
    pub(super) instance: wgpu::Texture,
    pub(super) instance_view: wgpu::TextureView,
    pub(super) pinhole_instance_view: wgpu::TextureView,
    pub(super) radiance: wgpu::Texture,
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

impl Renderer {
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
        // The coarse sub-frames' atlas.
        let pc = p.coarse(DVec2::ZERO);
        let rows = shaders::COARSE_TILES.div_ceil(COARSE_ATLAS_COLUMNS);
        let [coarse, coarse_depth] = [
            (RADIANCE_FORMAT, U::RENDER_ATTACHMENT | U::TEXTURE_BINDING),
            (DEPTH_FORMAT, U::RENDER_ATTACHMENT),
        ]
        .map(|(format, usage)| {
            let (w, h) = (pc.width * COARSE_ATLAS_COLUMNS, pc.height * rows);
            tex("coarse atlas", w, h, format, 1, usage)
        });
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
        let instance = tex(
            "instance ids",
            w,
            h,
            INSTANCE_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::COPY_SRC,
        );
        let pinhole_instance = tex(
            "pinhole instance ids",
            p.width,
            p.height,
            INSTANCE_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let output = tex(
            "sensor output",
            w,
            h,
            OUTPUT_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::COPY_SRC,
        );
        let gb = shaders::GLARE_BLOCK;
        let glare = [0, 1].map(|_| {
            tex(
                "glare halo",
                w.div_ceil(gb),
                h.div_ceil(gb),
                RADIANCE_FORMAT,
                1,
                U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
            )
        });
        // A look-up table of `N` floats a texel (2 or 4).
        let upload_lut = |label: &str, width: u32, height: u32, data: &[f32]| {
            let channels = data.len() as u32 / (width * height);
            let format = if channels == 4 {
                wgpu::TextureFormat::Rgba32Float
            } else {
                wgpu::TextureFormat::Rg32Float
            };
            let t = tex(
                label,
                width,
                height,
                format,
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
                    bytes_per_row: Some(width * 4 * channels),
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
        // Horizontal neighbours in pairs, one texel each (distort.wgsl).
        let subpixel_lut = upload_lut(
            "subpixel lut",
            w * s / 2,
            h * s,
            bytemuck::cast_slice(&luts.subpixel),
        );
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
        let centre_lut = upload_lut("centre lut", w, h, bytemuck::cast_slice(&luts.centre));

        let frame_uniforms = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms, one slot a sub-frame and one for the surface outputs"),
            size: ((MAX_SUBFRAMES as u32 + 1) * FRAME_UNIFORM_STRIDE) as u64,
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
        let pinhole_instance_view = view(&pinhole_instance);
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
                entry(5, R::TextureView(&pinhole_instance_view)),
                entry(6, subframe_binding(&frame_uniforms)),
                entry(7, R::Sampler(&self.nearest_clamp)),
            ],
        });
        let coarse_view = view(&coarse);
        let batches = (MAX_SUBFRAMES as u32).div_ceil(shaders::COARSE_TILES);
        let coarse_uniforms = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("coarse batch uniforms, one slot a batch"),
            size: (batches * COARSE_BATCH_STRIDE) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let coarse_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("coarse bind group"),
            layout: &self.coarse_layout,
            entries: &[
                entry(0, R::TextureView(&coarse_view)),
                entry(1, R::TextureView(&centre_view)),
                entry(
                    2,
                    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &coarse_uniforms,
                        offset: 0,
                        size: wgpu::BufferSize::new(
                            std::mem::size_of::<CoarseBatchUniforms>() as u64
                        ),
                    }),
                ),
            ],
        });
        let glare_views = [view(&glare[0]), view(&glare[1])];
        let sensor_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sensor bind group"),
            layout: &self.sensor_layout,
            entries: &[
                entry(0, R::TextureView(&radiance_view)),
                entry(1, sensor_uniforms.as_entire_binding()),
                entry(2, R::TextureView(&vignette_view)),
                entry(3, R::TextureView(&glare_views[0])),
                entry(4, R::Sampler(&self.linear_clamp)),
            ],
        });
        let glare_bind_groups = [&radiance_view, &glare_views[0], &glare_views[1]].map(|source| {
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("glare bind group"),
                layout: &self.glare_layout,
                entries: &[entry(0, R::TextureView(source))],
            })
        });
        // Both read-backs (RGBA8 and R32F) have 4 bytes a pixel: one buffer, two halves.
        let align = |b: u32| {
            b.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
        };
        let texel = surface.format().block_copy_size(None).unwrap_or(16);
        let row_bytes = [align(w * 4), align(w * texel), align(w * 4), align(w * 8)];
        let readback = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (row_bytes.iter().sum::<u32>() * h) as u64,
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
            coarse_depth_view: view(&coarse_depth),
            coarse_view,
            coarse_tile: (pc.width, pc.height),
            coarse_uniforms,
            coarse_bind_group,
            pinhole_range_view,
            depth_view,
            range_view: view(&range),
            instance_view: view(&instance),
            pinhole_instance_view,
            instance,
            radiance,
            output_view: view(&output),
            radiance_view,
            range,
            output,
            distort_bind_group,
            sensor_bind_group,
            glare_views,
            glare_bind_groups,
            readback,
            row_bytes,
        })
    }
}
