//! The sensor pass: the exposure's mean radiance, less the veiling glare's share and plus the
//! halo, to photo-electrons with vignetting and shot noise, the full-well clip, read noise,
//! gain, sRGB and 8-bit codes (`sensor.wgsl`; the model is `swarmcam-core::sensor`). A colour
//! sensor writes its Bayer mosaic instead and four more passes make the image: the mosaic's
//! block means, the grey-world white balance's gains, and the ISP (demosaicing, gains, colour
//! matrix, sRGB; `isp.wgsl`). Noise stages are pipeline constants, so a noise-free sensor
//! skips them.

use swarmcam_core::sensor::Sensor;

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
    pub(crate) _pad_0: u32,
    pub(crate) _pad_1: u32,
    pub(crate) response_r: [f32; 4],
    pub(crate) response_g: [f32; 4],
    pub(crate) response_b: [f32; 4],
    pub(crate) matrix_r: [f32; 4],
    pub(crate) matrix_g: [f32; 4],
    pub(crate) matrix_b: [f32; 4],
    pub(crate) awb_range: [f32; 2],
    pub(crate) awb_saturation: f32,
    pub(crate) _pad_2: f32,
}

/// Bytes between views' sensor uniforms (a multiple of the dynamic-offset alignment).
pub(crate) const SENSOR_STRIDE: u32 =
    (std::mem::size_of::<SensorUniforms>() as u32).div_ceil(256) * 256;

/// The sensor uniforms' entry: one view's slot, picked by a dynamic offset.
fn sensor_uniform_entry() -> wgpu::BindGroupLayoutEntry {
    let mut e = uniform_entry(1, wgpu::ShaderStages::FRAGMENT);
    e.ty = wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Uniform,
        has_dynamic_offset: true,
        min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<SensorUniforms>() as u64),
    };
    e
}

/// A row of three as a vec4.
fn row4(r: [f64; 3]) -> [f32; 4] {
    [r[0] as f32, r[1] as f32, r[2] as f32, 0.0]
}

/// The response rows (red, green, blue filter) of `sensor`'s colour filter array as the lens
/// passes take them (photosites.wgsl); zero for a sensor without one.
pub(crate) fn filter_rows(sensor: &Sensor) -> [[f32; 4]; 3] {
    sensor
        .colour
        .as_ref()
        .map_or([[0.0; 4]; 3], |c| c.response.map(row4))
}

impl SensorUniforms {
    /// The uniforms of `shot`'s sensor, exposure and seed.
    pub(crate) fn of(shot: &Shot) -> Self {
        let sensor = &shot.sensor;
        let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let (response, matrix, awb, saturation) =
            sensor
                .colour
                .as_ref()
                .map_or((identity, identity, [1.0, 1.0], 1.0), |c| {
                    (
                        c.response,
                        c.colour_matrix,
                        c.awb_gain_range,
                        c.awb_saturation,
                    )
                });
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
            _pad_0: 0,
            _pad_1: 0,
            response_r: row4(response[0]),
            response_g: row4(response[1]),
            response_b: row4(response[2]),
            matrix_r: row4(matrix[0]),
            matrix_g: row4(matrix[1]),
            matrix_b: row4(matrix[2]),
            awb_range: awb.map(|v| v as f32),
            awb_saturation: saturation as f32,
            _pad_2: 0.0,
        }
    }
}

/// The index into the sensor's pipelines: with output noise (the official simulator's), and
/// with the sensor's own shot or read noise.
fn variant(output_noise: bool, sensor_noise: bool) -> usize {
    usize::from(output_noise) + 2 * usize::from(sensor_noise)
}

/// The mosaic of a colour sensor: an RGGB quad of photosites a texel (one for each output
/// pixel), each the ADC's fraction of full scale.
pub(crate) const MOSAIC_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// The mosaic's block means and the white balance's gains.
pub(crate) const MEANS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The sensor pass's layouts and pipelines.
pub(crate) struct SensorPass {
    /// Its bind group: the lens image's radiance, the sensor uniforms, the vignetting, the
    /// halo and its sampler, a colour sensor's photosites.
    pub(crate) layout: wgpu::BindGroupLayout,
    /// By [`variant`].
    pipelines: [wgpu::RenderPipeline; 4],
    /// A colour sensor's mosaic, without and with its noise.
    mosaic: [wgpu::RenderPipeline; 2],
    /// The ISP's bind groups: a source texture, the sensor uniforms, the gains.
    pub(crate) isp_layout: wgpu::BindGroupLayout,
    /// The mosaic's block means, the frame's white-balance gains.
    raw_means: wgpu::RenderPipeline,
    awb: wgpu::RenderPipeline,
    /// The ISP to 8-bit codes, without and with output noise.
    isp: [wgpu::RenderPipeline; 2],
}

impl SensorPass {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let layout = bind_group_layout(
            device,
            "sensor layout",
            &[
                texture_entry(0, FLOAT, D2),
                sensor_uniform_entry(),
                texture_entry(2, UNFILTERABLE, D2),
                texture_entry(3, FLOAT, D2),
                sampler_entry(4, wgpu::SamplerBindingType::Filtering),
                texture_entry(5, UNFILTERABLE, D2),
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
        let mosaic = [false, true].map(|noise| {
            fullscreen_pipeline(
                device,
                "mosaic pipeline",
                &module,
                "fs_mosaic",
                &layout,
                &[Some(MOSAIC_FORMAT.into())],
                &[("SENSOR_NOISE", flag(noise))],
            )
        });
        let isp_layout = bind_group_layout(
            device,
            "isp layout",
            &[
                texture_entry(0, UNFILTERABLE, D2),
                sensor_uniform_entry(),
                texture_entry(2, UNFILTERABLE, D2),
            ],
        );
        let isp_module = shader_module(device, "isp.wgsl", shaders::isp());
        let isp_pipeline = |entry: &str, format: wgpu::TextureFormat, noise: bool| {
            fullscreen_pipeline(
                device,
                "isp pipeline",
                &isp_module,
                entry,
                &isp_layout,
                &[Some(format.into())],
                &[("OUTPUT_NOISE", flag(noise))],
            )
        };
        SensorPass {
            layout,
            pipelines,
            mosaic,
            raw_means: isp_pipeline("fs_raw_means", MEANS_FORMAT, false),
            awb: isp_pipeline("fs_awb", MEANS_FORMAT, false),
            isp: [false, true].map(|noise| isp_pipeline("fs_isp", OUTPUT_FORMAT, noise)),
            isp_layout,
        }
    }

    /// Writes `shot`'s sensor uniforms into view `view`'s slot; the pass that reads them is
    /// recorded by [`Self::record`].
    pub(crate) fn write_uniforms(
        &self,
        queue: &wgpu::Queue,
        target: &RenderTarget,
        view: usize,
        shot: &Shot,
    ) {
        queue.write_buffer(
            &target.sensor_uniforms,
            RenderTarget::sensor_base(view) as u64,
            bytemuck::bytes_of(&SensorUniforms::of(shot)),
        );
    }

    /// The lens image to 8-bit codes with `shot`'s sensor (its uniforms view `view`'s).
    pub(crate) fn record(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        view: usize,
        shot: &Shot,
    ) {
        let at = RenderTarget::sensor_base(view);
        let sensor = &shot.sensor;
        let sensor_noise = sensor.shot_noise || sensor.read_noise_e > 0.0;
        let output_noise = sensor.output_noise_stddev > 0.0;
        if sensor.colour.is_some() {
            self.record_colour(enc, target, at, [sensor_noise, output_noise]);
            return;
        }
        let v = variant(output_noise, sensor_noise);
        fullscreen_draw(
            enc,
            "sensor pass",
            &[attachment(
                &target.output_view,
                wgpu::LoadOp::Clear(wgpu::Color::BLACK),
            )],
            &self.pipelines[v],
            &target.sensor_bind_group,
            &[at],
        );
    }

    /// A colour sensor: its mosaic, the white balance's two reductions, the ISP (its uniforms
    /// at `at`).
    fn record_colour(
        &self,
        enc: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        at: u32,
        [sensor_noise, output_noise]: [bool; 2],
    ) {
        let clear = wgpu::LoadOp::Clear(wgpu::Color::BLACK);
        let isp = &target.isp;
        let [means_group, awb_group, isp_group] = &isp.bind_groups;
        let steps = [
            (
                "mosaic pass",
                &isp.mosaic,
                &self.mosaic[usize::from(sensor_noise)],
                &target.sensor_bind_group,
            ),
            (
                "raw means pass",
                &isp.raw_means,
                &self.raw_means,
                means_group,
            ),
            ("white balance pass", &isp.awb, &self.awb, awb_group),
            (
                "isp pass",
                &target.output_view,
                &self.isp[usize::from(output_noise)],
                isp_group,
            ),
        ];
        for (label, view, pipeline, group) in steps {
            fullscreen_draw(
                enc,
                label,
                &[attachment(view, clear)],
                pipeline,
                group,
                &[at],
            );
        }
    }
}
