// Veiling glare: the lens scatters a small fraction of the light that reaches each point of the
// image into a broad halo around it (stray light from its surfaces, coatings and dust; ISO 9358
// measures it as the veiling glare index). The halo is built at one texel per BLOCK x BLOCK
// pixels: the block means of the radiance image, then a wide separable Gaussian. Light the
// kernel spreads past the image's edge is lost, as on the real sensor. The sensor pass mixes the
// halo in by the lens's glare fraction.

// BLOCK, the pixels a side of one halo texel, and the halo's Gaussian in halo texels (SIGMA,
// 48 px, 15 % of a 320 px image, and RADIUS, where it is cut) come from the renderer
// (GLARE_BLOCK, GLARE_SIGMA_PX).

@group(0) @binding(0) var source: texture_2d<f32>;

@fragment
fn fs_glare_down(in: FullscreenOut) -> @location(0) vec4<f32> {
    let t = vec2<i32>(floor(in.position.xy));
    let size = vec2<i32>(textureDimensions(source));
    var sum = vec3<f32>(0.0);
    for (var y = 0; y < BLOCK; y += 1) {
        for (var x = 0; x < BLOCK; x += 1) {
            let p = t * BLOCK + vec2<i32>(x, y);
            if all(p < size) {
                sum += textureLoad(source, p, 0).rgb;
            }
        }
    }
    return vec4<f32>(sum / f32(BLOCK * BLOCK), 1.0);
}

fn blur(t: vec2<i32>, step: vec2<i32>) -> vec4<f32> {
    let size = vec2<i32>(textureDimensions(source));
    var norm = 0.0;
    var sum = vec3<f32>(0.0);
    for (var k = -RADIUS; k <= RADIUS; k += 1) {
        let w = exp(-f32(k * k) / (2.0 * SIGMA * SIGMA));
        norm += w;
        let p = t + step * k;
        if all(p >= vec2<i32>(0)) && all(p < size) {
            sum += w * textureLoad(source, p, 0).rgb;
        }
    }
    return vec4<f32>(sum / norm, 1.0);
}

@fragment
fn fs_glare_h(in: FullscreenOut) -> @location(0) vec4<f32> {
    return blur(vec2<i32>(floor(in.position.xy)), vec2<i32>(1, 0));
}

@fragment
fn fs_glare_v(in: FullscreenOut) -> @location(0) vec4<f32> {
    return blur(vec2<i32>(floor(in.position.xy)), vec2<i32>(0, 1));
}
