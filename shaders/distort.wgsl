// From the pinhole render to the real lens: each output pixel averages TAPS x TAPS bilinear
// taps of the supersampled pinhole radiance at the places the distortion model maps its
// sub-pixels to (look-up tables computed on the CPU by swarmcam-core), and takes the surface
// (world position and range from the lens) where it maps the pixel's centre. TAPS is prepended by the renderer.
// (A motion-blurred exposure's other sub-frames can be coarse instead: coarse.wgsl.)

@group(0) @binding(0) var pinhole: texture_2d<f32>;
@group(0) @binding(1) var pinhole_sampler: sampler;
@group(0) @binding(2) var pinhole_surface: texture_2d<f32>;
// Pinhole pixel position (corner convention) of each output pixel's centre, and of each of its
// sub-pixels (a TAPS x TAPS block a pixel).
@group(0) @binding(3) var centre_lut: texture_2d<f32>;
// Two sub-pixels a texel (xy and zw: horizontal neighbours, left first), so TAPS / 2 texels a
// row of a pixel's block: half the loads, which llvmpipe pays for one by one.
@group(0) @binding(4) var subpixel_lut: texture_2d<f32>;
// The instance id at each pinhole pixel (0: nothing).
@group(0) @binding(5) var pinhole_instance: texture_2d<u32>;
// The sub-frame's uniforms (its slice of time and the shutter).
@group(0) @binding(6) var<uniform> frame: FrameUniforms;
// Nearest, clamped to the edge: for gathering the range's four texels at once.
@group(0) @binding(7) var surface_sampler: sampler;

// 1 when the surface target keeps the world position (rgba32float) beside the range, 0 when it
// keeps the range alone (r32float: one gather instead of four loads).
override WORLD: bool = false;
// 1 in the pipeline of the sub-frame that writes the surface outputs (the others' pipelines
// mask those targets off, and skip their look-ups).
override SURFACE: bool = true;

// This sub-frame's share of the row's exposure.
fn row_weight(row: f32, rows: f32) -> f32 {
    let slice = vec2<f32>(frame.slice_start_s, frame.slice_end_s);
    return shutter_share(row / rows, slice, frame.exposure_s, frame.readout_s);
}

struct DistortOut {
    @location(0) radiance: vec4<f32>,
    @location(1) surface: vec4<f32>,
    @location(2) instance: u32,
}

// Bilinear surface (range in x, then the world position where the target keeps it) at pinhole
// position p; across a silhouette (the
// four texels' ranges disagree by more than 1 %), the nearest surface instead of a blend of two.
fn surface_at(p: vec2<f32>) -> vec4<f32> {
    let maxc = vec2<i32>(textureDimensions(pinhole_surface)) - 1;
    let q = p - 0.5;
    let base = vec2<i32>(floor(q));
    let f = q - floor(q);
    var s00: vec4<f32>;
    var s10: vec4<f32>;
    var s01: vec4<f32>;
    var s11: vec4<f32>;
    if WORLD {
        s00 = textureLoad(pinhole_surface, clamp(base, vec2<i32>(0), maxc), 0);
        s10 = textureLoad(pinhole_surface, clamp(base + vec2<i32>(1, 0), vec2<i32>(0), maxc), 0);
        s01 = textureLoad(pinhole_surface, clamp(base + vec2<i32>(0, 1), vec2<i32>(0), maxc), 0);
        s11 = textureLoad(pinhole_surface, clamp(base + vec2<i32>(1, 1), vec2<i32>(0), maxc), 0);
    } else {
        // The four texels around p (the shared corner of base and base + 1), the edge's
        // repeated where the address clamps, as the loads' clamp does; gather order is
        // (0, 1), (1, 1), (1, 0), (0, 0); a loaded r32float texel is (r, 0, 0, 1).
        let size = vec2<f32>(textureDimensions(pinhole_surface));
        let r = textureGather(0, pinhole_surface, surface_sampler, (floor(q) + 1.0) / size);
        s00 = vec4<f32>(r.w, 0.0, 0.0, 1.0);
        s10 = vec4<f32>(r.z, 0.0, 0.0, 1.0);
        s01 = vec4<f32>(r.x, 0.0, 0.0, 1.0);
        s11 = vec4<f32>(r.y, 0.0, 0.0, 1.0);
    }
    let lo = min(min(s00.x, s10.x), min(s01.x, s11.x));
    let hi = max(max(s00.x, s10.x), max(s01.x, s11.x));
    if hi - lo > 0.01 * lo {
        var nearest = s00;
        if s10.x < nearest.x { nearest = s10; }
        if s01.x < nearest.x { nearest = s01; }
        if s11.x < nearest.x { nearest = s11; }
        return nearest;
    }
    return mix(mix(s00, s10, f.x), mix(s01, s11, f.x), f.y);
}

@fragment
fn fs_distort(in: FullscreenOut) -> DistortOut {
    let px = vec2<i32>(floor(in.position.xy));
    let size = vec2<f32>(textureDimensions(pinhole));
    var sum = vec3<f32>(0.0);
    for (var j = 0; j < TAPS; j += 1) {
        for (var i = 0; i < TAPS / 2; i += 1) {
            let p = textureLoad(subpixel_lut, vec2<i32>(px.x * (TAPS / 2) + i, px.y * TAPS + j), 0);
            sum += textureSampleLevel(pinhole, pinhole_sampler, p.xy / size, 0.0).rgb;
            sum += textureSampleLevel(pinhole, pinhole_sampler, p.zw / size, 0.0).rgb;
        }
    }
    var out: DistortOut;
    let weight = row_weight(in.position.y, f32(textureDimensions(centre_lut).y));
    out.radiance = vec4<f32>(sum / f32(TAPS * TAPS) * weight, 1.0);
    if SURFACE {
        let s = surface_of(px);
        out.surface = s.surface;
        out.instance = s.instance;
    }
    return out;
}

struct SurfaceOut {
    @location(1) surface: vec4<f32>,
    @location(2) instance: u32,
}

// The surface and the instance id where the lens maps output pixel px's centre.
fn surface_of(px: vec2<i32>) -> SurfaceOut {
    var out: SurfaceOut;
    let centre = textureLoad(centre_lut, px, 0).xy;
    out.surface = surface_at(centre);
    let maxc = vec2<i32>(textureDimensions(pinhole_instance)) - 1;
    out.instance = textureLoad(pinhole_instance, clamp(vec2<i32>(floor(centre)), vec2<i32>(0), maxc), 0).r;
    return out;
}

// The surface outputs alone (the radiance comes from coarse sub-frames: coarse.wgsl).
@fragment
fn fs_distort_surface(in: FullscreenOut) -> SurfaceOut {
    return surface_of(vec2<i32>(floor(in.position.xy)));
}
