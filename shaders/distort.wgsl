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

// 1 in the pipeline of the sub-frame that writes the surface outputs (the others' pipelines
// mask those targets off, and skip their look-ups).
override SURFACE: bool = true;

struct DistortOut {
    @location(0) radiance: vec4<f32>,
    @location(1) surface: vec4<f32>,
    @location(2) instance: u32,
    // A colour sensor's photosites (photosites.wgsl): each one tap, the one at its centre.
    @location(3) photosites: vec4<f32>,
}

@fragment
fn fs_distort(in: FullscreenOut) -> DistortOut {
    let px = vec2<i32>(floor(in.position.xy));
    let size = vec2<f32>(textureDimensions(pinhole));
    var sum = vec3<f32>(0.0);
    // With two taps a side (TAPS = 2), the taps lie at the centres of the pixel's four
    // photosites, in their order: the top row's pair, then the bottom row's.
    var quad = vec4<f32>(0.0);
    for (var j = 0; j < TAPS; j += 1) {
        for (var i = 0; i < TAPS / 2; i += 1) {
            let p = textureLoad(subpixel_lut, vec2<i32>(px.x * (TAPS / 2) + i, px.y * TAPS + j), 0);
            let left = textureSampleLevel(pinhole, pinhole_sampler, p.xy / size, 0.0).rgb;
            let right = textureSampleLevel(pinhole, pinhole_sampler, p.zw / size, 0.0).rgb;
            sum += left + right;
            if PHOTOSITES {
                let g = frame.photosite_g.xyz;
                let red_row = j == 0;
                quad = select(
                    vec4<f32>(quad.xy, dot(g, left), dot(frame.photosite_b.xyz, right)),
                    vec4<f32>(dot(frame.photosite_r.xyz, left), dot(g, right), quad.zw),
                    red_row,
                );
            }
        }
    }
    var out: DistortOut;
    let weight = row_weight(in.position.y, f32(textureDimensions(centre_lut).y));
    out.radiance = vec4<f32>(sum / f32(TAPS * TAPS) * weight, 1.0);
    out.photosites = quad * weight;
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
