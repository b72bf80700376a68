// The shading passes: the visibility buffer's surfaces (visibility.wgsl) shaded once per output
// pixel, through the lens. Each output pixel's 2 x 2 sub-pixels map (look-up table) to pinhole
// positions, and each takes the surface of the visibility texel it falls in. The sub-pixels that
// see the first one's surface (same instance, primitive and normal) are shaded together, once
// (fs_shade): lit where that texel's ray meets the surface (lighting.wgsl), the albedo filtered
// over the pixel's footprint on the texture (its texture coordinates' change per pinhole pixel,
// from the other sub-pixels' texels). Pixels on a geometry edge, whose sub-pixels see more than
// one surface, are shaded a second time for the others (fs_shade_edge, a pass of its own that
// discards every pixel the first pass did not mark: llvmpipe runs both sides of a branch, but
// skips a block whose pixels are all discarded). So each pixel's geometry keeps the coverage of
// its sub-pixels. Every texel read costs llvmpipe about half a millisecond a frame at this
// size, so the passes read as few as they can.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;

// The scene: what the shading needs of its instances, a texel each (in
// rows of INSTANCE_ROW): the instance id of the labels ((model + 1) << 24 | object index) and
// the tag layer (or -1). Tables are textures, not storage buffers: llvmpipe loads a texel for
// each pixel far faster than a storage buffer's struct (6 ms a still).
@group(1) @binding(2) var instances: texture_2d<u32>;
// Each tag's black cells counted from its top-left corner, a texel a cell: the counts at the
// cell's four corners (top left, top right, bottom left, bottom right), a byte each, first
// lowest (gpu_scene.rs, `black_sums`). Within a cell the black area above and left of a point is
// bilinear between them, so the texels of a box's four corners give its black area exactly, at
// any size.
@group(1) @binding(3) var tag_black_sums: texture_2d_array<u32>;

// The black sums of the cell at `cell` of tag layer `layer`.
fn black_sums_at(cell: vec2<f32>, layer: i32) -> vec4<f32> {
    let v = textureLoad(tag_black_sums, vec2<i32>(cell), layer, 0).x;
    return vec4<f32>((vec4<u32>(v) >> vec4<u32>(0u, 8u, 16u, 24u)) & vec4<u32>(255u));
}

// The models' primitives' materials, a column a slot: row 0 the base colour; row 1 the GGX
// roughness, the reflectance at normal incidence, flags (1: a tag material, its albedo from the
// instance's tag layer; 2: its texture repeats, else it clamps to the edge), and the base
// texture's layer in base_textures (a white one where it has none).
@group(2) @binding(0) var materials: texture_2d<f32>;
@group(2) @binding(1) var base_textures: texture_2d_array<f32>;
@group(2) @binding(2) var base_sampler: sampler;

// The target: the visibility, texture coordinate and surface textures at the pinhole, the
// lens's look-up tables.
@group(3) @binding(0) var visibility: texture_2d<u32>;
@group(3) @binding(5) var texture_coords: texture_2d<u32>;
@group(3) @binding(1) var pinhole_surface: texture_2d<f32>;
// Pinhole pixel position (corner convention) of each output pixel's centre.
@group(3) @binding(2) var centre_lut: texture_2d<f32>;
// Two sub-pixels a texel (xy and zw: horizontal neighbours, left first).
@group(3) @binding(3) var subpixel_lut: texture_2d<f32>;
@group(3) @binding(4) var surface_sampler: sampler;
// The edge pass's: how many of each output pixel's sub-pixels the first pass left (a quarter
// each).
@group(3) @binding(6) var edge_mask: texture_2d<f32>;

// Laminated printed tag: white paper and black toner albedo (as scene.wgsl).
const TAG_WHITE: f32 = 0.85;
const TAG_BLACK: f32 = 0.04;

// 1 in the pipeline of the sub-frame that writes the surface outputs.
override SURFACE: bool = true;

// The ray from the lens through pinhole position p (not unit length).
fn ray(p: vec2<f32>) -> vec3<f32> {
    let n = (p - vec2<f32>(frame.pinhole_cx, frame.pinhole_cy)) / frame.pinhole_focal_px;
    return frame.camera_x * n.x + frame.camera_y * n.y + frame.camera_z;
}

fn unoctahedral(q: u32) -> vec3<f32> {
    let p = vec2<f32>(f32(q & 1023u), f32((q >> 10u) & 1023u)) / 1023.0 * 2.0 - 1.0;
    var n = vec3<f32>(p, 1.0 - abs(p.x) - abs(p.y));
    if n.z < 0.0 {
        n = vec3<f32>((1.0 - abs(n.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), n.xy >= vec2<f32>(0.0)), n.z);
    }
    return normalize(n);
}

// Instance `key - 1`'s label id and tag layer (key 0: nothing hit).
fn instance(key: u32) -> vec2<u32> {
    let i = max(key, 1u) - 1u;
    return textureLoad(instances, vec2<u32>(i % INSTANCE_ROW, i / INSTANCE_ROW), 0).xy;
}

fn texel_of(p: vec2<f32>) -> vec2<i32> {
    return clamp(vec2<i32>(floor(p)), vec2<i32>(0), vec2<i32>(textureDimensions(visibility)) - 1);
}

fn key_at(texel: vec2<i32>) -> vec2<u32> {
    return textureLoad(visibility, texel, 0).xy;
}

// Whether two visibility texels see the same surface.
fn same(a: vec2<u32>, b: vec2<u32>) -> bool {
    return all(a == b);
}

fn uv_at(texel: vec2<i32>) -> vec2<f32> {
    return unpack2x16unorm(textureLoad(texture_coords, texel, 0).x);
}

// The change of texture coordinates from a to b, over less than half a period.
fn uv_change(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let d = b - a;
    return d - round(d);
}

// The change of the texture coordinates per pinhole pixel along `step` at `texel` (of key k,
// coordinates uv): from the neighbour ahead where it sees the same surface, else the one
// behind, else none.
fn uv_step(k: vec2<u32>, uv: vec2<f32>, texel: vec2<i32>, step: vec2<i32>) -> vec2<f32> {
    let ahead = texel_of(vec2<f32>(texel + step) + 0.5);
    let behind = texel_of(vec2<f32>(texel - step) + 0.5);
    let ahead_same = same(key_at(ahead), k);
    let behind_same = same(key_at(behind), k);
    let d_ahead = select(vec2<f32>(0.0), uv_change(uv, uv_at(ahead)), ahead_same);
    return select(d_ahead, uv_change(uv_at(behind), uv), behind_same && !ahead_same);
}

// What shading surface k, seen in the visibility texel at pinhole position p, takes from its
// material and its light.
struct Surface {
    // The texel's centre, pinhole pixels.
    centre: vec2<f32>,
    inst: vec2<u32>,
    base_color: vec3<f32>,
    // GGX roughness, reflectance at normal incidence, flags, base texture layer.
    m: vec4<f32>,
    flags: u32,
    light: SurfaceLight,
}

fn surface_at_texel(k: vec2<u32>, p: vec2<f32>) -> Surface {
    var s: Surface;
    let texel = texel_of(p);
    s.centre = vec2<f32>(texel) + 0.5;
    s.inst = instance(k.x);
    let slot = i32(k.y >> NORMAL_BITS);
    s.base_color = textureLoad(materials, vec2<i32>(slot, 0), 0).rgb;
    s.m = textureLoad(materials, vec2<i32>(slot, 1), 0);
    s.flags = u32(s.m.z);
    let n = unoctahedral(k.y);
    // Lit where the texel's ray meets the surface.
    let range = textureLoad(pinhole_surface, texel, 0).x;
    let world = frame.lens_world + normalize(ray(s.centre)) * range;
    s.light = surface_light(world, n, s.m.x, s.m.y);
    return s;
}

// A count's change along x (A), along y (B) and its black cell (C), from texel t of the black
// sums: within the cell, the count at (fx, fy) is t.x + A fx + B fy + C fx fy.
fn along_x(t: vec4<f32>) -> f32 {
    return t.y - t.x;
}
fn along_y(t: vec4<f32>) -> f32 {
    return t.z - t.x;
}
fn black_cell(t: vec4<f32>) -> f32 {
    return t.w - t.z - t.y + t.x;
}

// A tag's albedo (0 black, 1 white) over the footprint gx, gy around uv (the texture
// coordinates' change across the output pixel and down it), box-filtered exactly over the
// footprint's bounding box widened by a quarter: 1.25 pixels, the box that the scene pass's
// frames fit best against the cells' exact coverage (its four taps each bilinear between the
// supersampled image's texels; tests/tag_filter.rs). Per axis, so a tag foreshortened along one
// keeps its detail along the other; at any size, so a distant tag is its cells' mean. The black
// area is the four corners' counts, added with their signs (d - c - b + a) term by term: the
// counts' differences are whole numbers, exact, so a box within a cell, where the counts
// cancel, keeps its precision. Outside the tag the albedo is its white ring's: no black is
// counted there (as the scene pass's sampler clamps to the ring).
fn tag_albedo(uv: vec2<f32>, gx: vec2<f32>, gy: vec2<f32>, layer: i32) -> f32 {
    let cells = vec2<f32>(TAG_CELLS);
    let reach = max(0.625 * (abs(gx) + abs(gy)) * cells, vec2<f32>(1e-4));
    let box_lo = uv * cells - reach;
    let box_hi = uv * cells + reach;
    let lo = clamp(box_lo, vec2<f32>(0.0), cells);
    let hi = clamp(box_hi, vec2<f32>(0.0), cells);
    let cell_lo = min(floor(lo), cells - 1.0);
    let cell_hi = min(floor(hi), cells - 1.0);
    let a = black_sums_at(cell_lo, layer);
    let b = black_sums_at(vec2<f32>(cell_hi.x, cell_lo.y), layer);
    let c = black_sums_at(vec2<f32>(cell_lo.x, cell_hi.y), layer);
    let d = black_sums_at(cell_hi, layer);
    let fl = lo - cell_lo;
    let fh = hi - cell_hi;
    let black = (d.x - c.x - b.x + a.x)
        + fh.x * (along_x(d) - along_x(b)) - fl.x * (along_x(c) - along_x(a))
        + fh.y * (along_y(d) - along_y(c)) - fl.y * (along_y(b) - along_y(a))
        + fh.y * (black_cell(d) * fh.x - black_cell(c) * fl.x)
        - fl.y * (black_cell(b) * fh.x - black_cell(a) * fl.x);
    let area = (box_hi.x - box_lo.x) * (box_hi.y - box_lo.y);
    return clamp(1.0 - black / area, 0.0, 1.0);
}

// Surface s's albedo at pinhole position `at` (texture coordinates uv_texel at its texel's
// centre, changing by du and dv per pinhole pixel across and down), filtered over a footprint
// of gx, gy (the texture coordinates' change across it, across and down).
fn albedo_at(s: Surface, at: vec2<f32>, uv_texel: vec2<f32>, du: vec2<f32>, dv: vec2<f32>, gx: vec2<f32>, gy: vec2<f32>) -> vec3<f32> {
    let d = at - s.centre;
    var uv = uv_texel + du * d.x + dv * d.y;
    let layer = bitcast<i32>(s.inst.y);
    let tag = tag_albedo(uv, gx, gy, layer);
    // One sampler, repeating: a clamped texture's coordinates stay half a texel inside.
    let edge = 0.5 / f32(textureDimensions(base_textures).x);
    uv = select(clamp(uv, vec2<f32>(edge), vec2<f32>(1.0 - edge)), uv, (s.flags & 2u) != 0u);
    let base = textureSampleGrad(base_textures, base_sampler, uv, i32(s.m.w), gx, gy).rgb;
    return select(s.base_color * base, vec3<f32>(mix(TAG_BLACK, TAG_WHITE, tag)), (s.flags & 1u) != 0u);
}

// Surface s's radiance with albedo `albedo` (the background where key k hit nothing).
fn radiance_of(k: vec2<u32>, s: Surface, albedo: vec3<f32>) -> vec3<f32> {
    // Half-float storage, as the scene pass: only the sun's glints exceed this.
    let radiance = min(lit(albedo, s.light), vec3<f32>(65000.0));
    return select(radiance, frame.background, k.x == 0u);
}

// A shading of one surface over some of a pixel's sub-pixels: their radiance, and a colour
// sensor's photosites' light (each photosite its own sub-pixel's albedo, sampled over its
// quarter of the pixel: the detail the forward path's taps see), the photosites that do not
// see the surface zero.
struct Shaded {
    radiance: vec3<f32>,
    photosites: vec4<f32>,
}

// The shading of surface k, seen in the visibility texel at pinhole position p (whose texture
// coordinates are uv_texel and change by du and dv per pinhole pixel across and down), its
// albedo filtered around pinhole position `at` (the mean of the sub-pixels `seen` that see it,
// 1 each) over pixel px's footprint, dx, dy (pinhole pixels per output pixel across and down).
fn shade_surface(k: vec2<u32>, p: vec2<f32>, at: vec2<f32>, uv_texel: vec2<f32>, du: vec2<f32>, dv: vec2<f32>, px: Pixel, seen: vec4<f32>) -> Shaded {
    let s = surface_at_texel(k, p);
    let gx = du * px.dx.x + dv * px.dx.y;
    let gy = du * px.dy.x + dv * px.dy.y;
    var out: Shaded;
    out.radiance = radiance_of(k, s, albedo_at(s, at, uv_texel, du, dv, gx, gy));
    if PHOTOSITES {
        let subs = array<vec2<f32>, 4>(px.p0, px.p1, px.p2, px.p3);
        let rows = array<vec3<f32>, 4>(frame.photosite_r.xyz, frame.photosite_g.xyz, frame.photosite_g.xyz, frame.photosite_b.xyz);
        for (var i = 0; i < 4; i += 1) {
            if seen[i] > 0.0 {
                let a = albedo_at(s, subs[i], uv_texel, du, dv, 0.5 * gx, 0.5 * gy);
                out.photosites[i] = dot(rows[i], radiance_of(k, s, a));
            }
        }
    }
    return out;
}

// One output pixel's sub-pixels: their pinhole positions and surfaces.
struct Pixel {
    p0: vec2<f32>,
    p1: vec2<f32>,
    p2: vec2<f32>,
    p3: vec2<f32>,
    k0: vec2<u32>,
    k1: vec2<u32>,
    k2: vec2<u32>,
    k3: vec2<u32>,
    // The pixel's footprint: pinhole pixels per output pixel, across and down.
    dx: vec2<f32>,
    dy: vec2<f32>,
    // Sub-pixels that see the first one's surface, and their mean position; the mean position
    // of the others.
    first_count: f32,
    first_mean: vec2<f32>,
    other_mean: vec2<f32>,
    // 1 for each sub-pixel (the photosites' order) that sees the first one's surface.
    first: vec4<f32>,
}

fn pixel(px: vec2<i32>) -> Pixel {
    var out: Pixel;
    let top = textureLoad(subpixel_lut, vec2<i32>(px.x, px.y * 2), 0);
    let bottom = textureLoad(subpixel_lut, vec2<i32>(px.x, px.y * 2 + 1), 0);
    out.p0 = top.xy;
    out.p1 = top.zw;
    out.p2 = bottom.xy;
    out.p3 = bottom.zw;
    out.k0 = key_at(texel_of(out.p0));
    out.k1 = key_at(texel_of(out.p1));
    out.k2 = key_at(texel_of(out.p2));
    out.k3 = key_at(texel_of(out.p3));
    // The sub-pixels are half an output pixel apart.
    out.dx = 2.0 * (out.p1 - out.p0);
    out.dy = 2.0 * (out.p2 - out.p0);
    let w = vec3<f32>(f32(same(out.k1, out.k0)), f32(same(out.k2, out.k0)), f32(same(out.k3, out.k0)));
    out.first_count = 1.0 + w.x + w.y + w.z;
    out.first = vec4<f32>(1.0, w);
    let all = out.p0 + out.p1 + out.p2 + out.p3;
    let first = out.p0 + out.p1 * w.x + out.p2 * w.y + out.p3 * w.z;
    out.first_mean = first / out.first_count;
    out.other_mean = (all - first) / max(4.0 - out.first_count, 1.0);
    return out;
}

// The first sub-pixel's texture coordinates and their change per pinhole pixel (du, dv), from
// the sub-pixels across and below it (half an output pixel away, usually in other texels)
// where they see the same surface in texels that span both directions; else from the
// neighbouring texels (as the edge pass takes them).
struct Coords {
    uv: vec2<f32>,
    du: vec2<f32>,
    dv: vec2<f32>,
}

fn first_coords(s: Pixel) -> Coords {
    let t0 = texel_of(s.p0);
    let t1 = texel_of(s.p1);
    let t2 = texel_of(s.p2);
    var out: Coords;
    out.uv = uv_at(t0);
    let d1 = uv_change(out.uv, uv_at(t1));
    let d2 = uv_change(out.uv, uv_at(t2));
    // The texel steps e1, e2 saw the changes d1, d2: [du dv] [e1 e2] = [d1 d2].
    let e1 = vec2<f32>(t1 - t0);
    let e2 = vec2<f32>(t2 - t0);
    let det = e1.x * e2.y - e2.x * e1.y;
    let valid = det != 0.0 && same(s.k1, s.k0) && same(s.k2, s.k0);
    let inv = mat2x2<f32>(vec2<f32>(e2.y, -e1.y), vec2<f32>(-e2.x, e1.x)) * (1.0 / select(1.0, det, valid));
    let j = mat2x2<f32>(d1, d2) * inv;
    out.du = j[0];
    out.dv = j[1];
    if !valid {
        // The sub-pixels fall in one texel row or column (the lens packs them closer than a
        // texel there), or see other surfaces: the neighbouring texels instead.
        out.du = uv_step(s.k0, out.uv, t0, vec2<i32>(1, 0));
        out.dv = uv_step(s.k0, out.uv, t0, vec2<i32>(0, 1));
    }
    return out;
}

fn share(y: f32) -> f32 {
    return row_weight(y, f32(textureDimensions(centre_lut).y)) / 4.0;
}

struct ShadeOut {
    @location(0) radiance: vec4<f32>,
    @location(1) surface: vec4<f32>,
    @location(2) instance: u32,
    // The sub-pixels left to the edge pass, a quarter each.
    @location(3) edge: f32,
    // A colour sensor's photosites (photosites.wgsl): each the surface its sub-pixel sees.
    @location(4) photosites: vec4<f32>,
}

// The first sub-pixel's surface, for every sub-pixel that sees it; and the surface outputs.
@fragment
fn fs_shade(in: FullscreenOut) -> ShadeOut {
    let px = vec2<i32>(floor(in.position.xy));
    let s = pixel(px);
    var out: ShadeOut;
    let c = first_coords(s);
    let shaded = shade_surface(s.k0, s.p0, s.first_mean, c.uv, c.du, c.dv, s, s.first);
    let weight = share(in.position.y);
    out.radiance = vec4<f32>(shaded.radiance * s.first_count * weight, 1.0);
    // (Each photosite is one sub-pixel, a quarter of the pixel's share.)
    out.photosites = shaded.photosites * (4.0 * weight);
    out.edge = 1.0 - s.first_count / 4.0;
    if SURFACE {
        let centre = textureLoad(centre_lut, px, 0).xy;
        out.surface = surface_at(centre);
        let key = key_at(texel_of(centre)).x;
        out.instance = select(instance(key).x, 0u, key == 0u);
    }
    return out;
}

// On a geometry edge, the other sub-pixels: the surface of the first of them that sees another
// one, for all of them (a third surface in one pixel is rare, and takes the second's light).
struct EdgeOut {
    @location(0) radiance: vec4<f32>,
    @location(1) photosites: vec4<f32>,
}

@fragment
fn fs_shade_edge(in: FullscreenOut) -> EdgeOut {
    let px = vec2<i32>(floor(in.position.xy));
    // One load for every pixel; the rest only in blocks with an edge.
    if textureLoad(edge_mask, px, 0).x == 0.0 {
        discard;
    }
    let s = pixel(px);
    let other1 = !same(s.k1, s.k0);
    let other2 = !same(s.k2, s.k0);
    let k = select(select(s.k3, s.k2, other2), s.k1, other1);
    let p = select(select(s.p3, s.p2, other2), s.p1, other1);
    let texel = texel_of(p);
    let uv = uv_at(texel);
    let du = uv_step(k, uv, texel, vec2<i32>(1, 0));
    let dv = uv_step(k, uv, texel, vec2<i32>(0, 1));
    let shaded = shade_surface(k, p, s.other_mean, uv, du, dv, s, 1.0 - s.first);
    let weight = share(in.position.y);
    var out: EdgeOut;
    out.radiance = vec4<f32>(shaded.radiance * (4.0 - s.first_count) * weight, 1.0);
    out.photosites = shaded.photosites * (4.0 * weight);
    return out;
}
