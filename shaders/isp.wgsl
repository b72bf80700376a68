// The colour webcam's ISP, after the sensor's mosaic (sensor.wgsl's fs_mosaic): the grey-world
// auto white balance in two reductions (`fs_raw_means`: each BLOCK x BLOCK block's mean red,
// green and blue photosite over its unclipped RGGB quads; `fs_awb`: the frame's, to the gains
// that make red and blue average as green, within the ISP's range), then `fs_isp`: bilinear
// demosaicing (each photosite keeps its channel and takes the others as the mean of its
// nearest photosites of each, the mosaic mirrored at its edges), the mean of each output
// pixel's 2 x 2 photosites, the white-balance gains (clipped at full scale), the colour
// matrix, the sRGB curve and 8-bit codes. swarmcam-core's `sensor::cfa` is the CPU reference.

// The mosaic, two photosites a side an output pixel (fs_raw_means, fs_isp), or the block
// means (fs_awb).
@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var<uniform> sensor: SensorParams;
// The white-balance gains (fs_isp; the other entry points do not read it).
@group(0) @binding(2) var gains: texture_2d<f32>;

override OUTPUT_NOISE: bool = false;

@fragment
fn fs_raw_means(in: FullscreenOut) -> @location(0) vec4<f32> {
    let t = vec2<i32>(floor(in.position.xy));
    let size = vec2<i32>(textureDimensions(source));
    // A block of BLOCK x BLOCK output pixels: twice that many photosites a side.
    let b = 2 * i32(BLOCK);
    var sum = vec3<f32>(0.0);
    var quads = 0.0;
    // Whole RGGB quads (BLOCK is even), those with a photosite near full scale left out: the
    // white balance sees only what the sensor measured.
    for (var y = 0; y < b; y += 2) {
        for (var x = 0; x < b; x += 2) {
            let p = t * b + vec2<i32>(x, y);
            if all(p + vec2<i32>(1) < size) {
                let red = textureLoad(source, p, 0).r;
                let g1 = textureLoad(source, p + vec2<i32>(1, 0), 0).r;
                let g2 = textureLoad(source, p + vec2<i32>(0, 1), 0).r;
                let blue = textureLoad(source, p + vec2<i32>(1, 1), 0).r;
                if max(max(red, blue), max(g1, g2)) < sensor.awb_saturation {
                    sum += vec3<f32>(red, 0.5 * (g1 + g2), blue);
                    quads += 1.0;
                }
            }
        }
    }
    // The means, and the quads they cover (the block's weight).
    return vec4<f32>(sum / max(quads, 1.0), quads);
}

@fragment
fn fs_awb(in: FullscreenOut) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(source));
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var y = 0; y < size.y; y += 1) {
        for (var x = 0; x < size.x; x += 1) {
            let m = textureLoad(source, vec2<i32>(x, y), 0);
            sum += m.rgb * m.a;
            weight += m.a;
        }
    }
    // Nothing measured (every quad clipped or black): the gains for white.
    let white = vec3<f32>(
        dot(sensor.response_r.xyz, vec3<f32>(1.0)),
        dot(sensor.response_g.xyz, vec3<f32>(1.0)),
        dot(sensor.response_b.xyz, vec3<f32>(1.0)),
    );
    var mean = white;
    if weight > 0.0 && all(sum > vec3<f32>(0.0)) {
        mean = sum / weight;
    }
    let lo = sensor.awb_range.x;
    let hi = sensor.awb_range.y;
    return vec4<f32>(
        clamp(mean.g / mean.r, lo, hi),
        1.0,
        clamp(mean.g / mean.b, lo, hi),
        1.0,
    );
}

fn mirrored(p: vec2<i32>, size: vec2<i32>) -> vec2<i32> {
    let q = abs(p);
    return select(q, 2 * size - 2 - q, q >= size);
}

fn raw_at(p: vec2<i32>) -> f32 {
    return textureLoad(source, mirrored(p, vec2<i32>(textureDimensions(source))), 0).r;
}

// Bilinear demosaicing of photosite `q`: its camera RGB.
fn demosaic(q: vec2<i32>) -> vec3<f32> {
    let own = raw_at(q);
    let l = raw_at(q + vec2<i32>(-1, 0));
    let r = raw_at(q + vec2<i32>(1, 0));
    let u = raw_at(q + vec2<i32>(0, -1));
    let d = raw_at(q + vec2<i32>(0, 1));
    let cross = 0.25 * (l + r + u + d);
    let diagonal = 0.25 * (raw_at(q + vec2<i32>(-1, -1)) + raw_at(q + vec2<i32>(1, -1))
        + raw_at(q + vec2<i32>(-1, 1)) + raw_at(q + vec2<i32>(1, 1)));
    let across = 0.5 * (l + r);
    let down = 0.5 * (u + d);
    let odd = vec2<bool>((q.x & 1) == 1, (q.y & 1) == 1);
    if !odd.x && !odd.y {
        return vec3<f32>(own, cross, diagonal);
    } else if odd.x && odd.y {
        return vec3<f32>(diagonal, cross, own);
    } else if odd.x {
        // Green on a red row: red beside it, blue above and below.
        return vec3<f32>(across, own, down);
    }
    return vec3<f32>(down, own, across);
}

// Output pixel `p`: its four photosites demosaiced and averaged (the ISP's scaling of the
// sensor to the output size), white-balanced, colour-corrected, encoded.
@fragment
fn fs_isp(in: FullscreenOut) -> @location(0) vec4<f32> {
    let p = vec2<i32>(floor(in.position.xy));
    let q = 2 * p;
    let camera = 0.25 * (demosaic(q) + demosaic(q + vec2<i32>(1, 0))
        + demosaic(q + vec2<i32>(0, 1)) + demosaic(q + vec2<i32>(1, 1)));
    // Balanced, each channel clipped where green clips (the smallest gain), so that a pixel
    // clipped in every channel stays white.
    let balanced = min(camera * textureLoad(gains, vec2<i32>(0, 0), 0).rgb, vec3<f32>(1.0));
    let rgb = vec3<f32>(
        dot(sensor.matrix_r.xyz, balanced),
        dot(sensor.matrix_g.xyz, balanced),
        dot(sensor.matrix_b.xyz, balanced),
    );
    var code = srgb_encode(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)));
    if OUTPUT_NOISE {
        let width = textureDimensions(source).x / 2u;
        var state = pcg(sensor.seed_lo ^ pcg(sensor.seed_hi ^ pcg(~(u32(p.y) * width + u32(p.x)))));
        let h0 = gaussian2(&state);
        let h1 = gaussian2(&state);
        code += sensor.output_noise * vec3<f32>(h0, h1.x);
    }
    return vec4<f32>(clamp(code, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
}
