// The sensor: radiance (cd/m^2, averaged over the shutter's sub-frames), less the fraction the
// lens scatters into its veiling-glare halo and plus the halo, to photo-electrons
// (with natural vignetting and photon shot noise), the full-well clip, read noise, gain and
// the ADC's full scale. A sensor that sees every channel at every pixel (the official
// simulator's, `fs_sensor`) then applies the sRGB transfer curve, additive output noise (on
// the finished image) and 8-bit quantisation (the Rgba8Unorm target rounds to the nearest
// code); a colour sensor (`fs_mosaic`) writes its Bayer mosaic, one filtered channel a
// photosite and an RGGB quad of them for each output pixel, for the ISP (isp.wgsl). A zero parameter turns its stage off.
// Randomness comes from a counter-based hash of (seed, pixel): the same seed gives the
// same image.

@group(0) @binding(0) var radiance: texture_2d<f32>;
@group(0) @binding(1) var<uniform> sensor: SensorParams;
// cos^4 of each pixel's off-axis angle.
@group(0) @binding(2) var vignette: texture_2d<f32>;
// The lens's veiling-glare halo (glare.wgsl), one texel a block of pixels.
@group(0) @binding(3) var glare: texture_2d<f32>;
@group(0) @binding(4) var glare_sampler: sampler;
// A colour sensor's photosites behind each output pixel, an RGGB quad a texel: each the lens
// image's light through its filter (the lens passes' photosites.wgsl).
@group(0) @binding(5) var photosites: texture_2d<f32>;

// Pipeline constants (llvmpipe runs both sides of a uniform branch, so a stage turned off by a
// uniform still cost every pixel its draws): 1 with output noise (sensor.output_noise > 0), 1 with
// the sensor's shot or read noise.
override OUTPUT_NOISE: bool = false;
override SENSOR_NOISE: bool = true;

// The lens's veiling-glare halo at output pixel centre `pos` (zero without glare).
fn halo_at(pos: vec2<f32>) -> vec3<f32> {
    if sensor.veiling_glare > 0.0 {
        // The halo texture covers whole blocks: map this pixel's centre into it.
        let covered = vec2<f32>(textureDimensions(glare) * BLOCK);
        return textureSampleLevel(glare, glare_sampler, pos / covered, 0.0).rgb;
    }
    return vec3<f32>(0.0);
}

// The natural vignetting at output pixel `px` (1 without it).
fn vignetting_at(px: vec2<i32>) -> f32 {
    if sensor.vignetting != 0u {
        return textureLoad(vignette, px, 0).r;
    }
    return 1.0;
}

// The light reaching the sensor from lens radiance `l`: less the glare's share, plus the
// pixel's `halo`, times its `vignetting`.
// (Four channels: a pixel's RGB, or a colour sensor's quad of photosites.)
fn sensor_plane(l: vec4<f32>, halo: vec4<f32>, vignetting: f32) -> vec4<f32> {
    let g = sensor.veiling_glare;
    return ((1.0 - g) * l + g * halo) * vignetting;
}

// The random stream of sensor pixel `px` in a sensor `width` pixels wide.
fn pixel_state(px: vec2<i32>, width: u32) -> u32 {
    return pcg(sensor.seed_lo ^ pcg(sensor.seed_hi ^ pcg(u32(px.y) * width + u32(px.x))));
}

@fragment
fn fs_sensor(in: FullscreenOut) -> @location(0) vec4<f32> {
    let px = vec2<i32>(floor(in.position.xy));
    let lens = textureLoad(radiance, px, 0).rgb;
    let halo = vec4<f32>(halo_at(in.position.xy), 0.0);
    let l = sensor_plane(vec4<f32>(lens, 0.0), halo, vignetting_at(px)).rgb;
    let full_well = sensor.full_well_e;
    var state = pixel_state(px, textureDimensions(radiance).x);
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

// The colour sensor's photosites behind output pixel `p`: the sensor has two photosites a
// side for each output pixel (a VGA sensor scaled to 320 x 240 by its ISP), an RGGB quad
// written as one texel (red, green on the red row, green on the blue row, blue). Each sees the
// lens image through its filter at its own centre (the lens passes' photosites), with the
// pixel's glare (its halo through the same filter) and vignetting, its electrons with its own
// shot and read noise, clipped, as the ADC's fraction of full scale (0..1).
@fragment
fn fs_mosaic(in: FullscreenOut) -> @location(0) vec4<f32> {
    let p = vec2<i32>(floor(in.position.xy));
    let halo = halo_at(vec2<f32>(p) + 0.5);
    let halo_quad = vec4<f32>(
        dot(sensor.response_r.xyz, halo),
        dot(sensor.response_g.xyz, halo),
        dot(sensor.response_g.xyz, halo),
        dot(sensor.response_b.xyz, halo),
    );
    let light = sensor_plane(textureLoad(photosites, p, 0), halo_quad, vignetting_at(p));
    var state = pixel_state(p, textureDimensions(radiance).x);
    var quad = vec4<f32>(0.0);
    for (var k = 0; k < 4; k += 1) {
        var e = max(light[k], 0.0) * sensor.electrons_per_nit;
        var n = vec2<f32>(0.0);
        if SENSOR_NOISE {
            n = gaussian2(&state);
        }
        if sensor.shot_noise != 0u {
            e = max(e + sqrt(e) * n.x, 0.0);
        }
        e = min(e, sensor.full_well_e) + sensor.read_noise_e * n.y;
        quad[k] = clamp(e * (sensor.gain / sensor.full_well_e), 0.0, 1.0);
    }
    return quad;
}
