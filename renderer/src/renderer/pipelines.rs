//! The scene pass's pipelines, each built the first time a frame needs it: one a pass (the
//! scene at the fine pinhole with either surface output, the coarse sub-frames, the surface
//! outputs alone), lighting (the sun up or not, the polariser or not) and material (tag or
//! base-coloured). What they switch is a pipeline constant of scene.wgsl, not a uniform,
//! because llvmpipe runs both sides of a uniform branch: a uniform that turned the sun's terms
//! off, or picked the tag texture over the base one, still cost every fragment both.

use std::sync::OnceLock;

use super::*;

/// A scene pass's pipelines by material: `[0]` for a base-coloured (textured) one, `[1]` for a
/// tag (the shader's `TAG`).
pub(super) type Materials = [wgpu::RenderPipeline; 2];

/// Which scene pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ScenePass {
    /// Shaded, at the fine pinhole, with the target's surface output.
    Fine(SurfaceOutput),
    /// Shaded, radiance only, into the coarse sub-frames' atlas.
    Coarse,
    /// The surface outputs alone, unshaded (lighting plays no part).
    Surface(SurfaceOutput),
}

impl ScenePass {
    const COUNT: usize = 5;

    fn index(self) -> usize {
        match self {
            ScenePass::Fine(s) => s.index(),
            ScenePass::Coarse => 2,
            ScenePass::Surface(s) => 3 + s.index(),
        }
    }
}

/// The lighting a scene pipeline is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Lighting {
    /// The sun is up (frame.sun.w > 0): its direct light, shadow and glint (`SUN`).
    pub sun: bool,
    /// A polariser in front of the lens (`POLARIZED`).
    pub polarized: bool,
}

impl Lighting {
    fn index(self) -> usize {
        usize::from(self.sun) + 2 * usize::from(self.polarized)
    }
}

const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 8] = wgpu::vertex_attr_array![
    3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4,
    7 => Float32x4, 8 => Float32x4, 9 => Float32x4, 10 => Float32x4
];

/// The models' vertex buffers: vertices, then instances.
pub(super) fn vertex_layouts() -> [Option<wgpu::VertexBufferLayout<'static>>; 2] {
    [
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &VERTEX_ATTRIBUTES,
        }),
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Instance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &INSTANCE_ATTRIBUTES,
        }),
    ]
}

/// The models' depth test: the nearest wins.
pub(super) fn depth_less(bias: wgpu::DepthBiasState) -> Option<wgpu::DepthStencilState> {
    Some(wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Less),
        stencil: Default::default(),
        bias,
    })
}

/// A pipeline constant's value for a flag.
pub(super) fn flag(on: bool) -> f64 {
    if on {
        1.0
    } else {
        0.0
    }
}

/// The scene pipelines, built on first use.
pub(super) struct ScenePipelines {
    device: wgpu::Device,
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    built: [[OnceLock<Materials>; 4]; ScenePass::COUNT],
}

impl ScenePipelines {
    pub(super) fn new(
        device: &wgpu::Device,
        module: wgpu::ShaderModule,
        layout: wgpu::PipelineLayout,
    ) -> Self {
        ScenePipelines {
            device: device.clone(),
            module,
            layout,
            built: Default::default(),
        }
    }

    /// The pipelines (by material) of `pass` with `lighting`.
    pub(super) fn get(&self, pass: ScenePass, lighting: Lighting) -> &Materials {
        // The surface outputs take no light: one set serves every lighting.
        let l = match pass {
            ScenePass::Surface(_) => 0,
            _ => lighting.index(),
        };
        self.built[pass.index()][l].get_or_init(|| self.build(pass, lighting))
    }

    fn build(&self, pass: ScenePass, lighting: Lighting) -> Materials {
        let (entry, targets, coarse): (_, [Option<wgpu::ColorTargetState>; 3], _) = match pass {
            ScenePass::Fine(s) => (
                "fs_scene",
                [
                    Some(RADIANCE_FORMAT.into()),
                    Some(s.format().into()),
                    Some(INSTANCE_FORMAT.into()),
                ],
                false,
            ),
            ScenePass::Coarse => ("fs_scene", [Some(RADIANCE_FORMAT.into()), None, None], true),
            ScenePass::Surface(s) => (
                "fs_surface",
                [None, Some(s.format().into()), Some(INSTANCE_FORMAT.into())],
                false,
            ),
        };
        let buffers = vertex_layouts();
        [false, true].map(|tag| {
            let constants = [
                ("COARSE", flag(coarse)),
                ("TAG", flag(tag)),
                ("SUN", flag(lighting.sun)),
                ("POLARIZED", flag(lighting.polarized)),
            ];
            self.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("scene pipeline"),
                    layout: Some(&self.layout),
                    vertex: wgpu::VertexState {
                        module: &self.module,
                        entry_point: Some("vs_scene"),
                        compilation_options: Default::default(),
                        buffers: &buffers,
                    },
                    primitive: wgpu::PrimitiveState::default(),
                    depth_stencil: depth_less(Default::default()),
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &self.module,
                        entry_point: Some(entry),
                        compilation_options: wgpu::PipelineCompilationOptions {
                            constants: &constants,
                            ..Default::default()
                        },
                        targets: &targets,
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        })
    }
}
