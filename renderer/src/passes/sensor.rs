//! The sensor pass: the exposure's mean radiance, less the veiling glare's share and plus the
//! halo, to photo-electrons with vignetting and shot noise, the full-well clip, read noise,
//! gain, sRGB and 8-bit codes (`sensor.wgsl`; the model is `swarmcam-core::sensor`). Its noise
//! stages are pipeline constants, so a noise-free sensor skips them.

use crate::renderer::{RenderTarget, Shot};
use crate::shaders;

use super::{
    attachment, bind_group_layout, flag, fullscreen_draw, fullscreen_pipeline, sampler_entry,
    shader_module, texture_entry, uniform_entry, D2, FLOAT, OUTPUT_FORMAT, UNFILTERABLE,
};

/// The sensor's parameters for one frame (sensor.wgsl's `SensorParams`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct SensorUniforms {
    pub(crate) electrons_per_nit: f32,
    pub(crate) full_well_e: f32,
    pub(crate) read_noise_e: f32,
    pub(crate) gain: f32,
    pub(crate) output_noise: f32,
    pub(crate) shot_noise: u32,
    pub(crate) vignetting: u32,
    pub(crate) veiling_glare: f32,
    pub(crate) seed_lo: u32,
    pub(crate) seed_hi: u32,
}

impl SensorUniforms {
    /// The uniforms of `shot`'s sensor, exposure and seed.
    pub(crate) fn of(shot: &Shot) -> Self {
        let sensor = &shot.sensor;
        SensorUniforms {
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
        }
    }
}

/// The index into the sensor's pipelines: with output noise (the official simulator's), and
/// with the sensor's own shot or read noise.
fn variant(output_noise: bool, sensor_noise: bool) -> usize {
    usize::from(output_noise) + 2 * usize::from(sensor_noise)
}

/// The sensor pass's layout and pipelines.
pub(crate) struct SensorPass {
    /// Its bind group: the lens image's radiance, the sensor uniforms, the vignetting, the
    /// halo and its sampler.
    pub(crate) layout: wgpu::BindGroupLayout,
    /// By [`variant`].
    pipelines: [wgpu::RenderPipeline; 4],
}

impl SensorPass {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let layout = bind_group_layout(
            device,
            "sensor layout",
            &[
                texture_entry(0, UNFILTERABLE, D2),
                uniform_entry(1, wgpu::ShaderStages::FRAGMENT),
                texture_entry(2, UNFILTERABLE, D2),
                texture_entry(3, FLOAT, D2),
                sampler_entry(4, wgpu::SamplerBindingType::Filtering),
            ],
        );
        let module = shader_module(device, "sensor.wgsl", shaders::sensor());
        let pipelines = [0, 1, 2, 3].map(|v: usize| {
            let constants = [
                ("OUTPUT_NOISE", flag(v & 1 == 1)),
                ("SENSOR_NOISE", flag(v & 2 == 2)),
            ];
            fullscreen_pipeline(
                device,
                "sensor pipeline",
                &module,
                "fs_sensor",
                &layout,
                &[Some(OUTPUT_FORMAT.into())],
                &constants,
            )
        });
        SensorPass { layout, pipelines }
    }

    /// Writes `shot`'s sensor uniforms; the pass that reads them is recorded by [`Self::record`].
    pub(crate) fn write_uniforms(&self, queue: &wgpu::Queue, target: &RenderTarget, shot: &Shot) {
        queue.write_buffer(
            &target.sensor_uniforms,
            0,
            bytemuck::bytes_of(&SensorUniforms::of(shot)),
        );
    }

    /// The lens image to 8-bit codes with `shot`'s sensor.
    pub(crate) fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        shot: &Shot,
    ) {
        let sensor = &shot.sensor;
        let v = variant(
            sensor.output_noise_stddev > 0.0,
            sensor.shot_noise || sensor.read_noise_e > 0.0,
        );
        fullscreen_draw(
            enc,
            "sensor pass",
            &[attachment(
                &target.output_view,
                wgpu::LoadOp::Clear(wgpu::Color::BLACK),
            )],
            &self.pipelines[v],
            &target.sensor_bind_group,
            &[],
        );
    }
}
