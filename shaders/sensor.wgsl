// The sensor: radiance (cd/m^2, averaged over the shutter's sub-frames), less the fraction the
// lens scatters into its veiling-glare halo and plus the halo, to photo-electrons
// (with natural vignetting and photon shot noise), the full-well clip, read noise, gain, the
// ADC's full scale, the sRGB transfer curve, additive output noise (the official simulator's,
// on the finished image), and 8-bit quantisation
// (the Rgba8Unorm target rounds to the nearest code). A zero parameter turns its stage off.
// Randomness comes from a counter-based hash of (seed, pixel, channel): the same seed gives the
// same image.

@group(0) @binding(0) var radiance: texture_2d<f32>;
@group(0) @binding(1) var<uniform> sensor: SensorParams;
// cos^4 of each pixel's off-axis angle.
@group(0) @binding(2) var vignette: texture_2d<f32>;
// The lens's veiling-glare halo (glare.wgsl), one texel a block of pixels.
@group(0) @binding(3) var glare: texture_2d<f32>;
@group(0) @binding(4) var glare_sampler: sampler;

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

// Pipeline constants (llvmpipe runs both sides of a uniform branch, so a stage turned off by a
// uniform still cost every pixel its draws): 1 with output noise (sensor.output_noise > 0), 1 with
// the sensor's shot or read noise.
override OUTPUT_NOISE: bool = false;
override SENSOR_NOISE: bool = true;

@fragment
fn fs_sensor(in: FullscreenOut) -> @location(0) vec4<f32> {
    let px = vec2<i32>(floor(in.position.xy));
    let width = textureDimensions(radiance).x;
    var l = textureLoad(radiance, px, 0).rgb;
    let g = sensor.veiling_glare;
    if g > 0.0 {
        // The halo texture covers whole blocks: map this pixel's centre into it.
        let covered = vec2<f32>(textureDimensions(glare) * BLOCK);
        let halo = textureSampleLevel(glare, glare_sampler, in.position.xy / covered, 0.0).rgb;
        l = (1.0 - g) * l + g * halo;
    }
    if sensor.vignetting != 0u {
        l *= textureLoad(vignette, px, 0).r;
    }
    let full_well = sensor.full_well_e;
    var state = pcg(sensor.seed_lo ^ pcg(sensor.seed_hi ^ pcg(u32(px.y) * width + u32(px.x))));
    let shot = sensor.shot_noise != 0u;
    let read = sensor.read_noise_e > 0.0;
    // Six normals at most for the three channels' shot and read noise, drawn in pairs (whole
    // vectors, no per-channel loop: llvmpipe runs this on the CPU).
    var g0 = vec2<f32>(0.0);
    var g1 = vec2<f32>(0.0);
    var g2 = vec2<f32>(0.0);
    if SENSOR_NOISE {
        g0 = gaussian2(&state);
        g1 = gaussian2(&state);
    }
    if shot && read {
        g2 = gaussian2(&state);
    }
    var e = max(l, vec3<f32>(0.0)) * sensor.electrons_per_nit;
    if shot {
        // Poisson by its normal approximation (exact enough above a few electrons, and read
        // noise dominates below).
        e = max(e + sqrt(e) * vec3<f32>(g0, g1.x), vec3<f32>(0.0));
    }
    e = min(e, vec3<f32>(full_well));
    if read {
        let n = select(vec3<f32>(g0, g1.x), vec3<f32>(g1.y, g2), shot);
        e += sensor.read_noise_e * n;
    }
    let signal = e * (sensor.gain / full_well);
    var code = srgb_encode(clamp(signal, vec3<f32>(0.0), vec3<f32>(1.0)));
    // The official simulator adds its Gaussian noise to the finished image.
    if OUTPUT_NOISE {
        let h0 = gaussian2(&state);
        let h1 = gaussian2(&state);
        code += sensor.output_noise * vec3<f32>(h0, h1.x);
    }
    return vec4<f32>(clamp(code, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
}
