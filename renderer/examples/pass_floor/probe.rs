//! The floor probe's plumbing: its do-nothing shaders, its targets, its passes and their timing.

use std::time::Instant;

use swarmcam_renderer::Gpu;

/// The probe's shaders: each writes a constant or reads the texels its pass would.
const SHADER: &str = include_str!("pass_floor.wgsl");

pub(crate) const F16: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
pub(crate) const R32F: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
pub(crate) const R32U: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
pub(crate) const RG32U: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;
pub(crate) const RGBA8: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub(crate) const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

pub(crate) struct Probe {
    device: wgpu::Device,
    queue: wgpu::Queue,
    module: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
}

/// A target texture and its view.
pub(crate) struct Tex {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    size: (u32, u32),
}

/// One pass: its pipeline, what it reads, what it writes, and the viewports it draws into.
pub(crate) struct Pass {
    pipeline: wgpu::RenderPipeline,
    group: wgpu::BindGroup,
    colour: Vec<Option<usize>>,
    depth: Option<usize>,
    /// The depth attachment is loaded (it holds an earlier pass's), not cleared; it is kept
    /// (a later pass loads it), not discarded.
    depth_load: bool,
    depth_store: bool,
    viewports: Vec<[u32; 4]>,
}

/// How a pass uses its depth: whether it loads the attachment (else clears it), whether it
/// keeps it for a later pass (else discards it), and its compare function.
pub(crate) type DepthUse = (bool, bool, wgpu::CompareFunction);

/// The scene pass's depth: cleared, nearer wins, discarded.
const DEPTH_CLEARED: DepthUse = (false, false, wgpu::CompareFunction::Less);

impl Probe {
    pub(crate) fn tex(&self, (w, h): (u32, u32), format: wgpu::TextureFormat) -> Tex {
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        Tex {
            texture,
            view,
            size: (w, h),
        }
    }

    pub(crate) fn pass(
        &self,
        texs: &[Tex],
        entry: &str,
        read: (usize, f32, u32),
        colour: &[Option<usize>],
        depth: Option<usize>,
        viewports: Vec<[u32; 4]>,
    ) -> Pass {
        let depth = depth.map(|d| (d, DEPTH_CLEARED));
        self.depth_pass(texs, entry, read, colour, depth, viewports)
    }

    /// [`Self::pass`], its depth attachment used as `depth` says.
    pub(crate) fn depth_pass(
        &self,
        texs: &[Tex],
        entry: &str,
        (read, scale, taps): (usize, f32, u32),
        colour: &[Option<usize>],
        depth: Option<(usize, DepthUse)>,
        viewports: Vec<[u32; 4]>,
    ) -> Pass {
        let targets: Vec<_> = colour
            .iter()
            .map(|c| c.map(|i| texs[i].texture.format().into()))
            .collect();
        let pipeline = self
            .device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(entry),
                layout: Some(&self.pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &self.module,
                    entry_point: Some("vs"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &self.module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("SCALE", scale as f64), ("TAPS", taps as f64)],
                        ..Default::default()
                    },
                    targets: &targets,
                }),
                primitive: Default::default(),
                depth_stencil: depth.map(|(_, (_, _, compare))| wgpu::DepthStencilState {
                    format: DEPTH,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            });
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&texs[read].view),
            }],
        });
        Pass {
            pipeline,
            group,
            colour: colour.to_vec(),
            depth: depth.map(|(d, _)| d),
            depth_load: depth.is_some_and(|(_, (load, _, _))| load),
            depth_store: depth.is_some_and(|(_, (_, store, _))| store),
            viewports,
        }
    }

    /// Mean milliseconds a frame of `passes`, then copies of `copies` and a readback, over
    /// `frames` after warm-up.
    pub(crate) fn time(&self, texs: &[Tex], passes: &[Pass], copies: &[usize], frames: u32) -> f64 {
        let row = |t: &Tex| {
            (t.size.0 * t.texture.format().block_copy_size(None).unwrap_or(4)).div_ceil(256) * 256
        };
        let bytes: u64 = copies
            .iter()
            .map(|&i| (row(&texs[i]) * texs[i].size.1) as u64)
            .sum();
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: bytes,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let frame = || {
            let mut enc = self.device.create_command_encoder(&Default::default());
            for p in passes {
                let colour: Vec<_> = p
                    .colour
                    .iter()
                    .map(|c| {
                        c.map(|i| wgpu::RenderPassColorAttachment {
                            view: &texs[i].view,
                            depth_slice: None,
                            resolve_target: None,
                            ops: wgpu::Operations {
                                load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                                store: wgpu::StoreOp::Store,
                            },
                        })
                    })
                    .collect();
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: None,
                    color_attachments: &colour,
                    depth_stencil_attachment: p.depth.map(|i| {
                        wgpu::RenderPassDepthStencilAttachment {
                            view: &texs[i].view,
                            depth_ops: Some(wgpu::Operations {
                                load: match p.depth_load {
                                    true => wgpu::LoadOp::Load,
                                    false => wgpu::LoadOp::Clear(1.0),
                                },
                                store: match p.depth_store {
                                    true => wgpu::StoreOp::Store,
                                    false => wgpu::StoreOp::Discard,
                                },
                            }),
                            stencil_ops: None,
                        }
                    }),
                    ..Default::default()
                });
                pass.set_pipeline(&p.pipeline);
                pass.set_bind_group(0, &p.group, &[]);
                for &[x, y, w, h] in &p.viewports {
                    pass.set_viewport(x as f32, y as f32, w as f32, h as f32, 0.0, 1.0);
                    pass.set_scissor_rect(x, y, w, h);
                    pass.draw(0..3, 0..1);
                }
            }
            let mut offset = 0;
            for &i in copies {
                let t = &texs[i];
                enc.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture: &t.texture,
                        mip_level: 0,
                        origin: wgpu::Origin3d::ZERO,
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer: &readback,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset,
                            bytes_per_row: Some(row(t)),
                            rows_per_image: Some(t.size.1),
                        },
                    },
                    wgpu::Extent3d {
                        width: t.size.0,
                        height: t.size.1,
                        depth_or_array_layers: 1,
                    },
                );
                offset += (row(t) * t.size.1) as u64;
            }
            self.queue.submit([enc.finish()]);
            let slice = readback.slice(..);
            slice.map_async(wgpu::MapMode::Read, |_| {});
            self.device
                .poll(wgpu::PollType::wait_indefinitely())
                .expect("poll");
            std::hint::black_box(slice.get_mapped_range().expect("mapped")[0]);
            readback.unmap();
        };
        for _ in 0..20 {
            frame();
        }
        let t = Instant::now();
        for _ in 0..frames {
            frame();
        }
        t.elapsed().as_secs_f64() * 1e3 / frames as f64
    }
}

impl Probe {
    /// A probe on `gpu` with the trivial shaders.
    pub(crate) fn new(gpu: &Gpu) -> Self {
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("floor"),
                source: wgpu::ShaderSource::Wgsl(SHADER.into()),
            });
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: None,
                entries: &[wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                }],
            });
        let pipeline_layout = gpu
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
        Probe {
            device: gpu.device.clone(),
            queue: gpu.queue.clone(),
            module,
            layout,
            pipeline_layout,
        }
    }
}
