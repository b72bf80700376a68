// From the pinhole render to the real lens: each output pixel averages SUPERSAMPLE x SUPERSAMPLE
// bilinear taps of the pinhole radiance at the positions the distortion model maps its
// sub-pixels to (a look-up table computed on the CPU by swarmcam-core). It also writes the
// range (metres from the lens) of the surface at the pixel centre, from the depth buffer.

@group(0) @binding(0) var pinhole: texture_2d<f32>;
@group(0) @binding(1) var pinhole_sampler: sampler;
@group(0) @binding(2) var pinhole_depth: texture_depth_multisampled_2d;
// Pinhole pixel position (corner convention) of each output sub-pixel, and of each output
// pixel's centre.
@group(0) @binding(3) var subpixel_lut: texture_2d<f32>;
@group(0) @binding(4) var centre_lut: texture_2d<f32>;
@group(0) @binding(5) var<uniform> params: DistortParams;

struct DistortParams {
    // View position from (ndc.x, ndc.y, depth, 1).
    view_from_clip: mat4x4<f32>,
    // x: sub-pixels per side.
    config: vec4<u32>,
}

struct DistortOut {
    @location(0) radiance: vec4<f32>,
    @location(1) range: f32,
}

// Beyond this the pixel saw nothing (sky); the CPU reads it as infinity.
const NO_HIT: f32 = 3.0e38;

// Mean depth of a texel's four samples: on a plane this is the depth at the texel's centre,
// since depth is affine in screen space and the standard 4x sample positions average to it.
fn texel_depth(texel: vec2<i32>) -> f32 {
    var d = 0.0;
    for (var k = 0; k < 4; k += 1) {
        d += textureLoad(pinhole_depth, texel, k);
    }
    return d * 0.25;
}

// Nearest surface among a texel's samples.
fn texel_min_depth(texel: vec2<i32>) -> f32 {
    var d = 1.0;
    for (var k = 0; k < 4; k += 1) {
        d = min(d, textureLoad(pinhole_depth, texel, k));
    }
    return d;
}

fn view_z(d: f32) -> f32 {
    let h = params.view_from_clip * vec4<f32>(0.0, 0.0, d, 1.0);
    return h.z / h.w;
}

fn range_at(p: vec2<f32>) -> f32 {
    let size = vec2<f32>(textureDimensions(pinhole_depth));
    let maxc = vec2<i32>(size) - 1;
    let q = p - 0.5;
    let base = vec2<i32>(floor(q));
    let f = q - floor(q);
    let d00 = texel_depth(clamp(base, vec2<i32>(0), maxc));
    let d10 = texel_depth(clamp(base + vec2<i32>(1, 0), vec2<i32>(0), maxc));
    let d01 = texel_depth(clamp(base + vec2<i32>(0, 1), vec2<i32>(0), maxc));
    let d11 = texel_depth(clamp(base + vec2<i32>(1, 1), vec2<i32>(0), maxc));
    // Bilinear in depth, exact on a plane.
    var d = mix(mix(d00, d10, f.x), mix(d01, d11, f.x), f.y);
    let lo = min(min(d00, d10), min(d01, d11));
    let hi = max(max(d00, d10), max(d01, d11));
    // Across a silhouette, take the nearest surface of the texel under the point rather than
    // a blend of two surfaces.
    if hi >= 1.0 || view_z(hi) - view_z(lo) > 0.01 * view_z(lo) {
        d = texel_min_depth(clamp(vec2<i32>(floor(p)), vec2<i32>(0), maxc));
    }
    if d >= 1.0 {
        return NO_HIT;
    }
    let ndc = vec2<f32>(p.x / size.x * 2.0 - 1.0, 1.0 - p.y / size.y * 2.0);
    let h = params.view_from_clip * vec4<f32>(ndc, d, 1.0);
    return length(h.xyz / h.w);
}

@fragment
fn fs_distort(in: FullscreenOut) -> DistortOut {
    let px = vec2<i32>(floor(in.position.xy));
    let s = i32(params.config.x);
    let size = vec2<f32>(textureDimensions(pinhole));
    var sum = vec3<f32>(0.0);
    for (var j = 0; j < s; j += 1) {
        for (var i = 0; i < s; i += 1) {
            let p = textureLoad(subpixel_lut, px * s + vec2<i32>(i, j), 0).xy;
            sum += textureSampleLevel(pinhole, pinhole_sampler, p / size, 0.0).rgb;
        }
    }
    var out: DistortOut;
    out.radiance = vec4<f32>(sum / f32(s * s), 1.0);
    let centre = textureLoad(centre_lut, px, 0).xy;
    out.range = range_at(centre);
    return out;
}
