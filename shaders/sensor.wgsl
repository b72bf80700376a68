// The first sensor stage: exposure (radiance to relative exposure), the sRGB transfer curve,
// and 8-bit quantisation (the Rgba8Unorm target rounds to the nearest code).

@group(0) @binding(0) var radiance: texture_2d<f32>;
@group(0) @binding(1) var<uniform> sensor: SensorParams;

struct SensorParams {
    // x: exposure, relative signal per cd/m^2 (1.0 is full scale).
    exposure: vec4<f32>,
}

fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_sensor(in: FullscreenOut) -> @location(0) vec4<f32> {
    let l = textureLoad(radiance, vec2<i32>(floor(in.position.xy)), 0).rgb;
    let signal = clamp(l * sensor.exposure.x, vec3<f32>(0.0), vec3<f32>(1.0));
    return vec4<f32>(srgb_encode(signal), 1.0);
}
