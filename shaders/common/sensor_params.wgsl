// Shared by sensor.wgsl and isp.wgsl: the sensor's parameters, the sRGB curve and the
// counter-based random numbers.

struct SensorParams {
    // Photo-electrons per cd/m^2 on axis for this exposure.
    electrons_per_nit: f32,
    // Full well, electrons (the ADC's full scale at unit gain).
    full_well_e: f32,
    // Read noise, electrons RMS.
    read_noise_e: f32,
    // Analogue gain.
    gain: f32,
    // Additive output noise, fraction of the code range.
    output_noise: f32,
    // 1 for photon shot noise.
    shot_noise: u32,
    // 1 for natural cos^4 vignetting.
    vignetting: u32,
    // The lens's veiling-glare fraction.
    veiling_glare: f32,
    // The frame's seed, low and high words.
    seed_lo: u32,
    seed_hi: u32,
    // The colour sensor's photosites: the R, G and B photosites' response to linear sRGB light
    // (xyz; the green one's to white is 1).
    response_r: vec4<f32>,
    response_g: vec4<f32>,
    response_b: vec4<f32>,
    // Its ISP's colour matrix, white-balanced camera RGB to linear sRGB, by rows (xyz).
    matrix_r: vec4<f32>,
    matrix_g: vec4<f32>,
    matrix_b: vec4<f32>,
    // The auto white balance's range of gains, relative to green.
    awb_range: vec2<f32>,
    // Quads with a photosite at or above this fraction of full scale are left out of it.
    awb_saturation: f32,
}

fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// PCG hash (Jarzynski and Olano, "Hash Functions for GPU Rendering", 2020).
fn pcg(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// Uniform in (0, 1].
fn uniform01(state: ptr<function, u32>) -> f32 {
    *state = pcg(*state);
    return (f32(*state >> 8u) + 1.0) / 16777216.0;
}

// Two independent standard normals: Box-Muller, both outputs.
fn gaussian2(state: ptr<function, u32>) -> vec2<f32> {
    let u1 = uniform01(state);
    let u2 = uniform01(state);
    let a = 6.28318531 * u2;
    return sqrt(-2.0 * log(u1)) * vec2<f32>(cos(a), sin(a));
}

