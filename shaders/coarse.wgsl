// The coarse sub-frames of a motion-blurred exposure, resolved into the lens image. All but the
// middle sub-frame are drawn coarse (about one pinhole pixel an output pixel), each with its
// pinhole shifted by its own sub-pixel jitter, into the tiles of one atlas in one pass; this pass
// then adds their shares to every output pixel at once. Each share is one texel, the one that
// holds the output pixel centre's point: its centre lies within half a coarse pixel of that
// point, offset by the tile's jitter, so over the jittered sub-frames the samples cover the pixel
// evenly (a box filter of one coarse pinhole pixel), each an exact sample of the scene (no
// interpolation). The average over the shutter is then also the average over each pixel's area,
// as a path tracer samples pixel and time together. TILES (sub-frames a batch at most) is
// prepended by the renderer.
//
// Re-projected (issue 19, item 3): only the middle sub-frame is drawn, shaded at the fine
// pinhole as a still's (its depth kept), and each other sub-frame's sample (the centre of the
// texel that holds the point, in its own jittered coarse pinhole, as drawn) is found in it: the
// fine pinhole position whose surface point that sub-frame's camera sees there, by a fixed-point
// search on the middle one's depth, and its radiance sampled there (bilinear). Over an exposure
// the lighting does not change, only the camera moves (but for the glossy layer's view, a few
// millimetres over the exposure). Near an occluder's edge, where the lens's travel moves it
// against what lies behind, the search is not to be trusted: the middle one may not see what
// the sample sees (a disocclusion), or the search may find a farther surface that the
// occluder covers in that sub-frame. There the sample is drawn directly. The renderer bounds
// each near occluder in the tile, widened by how far it can move against its background
// (`drawn_rects`); in those rectangles `fs_stamp` opens the atlas's depth (1; 0 shuts it)
// where the search is not to be trusted (`unseen`); the scene is drawn into the rectangles,
// where the depth test lets it through the open texels alone (before shading), with alpha 1;
// and the resolve takes those texels from the atlas.

struct CoarseTile {
    // The tile's jitter: its pinhole's principal point shift, coarse pixels.
    jitter_px: vec2<f32>,
    // Its origin in the atlas, pixels.
    origin_px: vec2<f32>,
    // The sub-frame's slice of time (start, end), seconds from the frame's time.
    @size(16) slice_s: vec2<f32>,
    // A re-projected tile's pixel (x w, y w, depth, w) from the fine reference's pixel and depth
    // (x, y, depth, 1).
    from_reference: mat4x4<f32>,
}

// A re-projected tile's rectangles drawn directly.
struct TileRects {
    // The reach of `unseen`'s edge test, fine pixels: how far its nearest occluder can move
    // against its background.
    @size(16) edge_px: f32,
    // Tile pixels (x0, y0, x1, y1; x1 and y1 not included; none where empty).
    drawn: array<vec4<f32>, DRAWN_RECTS>,
}

struct CoarseBatch {
    // Tiles in this batch.
    tile_count: u32,
    // Coarse pinhole pixels per fine pinhole pixel.
    coarse_scale: f32,
    // The exposure, seconds.
    exposure_s: f32,
    // The rolling shutter's read-out time, seconds.
    readout_s: f32,
    // A tile's size, pixels (16 bytes: the photosites' rows start 16-aligned).
    @size(16) tile_size_px: vec2<f32>,
    // A colour sensor's filters' response rows (photosites.wgsl; zero without colour).
    photosite_r: vec4<f32>,
    photosite_g: vec4<f32>,
    photosite_b: vec4<f32>,
    // The batch's first tiles that were drawn: all, or none where they are re-projected from
    // the reference.
    drawn_tiles: u32,
    // The re-projected tiles' first that have rectangles drawn directly (the test of each
    // texel against them costs; 12 bytes: the tiles start 16-aligned, as a uniform array
    // must).
    @size(12) rect_tiles: u32,
    tiles: array<CoarseTile, TILES>,
    // Each re-projected tile's rectangles drawn directly (apart, so that a tile's copy stays
    // small).
    rects: array<TileRects, TILES>,
}

@group(0) @binding(0) var atlas: texture_2d<f32>;
// Fine pinhole pixel position (corner convention) of each output pixel's centre.
@group(0) @binding(1) var centre_lut: texture_2d<f32>;
@group(0) @binding(2) var<uniform> batch: CoarseBatch;
// The reference of re-projected sub-frames: the middle sub-frame's radiance at the fine
// pinhole, a bilinear sampler, its depth.
@group(0) @binding(3) var pinhole: texture_2d<f32>;
@group(0) @binding(4) var pinhole_sampler: sampler;
@group(0) @binding(5) var pinhole_depth: texture_depth_2d;
// Fine re-projected sub-frames: the fine pinhole positions of each output pixel's 2 x 2
// sub-pixels, two a texel (as distort.wgsl reads them).
@group(0) @binding(6) var subpixel_lut: texture_2d<f32>;

// Whether the batch has tiles with rectangles drawn directly (a pipeline of its own: their
// loop's code costs the resolve about 4 % on lavapipe even where it runs no tile).
override RECTS: bool = false;

// Whether tile `i`'s texel at `at` is drawn directly.
fn drawn_at(i: u32, at: vec2<f32>) -> bool {
    var inside = false;
    for (var r = 0u; r < DRAWN_RECTS; r += 1u) {
        let q = batch.rects[i].drawn[r];
        inside = inside || (all(at >= q.xy) && all(at < q.zw));
    }
    return inside;
}

// Steps of the fixed-point search: over an exposure the image moves a few pixels, nearly a
// shift, so each step cuts the error many times over.
const SEARCH_STEPS: u32 = 2u;

// The fine pinhole position whose surface point (its depth in the reference) tile `i`'s
// camera sees at `want`, its own pixel: from `start`, each step moves the guess by how far the
// point it sees lands from `want` (`per_px` fine pixels a pixel of the tile's own).
fn search(tile: CoarseTile, want: vec2<f32>, start: vec2<f32>, per_px: f32) -> vec2<f32> {
    let maxq = vec2<i32>(textureDimensions(pinhole_depth)) - 1;
    var q = start;
    for (var s = 0u; s < SEARCH_STEPS; s += 1u) {
        let t = clamp(vec2<i32>(floor(q)), vec2<i32>(0), maxq);
        let h = tile.from_reference * vec4<f32>(q, textureLoad(pinhole_depth, t, 0), 1.0);
        q += (want - h.xy / h.w) * per_px;
    }
    return q;
}

// The reference's radiance at fine pinhole position q (bilinear).
fn reference_at(q: vec2<f32>) -> vec3<f32> {
    let size = vec2<f32>(textureDimensions(pinhole));
    return textureSampleLevel(pinhole, pinhole_sampler, q / size, 0.0).rgb;
}

// Where in the reference coarse tile `i`'s sample at its texel `texel` is found: the
// search starts from the same place less the tile's jitter.
fn found(tile: CoarseTile, texel: vec2<i32>) -> vec2<f32> {
    let want = vec2<f32>(texel) + 0.5;
    let start = (want - tile.jitter_px) / batch.coarse_scale;
    return search(tile, want, start, 1.0 / batch.coarse_scale);
}

// The radiance that sample sees, found in the reference.
fn reprojected(tile: CoarseTile, texel: vec2<i32>) -> vec3<f32> {
    return reference_at(found(tile, texel));
}

// The reference's depth at fine pinhole position q (its texel's), clamped to the edge.
fn depth_at(q: vec2<f32>) -> f32 {
    let maxq = vec2<i32>(textureDimensions(pinhole_depth)) - 1;
    return textureLoad(pinhole_depth, clamp(vec2<i32>(floor(q)), vec2<i32>(0), maxq), 0);
}

// Tile `i`'s pixel of the reference's fine pinhole position q at depth d.
fn in_tile(tile: CoarseTile, q: vec2<f32>, d: f32) -> vec2<f32> {
    let h = tile.from_reference * vec4<f32>(q, d, 1.0);
    return h.xy / h.w;
}

// Whether the search is not to be trusted for that sample: the point it ends on is outside
// the reference, or lands outside the sample's texel of the tile's own view (a disocclusion);
// or it lies near a depth edge, where a nearer surface may cover it in this view though not in
// the reference: a depth tap up to the tile's `edge_px` away along either axis would land, in
// this view, over half a texel from where it would at the point's own depth.
fn unseen(tile: CoarseTile, edge_px: f32, texel: vec2<i32>) -> bool {
    let q = found(tile, texel);
    let size = vec2<f32>(textureDimensions(pinhole_depth));
    if any(q < vec2<f32>(0.0)) || any(q >= size) {
        return true;
    }
    let d = depth_at(q);
    let miss = abs(in_tile(tile, q, d) - (vec2<f32>(texel) + 0.5));
    var worst = max(miss.x, miss.y);
    for (var t = 0u; t < 8u; t += 1u) {
        let r = edge_px * select(0.5, 1.0, t >= 4u);
        let axis = select(vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 0.0), (t & 2u) == 0u);
        let n = q + axis * select(-r, r, (t & 1u) == 1u);
        worst = max(worst, length(in_tile(tile, n, depth_at(n)) - in_tile(tile, n, d)));
    }
    return worst > 0.5;
}

struct StampOut {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) tile: u32,
}

// A tile's stamp: a triangle over the whole tile (its viewport; the scissor keeps its
// rectangle), the tile its instance.
@vertex
fn vs_stamp(@builtin(vertex_index) i: u32, @builtin(instance_index) tile: u32) -> StampOut {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: StampOut;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.tile = tile;
    return out;
}

// The atlas's depth in a tile's rectangle drawn directly: open (1) where the search is not to
// be trusted, so that the scene is drawn there; shut (0) elsewhere.
@fragment
fn fs_stamp(in: StampOut) -> @builtin(frag_depth) f32 {
    let tile = batch.tiles[in.tile];
    let texel = vec2<i32>(floor(in.position.xy - tile.origin_px));
    return select(0.0, 1.0, unseen(tile, batch.rects[in.tile].edge_px, texel));
}

struct ResolveOut {
    @location(0) radiance: vec4<f32>,
    // A colour sensor's photosites: a coarse share is one sample of the pixel, so each of its
    // photosites sees it.
    @location(1) photosites: vec4<f32>,
}

@fragment
fn fs_resolve_coarse(in: FullscreenOut) -> ResolveOut {
    let px = vec2<i32>(floor(in.position.xy));
    let p = textureLoad(centre_lut, px, 0).xy * batch.coarse_scale;
    let row = in.position.y / f32(textureDimensions(centre_lut).y);
    let maxc = vec2<i32>(batch.tile_size_px) - 1;
    var sum = vec3<f32>(0.0);
    for (var i = 0u; i < batch.drawn_tiles; i += 1u) {
        let tile = batch.tiles[i];
        let texel = clamp(vec2<i32>(floor(p + tile.jitter_px)), vec2<i32>(0), maxc);
        let c = textureLoad(atlas, texel + vec2<i32>(tile.origin_px), 0).rgb;
        sum += c * shutter_share(row, tile.slice_s, batch.exposure_s, batch.readout_s);
    }
    var rects_end = batch.drawn_tiles;
    if RECTS {
        rects_end += batch.rect_tiles;
        for (var i = batch.drawn_tiles; i < rects_end; i += 1u) {
            let tile = batch.tiles[i];
            let texel = clamp(vec2<i32>(floor(p + tile.jitter_px)), vec2<i32>(0), maxc);
            // Drawn directly where the stamp opened the depth (alpha 1 there), else
            // re-projected.
            var c = vec4<f32>(0.0);
            if drawn_at(i, vec2<f32>(texel)) {
                c = textureLoad(atlas, texel + vec2<i32>(tile.origin_px), 0);
            }
            if c.a < 0.5 {
                c = vec4<f32>(reprojected(tile, texel), 1.0);
            }
            sum += c.rgb * shutter_share(row, tile.slice_s, batch.exposure_s, batch.readout_s);
        }
    }
    for (var i = rects_end; i < batch.tile_count; i += 1u) {
        let tile = batch.tiles[i];
        let texel = clamp(vec2<i32>(floor(p + tile.jitter_px)), vec2<i32>(0), maxc);
        sum += reprojected(tile, texel) * shutter_share(row, tile.slice_s, batch.exposure_s, batch.readout_s);
    }
    var out: ResolveOut;
    out.radiance = vec4<f32>(sum, 1.0);
    if PHOTOSITES {
        out.photosites = through_filters(sum, batch.photosite_r.xyz, batch.photosite_g.xyz, batch.photosite_b.xyz);
    }
    return out;
}

// Fine sub-frames re-projected (a lightly blurred exposure, its few sub-frames supersampled
// when drawn): each output pixel's 2 x 2 sub-pixels, at the fine pinhole positions the lens
// maps them to (the warp's taps, distort.wgsl), found in the reference and tapped there, each
// a quarter of the sub-frame's share; a colour sensor's photosites each their own tap.
@fragment
fn fs_resolve_fine(in: FullscreenOut) -> ResolveOut {
    let px = vec2<i32>(floor(in.position.xy));
    let row = in.position.y / f32(textureDimensions(centre_lut).y);
    let top = textureLoad(subpixel_lut, vec2<i32>(px.x, px.y * 2), 0);
    let bottom = textureLoad(subpixel_lut, vec2<i32>(px.x, px.y * 2 + 1), 0);
    var sum = vec3<f32>(0.0);
    var quad = vec4<f32>(0.0);
    for (var i = 0u; i < batch.tile_count; i += 1u) {
        let tile = batch.tiles[i];
        let share = shutter_share(row, tile.slice_s, batch.exposure_s, batch.readout_s);
        let a = reference_at(search(tile, top.xy, top.xy, 1.0));
        let b = reference_at(search(tile, top.zw, top.zw, 1.0));
        let c = reference_at(search(tile, bottom.xy, bottom.xy, 1.0));
        let d = reference_at(search(tile, bottom.zw, bottom.zw, 1.0));
        sum += (a + b + c + d) * (0.25 * share);
        if PHOTOSITES {
            let g = batch.photosite_g.xyz;
            quad += vec4<f32>(dot(batch.photosite_r.xyz, a), dot(g, b), dot(g, c), dot(batch.photosite_b.xyz, d)) * share;
        }
    }
    var out: ResolveOut;
    out.radiance = vec4<f32>(sum, 1.0);
    out.photosites = quad;
    return out;
}
