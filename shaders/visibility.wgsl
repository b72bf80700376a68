// The visibility pass's fragment stage (after scene.wgsl's vertex stage): what identifies and
// describes the surface at each supersampled pinhole pixel, nothing shaded. visibility.x: the
// instance's index in the scene's instance table + 1 (0: nothing hit); visibility.y: the
// primitive's slot << NORMAL_BITS | the surface normal, octahedral, 10 bits an axis; uv: the
// texture coordinates, 16 bits each (in one period of a repeating texture: only their fraction
// outside 0..1). Two targets of 64 and 32 bits, not one of 128: llvmpipe writes a 128-bit
// format far slower (7 ms a still more). shade.wgsl shades these surfaces once per output
// pixel. The range (and world position) still come from here, as the scene pass writes them,
// for the labels.

struct VisibilityOut {
    @location(1) surface: vec4<f32>,
    @location(3) visibility: vec2<u32>,
    @location(4) uv: u32,
}

// A unit vector as two 10-bit octahedral coordinates (x in the low bits).
fn octahedral(n: vec3<f32>) -> u32 {
    var p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    if n.z < 0.0 {
        p = (1.0 - abs(p.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
    }
    let q = vec2<u32>(round(clamp(p * 0.5 + 0.5, vec2<f32>(0.0), vec2<f32>(1.0)) * 1023.0));
    return q.x | (q.y << 10u);
}

@fragment
fn fs_visibility(in: VertexOutput) -> VisibilityOut {
    var out: VisibilityOut;
    out.surface = vec4<f32>(length(frame.lens_world - in.world), in.world);
    out.visibility = vec2<u32>(
        in.table_index + 1u,
        (material.slot << NORMAL_BITS) | octahedral(normalize(in.normal)),
    );
    let inside = (in.uv >= vec2<f32>(0.0)) & (in.uv <= vec2<f32>(1.0));
    out.uv = pack2x16unorm(select(fract(in.uv), in.uv, inside));
    return out;
}
