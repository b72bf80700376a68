// The floor probe's do-nothing shaders (probe.rs): each writes a constant or reads the
// texels its pass would, nothing more.
@group(0) @binding(0) var src: texture_2d<f32>;
// Source pixels a target pixel, and how many texels the resolve reads.
override SCALE: f32 = 1.0;
override TAPS: u32 = 1u;

@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    return vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.5, 1.0);
}

fn at(p: vec2<f32>) -> vec4<f32> {
    return textureLoad(src, vec2<i32>(p * SCALE), 0);
}

struct Three {
    @location(0) radiance: vec4<f32>,
    @location(1) range: f32,
    @location(2) instance: u32,
}
struct Two {
    @location(1) range: f32,
    @location(2) instance: u32,
}

// The scene pass: radiance, range and instance id, nothing shaded.
@fragment fn fs_scene(@builtin(position) p: vec4<f32>) -> Three {
    return Three(vec4<f32>(p.x * 1e-3, p.y * 1e-3, 0.5, 1.0), p.x, u32(p.y));
}
// The surface outputs alone.
@fragment fn fs_surface(@builtin(position) p: vec4<f32>) -> Two {
    return Two(p.x, u32(p.y));
}
// The lens pass: one texel of the pinhole image for each output.
@fragment fn fs_lens(@builtin(position) p: vec4<f32>) -> Three {
    let c = at(p.xy);
    return Three(c, c.g, u32(c.r));
}
@fragment fn fs_lens_surface(@builtin(position) p: vec4<f32>) -> Two {
    let c = at(p.xy);
    return Two(c.g, u32(c.r));
}
// The visibility pass (issue 19's deferred shading): range, surface id and texture coordinates.
struct Visibility {
    @location(1) range: f32,
    @location(3) id: vec2<u32>,
    @location(4) uv: u32,
}
@fragment fn fs_visibility(@builtin(position) p: vec4<f32>) -> Visibility {
    return Visibility(p.x, vec2<u32>(u32(p.x), u32(p.y)), u32(p.x + p.y));
}
// The shading pass: TAPS texels of the pinhole image, scattered (each a random fetch, as the
// visibility buffer's surfaces and tables are read), for each output.
@fragment fn fs_shade(@builtin(position) p: vec4<f32>) -> Three {
    var sum = vec4<f32>(0.0);
    for (var t = 0u; t < TAPS; t++) {
        sum += at(p.xy + vec2<f32>(f32(t % 3u), f32(t / 3u)));
    }
    return Three(sum, sum.g, u32(sum.r));
}
// A sub-frame's radiance re-projected from the reference sub-frame's (issue 19, item 3): TAPS
// texels of the reference near the fragment's place in it (its range, and the radiance's
// bilinear taps).
@fragment fn fs_reproject(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    var sum = vec4<f32>(0.0);
    for (var t = 0u; t < TAPS; t++) {
        sum += at(p.xy + vec2<f32>(f32(t % 2u), f32(t / 2u)) / SCALE);
    }
    return sum;
}
// The stamp of re-projected tiles' rectangles drawn directly (issue 19, item 3): TAPS texels of
// the reference (the search's and its edge test's depth reads), the verdict its depth.
@fragment fn fs_stamp(@builtin(position) p: vec4<f32>) -> @builtin(frag_depth) f32 {
    var sum = 0.0;
    for (var t = 0u; t < TAPS; t++) {
        sum += at(p.xy + vec2<f32>(f32(t % 3u), f32(t / 3u))).r;
    }
    return select(0.0, 1.0, sum > 0.5);
}
// The scene's radiance alone (the coarse scene pass through the stamp).
@fragment fn fs_scene_radiance(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(p.x * 1e-3, p.y * 1e-3, 0.5, 1.0);
}
// Depth alone (a depth pre-pass, or the depth and stencil test of a pass that shades almost
// nothing).
@fragment fn fs_depth() {}
// A copy (glare passes, sensor) or, with TAPS > 1, the coarse resolve's sum over the tiles.
@fragment fn fs_copy(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    var sum = vec4<f32>(0.0);
    for (var t = 0u; t < TAPS; t++) {
        sum += at(p.xy + vec2<f32>(f32(t % 5u) * 334.0, f32(t / 5u) * 251.0));
    }
    return sum / f32(TAPS);
}
