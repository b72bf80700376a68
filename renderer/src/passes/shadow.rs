//! The shadow pass: the sun's orthographic depth map of everything that casts a shadow worth
//! drawing, redrawn only when the scene or the rover's shadow cell changes.

use crate::assets::MODELS;
use crate::gpu_scene::GpuScene;
use crate::renderer::RenderTarget;
use crate::shaders;

use super::scene::{depth_less, vertex_layouts, GpuPrimitive};
use super::{
    bind_group_layout, draw_model, pipeline_layout, shader_module, subframe_uniform_entry,
};

/// The shadow pass's layout and pipeline.
pub(crate) struct ShadowPass {
    /// Its bind group: the sub-frame uniforms (the sun's view).
    pub(crate) layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
}

impl ShadowPass {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let layout = bind_group_layout(
            device,
            "shadow layout",
            &[subframe_uniform_entry(wgpu::ShaderStages::VERTEX)],
        );
        let module = shader_module(device, "shadow.wgsl", shaders::shadow());
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("shadow pipeline"),
            layout: Some(&pipeline_layout(
                device,
                "shadow pipeline layout",
                &[Some(&layout)],
            )),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_shadow"),
                compilation_options: Default::default(),
                buffers: &vertex_layouts(),
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: depth_less(wgpu::DepthBiasState {
                constant: 2,
                slope_scale: 2.0,
                clamp: 0.0,
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        ShadowPass { layout, pipeline }
    }

    /// Draws the shadow map of `scene` with the sub-frame uniforms at `offset`, unless the
    /// target already holds the one of `key` (scene id and shadow cell; `None`: no sun).
    pub(crate) fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        models: &[Vec<GpuPrimitive>],
        scene: &GpuScene,
        key: Option<(u64, i64, i64)>,
        offset: u32,
    ) {
        if key.is_none() || target.shadow_key.get() == key {
            return;
        }
        let mut pass = super::depth_only_pass(enc, "shadow pass", &target.shadow_view, 1.0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &target.shadow_bind_group, &[offset]);
        for (m, name) in MODELS.iter().enumerate() {
            // Flat things on the ground cast no shadow worth a pass.
            if matches!(*name, "ground" | "home_plate" | "home_tag") {
                continue;
            }
            draw_model(&mut pass, models, scene, m, None);
        }
        drop(pass);
        target.shadow_key.set(key);
    }
}
