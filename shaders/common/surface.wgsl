// Shared by distort.wgsl and shade.wgsl: the sub-frame's share of each row, and the surface
// (range, world position) at a pinhole position, from the scene or visibility pass's surface
// target. The including module declares `frame`, `pinhole_surface` and `surface_sampler`.

// 1 when the surface target keeps the world position (rgba32float) beside the range, 0 when it
// keeps the range alone (r32float: one gather instead of four loads).
override WORLD: bool = false;
// This sub-frame's share of the row's exposure.
fn row_weight(row: f32, rows: f32) -> f32 {
    let slice = vec2<f32>(frame.slice_start_s, frame.slice_end_s);
    return shutter_share(row / rows, slice, frame.exposure_s, frame.readout_s);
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

