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

struct CoarseTile {
    // The tile's jitter: its pinhole's principal point shift, coarse pixels.
    jitter_px: vec2<f32>,
    // Its origin in the atlas, pixels.
    origin_px: vec2<f32>,
    // The sub-frame's slice of time (start, end), seconds from the frame's time; 16 bytes, so
    // that the tiles' stride is the uniform array's 32.
    @size(16) slice_s: vec2<f32>,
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
    // A tile's size, pixels (16 bytes: the tiles start 16-aligned, as a uniform array must).
    @size(16) tile_size_px: vec2<f32>,
    // A colour sensor's filters' response rows (photosites.wgsl; zero without colour).
    photosite_r: vec4<f32>,
    photosite_g: vec4<f32>,
    photosite_b: vec4<f32>,
    tiles: array<CoarseTile, TILES>,
}

@group(0) @binding(0) var atlas: texture_2d<f32>;
// Fine pinhole pixel position (corner convention) of each output pixel's centre.
@group(0) @binding(1) var centre_lut: texture_2d<f32>;
@group(0) @binding(2) var<uniform> batch: CoarseBatch;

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
    for (var i = 0u; i < batch.tile_count; i += 1u) {
        let tile = batch.tiles[i];
        let texel = clamp(vec2<i32>(floor(p + tile.jitter_px)), vec2<i32>(0), maxc);
        let c = textureLoad(atlas, texel + vec2<i32>(tile.origin_px), 0).rgb;
        sum += c * shutter_share(row, tile.slice_s, batch.exposure_s, batch.readout_s);
    }
    var out: ResolveOut;
    out.radiance = vec4<f32>(sum, 1.0);
    if PHOTOSITES {
        out.photosites = through_filters(sum, batch.photosite_r.xyz, batch.photosite_g.xyz, batch.photosite_b.xyz);
    }
    return out;
}
