//! The veiling-glare pass: the lens's halo, in three full-screen passes at one texel a
//! [`shaders::GLARE_BLOCK`] square: block means of the radiance, then a wide Gaussian across
//! and down (`glare.wgsl`).

use crate::renderer::RenderTarget;
use crate::shaders;

use super::{
    attachment, bind_group_layout, fullscreen_draw, fullscreen_pipeline, shader_module,
    texture_entry, D2, RADIANCE_FORMAT, UNFILTERABLE,
};

/// The glare pass's layout and pipelines.
pub(crate) struct GlarePass {
    /// Each of its passes' bind group: the texture it reads.
    pub(crate) layout: wgpu::BindGroupLayout,
    /// Block means, horizontal and vertical blur.
    pipelines: [wgpu::RenderPipeline; 3],
}

impl GlarePass {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let layout = bind_group_layout(
            device,
            "glare layout",
            &[texture_entry(0, UNFILTERABLE, D2)],
        );
        let module = shader_module(device, "glare.wgsl", shaders::glare());
        let pipelines = ["fs_glare_down", "fs_glare_h", "fs_glare_v"].map(|entry| {
            fullscreen_pipeline(
                device,
                "glare pipeline",
                &module,
                entry,
                &layout,
                &[Some(RADIANCE_FORMAT.into())],
                &[],
            )
        });
        GlarePass { layout, pipelines }
    }

    /// The halo of the lens image's radiance: radiance to A (block means), A to B (across), B
    /// to A (down).
    pub(crate) fn record(&self, enc: &mut wgpu::CommandEncoder, target: &RenderTarget) {
        let writes = [0, 1, 0];
        for (i, (pipeline, group)) in self
            .pipelines
            .iter()
            .zip(&target.glare_bind_groups)
            .enumerate()
        {
            fullscreen_draw(
                enc,
                "glare pass",
                &[attachment(
                    &target.glare_views[writes[i]],
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                )],
                pipeline,
                group,
                &[],
            );
        }
    }
}
