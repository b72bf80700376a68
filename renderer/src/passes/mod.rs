//! The passes of a frame, one type each: [`shadow`] (the sun's depth map), [`scene`] (the
//! models' radiance and surface outputs through the pinhole), [`lens`] (the warp through the
//! distortion, and the coarse sub-frames' resolve), [`glare`] (the lens's halo), [`sensor`]
//! (radiance to 8-bit codes) and [`readback`] (to the host); where the device has the
//! primitive index, the scene pass's visibility variant and [`shade`] (its surfaces shaded once
//! per output pixel, through the lens) take the place of the shaded scene and lens passes. Each is built once from a device
//! (`new`: its bind group layouts and pipelines) and records its work into a frame's command
//! encoder (`record`); `Renderer::render_shot` is the list of them. What this module holds is
//! what several passes share: formats, the per-sub-frame uniforms, and pipeline helpers.

pub(crate) mod glare;
pub(crate) mod lens;
pub(crate) mod readback;
pub(crate) mod scene;
pub(crate) mod sensor;
pub(crate) mod shade;
pub(crate) mod shadow;

use crate::gpu_scene::GpuScene;

/// Linear radiance (cd/m^2) through the pinhole and the lens.
pub(crate) const RADIANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// A colour sensor's photosites behind each output pixel (photosites.wgsl): the light of each
/// of its RGGB quad through its filter, summed over the sub-frames as the radiance is.
pub(crate) const PHOTOSITES_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Depth of the scene and shadow passes.
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The sensor's 8-bit codes.
pub(crate) const OUTPUT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Instance ids: (model + 1) << 24 | object index, 0 for nothing.
pub(crate) const INSTANCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

/// Bytes between sub-frames' uniforms in the frame uniform buffer (the dynamic-offset
/// alignment).
pub(crate) const FRAME_UNIFORM_STRIDE: u32 = 512;

/// One sub-frame's uniforms (frame.wgsl's `FrameUniforms`, which says what each field means),
/// shared by the shadow, scene and lens passes.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct FrameUniforms {
    pub(crate) clip_from_world: [[f32; 4]; 4],
    pub(crate) sun_clip_from_world: [[f32; 4]; 4],
    pub(crate) sun_direction: [f32; 3],
    pub(crate) sun_lux: f32,
    pub(crate) lens_world: [f32; 3],
    pub(crate) sky_lux: f32,
    pub(crate) background: [f32; 3],
    pub(crate) sun_shadows: u32,
    pub(crate) ground_bounce_lux: f32,
    pub(crate) slice_start_s: f32,
    pub(crate) slice_end_s: f32,
    pub(crate) exposure_s: f32,
    pub(crate) readout_s: f32,
    pub(crate) pinhole_focal_px: f32,
    pub(crate) pinhole_cx: f32,
    pub(crate) pinhole_cy: f32,
    pub(crate) camera_x: [f32; 3],
    pub(crate) _pad_x: f32,
    pub(crate) camera_y: [f32; 3],
    pub(crate) _pad_y: f32,
    pub(crate) camera_z: [f32; 3],
    pub(crate) _pad_z: f32,
    pub(crate) sun_rgb: [f32; 3],
    pub(crate) _pad_sun: f32,
    pub(crate) sky_rgb: [f32; 3],
    pub(crate) _pad_sky: f32,
    pub(crate) bounce_rgb: [f32; 3],
    pub(crate) _pad_bounce: f32,
    pub(crate) photosite_r: [f32; 4],
    pub(crate) photosite_g: [f32; 4],
    pub(crate) photosite_b: [f32; 4],
}

/// The byte offset of sub-frame slot `k` in the frame uniform buffer.
pub(crate) fn subframe_offset(k: usize) -> u32 {
    (k as u32) * FRAME_UNIFORM_STRIDE
}

pub(crate) fn uniform_entry(binding: u32, vis: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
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
pub(crate) fn subframe_uniform_entry(vis: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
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

pub(crate) fn texture_entry(
    binding: u32,
    sample_type: wgpu::TextureSampleType,
    dim: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: dim,
            multisampled: false,
        },
        count: None,
    }
}

/// The sub-frame uniforms' binding (one slot, moved by the dynamic offset).
pub(crate) fn subframe_binding(buffer: &wgpu::Buffer) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: 0,
        size: wgpu::BufferSize::new(std::mem::size_of::<FrameUniforms>() as u64),
    })
}

pub(crate) fn entry(binding: u32, resource: wgpu::BindingResource<'_>) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource }
}

pub(crate) fn sampler_entry(
    binding: u32,
    ty: wgpu::SamplerBindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(ty),
        count: None,
    }
}

pub(crate) const FLOAT: wgpu::TextureSampleType =
    wgpu::TextureSampleType::Float { filterable: true };
pub(crate) const UNFILTERABLE: wgpu::TextureSampleType =
    wgpu::TextureSampleType::Float { filterable: false };
pub(crate) const D2: wgpu::TextureViewDimension = wgpu::TextureViewDimension::D2;

/// A 2-D texture of one level and one sample.
pub(crate) fn texture_2d<'a>(
    label: &'a str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureDescriptor<'a> {
    wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    }
}

/// A bind group layout.
pub(crate) fn bind_group_layout(
    device: &wgpu::Device,
    label: &str,
    entries: &[wgpu::BindGroupLayoutEntry],
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries,
    })
}

/// A WGSL module.
pub(crate) fn shader_module(device: &wgpu::Device, label: &str, src: String) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    })
}

/// A pipeline layout of `groups`.
pub(crate) fn pipeline_layout(
    device: &wgpu::Device,
    label: &str,
    groups: &[Option<&wgpu::BindGroupLayout>],
) -> wgpu::PipelineLayout {
    device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: groups,
        immediate_size: 0,
    })
}

/// A pipeline constant's value for a flag.
pub(crate) fn flag(on: bool) -> f64 {
    if on {
        1.0
    } else {
        0.0
    }
}

/// A full-screen pass's pipeline (`vs_fullscreen` and the fragment stage `entry` of `module`),
/// with the fragment stage's pipeline constants.
pub(crate) fn fullscreen_pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    entry: &str,
    bgl: &wgpu::BindGroupLayout,
    targets: &[Option<wgpu::ColorTargetState>],
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    let layout = pipeline_layout(device, label, &[Some(bgl)]);
    fullscreen_pipeline_with(device, label, module, entry, &layout, targets, constants)
}

/// [`fullscreen_pipeline`] with a pipeline layout of several groups.
pub(crate) fn fullscreen_pipeline_with(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    entry: &str,
    layout: &wgpu::PipelineLayout,
    targets: &[Option<wgpu::ColorTargetState>],
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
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
}

/// Sub-frames add their share of radiance (weighted in the shader by the overlap of their slice
/// of time with each row's exposure).
pub(crate) const ADD_SHARE: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent::REPLACE,
};

/// A colour attachment that is stored, loaded as `load`.
pub(crate) fn attachment(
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

/// Cleared to black on the first of several passes into the same target, else loaded.
pub(crate) fn clear_first(first: bool) -> wgpu::LoadOp<wgpu::Color> {
    if first {
        wgpu::LoadOp::Clear(wgpu::Color::BLACK)
    } else {
        wgpu::LoadOp::Load
    }
}

/// A pass that writes depth alone into `view`, cleared to `clear` first, and keeps it.
pub(crate) fn depth_only_pass<'e>(
    enc: &'e mut wgpu::CommandEncoder,
    label: &str,
    view: &wgpu::TextureView,
    clear: f32,
) -> wgpu::RenderPass<'e> {
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(clear),
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        ..Default::default()
    })
}

/// The photosites' target's load op: cleared to zero in all four channels (the blue photosite
/// is the fourth) by the first sub-frame, loaded by the others.
pub(crate) fn clear_photosites_first(first: bool) -> wgpu::LoadOp<wgpu::Color> {
    if first {
        wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
    } else {
        wgpu::LoadOp::Load
    }
}

/// One full-screen draw into `targets` with `pipeline` and `group` (at `offsets`).
pub(crate) fn fullscreen_draw(
    enc: &mut wgpu::CommandEncoder,
    label: &str,
    targets: &[Option<wgpu::RenderPassColorAttachment<'_>>],
    pipeline: &wgpu::RenderPipeline,
    group: &wgpu::BindGroup,
    offsets: &[u32],
) {
    let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: targets,
        ..Default::default()
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, group, offsets);
    pass.draw(0..3, 0..1);
}

/// Draws model `m`'s instances of `scene`; with `materials`, each primitive with its
/// material's pipeline and bind group (else with the pipeline the pass has set, untextured).
pub(crate) fn draw_model(
    pass: &mut wgpu::RenderPass<'_>,
    models: &[Vec<scene::GpuPrimitive>],
    scene: &GpuScene,
    m: usize,
    materials: Option<&scene::Materials>,
) {
    let (Some(instances), count) = &scene.instances[m] else {
        return;
    };
    for (i, prim) in models[m].iter().enumerate() {
        if let Some(pipelines) = materials {
            pass.set_pipeline(&pipelines[usize::from(prim.tag)]);
            let material = scene.material_of(m, i).unwrap_or(&prim.material);
            pass.set_bind_group(2, material, &[]);
        }
        pass.set_vertex_buffer(0, prim.vertices.slice(..));
        pass.set_vertex_buffer(1, instances.slice(..));
        pass.set_index_buffer(prim.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..prim.index_count, 0, 0..*count);
    }
}

#[cfg(test)]
mod uniform_layout_tests {
    //! Every uniform struct's WGSL layout, as naga lays it out, against its Rust twin: the same
    //! members in the same order, at the same offsets, of the same sizes, and the same total size.
    use super::lens::{CoarseBatchUniforms, CoarseTileUniforms, TileRectsUniforms};
    use super::scene::MaterialUniforms;
    use super::sensor::SensorUniforms;
    use super::FrameUniforms;
    use crate::shaders;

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
                pinhole_focal_px,
                pinhole_cx,
                pinhole_cy,
                camera_x,
                _pad_x,
                camera_y,
                _pad_y,
                camera_z,
                _pad_z,
                sun_rgb,
                _pad_sun,
                sky_rgb,
                _pad_sky,
                bounce_rgb,
                _pad_bounce,
                photosite_r,
                photosite_g,
                photosite_b,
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
                slot,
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
                _pad_0,
                _pad_1,
                response_r,
                response_g,
                response_b,
                matrix_r,
                matrix_g,
                matrix_b,
                awb_range,
                awb_saturation,
                _pad_2,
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
                _pad_size,
                photosite_r,
                photosite_g,
                photosite_b,
                drawn_tiles,
                rect_tiles,
                _pad,
                tiles,
                rects,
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
                from_reference,
            }),
        );
        check(
            "coarse",
            &coarse,
            "TileRects",
            rust_fields!(TileRectsUniforms {
                edge_px,
                _pad,
                drawn,
            }),
        );
    }
}
