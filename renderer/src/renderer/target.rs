//! The per-camera render target: every texture, buffer and bind group one camera needs (its
//! pinhole camera and lens look-up tables are `pinhole`'s), with room for the views of one
//! submission.

use glam::DVec2;

use swarmcam_core::motion::MAX_SUBFRAMES;
use swarmcam_core::CameraModel;

use crate::error::Result;
use crate::passes::lens::{CoarseBatchUniforms, COARSE_BATCH_STRIDE};
use crate::passes::scene::{TEXTURE_COORDS_FORMAT, VISIBILITY_FORMAT};
use crate::passes::sensor::{MEANS_FORMAT, MOSAIC_FORMAT, SENSOR_STRIDE};
use crate::passes::shade::EDGE_MASK_FORMAT;
use crate::passes::{
    entry, subframe_binding, DEPTH_FORMAT, FRAME_UNIFORM_STRIDE, INSTANCE_FORMAT, OUTPUT_FORMAT,
    PHOTOSITES_FORMAT, RADIANCE_FORMAT,
};
use crate::shaders::{self, DISTORT_TAPS};

use super::pinhole::{build_luts, Luts, Pinhole};
use super::{Renderer, SurfaceOutput, COARSE_ATLAS_COLUMNS, SHADOW_MAP_TEXELS, VIEWS_A_SUBMISSION};

/// Everything that belongs to one camera: its targets, look-up tables and readback buffers.
/// Up to [`VIEWS_A_SUBMISSION`] views share its textures in one submission
/// ([`Renderer::render_many`]): each view has its own slots of the uniform buffers and its own
/// region of the readback buffer, and the passes of one view run after the last's, so that
/// the intermediate targets are drawn over, not made again.
pub struct RenderTarget {
    pub(crate) surface: SurfaceOutput,
    pub(crate) camera: CameraModel,
    pub(crate) pinhole: Pinhole,
    pub(crate) frame_uniforms: wgpu::Buffer,
    pub(crate) sensor_uniforms: wgpu::Buffer,
    pub(crate) shadow_view: wgpu::TextureView,
    pub(crate) shadow_bind_group: wgpu::BindGroup,
    pub(crate) frame_bind_group: wgpu::BindGroup,
    /// (scene id, shadow cell) the shadow map holds, so that a rover that stays put reuses it.
    pub(crate) shadow_key: std::cell::Cell<Option<(u64, i64, i64)>>,
    pub(crate) pinhole_view: wgpu::TextureView,
    /// The coarse sub-frames' atlas (radiance and depth; [`COARSE_ATLAS_COLUMNS`] tiles a row
    /// of one coarse pinhole image each), the size of a tile, their batches' uniforms (one slot
    /// of [`COARSE_BATCH_STRIDE`] bytes a batch) and their resolve's bind group.
    pub(crate) coarse_view: wgpu::TextureView,
    pub(crate) coarse_depth_view: wgpu::TextureView,
    pub(crate) coarse_tile: (u32, u32),
    pub(crate) coarse_uniforms: wgpu::Buffer,
    pub(crate) coarse_bind_group: wgpu::BindGroup,
    pub(crate) pinhole_range_view: wgpu::TextureView,
    pub(crate) depth_view: wgpu::TextureView,
    pub(crate) radiance_view: wgpu::TextureView,
    pub(crate) range: wgpu::Texture,
    pub(crate) range_view: wgpu::TextureView,
    pub(crate) output: wgpu::Texture,
    pub(crate) output_view: wgpu::TextureView,
    pub(crate) distort_bind_group: wgpu::BindGroup,
    pub(crate) sensor_bind_group: wgpu::BindGroup,
    /// The veiling-glare halo's two textures (one texel a GLARE_BLOCK square) and the bind
    /// groups of its three passes: radiance to halo A, A to B, B to A.
    pub(crate) glare_views: [wgpu::TextureView; 2],
    pub(crate) glare_bind_groups: [wgpu::BindGroup; 3],
    /// A colour sensor's ISP targets.
    pub(crate) isp: IspTargets,
    /// The readback buffer: one region of [`Self::view_readback_bytes`] a view, for as many
    /// views as the largest submission so far (made again when a larger one comes).
    pub(crate) readback: std::cell::RefCell<(wgpu::Buffer, usize)>,
    /// Bytes a row in the readback buffer of: the 8-bit image, the surface output, the
    /// instance ids, the radiance, a colour sensor's photosites.
    pub(crate) row_bytes: [u32; 5],
    pub(crate) instance: wgpu::Texture,
    pub(crate) instance_view: wgpu::TextureView,
    pub(crate) pinhole_instance_view: wgpu::TextureView,
    /// The visibility buffer at the pinhole (the visibility pass's), and the shading pass's
    /// target group.
    pub(crate) pinhole_vis_view: wgpu::TextureView,
    pub(crate) pinhole_uv_view: wgpu::TextureView,
    pub(crate) shade_bind_group: wgpu::BindGroup,
    /// The first shading pass's edge mask, and the edge pass's target group (which reads it).
    pub(crate) edge_mask_view: wgpu::TextureView,
    pub(crate) shade_edge_bind_group: wgpu::BindGroup,
    pub(crate) radiance: wgpu::Texture,
    /// A colour sensor's photosites behind each output pixel, an RGGB quad a texel (the lens
    /// passes write them for a colour sensor only).
    pub(crate) photosites: wgpu::Texture,
    pub(crate) photosites_view: wgpu::TextureView,
}

/// A colour sensor's intermediate targets (sensor.wgsl's mosaic, isp.wgsl's reductions) and
/// the bind groups of the raw-means, white-balance and ISP passes.
pub(crate) struct IspTargets {
    pub(crate) mosaic: wgpu::TextureView,
    pub(crate) raw_means: wgpu::TextureView,
    pub(crate) awb: wgpu::TextureView,
    pub(crate) bind_groups: [wgpu::BindGroup; 3],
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

    /// The byte offset of view `view`'s sub-frame slots in the frame uniform buffer.
    pub(crate) fn frame_base(view: usize) -> u32 {
        view as u32 * (MAX_SUBFRAMES as u32 + 1) * FRAME_UNIFORM_STRIDE
    }

    /// The byte offset of view `view`'s coarse batches in the coarse uniform buffer.
    pub(crate) fn coarse_base(view: usize) -> u32 {
        view as u32 * coarse_batches_a_view() * COARSE_BATCH_STRIDE
    }

    /// The byte offset of view `view`'s sensor uniforms.
    pub(crate) fn sensor_base(view: usize) -> u32 {
        view as u32 * SENSOR_STRIDE
    }

    /// Bytes a view's region of the readback buffer holds (a multiple of the copy alignment).
    pub(crate) fn view_readback_bytes(&self) -> u64 {
        (self.row_bytes.iter().sum::<u32>() * self.camera.resolution.height) as u64
    }

    /// The readback buffer, made again with room for `views` if it has less.
    pub(crate) fn readback_for(&self, device: &wgpu::Device, views: usize) -> wgpu::Buffer {
        let mut slot = self.readback.borrow_mut();
        if slot.1 < views {
            *slot = (
                readback_buffer(device, self.view_readback_bytes() * views as u64),
                views,
            );
        }
        slot.0.clone()
    }
}

/// Coarse batches one view may need.
fn coarse_batches_a_view() -> u32 {
    (MAX_SUBFRAMES as u32).div_ceil(shaders::COARSE_TILES)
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
        let pc = p.coarse(DVec2::ZERO);
        let t = self.textures(camera, surface, &luts);
        let views = VIEWS_A_SUBMISSION;
        let frame_uniforms = uniform_buffer(
            d,
            "frame uniforms, a view's slots: one a sub-frame and one for the surface outputs",
            RenderTarget::frame_base(views),
        );
        let sensor_uniforms = uniform_buffer(
            d,
            "sensor uniforms, a slot a view",
            RenderTarget::sensor_base(views),
        );
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let shadow_view = view(&t.shadow);
        let pinhole_view = view(&t.pinhole);
        let depth_view = view(&t.depth);
        let pinhole_instance_view = view(&t.pinhole_instance);
        let pinhole_range_view = view(&t.pinhole_range);
        let radiance_view = view(&t.radiance);
        let photosites_view = view(&t.photosites);
        let subpixel_view = view(&t.subpixel_lut);
        let vignette_view = view(&t.vignette);
        let centre_view = view(&t.centre_lut);
        use wgpu::BindingResource as R;
        let shadow_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow bind group"),
            layout: &self.shadow.layout,
            entries: &[entry(0, subframe_binding(&frame_uniforms))],
        });
        let frame_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame bind group"),
            layout: &self.scene.frame_layout,
            entries: &[
                entry(0, subframe_binding(&frame_uniforms)),
                entry(1, R::TextureView(&shadow_view)),
                entry(2, R::Sampler(&self.shadow_sampler)),
            ],
        });
        let distort_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("distort bind group"),
            layout: &self.lens.layout,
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
        let pinhole_vis_view = view(&t.pinhole_vis);
        let pinhole_uv_view = view(&t.pinhole_uv);
        let edge_mask_view = view(&t.edge_mask);
        let (shade_bind_group, shade_edge_bind_group) = self.shade_bind_groups([
            &pinhole_vis_view,
            &pinhole_range_view,
            &centre_view,
            &subpixel_view,
            &pinhole_uv_view,
            &edge_mask_view,
        ]);
        let coarse_view = view(&t.coarse);
        let (coarse_uniforms, coarse_bind_group) = self.coarse_bind_group(
            [&coarse_view, &centre_view, &subpixel_view],
            [&pinhole_view, &depth_view],
        );
        let glare_views = [view(&t.glare[0]), view(&t.glare[1])];
        let sensor_bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sensor bind group"),
            layout: &self.sensor.layout,
            entries: &[
                entry(0, R::TextureView(&radiance_view)),
                entry(1, sensor_binding(&sensor_uniforms)),
                entry(2, R::TextureView(&vignette_view)),
                entry(3, R::TextureView(&glare_views[0])),
                entry(4, R::Sampler(&self.linear_clamp)),
                entry(5, R::TextureView(&photosites_view)),
            ],
        });
        let glare_bind_groups = [&radiance_view, &glare_views[0], &glare_views[1]].map(|source| {
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("glare bind group"),
                layout: &self.glare.layout,
                entries: &[entry(0, R::TextureView(source))],
            })
        });
        let isp = self.isp_targets(w, h, &sensor_uniforms);
        let row_bytes = readback_rows(surface, w);
        let one_view = (row_bytes.iter().sum::<u32>() * h) as u64;
        let readback = std::cell::RefCell::new((readback_buffer(d, one_view), 1));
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
            coarse_depth_view: view(&t.coarse_depth),
            coarse_view,
            coarse_tile: (pc.width, pc.height),
            coarse_uniforms,
            coarse_bind_group,
            pinhole_range_view,
            depth_view,
            range_view: view(&t.range),
            instance_view: view(&t.instance),
            pinhole_instance_view,
            pinhole_vis_view,
            pinhole_uv_view,
            shade_bind_group,
            edge_mask_view,
            shade_edge_bind_group,
            instance: t.instance,
            radiance: t.radiance,
            photosites: t.photosites,
            photosites_view,
            output_view: view(&t.output),
            radiance_view,
            range: t.range,
            output: t.output,
            distort_bind_group,
            sensor_bind_group,
            glare_views,
            glare_bind_groups,
            isp,
            readback,
            row_bytes,
        })
    }

    /// A colour sensor's mosaic, its block means, the white-balance gains, and the bind groups
    /// of the passes that read them, for `w` x `h` pixels.
    fn isp_targets(&self, w: u32, h: u32, sensor_uniforms: &wgpu::Buffer) -> IspTargets {
        use wgpu::TextureUsages as U;
        let d = &self.device;
        let usage = U::RENDER_ATTACHMENT | U::TEXTURE_BINDING;
        let gb = shaders::GLARE_BLOCK;
        let view = |label, (w, h), format| {
            texture(d, label, w, h, format, usage).create_view(&Default::default())
        };
        // An RGGB quad of photosites a texel, one for each output pixel.
        let mosaic = view("colour mosaic", (w, h), MOSAIC_FORMAT);
        let raw_means = view(
            "mosaic block means",
            (w.div_ceil(gb), h.div_ceil(gb)),
            MEANS_FORMAT,
        );
        let awb = view("white-balance gains", (1, 1), MEANS_FORMAT);
        // (The white-balance pass writes the gains, so its unread third binding is the mosaic.)
        let groups =
            [(&mosaic, &awb), (&raw_means, &mosaic), (&mosaic, &awb)].map(|(source, gains)| {
                d.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("isp bind group"),
                    layout: &self.sensor.isp_layout,
                    entries: &[
                        entry(0, wgpu::BindingResource::TextureView(source)),
                        entry(1, sensor_binding(sensor_uniforms)),
                        entry(2, wgpu::BindingResource::TextureView(gains)),
                    ],
                })
            });
        IspTargets {
            mosaic,
            raw_means,
            awb,
            bind_groups: groups,
        }
    }

    /// The coarse resolve's batch uniforms (one slot a batch) and its group: the atlas, the
    /// centre and sub-pixel look-up tables, the batch's uniforms; the pinhole's radiance, its
    /// sampler and its depth (the reference that re-projected sub-frames are found in).
    fn coarse_bind_group(
        &self,
        [atlas, centre, subpixel]: [&wgpu::TextureView; 3],
        [pinhole, pinhole_depth]: [&wgpu::TextureView; 2],
    ) -> (wgpu::Buffer, wgpu::BindGroup) {
        let uniforms = uniform_buffer(
            &self.device,
            "coarse batch uniforms, a view's slots: one a batch",
            RenderTarget::coarse_base(VIEWS_A_SUBMISSION),
        );
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("coarse bind group"),
            layout: &self.lens.coarse_layout,
            entries: &[
                entry(0, wgpu::BindingResource::TextureView(atlas)),
                entry(1, wgpu::BindingResource::TextureView(centre)),
                entry(3, wgpu::BindingResource::TextureView(pinhole)),
                entry(4, wgpu::BindingResource::Sampler(&self.linear_clamp)),
                entry(5, wgpu::BindingResource::TextureView(pinhole_depth)),
                entry(6, wgpu::BindingResource::TextureView(subpixel)),
                entry(
                    2,
                    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &uniforms,
                        offset: 0,
                        size: wgpu::BufferSize::new(
                            std::mem::size_of::<CoarseBatchUniforms>() as u64
                        ),
                    }),
                ),
            ],
        });
        (uniforms, group)
    }

    /// The shading passes' target groups: the first pass's (visibility, range, centre and
    /// sub-pixel tables, texture coordinates) and the edge pass's (the same and the edge mask).
    fn shade_bind_groups(
        &self,
        [vis, range, centre, subpixel, uv, edge_mask]: [&wgpu::TextureView; 6],
    ) -> (wgpu::BindGroup, wgpu::BindGroup) {
        use wgpu::BindingResource as R;
        let entries = [
            entry(0, R::TextureView(vis)),
            entry(1, R::TextureView(range)),
            entry(2, R::TextureView(centre)),
            entry(3, R::TextureView(subpixel)),
            entry(4, R::Sampler(&self.nearest_clamp)),
            entry(5, R::TextureView(uv)),
            entry(6, R::TextureView(edge_mask)),
        ];
        let group = |label, layout, entries: &[wgpu::BindGroupEntry<'_>]| {
            self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout,
                entries,
            })
        };
        (
            group(
                "shade target bind group",
                &self.shade.target_layout,
                &entries[..6],
            ),
            group("shade edge bind group", &self.shade.edge_layout, &entries),
        )
    }

    /// The textures of one camera's target, the look-up tables uploaded.
    fn textures(&self, camera: &CameraModel, surface: SurfaceOutput, luts: &Luts) -> Textures {
        let d = &self.device;
        let (w, h) = (camera.resolution.width, camera.resolution.height);
        let p = luts.pinhole;
        let tex = |label: &str,
                   width: u32,
                   height: u32,
                   format: wgpu::TextureFormat,
                   usage: wgpu::TextureUsages| {
            texture(d, label, width, height, format, usage)
        };
        use wgpu::TextureUsages as U;
        let shadow = tex(
            "shadow map",
            SHADOW_MAP_TEXELS,
            SHADOW_MAP_TEXELS,
            DEPTH_FORMAT,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let pinhole = tex(
            "pinhole radiance",
            p.width,
            p.height,
            RADIANCE_FORMAT,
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
            tex("coarse atlas", w, h, format, usage)
        });
        let pinhole_range = tex(
            "pinhole range",
            p.width,
            p.height,
            surface.format(),
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let depth = tex(
            "pinhole depth",
            p.width,
            p.height,
            DEPTH_FORMAT,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let [radiance, photosites] = [
            ("radiance", RADIANCE_FORMAT),
            ("colour photosites", PHOTOSITES_FORMAT),
        ]
        .map(|(label, format)| {
            let usage = U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC;
            tex(label, w, h, format, usage)
        });
        let range = tex(
            "range",
            w,
            h,
            surface.format(),
            U::RENDER_ATTACHMENT | U::COPY_SRC,
        );
        let instance = tex(
            "instance ids",
            w,
            h,
            INSTANCE_FORMAT,
            U::RENDER_ATTACHMENT | U::COPY_SRC,
        );
        // The scene and visibility passes' integer targets.
        let [pinhole_instance, pinhole_vis, pinhole_uv] = [
            ("pinhole instance ids", INSTANCE_FORMAT),
            ("pinhole visibility buffer", VISIBILITY_FORMAT),
            ("pinhole texture coordinates", TEXTURE_COORDS_FORMAT),
        ]
        .map(|(label, format)| {
            tex(
                label,
                p.width,
                p.height,
                format,
                U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
            )
        });
        let edge_mask = tex(
            "edge mask",
            w,
            h,
            EDGE_MASK_FORMAT,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
        );
        let output = tex(
            "sensor output",
            w,
            h,
            OUTPUT_FORMAT,
            U::RENDER_ATTACHMENT | U::COPY_SRC,
        );
        let gb = shaders::GLARE_BLOCK;
        let glare = [0, 1].map(|_| {
            tex(
                "glare halo",
                w.div_ceil(gb),
                h.div_ceil(gb),
                RADIANCE_FORMAT,
                U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
            )
        });
        let (subpixel_lut, vignette, centre_lut) = self.upload_luts(luts, w, h);
        Textures {
            shadow,
            pinhole,
            coarse,
            coarse_depth,
            pinhole_range,
            depth,
            radiance,
            photosites,
            range,
            instance,
            pinhole_instance,
            pinhole_vis,
            pinhole_uv,
            edge_mask,
            output,
            glare,
            subpixel_lut,
            vignette,
            centre_lut,
        }
    }

    /// The lens's look-up tables as textures: sub-pixel positions, vignetting, pixel centres.
    fn upload_luts(
        &self,
        luts: &Luts,
        w: u32,
        h: u32,
    ) -> (wgpu::Texture, wgpu::Texture, wgpu::Texture) {
        use wgpu::TextureUsages as U;
        let d = &self.device;
        // A look-up table of `N` floats a texel (2 or 4).
        let upload_lut = |label: &str, width: u32, height: u32, data: &[f32]| {
            let channels = data.len() as u32 / (width * height);
            let format = if channels == 4 {
                wgpu::TextureFormat::Rgba32Float
            } else {
                wgpu::TextureFormat::Rg32Float
            };
            let t = texture(
                d,
                label,
                width,
                height,
                format,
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
        let vignette = texture(
            d,
            "vignetting",
            w,
            h,
            wgpu::TextureFormat::R32Float,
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
        let centre_lut = upload_lut("centre lut", w, h, bytemuck::cast_slice(&luts.centre));
        (subpixel_lut, vignette, centre_lut)
    }
}

/// One camera target's textures.
struct Textures {
    shadow: wgpu::Texture,
    pinhole: wgpu::Texture,
    coarse: wgpu::Texture,
    coarse_depth: wgpu::Texture,
    pinhole_range: wgpu::Texture,
    depth: wgpu::Texture,
    radiance: wgpu::Texture,
    photosites: wgpu::Texture,
    range: wgpu::Texture,
    instance: wgpu::Texture,
    pinhole_instance: wgpu::Texture,
    pinhole_vis: wgpu::Texture,
    pinhole_uv: wgpu::Texture,
    edge_mask: wgpu::Texture,
    output: wgpu::Texture,
    glare: [wgpu::Texture; 2],
    subpixel_lut: wgpu::Texture,
    vignette: wgpu::Texture,
    centre_lut: wgpu::Texture,
}

/// A 2-D texture of one level and one sample.
fn texture(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&crate::passes::texture_2d(
        label,
        (width, height),
        format,
        usage,
    ))
}

/// A uniform buffer of `size` bytes that the queue writes.
fn uniform_buffer(device: &wgpu::Device, label: &str, size: u32) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The sensor uniforms' binding (one view's slot, moved by the dynamic offset).
fn sensor_binding(buffer: &wgpu::Buffer) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: 0,
        size: wgpu::BufferSize::new(SENSOR_STRIDE as u64),
    })
}

/// Bytes a row, in a view's region of the readback buffer of a target `w` pixels wide, of the
/// 8-bit image, the surface output, the instance ids, the radiance and a colour sensor's
/// photosites (one after the other), each row aligned for the copy.
fn readback_rows(surface: SurfaceOutput, w: u32) -> [u32; 5] {
    let align = |b: u32| {
        b.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
    };
    let texel = surface.format().block_copy_size(None).unwrap_or(16);
    [
        align(w * 4),
        align(w * texel),
        align(w * 4),
        align(w * 8),
        align(w * 8),
    ]
}

/// A readback buffer of `bytes`.
fn readback_buffer(device: &wgpu::Device, bytes: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}
